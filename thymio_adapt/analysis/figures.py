"""
Figures drawn from the per-variant summary data (see summary.py).

Each written as a 300 dpi PNG and an SVG at paper width (7 in), legends with the variants' readable
labels (``label``).

x axes: evaluations are shown 1-based ("evaluations done": index k is drawn at k + 1), and so are
generations (generation 0 is drawn at 1). Bands are 90 % t-intervals clipped to the metric's
range; none is drawn where a variant has a single repetition. Output is deterministic (no dates,
fixed SVG ids), so the same summary gives the same files.

May import numpy, matplotlib and thymio_adapt.analysis / thymio_adapt.records.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..records import N_SENSORS  # noqa: E402

DPI = 300
WIDTH_IN = 7.0  # two-column paper width
FORMATS = ("png", "svg")
_RC = {
    "svg.hashsalt": "thymio_adapt",
    "svg.fonttype": "path",
    "font.size": 8.0,
    "axes.titlesize": 8.5,
    "legend.fontsize": 7.0,
}


def _label(name: str, v: dict[str, Any]) -> str:
    return f"{v.get('label') or name} (n={v['n']})"


def styled(func):
    """Run a figure function with the paper style (font sizes, deterministic SVG)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with plt.rc_context(_RC):
            return func(*args, **kwargs)

    return wrapper


def _new(nrows: int = 1, ncols: int = 1, height: float = 3.2, **kw):
    return plt.subplots(nrows, ncols, figsize=(WIDTH_IN, height), **kw)


def save_figure(
    fig, path: str | Path, formats: tuple[str, ...] = FORMATS, tight: bool = True
) -> list[Path]:
    """
    Write ``fig`` as ``path`` with each suffix in ``formats`` (PNG at :data:`DPI`); closes it.

    Metadata carries no date or software version, so equal figures give equal files.
    ``tight=False`` keeps the figure's own layout (e.g. one with a shared colour bar).
    """
    base = Path(path).with_suffix("")
    written = []
    with plt.rc_context(_RC):
        if tight:
            fig.tight_layout()
        for fmt in formats:
            out = base.with_suffix("." + fmt)
            meta = {"Software": None} if fmt == "png" else {"Date": None, "Creator": None}
            fig.savefig(out, dpi=DPI, metadata=meta)
            written.append(out)
    plt.close(fig)
    return written


def _colors(names: list[str]) -> dict[str, Any]:
    cmap = plt.get_cmap("tab10")
    return {name: cmap(i % 10) for i, name in enumerate(sorted(names))}


def _arr(values) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def _band(ci_pairs) -> tuple[np.ndarray, np.ndarray]:
    lo = _arr([None if p is None else p[0] for p in ci_pairs])
    hi = _arr([None if p is None else p[1] for p in ci_pairs])
    return lo, hi


def _save(fig, path: Path) -> list[Path]:
    return save_figure(fig, path)


def _line_with_band(ax, x, y, lo, hi, color, label: str, fmt: str, **kw) -> None:
    """Return a mean line and its confidence band (no band where the CI is undefined, n < 2)."""
    ax.plot(x, y, fmt, color=color, label=label, **kw)
    if np.isfinite(lo).any():
        ax.fill_between(x, lo, hi, color=color, alpha=0.2, lw=0)


def _finish_fitness_axes(fig, ax, path: Path, xlabel: str, title: str) -> list[Path]:
    ax.set_xlabel(xlabel)
    ax.set_ylabel("fitness / max fitness")
    ax.set_ylim(0.0, 1.02)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize="small")
    return _save(fig, path)


@styled
def plot_fitness(variants: dict[str, dict[str, Any]], path: Path) -> list[Path] | None:
    """Normalised fitness over evaluations, one line per variant (seed figs. 6–8)."""
    names = [n for n in sorted(variants) if variants[n]["evaluations"]]
    if not names:
        return None
    colors = _colors(list(variants))
    fig, ax = _new()
    for name in names:
        v = variants[name]
        _line_with_band(
            ax,
            np.array(v["evaluations"]) + 1,
            _arr(v["mean_curve"]),
            _arr(v["curve_ci90_low"]),
            _arr(v["curve_ci90_high"]),
            colors[name],
            _label(name, v),
            "-",
            lw=1.2,
        )
    lifetimes = {
        variants[n]["lifetime"]
        for n in names
        if variants[n]["evolution"] and variants[n]["lifetime"]
    }
    if len(lifetimes) == 1:
        life = lifetimes.pop()
        last = max(variants[n]["evaluations"][-1] + 1 for n in names)
        for b in range(life, last, life):
            ax.axvline(b, color="0.6", ls=":", lw=0.8)
    return _finish_fitness_axes(
        fig,
        ax,
        path,
        "evaluations",
        "Current-memome fitness, mean over robots (band: 90 % CI over repetitions)",
    )


