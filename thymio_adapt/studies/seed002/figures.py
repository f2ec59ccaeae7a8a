"""
Figures of seed 002 (DLES) from the summary of :mod:`.analysis`.

In the style of :mod:`.figures` (7 in wide, PNG at 300 dpi + SVG, deterministic files):

- ``fig7_<arena>``: best fitness per generation in the outer loop, in the inner (learning) loop
  (the run's best learner per learning generation), and diversity D per generation; mean ± sd over
  repetitions (P Fig. 7);
- ``fig8_<arena>``: Lamarckian's improvement over each other variant per generation, difference of
  the mean best fitness with its 90 % Welch interval (P Fig. 8);
- ``components_<arena>``: component distributions of the individuals with fitness > 0.3, one row
  per variant, one column per component (P Fig. 10-12);
- ``ablation_<parameter>``: Table I budget vs the budget with that parameter doubled, outer and
  inner loop (P Fig. 13-16).

Generations are drawn 1-based. May import numpy, matplotlib and this package's figure helpers.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from thymio_adapt.analysis.figures import (
    as_float_array,
    ci_band,
    line_with_band,
    new_figure,
    save_figure,
    styled,
)

import matplotlib.pyplot as plt  # noqa: E402  (figures sets the Agg backend)

VARIANT_ORDER = ("evolution_only", "baldwinian", "lamarckian")
VARIANT_COLORS = {
    "evolution_only": "tab:blue",
    "baldwinian": "tab:orange",
    "lamarckian": "tab:green",
}
COMPONENTS = ("wheels", "sensors", "joints", "casters")
PARAMETER_TITLES = {
    "outer_population": "outer evolution population size",
    "outer_generations": "outer evolution generations",
    "inner_population": "inner learning population size",
    "inner_generations": "inner learning generations",
}


def _arena_title(arena: str) -> str:
    return str(arena).replace("_", " ")


def _order(variants: dict[str, dict[str, Any]], names) -> list[str]:
    rank = {v: i for i, v in enumerate(VARIANT_ORDER)}
    return sorted(names, key=lambda n: (rank.get(variants[n]["variant"], 9), n))


def _legend(v: dict[str, Any], name: str) -> str:
    return f"{v.get('short_label') or v.get('label') or name} (n={v['n']})"


def _figure_legend(fig, ax, ncol: int = 3):
    """One legend for the whole figure, below the panels (long labels would squeeze them)."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize="small", frameon=False)
        fig.tight_layout(rect=(0, 0.1, 1, 1))


def _sd_band(v: dict[str, Any], key: str):
    y = as_float_array(v[f"{key}_mean"])
    sd = as_float_array(v[f"{key}_sd"])
    return y, y - sd, y + sd


def _finish(ax, xlabel: str, ylabel: str, title: str, ylim=(0.0, 1.02)):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.xaxis.get_major_locator().set_params(integer=True)


@styled
def plot_fig7(summary: dict[str, Any], arena: str, path: Path) -> list[Path] | None:
    variants = summary["variants"]
    info = summary["arenas"][arena]
    names = _order(variants, info.get("compared") or info["variants"])
    if not names:
        return None
    fig, axes = new_figure(1, 3, height=2.8)
    for n in names:
        v = variants[n]
        c = VARIANT_COLORS.get(v["variant"], "0.3")
        x = np.array(v["generations"]) + 1
        y, lo, hi = _sd_band(v, "best_fitness")
        line_with_band(
            axes[0],
            x,
            y,
            np.clip(lo, 0, 1),
            np.clip(hi, 0, 1),
            c,
            _legend(v, n),
            "o-",
            ms=2.5,
            lw=1.2,
        )
        if v["inner_generations"]:
            xi = np.array(v["inner_generations"]) + 1
            yi, li, hi_ = _sd_band(v, "inner_best_max")
            line_with_band(
                axes[1],
                xi,
                yi,
                np.clip(li, 0, 1),
                np.clip(hi_, 0, 1),
                c,
                _legend(v, n),
                "o-",
                ms=2.5,
                lw=1.2,
            )
        yd, ld, hd = _sd_band(v, "diversity")
        line_with_band(
            axes[2],
            x,
            yd * 1e3,
            np.clip(ld, 0, None) * 1e3,
            hd * 1e3,
            c,
            _legend(v, n),
            "o-",
            ms=2.5,
            lw=1.2,
        )
    _finish(axes[0], "outer generation", "best fitness", "evolution (outer loop)")
    _finish(axes[1], "learning generation", "best fitness", "learning (inner loop), best learner")
    _finish(
        axes[2], "outer generation", "diversity D (×10⁻³)", "morphological diversity", ylim=None
    )
    axes[2].set_ylim(bottom=0)
    fig.suptitle(f"{_arena_title(arena)}: mean ± sd over repetitions")
    _figure_legend(fig, axes[0])
    return save_figure(fig, path, tight=False)


