"""
Seed 001's figures (Heinerman et al. 2019, Figs. 2–5, plus fitness curves).

Drawn from plain arrays and dicts, each written as a 300 dpi PNG and an SVG at paper width (see
:func:`.figures.save_figure`).

Drawn from plain arrays and dicts, each written as a 300 dpi PNG and an SVG at paper width (see
:func:`.figures.save_figure`).

Drawn from plain arrays and dicts, each written as a 300 dpi PNG and an SVG at paper width (see
:func:`.figures.save_figure`).

Each ``plot_*`` function takes its data and an output path (suffix ignored) and returns the
written paths; the matching ``*_figure`` function builds the matplotlib Figure alone (for tests
and for callers that want to add to it). Configurations appear in the order of the mapping given
(pass them in rank order). A measure that is undefined (``None``, or a :class:`.measures.Value`
without value) is drawn as "n/a", never as a number.

May import numpy, matplotlib and thymio_adapt.analysis.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Hashable, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from thymio_adapt.analysis.figures import WIDTH_IN, save_figure, styled  # noqa: E402
from thymio_adapt.studies.seed001.measures import (  # noqa: E402
    Quality,
    Value,
    median_curve,
    strip_order,
)

CMAP = "turbo"  # blue (low) to red (high), as the seed's Fig. 3


def _value(v: Any) -> float | None:
    """Return a plain float or None from a float, None, a :class:`Value` or its JSON dict."""
    if v is None:
        return None
    if isinstance(v, Value):
        return v.value
    if isinstance(v, Mapping):
        return None if v.get("value") is None else float(v["value"])
    f = float(v)
    return f if np.isfinite(f) else None


def _quality(q: Any) -> tuple[float, float, float]:
    if isinstance(q, Quality):
        return q.median, q.q1, q.q3
    if isinstance(q, Mapping):
        return float(q["median"]), float(q["q1"]), float(q["q3"])
    med, q1, q3 = q
    return float(med), float(q1), float(q3)


def _robots(n: Hashable) -> str:
    return f"{n} robot" + ("" if n == 1 else "s")


# ------------------------------------------------------------------ Fig. 2


@styled
def quality_figure(
    qualities: Mapping[Hashable, Any], groups: Mapping[str, Sequence[Hashable]] | None = None
):
    """
    Quality (median of the runs' final performance) and its interquartile range per configuration.

    By rank (Fig. 2). ``qualities``: config id → Quality / {median, q1, q3} / (median, q1, q3), in
    rank order; ``groups`` (e.g. ``select_groups``) are shaded.
    """
    ids = list(qualities)
    if not ids:
        raise ValueError("quality_figure needs at least one configuration")
    vals = np.array([_quality(qualities[c]) for c in ids])
    x = np.arange(1, len(ids) + 1)
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 2.8))
    for (name, members), color in zip(
        sorted((groups or {}).items()), ("tab:green", "tab:orange", "tab:purple")
    ):
        ranks = [ids.index(c) + 1 for c in members if c in ids]
        if ranks:
            ax.axvspan(
                min(ranks) - 0.5,
                max(ranks) + 0.5,
                color=color,
                alpha=0.12,
                lw=0,
                label=f"{name} configurations",
            )
    ax.errorbar(
        x,
        vals[:, 0],
        yerr=np.vstack([vals[:, 0] - vals[:, 1], vals[:, 2] - vals[:, 0]]),
        fmt="o",
        ms=3,
        color="k",
        ecolor="0.45",
        capsize=2,
        lw=0.8,
        label="quality (median), interquartile range",
    )
    ax.set_xlabel("rank of the configuration")
    ax.set_ylabel("performance in the final generation\n(median fitness)")
    ax.set_xlim(0.3, len(ids) + 0.7)
    step = 5 if len(ids) > 20 else 1
    ax.set_xticks([1] + list(range(step, len(ids) + 1, step)) if step > 1 else list(x))
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left")
    ax.set_title("Quality of the configurations, individual learning (1 robot)")
    return fig


def plot_quality(
    qualities: Mapping[Hashable, Any],
    path: str | Path,
    groups: Mapping[str, Sequence[Hashable]] | None = None,
) -> list[Path]:
    """Fig. 2 as PNG + SVG; see :func:`quality_figure`."""
    return save_figure(quality_figure(qualities, groups), path)


# ------------------------------------------------------------------ Fig. 3


def _strip_matrix(runs: Sequence[Sequence[float]]) -> np.ndarray:
    ordered = strip_order(runs)
    width = max(r.size for r in ordered)
    m = np.full((len(ordered), width), np.nan)
    for i, r in enumerate(ordered):
        m[i, : r.size] = r
    return m


@styled
def strips_figure(
    strips: Mapping[Hashable, Mapping[Hashable, Sequence[Sequence[float]]]],
    vmax: float | None = None,
):
    """
    Final-generation fitness of every individual of every run (Fig. 3).

    One row of panels per group size (``strips`` key, e.g. 1, 2, 4), one column per configuration
    (inner key, e.g. the rank); in a panel one bar per run, runs sorted by their fitness sum and
    individuals by fitness, colour = fitness (robots' individuals pooled).
    """
    sizes = list(strips)
    configs: list[Hashable] = []
    for s in sizes:
        configs += [c for c in strips[s] if c not in configs]
    if not sizes or not configs:
        raise ValueError("strips_figure needs at least one group size and one configuration")
    top = (
        vmax
        if vmax is not None
        else max(
            float(np.max(np.concatenate([np.ravel(r) for r in runs])))
            for s in sizes
            for runs in strips[s].values()
        )
    )
    top = top if top > 0 else 1.0
    fig, axes = plt.subplots(
        len(sizes),
        len(configs),
        figsize=(WIDTH_IN, 1.5 * len(sizes) + 0.8),
        squeeze=False,
        sharey="row",
    )
    image = None
    for i, s in enumerate(sizes):
        for j, c in enumerate(configs):
            ax = axes[i][j]
            ax.set_xticks([])
            ax.set_yticks([])
            if c in strips[s]:
                m = _strip_matrix(strips[s][c])
                image = ax.imshow(
                    m, aspect="auto", cmap=CMAP, vmin=0.0, vmax=top, interpolation="nearest"
                )
            else:
                ax.text(
                    0.5, 0.5, "n/a", ha="center", va="center", transform=ax.transAxes, fontsize=6
                )
            if i == 0:
                ax.set_title(str(c), fontsize=6.5)
            if j == 0:
                ax.set_ylabel(_robots(s), fontsize=7)
    fig.supxlabel(
        "configuration (rank); in each panel: individuals sorted by fitness, one bar per run",
        fontsize=7,
    )
    if image is not None:
        fig.colorbar(image, ax=axes.ravel().tolist(), fraction=0.02, pad=0.01, label="fitness")
    return fig


def plot_strips(
    strips: Mapping[Hashable, Mapping[Hashable, Sequence[Sequence[float]]]],
    path: str | Path,
    vmax: float | None = None,
) -> list[Path]:
    """Fig. 3 as PNG + SVG; see :func:`strips_figure`."""
    return save_figure(strips_figure(strips, vmax), path, tight=False)  # the shared colour bar


# ------------------------------------------------------------------ Fig. 4 and 5


def _bars(
    ax, configs: list[Hashable], series: list[tuple[str, list[float | None], str]], baseline: float
) -> None:
    width = 0.8 / len(series)
    x = np.arange(len(configs))
    for k, (name, vals, color) in enumerate(series):
        pos = x - 0.4 + width * (k + 0.5)
        defined = [(p, v) for p, v in zip(pos, vals) if v is not None]
        if defined:
            ax.bar(
                [p for p, _ in defined],
                [v - baseline for _, v in defined],
                width,
                bottom=baseline,
                color=color,
                label=name,
            )
        for p, v in zip(pos, vals):
            if v is None:
                ax.text(
                    p,
                    baseline,
                    "n/a",
                    rotation=90,
                    ha="center",
                    va="bottom",
                    fontsize=6.5,
                    color=color,
                )
    ax.axhline(baseline, color="k", lw=1.2)
    values = [v for _, vals, _ in series for v in vals if v is not None] + [baseline]
    lo, hi = min(values), max(values)
    span = (hi - lo) or 1.0
    ax.set_ylim(lo - 0.05 * span, hi + 0.35 * span)  # room for the legend above the bars
    ax.set_xticks(x)
    ax.set_xticklabels([str(c) for c in configs], fontsize=6)
    ax.set_xlim(-0.6, len(configs) - 0.4)
    ax.grid(axis="y", alpha=0.3)


def _panels(data: Mapping[Hashable, Mapping[Hashable, Any]]):
    sizes = list(data)
    if not sizes:
        raise ValueError("need at least one group size")
    fig, axes = plt.subplots(
        len(sizes), 1, figsize=(WIDTH_IN, 2.2 * len(sizes) + 0.3), squeeze=False
    )
    return sizes, fig, [a[0] for a in axes]


@styled
def ratios_figure(ratios: Mapping[Hashable, Mapping[Hashable, Mapping[str, Any]]]):
    """
    SRR and PFR per configuration (Fig. 4).

    One panel per group size (key, e.g. 2 and 4), the inner mapping config → {"SRR": …, "PFR": …};
    the line at 1 is "no benefit".
    """
    sizes, fig, axes = _panels(ratios)
    for letter, s, ax in zip("ABCDEFGH", sizes, axes):
        configs = list(ratios[s])
        srr = [_value(ratios[s][c].get("SRR")) for c in configs]
        pfr = [_value(ratios[s][c].get("PFR")) for c in configs]
        _bars(
            ax,
            configs,
            [
                ("SRR (success rate ratio)", srr, "tab:red"),
                ("PFR (population failure ratio)", pfr, "tab:blue"),
            ],
            1.0,
        )
        ax.set_ylabel("ratio")
        ax.set_title(
            f"({letter}) {_robots(s)} vs individual learning; > 1: benefit of robot-to-robot "
            "learning"
        )
        ax.legend(loc="upper right", ncols=2)
    axes[-1].set_xlabel("configuration (rank)")
    return fig


def plot_ratios(
    ratios: Mapping[Hashable, Mapping[Hashable, Mapping[str, Any]]], path: str | Path
) -> list[Path]:
    """Fig. 4 as PNG + SVG; see :func:`ratios_figure`."""
    return save_figure(ratios_figure(ratios), path)


@styled
def lsi_figure(lsi: Mapping[Hashable, Mapping[Hashable, Any]]):
    """LSI per configuration (Fig. 5): one panel per group size, config → LSI; > 0: faster."""
    sizes, fig, axes = _panels(lsi)
    for letter, s, ax in zip("ABCDEFGH", sizes, axes):
        configs = list(lsi[s])
        _bars(
            ax,
            configs,
            [("LSI (learning speed increase)", [_value(lsi[s][c]) for c in configs], "tab:green")],
            0.0,
        )
        ax.set_ylabel("LSI")
        ax.set_title(f"({letter}) {_robots(s)} vs individual learning; > 0: faster learning")
    axes[-1].set_xlabel("configuration (rank)")
    return fig


def plot_lsi(lsi: Mapping[Hashable, Mapping[Hashable, Any]], path: str | Path) -> list[Path]:
    """Fig. 5 as PNG + SVG; see :func:`lsi_figure`."""
    return save_figure(lsi_figure(lsi), path)


# ------------------------------------------------------------------ fitness curves


@styled
def curves_figure(
    curves: Mapping[str, Any],
    generations: Mapping[str, Sequence[float]] | None = None,
    title: str = "Performance (median fitness of a generation): median and IQR over runs",
):
    """
    Draw the performance over generations per experiment (label → runs × generations array).

    The median over runs and the interquartile band.
    """
    if not curves:
        raise ValueError("curves_figure needs at least one curve set")
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 3.0))
    cmap = plt.get_cmap("tab10")
    for i, (label, runs) in enumerate(curves.items()):
        m = np.asarray(runs, dtype=float)
        med = median_curve(m)
        q1, q3 = np.percentile(m, [25.0, 75.0], axis=0)
        x = np.asarray((generations or {}).get(label, np.arange(1, med.size + 1)), dtype=float)
        color = cmap(i % 10)
        ax.plot(x, med, "-", color=color, lw=1.2, label=f"{label} (n={m.shape[0]})")
        if m.shape[0] > 1:
            ax.fill_between(x, q1, q3, color=color, alpha=0.2, lw=0)
    ax.set_xlabel("generation")
    ax.set_ylabel("performance (median fitness)")
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    ax.set_title(title)
    return fig


def plot_curves(
    curves: Mapping[str, Any],
    path: str | Path,
    generations: Mapping[str, Sequence[float]] | None = None,
) -> list[Path]:
    """Fitness curves as PNG + SVG; see :func:`curves_figure`."""
    return save_figure(curves_figure(curves, generations), path)


__all__ = [
    "curves_figure",
    "lsi_figure",
    "plot_curves",
    "plot_lsi",
    "plot_quality",
    "plot_ratios",
    "plot_strips",
    "quality_figure",
    "ratios_figure",
    "strips_figure",
]
