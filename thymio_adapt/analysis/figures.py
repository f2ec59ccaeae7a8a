"""
Figures drawn from the per-variant summary data (see summary.py).

The house style every study's figures share (:func:`styled`, :func:`save_figure`): a 300 dpi PNG,
an SVG with real text (``svg.fonttype: none``) and a PDF at paper width (7 in); legends under the
axes, never on the data (:func:`legend_outside`), with the variants' readable labels (``label``);
confidence bands drawn as a light fill with dashed edges in the line's colour, so overlapping bands
stay apart (:func:`line_with_band`); integer ticks on count axes; axes wide enough for every
plotted bound, negative ones included.

x axes use the indices of ``summary.json``: evaluation k and generation g (both from 0) are drawn
at k and g. Bands are 90 % t-intervals over runs clipped to the metric's range; none is drawn
where a variant has a single repetition. Output is deterministic (no dates, fixed SVG ids), so
the same summary gives the same files.

May import numpy, matplotlib and thymio_adapt.analysis / thymio_adapt.records.
"""

from __future__ import annotations

import functools
import warnings
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from thymio_adapt.records import N_SENSORS  # noqa: E402

DPI = 300
WIDTH_IN = 7.0  # two-column paper width
FORMATS = ("png", "svg", "pdf")
_RC = {
    "svg.hashsalt": "thymio_adapt",
    "svg.fonttype": "none",
    "pdf.fonttype": 42,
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


def new_figure(nrows: int = 1, ncols: int = 1, height: float = 3.2, **kw):
    return plt.subplots(nrows, ncols, figsize=(WIDTH_IN, height), **kw)


def save_figure(
    fig, path: str | Path, formats: tuple[str, ...] = FORMATS, tight: bool = True
) -> list[Path]:
    """
    Write ``fig`` as ``path`` with each suffix in ``formats`` (PNG at :data:`DPI`); closes it.

    Metadata carries no date or software version, so equal figures give equal files. The saved
    area is the drawn one (``bbox_inches="tight"``), so a legend under the axes or a long label is
    never cut. ``tight=False`` keeps the figure's own layout (e.g. one with a shared colour bar).
    """
    base = Path(path).with_suffix("")
    written = []
    with plt.rc_context(_RC), warnings.catch_warnings():
        # many variants: the legend under the axes is wider than tight_layout can fit; the saved
        # area is the drawn one anyway (bbox_inches="tight")
        warnings.filterwarnings("ignore", "Tight layout not applied", UserWarning)
        if tight:
            fig.tight_layout()
        for fmt in formats:
            out = base.with_suffix("." + fmt)
            meta = {
                "png": {"Software": None},
                "svg": {"Date": None, "Creator": None},
                "pdf": {"CreationDate": None, "Creator": None, "Producer": None},
            }[fmt]
            fig.savefig(out, dpi=DPI, metadata=meta, bbox_inches="tight", pad_inches=0.04)
            written.append(out)
    plt.close(fig)
    return written


def _colors(names: list[str]) -> dict[str, Any]:
    cmap = plt.get_cmap("tab10")
    return {name: cmap(i % 10) for i, name in enumerate(sorted(names))}


def as_float_array(values) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def ci_band(ci_pairs) -> tuple[np.ndarray, np.ndarray]:
    lo = as_float_array([None if p is None else p[0] for p in ci_pairs])
    hi = as_float_array([None if p is None else p[1] for p in ci_pairs])
    return lo, hi


def _save(fig, path: Path) -> list[Path]:
    return save_figure(fig, path)


def line_with_band(ax, x, y, lo, hi, color, label: str, fmt: str, **kw) -> None:
    """
    Draw a mean line and its confidence band (none where the CI is undefined, n < 2).

    The band is a light fill with dashed edges in the line's colour.
    """
    ax.plot(x, y, fmt, color=color, label=label, **kw)
    if np.isfinite(lo).any():
        ax.fill_between(x, lo, hi, facecolor=color, alpha=0.10, lw=0)
        for edge in (lo, hi):
            ax.plot(x, edge, color=color, lw=0.6, ls=(0, (3, 2)), alpha=0.9)


def legend_outside(ax, below: float = 0.16, ncol: int = 2, **kw) -> None:
    """Put the axes' legend under its x label (``below``: axes fraction), never over the data."""
    ax.legend(
        loc="upper center", bbox_to_anchor=(0.5, -below), ncol=ncol, frameon=False, **kw
    )


def span_with(values, low: float, high: float, margin: float = 0.02) -> tuple[float, float]:
    """Return axis limits covering [low, high] and every finite value (negative bounds too)."""
    arr = np.concatenate([np.ravel(np.asarray(v, dtype=float)) for v in values] or [np.array([])])
    arr = arr[np.isfinite(arr)]
    lo = min(low, float(arr.min())) if arr.size else low
    hi = max(high, float(arr.max())) if arr.size else high
    pad = margin * (hi - lo)
    return lo - pad, hi + pad


def _finish_fitness_axes(fig, ax, path: Path, xlabel: str, title: str, plotted) -> list[Path]:
    ax.set_xlabel(xlabel)
    ax.set_ylabel("fitness / max fitness")
    ax.set_ylim(*span_with(plotted, 0.0, 1.0))
    ax.set_title(title)
    ax.grid(alpha=0.3)
    legend_outside(ax, fontsize="small")
    return _save(fig, path)


@styled
def plot_fitness(variants: dict[str, dict[str, Any]], path: Path) -> list[Path] | None:
    """Normalised fitness over evaluations, one line per variant (seed figs. 6–8)."""
    names = [n for n in sorted(variants) if variants[n]["evaluations"]]
    if not names:
        return None
    colors = _colors(list(variants))
    fig, ax = new_figure()
    plotted = []
    for name in names:
        v = variants[name]
        keys = ("mean_curve", "curve_ci90_low", "curve_ci90_high")
        y, lo, hi = (as_float_array(v[k]) for k in keys)
        plotted += [y, lo, hi]
        line_with_band(
            ax, np.array(v["evaluations"]), y, lo, hi, colors[name], _label(name, v), "-", lw=1.2
        )
    lifetimes = {
        variants[n]["lifetime"]
        for n in names
        if variants[n]["evolution"] and variants[n]["lifetime"]
    }
    if len(lifetimes) == 1:
        life = lifetimes.pop()
        last = max(variants[n]["evaluations"][-1] + 1 for n in names)
        for b in range(life, last, life):  # between the last of a generation and the next
            ax.axvline(b - 0.5, color="0.6", ls=":", lw=0.8)
    return _finish_fitness_axes(
        fig,
        ax,
        path,
        "evaluation (index from 0, as in summary.json)",
        "Current-memome fitness, mean over robots (band: 90 % CI over repetitions)",
        plotted,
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
    fig, ax = new_figure()
    plotted = []
    for name in names:
        v = variants[name]
        y = as_float_array(v["generation_fitness_mean"])
        lo, hi = ci_band(v["generation_fitness_ci90"])
        plotted += [y, lo, hi]
        line_with_band(
            ax, np.array(v["generations"]), y, lo, hi, colors[name], _label(name, v), "o-", ms=3
        )
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    return _finish_fitness_axes(
        fig,
        ax,
        path,
        "generation (index from 0, as in summary.json)",
        "Average population fitness at the end of a generation (band: 90 % CI over repetitions)",
        plotted,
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
    fig, axes = new_figure(nrows, ncols, height=3.0 * nrows + 0.4, sharey=True, squeeze=False)
    flat = list(axes.ravel())
    for ax in flat[len(names):]:
        ax.set_visible(False)
    for ax, name in zip(flat, names):
        v = variants[name]
        gens = np.array(v["generations"], dtype=float)
        x = gens
        y = as_float_array(v[f"{key}_mean"])
        lo, hi = ci_band(v[f"{key}_ci90"])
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
        slope = (v.get(f"{key}_slope") or {}).get("mean")
        ok = np.isfinite(y)
        if slope is not None and ok.any():
            p = v[f"{key}_slope"].get("p_adjusted")
            ptxt = "p n/a" if p is None else (f"p = {p:.2g}" if p >= 1e-4 else "p < 0.0001")
            centre = gens[ok].mean()
            ax.plot(
                x,
                np.nanmean(y) + slope * (gens - centre),
                "--",
                color="0.3",
                label=f"mean per-run slope {slope:+.2f}/gen, "
                f"{v[f'{key}_slope'].get('correction', 'holm').capitalize()}-corrected {ptxt}",
            )
        ax.set_title(f"{v.get('label') or name}\n(n={v['n']} runs, {ci_note})")
        ax.set_xlabel("generation (index from 0)")
        ax.set_ylim(-0.2, N_SENSORS + 0.2)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.grid(alpha=0.3)
        legend_outside(ax, below=0.28, ncol=1)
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
        "CI over runs",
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