@styled
def plot_fig8(summary: dict[str, Any], arena: str, path: Path) -> list[Path] | None:
    info = summary["arenas"][arena]
    imp = info.get("improvement") or {}
    if not imp:
        return None
    variants = summary["variants"]
    fig, ax = new_figure(height=2.8)
    for other in _order(variants, imp):
        row = imp[other]
        x = np.array(row["generations"]) + 1
        y = as_float_array(row["difference_mean"])
        lo, hi = ci_band(row["difference_ci90"])
        c = VARIANT_COLORS.get(variants[other]["variant"], "0.3")
        line_with_band(
            ax, x, y, lo, hi, c, f"Lamarckian − {_legend(variants[other], other)}", "o-", ms=3
        )
    ax.axhline(0.0, color="0.4", lw=0.8)
    _finish(
        ax,
        "outer generation",
        "difference of best fitness",
        ylim=None,
        title=f"{_arena_title(arena)}: improvement of Lamarckian (band: 90 % Welch interval)",
    )
    ax.legend(loc="upper left", fontsize="small")
    return save_figure(fig, path)


@styled
def plot_components(summary: dict[str, Any], arena: str, path: Path) -> list[Path] | None:
    variants = summary["variants"]
    info = summary["arenas"][arena]
    names = _order(variants, info.get("compared") or info["variants"])
    if not names:
        return None
    height = 1.5 * len(names) + 0.7
    fig, axes = new_figure(len(names), 4, height=height, sharex=True, squeeze=False)
    x = np.arange(17)
    for r, n in enumerate(names):
        row = axes[r]
        v = variants[n]
        comp = v["components"]
        total = comp["n_working"]
        c = VARIANT_COLORS.get(v["variant"], "0.3")
        for ax, name in zip(row, COMPONENTS):
            h = np.array(comp["histogram"][name], float)
            ax.bar(x, h / total if total else h, color=c, width=0.8)
            ax.set_ylim(0, 1)
            ax.grid(alpha=0.3, axis="y")
            ax.set_xticks([0, 4, 8, 12, 16])
            if r == len(names) - 1:
                ax.set_xlabel(f"number of {name}")
        row[0].set_ylabel(f"{v.get('short_label') or n}\n{total} working", fontsize=6.5)
    for ax, name in zip(axes[0], COMPONENTS):
        ax.set_title(name)
    fig.suptitle(
        f"{_arena_title(arena)}: components of individuals with fitness > "
        f"{summary['working_threshold']} (fraction of them)"
    )
    return save_figure(fig, path)


@styled
def plot_ablation(summary: dict[str, Any], key: str, path: Path) -> list[Path] | None:
    row = summary["ablation"][key]
    variants = summary["variants"]
    pair = [row["baseline"], row["changed"]]
    fig, axes = new_figure(1, 2, height=2.8)
    for n, c in zip(pair, ("tab:gray", "tab:red")):
        v = variants[n]
        setup = row["setup_baseline"] if n == row["baseline"] else row["setup_changed"]
        b = v["budget"]
        label = (
            f"{setup or n}: "
            f"{b['outer_population']}/{b['outer_generations']}/{b['inner_population']}/"
            f"{b['inner_generations']} (n={v['n']})"
        )
        y, lo, hi = _sd_band(v, "best_fitness")
        line_with_band(
            axes[0],
            np.array(v["generations"]) + 1,
            y,
            np.clip(lo, 0, 1),
            np.clip(hi, 0, 1),
            c,
            label,
            "o-",
            ms=2.5,
        )
        if v["inner_generations"]:
            yi, li, hi_ = _sd_band(v, "inner_best_max")
            line_with_band(
                axes[1],
                np.array(v["inner_generations"]) + 1,
                yi,
                np.clip(li, 0, 1),
                np.clip(hi_, 0, 1),
                c,
                label,
                "o-",
                ms=2.5,
            )
    _finish(axes[0], "outer generation", "best fitness", "evolution (outer loop)")
    _finish(axes[1], "learning generation", "best fitness", "learning (inner loop), best learner")
    fig.suptitle(
        f"DLES, effect of the {PARAMETER_TITLES.get(row['parameter'], row['parameter'])} "
        f"({_arena_title(row['arena'])}, mean ± sd)\nsetup: population/generations/learning "
        "population/learning generations"
    )
    _figure_legend(fig, axes[0], ncol=2)
    return save_figure(fig, path, tight=False)


def draw_dles(summary: dict[str, Any], out_dir: str | Path) -> list[str]:
    """Every figure that applies; returns the written file names (PNG and SVG of each)."""
    out = Path(out_dir)
    written: list[str] = []
    jobs = []
    for arena in sorted(summary["arenas"]):
        jobs += [
            (plot_fig7, arena, f"fig7_{arena}"),
            (plot_fig8, arena, f"fig8_{arena}"),
            (plot_components, arena, f"components_{arena}"),
        ]
    for key in sorted(summary["ablation"]):
        jobs.append((plot_ablation, key, f"ablation_{key}"))
    for func, arg, stem in jobs:
        paths = func(summary, arg, out / stem)
        if paths is not None:
            written += [p.name for p in paths]
        plt.close("all")
    return written


__all__ = ["draw_dles", "plot_ablation", "plot_components", "plot_fig7", "plot_fig8"]