def _evolution_names(variants) -> list[str]:
    return [n for n in sorted(variants) if variants[n]["evolution"] and variants[n]["generations"]]


@styled
def plot_generation_fitness(variants: dict[str, dict[str, Any]], path: Path) -> list[Path] | None:
    """Average population fitness at the end of each generation (seed fig. 9)."""
    names = _evolution_names(variants)
    if not names:
        return None
    colors = _colors(list(variants))
    fig, ax = _new()
    for name in names:
        v = variants[name]
        _line_with_band(
            ax,
            np.array(v["generations"]) + 1,
            _arr(v["generation_fitness_mean"]),
            *_band(v["generation_fitness_ci90"]),
            colors[name],
            _label(name, v),
            "o-",
            ms=3,
        )
    ax.xaxis.get_major_locator().set_params(integer=True)
    return _finish_fitness_axes(
        fig,
        ax,
        path,
        "generation",
        "Average population fitness at the end of a generation (band: 90 % CI over repetitions)",
    )


def _per_variant_panels(
    variants, path: Path, key: str, ylabel: str, title: str, ci_note: str
) -> list[Path] | None:
    names = _evolution_names(variants)
    if not names:
        return None
    colors = _colors(list(variants))
    ncols = min(len(names), 2)
    nrows = -(-len(names) // ncols)
    fig, axes = _new(nrows, ncols, height=2.6 * nrows + 0.4, sharey=True, squeeze=False)
    flat = list(axes.ravel())
    for ax in flat[len(names):]:
        ax.set_visible(False)
    for ax, name in zip(flat, names):
        v = variants[name]
        gens = np.array(v["generations"], dtype=float)
        x = gens + 1
        y = _arr(v[f"{key}_mean"])
        lo, hi = _band(v[f"{key}_ci90"])
        err = np.vstack([y - lo, hi - y])
        if np.isfinite(err).any():
            ax.errorbar(
                x,
                y,
                yerr=np.nan_to_num(err),
                fmt="o",
                color=colors[name],
                capsize=3,
                label="mean, 90 % CI",
            )
        else:
            ax.plot(x, y, "o", color=colors[name], label="mean")
        fit = v[f"{key}_fit"]
        if fit["slope"] is not None:
            p = fit.get("p_value")
            ptxt = "p n/a" if p is None else (f"p = {p:.2g}" if p >= 1e-4 else "p < 0.0001")
            ax.plot(
                x,
                fit["slope"] * gens + fit["intercept"],
                "--",
                color="0.3",
                label=f"linear trend {fit['slope']:+.2f}/gen, {ptxt}",
            )
        ax.set_title(f"{v.get('label') or name}\n(n={v['n']} runs, {ci_note})")
        ax.set_xlabel("generation")
        ax.set_ylim(-0.2, N_SENSORS + 0.2)
        ax.xaxis.get_major_locator().set_params(integer=True)
        ax.grid(alpha=0.3)
        ax.legend(loc="lower left")
    for row in axes:
        row[0].set_ylabel(ylabel)
    fig.suptitle(title)
    return _save(fig, path)


@styled
def plot_active_sensors(variants: dict[str, dict[str, Any]], path: Path) -> list[Path] | None:
    """Active sensors per individual at the end of each generation (seed fig. 10, top row)."""
    return _per_variant_panels(
        variants,
        path,
        "active_sensors",
        "active sensors per individual",
        "Active sensors at the end of each generation",
        "CI over individuals × runs",
    )


@styled
def plot_agreement(variants: dict[str, dict[str, Any]], path: Path) -> list[Path] | None:
    """Level of agreement per generation (seed fig. 10, bottom row)."""
    return _per_variant_panels(
        variants,
        path,
        "agreement",
        "level of agreement (sensors, of 7)",
        "Level of agreement: sensors with the same status on all robots",
        "CI over runs",
    )


def draw_all(variants: dict[str, dict[str, Any]], out_dir: str | Path) -> list[str]:
    """Draw every figure that applies; returns the written file names (PNG and SVG of each)."""
    out = Path(out_dir)
    written: list[str] = []
    for stem, func in (
        ("fitness", plot_fitness),
        ("generation_fitness", plot_generation_fitness),
        ("active_sensors", plot_active_sensors),
        ("agreement", plot_agreement),
    ):
        paths = func(variants, out / stem)
        if paths is not None:
            written += [p.name for p in paths]
    return written
