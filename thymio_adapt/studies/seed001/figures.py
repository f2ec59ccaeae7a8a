"""
Seed 001's figures (Heinerman et al. 2019, Figs. 2–5, plus LSI 2 vs 4 robots and fitness curves).

Drawn from plain arrays and dicts in the house style of :mod:`thymio_adapt.analysis.figures`
(:func:`~thymio_adapt.analysis.figures.styled`, ``new_figure``, ``legend_outside``,
``line_with_band``), each written as a 300 dpi PNG, an SVG and a PDF at paper width
(:func:`~thymio_adapt.analysis.figures.save_figure`).

Each ``plot_*`` function takes its data and an output path (suffix ignored) and returns the
written paths; the matching ``*_figure`` function builds the matplotlib Figure alone (for tests
and for callers that want to add to it). Configurations appear in the order of the mapping given
(pass them in rank order) and are named by ``info`` (configuration → {"rank", "population"}):
every panel or tick names the configuration's id and its population size N (1 robot; k robots
hold N/k each). Legends sit outside the axes. A measure that is undefined (``None``, or a
:class:`.measures.Value` without value) is drawn as an explicit "n/a" marker with the values it
could not be computed from, never as a number.

May import numpy, matplotlib and thymio_adapt.analysis.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Hashable, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator  # noqa: E402

from thymio_adapt.analysis.figures import (  # noqa: E402
    legend_outside,
    line_with_band,
    new_figure,
    save_figure,
    styled,
)
from thymio_adapt.studies.seed001.measures import (  # noqa: E402
    Quality,
    Value,
    median_curve,
    strip_order,
)

CMAP = "turbo"  # blue (low) to red (high), as the seed's Fig. 3
STYLES = {1: "-", 2: "--", 4: ":"}  # line style per group size (others: dash-dot)
STACKED_TICKS = 12  # up to this many configurations: rank, id and N stacked under a tick

Info = Mapping[Hashable, Mapping[str, Any]]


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


def _pop(c: Hashable, info: Info | None) -> str:
    n = (info or {}).get(c, {}).get("population")
    return f"N={n}" if n is not None else "N=?"


def _rank(c: Hashable, info: Info | None) -> int | None:
    return (info or {}).get(c, {}).get("rank")


def config_name(c: Hashable, info: Info | None) -> str:
    """Return "c08, N=20": the configuration's id and population size."""
    return f"{c}, {_pop(c, info)}"


def _config_axis(ax, configs: Sequence[Hashable], info: Info | None, scope: str | None,
                 positions=None, xlabel: bool = True) -> None:
    """Tick every configuration with its rank, id and population size; say what ranks are."""
    x = np.arange(len(configs)) if positions is None else positions
    stacked = len(configs) <= STACKED_TICKS
    labels = []
    for c in configs:
        rank = _rank(c, info)
        parts = [f"{rank}" if rank is not None else "-", str(c), _pop(c, info)]
        labels.append("\n".join(parts) if stacked else " ".join(parts))
    ax.xaxis.set_major_locator(FixedLocator(list(x)))
    ax.set_xticklabels(labels, rotation=0 if stacked else 90)
    if xlabel:
        ax.set_xlabel(
            "rank / configuration / population size N (1 robot; k robots: N/k each)"
            + (f"\nrank {scope}" if scope else "")
        )


# ------------------------------------------------------------------ Fig. 2


@styled
def quality_figure(
    qualities: Mapping[Hashable, Any],
    groups: Mapping[str, Sequence[Hashable]] | None = None,
    info: Info | None = None,
    rank_scope: str | None = None,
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
    fig, ax = new_figure(height=3.6, layout="constrained")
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
    _config_axis(ax, ids, info, rank_scope, positions=x)
    ax.set_ylabel("performance in the final generation\n(median fitness)")
    ax.set_xlim(0.3, len(ids) + 0.7)
    ax.grid(alpha=0.3)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncols=3,
               frameon=False)  # under the tick labels, however many lines they take
    ax.set_title("Quality of the configurations, individual learning (1 robot)")
    return fig


def plot_quality(
    qualities: Mapping[Hashable, Any],
    path: str | Path,
    groups: Mapping[str, Sequence[Hashable]] | None = None,
    info: Info | None = None,
    rank_scope: str | None = None,
) -> list[Path]:
    """Fig. 2 as PNG, SVG and PDF; see :func:`quality_figure`."""
    return save_figure(quality_figure(qualities, groups, info, rank_scope), path, tight=False)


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
    threshold: float | None = None,
    info: Info | None = None,
    rank_scope: str | None = None,
):
    """
    Final-generation fitness of every individual of every run (Fig. 3).

    One row of panels per group size (``strips`` key, e.g. 1, 2, 4), one column per configuration
    (inner key); in a panel one bar per run, runs sorted by their fitness sum and individuals by
    fitness, colour = fitness (robots' individuals pooled). ``threshold``: the good fitness,
    marked on the colour bar and, in each panel, on the best individual of every successful run.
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
    fig, axes = new_figure(
        len(sizes),
        len(configs),
        height=1.7 * len(sizes) + 1.4,
        squeeze=False,
        layout="constrained",
    )
    image = None
    for i, s in enumerate(sizes):
        for j, c in enumerate(configs):
            ax = axes[i][j]
            ax.set_xticks([])
            ax.set_yticks([])
            rank = _rank(c, info)
            head = f"#{rank}\n" if i == 0 and rank is not None else ""
            ax.set_title(f"{head}{c}\n{_pop(c, info)}", fontsize=7 if len(configs) <= 10 else 6)
            if c not in strips[s]:
                ax.text(0.5, 0.5, "no runs", ha="center", va="center", transform=ax.transAxes)
                continue
            m = _strip_matrix(strips[s][c])
            image = ax.imshow(
                m, aspect="auto", cmap=CMAP, vmin=0.0, vmax=top, interpolation="nearest"
            )
            if threshold is not None:
                good = [
                    (int(np.flatnonzero(np.isfinite(row))[-1]), r)
                    for r, row in enumerate(m)
                    if np.nanmax(row) >= threshold
                ]
                if good:
                    ax.plot(
                        [g[0] for g in good], [g[1] for g in good], "o", ms=3.2, mfc="white",
                        mec="black", mew=0.8, label="good run", clip_on=False,
                    )
            if j == 0:
                per = "" if s == 1 else f"\n(N/{s} each)"
                ax.set_ylabel(f"{_robots(s)}{per}")
    fig.suptitle(
        "Fitness of every individual in the final generation; columns: configurations by rank #"
        + (f" ({rank_scope})" if rank_scope else "")
        + "\nin each panel one bar per run (runs sorted by fitness sum), its individuals (all "
        "robots pooled) sorted by fitness",
        fontsize=7.5,
    )
    if image is not None:
        bar = fig.colorbar(image, ax=axes.ravel().tolist(), fraction=0.03, pad=0.01)
        bar.set_label("fitness")
        if threshold is not None:
            bar.ax.axhline(threshold, color="black", lw=1.6)
    if threshold is not None:
        fig.legend(
            handles=[
                Line2D([], [], ls="", marker="o", ms=4, mfc="white", mec="black",
                       label=f"best individual of a successful run (fitness >= {threshold:g}, "
                             "the good threshold; black line on the colour bar)")
            ],
            loc="outside lower center",
            frameon=False,
        )
    return fig


def plot_strips(
    strips: Mapping[Hashable, Mapping[Hashable, Sequence[Sequence[float]]]],
    path: str | Path,
    vmax: float | None = None,
    threshold: float | None = None,
    info: Info | None = None,
    rank_scope: str | None = None,
) -> list[Path]:
    """Fig. 3 as PNG, SVG and PDF; see :func:`strips_figure`."""
    fig = strips_figure(strips, vmax, threshold, info, rank_scope)
    return save_figure(fig, path, tight=False)  # constrained layout: the shared colour bar


# ------------------------------------------------------------------ Fig. 4 and 5


def _na_marks(ax, marks: list[tuple[float, str, str]], y_axes: float, marker: str,
              crowded: bool) -> None:
    """Draw an explicit marker per unplottable value at ``y_axes`` with its explanation."""
    trans = ax.get_xaxis_transform()
    for x, text, color in marks:
        ax.plot([x], [y_axes], marker=marker, ms=6, mfc="white", mec=color, mew=1.4, ls="",
                transform=trans, clip_on=False)
        ax.text(
            x, y_axes - 0.06 if y_axes > 0.5 else y_axes + 0.06, text, transform=trans,
            ha="center", va="top" if y_axes > 0.5 else "bottom", fontsize=7,
            rotation=90 if crowded else 0,
        )


def _log2_axis(ax, values: list[float]) -> None:
    """Log axis around 1 covering ``values`` with powers of two as ticks, room for marks above."""
    lo, hi = min(values + [1.0]), max(values + [1.0])
    span = max(math.log10(hi / lo), math.log10(4.0))
    bottom = lo / 10 ** (0.12 * span)
    top = hi * 10 ** (0.75 * span)
    ax.set_yscale("log")
    ax.set_ylim(bottom, top)
    ticks = [2.0**k for k in range(math.floor(math.log2(bottom)), math.ceil(math.log2(top)) + 1)]
    ax.yaxis.set_major_locator(FixedLocator(ticks))
    ax.yaxis.set_minor_locator(NullLocator())
    ax.yaxis.set_major_formatter(
        FuncFormatter(lambda v, _: f"{v:g}" if v >= 1 else f"1/{1 / v:g}")
    )


def _pair(v: Any) -> tuple[float, float] | None:
    if v is None:
        return None
    a, b = v
    return float(a), float(b)


@styled
def ratios_figure(
    ratios: Mapping[Hashable, Mapping[Hashable, Mapping[str, Any]]],
    info: Info | None = None,
    rank_scope: str | None = None,
    threshold_text: str | None = None,
):
    """
    SRR and PFR per configuration (Fig. 4) on a log axis.

    On it a ratio and its inverse lie as far from 1 ("no benefit").

    One panel per group size (key, e.g. 2 and 4), the inner mapping config → {"SRR": …, "PFR": …,
    "SR": (individual, r2r), "PF": (individual, r2r)}. An undefined ratio (denominator 0) is a
    hollow circle at the top with its SR or PF values ("SR 0→0.1"); a ratio of 0 a hollow
    triangle at the bottom, likewise.
    """
    sizes = list(ratios)
    if not sizes:
        raise ValueError("need at least one group size")
    configs_all = [list(ratios[s]) for s in sizes]
    fig, axes = new_figure(
        len(sizes), 1, height=2.9 * len(sizes) + 0.9, squeeze=False, layout="constrained"
    )
    series = (("SRR", "SR", "tab:red", "SRR (success rate ratio)"),
              ("PFR", "PF", "tab:blue", "PFR (population failure ratio)"))
    width = 0.38
    for letter, s, configs, ax in zip("ABCDEFGH", sizes, configs_all, axes[:, 0]):
        crowded = len(configs) > 8
        defined = []
        for k, (key, _, _, _) in enumerate(series):
            defined += [v for c in configs if (v := _value(ratios[s][c].get(key))) and v > 0]
        _log2_axis(ax, defined)
        na, zero = [], []
        for k, (key, base, color, name) in enumerate(series):
            pos = np.arange(len(configs)) - width / 2 + k * width
            vals = [_value(ratios[s][c].get(key)) for c in configs]
            ok = [(p, v) for p, v in zip(pos, vals) if v is not None and v > 0]
            ax.bar([p for p, _ in ok], [v - 1.0 for _, v in ok], width, bottom=1.0,
                   color=color, label=name)
            # the bar's end as a line too: a ratio of exactly 1 has no bar to see
            if ok:
                ax.hlines([v for _, v in ok], [p - width / 2 for p, _ in ok],
                          [p + width / 2 for p, _ in ok], color=color, lw=2.0)
            for p, v, c in zip(pos, vals, configs):
                raw = _pair(ratios[s][c].get(base))
                what = f"{base} {raw[0]:.2g}→{raw[1]:.2g}" if raw else base
                if v is None:
                    na.append((p, f"n/a\n{what}", color))
                elif v <= 0:
                    zero.append((p, f"0\n{what}", color))
        _na_marks(ax, na, 0.93, "o", crowded)
        _na_marks(ax, zero, 0.04, "v", crowded)
        ax.axhline(1.0, color="k", lw=1.2)
        ax.set_xlim(-0.6, len(configs) - 0.4)
        ax.grid(axis="y", alpha=0.3)
        ax.set_ylabel("ratio (log scale)")
        _config_axis(ax, configs, info, rank_scope, xlabel=ax is axes[-1, 0])
        ax.set_title(
            f"({letter}) {_robots(s)} vs individual learning; > 1: benefit of robot-to-robot "
            "learning" + (f"\n{threshold_text}" if threshold_text else "")
        )
    handles, labels = axes[0, 0].get_legend_handles_labels()
    handles += [
        Line2D([], [], ls="", marker="o", mfc="white", mec="0.3", mew=1.4,
               label="n/a: ratio undefined (its denominator is 0), the values beside it"),
        Line2D([], [], ls="", marker="v", mfc="white", mec="0.3", mew=1.4,
               label="ratio 0 (off the log axis), the values beside it"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=2, frameon=False)
    return fig


def plot_ratios(
    ratios: Mapping[Hashable, Mapping[Hashable, Mapping[str, Any]]],
    path: str | Path,
    info: Info | None = None,
    rank_scope: str | None = None,
    threshold_text: str | None = None,
) -> list[Path]:
    """Fig. 4 as PNG, SVG and PDF; see :func:`ratios_figure`."""
    fig = ratios_figure(ratios, info, rank_scope, threshold_text)
    return save_figure(fig, path, tight=False)


@styled
def lsi_figure(
    lsi: Mapping[Hashable, Mapping[Hashable, Any]],
    info: Info | None = None,
    rank_scope: str | None = None,
):
    """LSI per configuration (Fig. 5): one panel per group size, config → LSI; > 0: faster."""
    sizes = list(lsi)
    if not sizes:
        raise ValueError("need at least one group size")
    fig, axes = new_figure(
        len(sizes), 1, height=2.6 * len(sizes) + 0.6, squeeze=False, layout="constrained"
    )
    for letter, s, ax in zip("ABCDEFGH", sizes, axes[:, 0]):
        configs = list(lsi[s])
        vals = [_value(lsi[s][c]) for c in configs]
        x = np.arange(len(configs))
        ok = [(p, v) for p, v in zip(x, vals) if v is not None]
        ax.bar([p for p, _ in ok], [v for _, v in ok], 0.6, color="tab:green")
        _na_marks(ax, [(p, "n/a", "tab:green") for p, v in zip(x, vals) if v is None], 0.93,
                  "o", len(configs) > 8)
        ax.axhline(0.0, color="k", lw=1.2)
        finite = [v for _, v in ok] + [0.0]
        lo, hi = min(finite), max(finite)
        pad = (hi - lo) or 0.1
        ax.set_ylim(lo - 0.1 * pad, hi + 0.3 * pad)
        ax.set_xlim(-0.6, len(configs) - 0.4)
        ax.grid(axis="y", alpha=0.3)
        ax.set_ylabel("LSI")
        _config_axis(ax, configs, info, rank_scope, xlabel=ax is axes[-1, 0])
        ax.set_title(f"({letter}) LSI, {_robots(s)} vs individual learning; > 0: faster learning")
    return fig


def plot_lsi(
    lsi: Mapping[Hashable, Mapping[Hashable, Any]],
    path: str | Path,
    info: Info | None = None,
    rank_scope: str | None = None,
) -> list[Path]:
    """Fig. 5 as PNG, SVG and PDF; see :func:`lsi_figure`."""
    return save_figure(lsi_figure(lsi, info, rank_scope), path, tight=False)


def _corr_text(c: Mapping[str, Any]) -> str:
    if c.get("r") is None:
        return f"n/a ({c.get('reason')})"
    parts = [f"r = {c['r']:.2f}"]
    if c.get("p_value") is not None:
        parts.append(f"t-test p = {c['p_value']:.2g}")
    if c.get("p_permutation") is not None:
        parts.append(f"permutation p = {c['p_permutation']:.2g}")
    return ", ".join(parts) + f" (n = {c['n']})"


@styled
def lsi_pairs_figure(
    naive: Mapping[Hashable, tuple[float | None, float | None]],
    split: Mapping[Hashable, tuple[float | None, float | None]],
    relation: Mapping[str, Any],
    info: Info | None = None,
    sizes: tuple[int, int] = (2, 4),
):
    """
    LSI with ``sizes[0]`` vs ``sizes[1]`` robots per configuration (sec. 5.3's correlation).

    Hollow: the paper's LSIs, both against all 1-robot runs (their r is biased upwards); filled:
    against disjoint halves of the 1-robot runs. ``relation``: :meth:`.LsiRelation.to_json`.
    """
    fig, ax = new_figure(height=3.8)
    a, b = sizes
    pts_n = [(c, x, y) for c, (x, y) in naive.items() if x is not None and y is not None]
    pts_s = [(c, x, y) for c, (x, y) in split.items() if x is not None and y is not None]
    shared = (relation.get("shared_baseline_permutation") or {}).get("p_permutation")
    kept = "" if shared is None else (
        f";\nthe same r against a null keeping the shared baseline: p = {shared:.2g}"
    )
    ax.plot([p[1] for p in pts_n], [p[2] for p in pts_n], "o", mfc="none", mec="0.45",
            label="paper's LSIs, one shared 1-robot baseline (biased): "
                  f"{_corr_text(relation.get('naive', {}))}{kept}")
    ax.plot([p[1] for p in pts_s], [p[2] for p in pts_s], "o", color="tab:purple",
            label="LSIs against disjoint halves of the 1-robot runs: "
                  f"{_corr_text(relation.get('split_baseline', {}))}")
    for c, x, y in pts_s:
        ax.annotate(config_name(c, info), (x, y), xytext=(3, 3), textcoords="offset points",
                    fontsize=6)
    ax.axhline(0.0, color="k", lw=0.6)
    ax.axvline(0.0, color="k", lw=0.6)
    ax.grid(alpha=0.3)
    ax.set_xlabel(f"LSI, {_robots(a)}")
    ax.set_ylabel(f"LSI, {_robots(b)}")
    ax.set_title(f"LSI with {a} vs {b} robots per configuration (id, population size N)")
    legend_outside(ax, below=0.14, ncol=1)
    return fig


def plot_lsi_pairs(naive, split, relation, path: str | Path, info: Info | None = None,
                   sizes: tuple[int, int] = (2, 4)) -> list[Path]:
    """LSI 2 vs 4 robots as PNG, SVG and PDF; see :func:`lsi_pairs_figure`."""
    return save_figure(lsi_pairs_figure(naive, split, relation, info, sizes), path)


# ------------------------------------------------------------------ fitness curves


@styled
def curves_figure(
    curves: Mapping[Hashable, Mapping[int, Any]],
    info: Info | None = None,
    title: str = "Performance (median fitness of a generation): median over runs, band: IQR",
):
    """
    Draw the performance per configuration over evaluations, one panel per configuration.

    ``curves``: configuration → {group size → runs × generations array}. x: the evaluations the
    group has spent by the end of generation g, (g + 1)·N with N the configuration's population
    size (with k robots each evaluates N/k per generation), so configurations with different N
    share the budget axis. One colour per configuration, one line style per group size.
    """
    configs = list(curves)
    if not configs:
        raise ValueError("curves_figure needs at least one configuration")
    ncols = min(len(configs), 2 if len(configs) <= 4 else 4)
    nrows = -(-len(configs) // ncols)
    fig, axes = new_figure(nrows, ncols, height=(2.3 if nrows <= 2 else 1.8) * nrows + 1.0,
                           squeeze=False, sharex=True, sharey=True, layout="constrained")
    flat = list(axes.ravel())
    for ax in flat[len(configs):]:
        ax.set_visible(False)
    cmap = plt.get_cmap("tab10" if len(configs) <= 10 else "tab20")
    sizes: list[int] = []
    for i, (c, ax) in enumerate(zip(configs, flat)):
        color = cmap(i % cmap.N)
        n = (info or {}).get(c, {}).get("population")
        for k, runs in sorted(curves[c].items()):
            m = np.asarray(runs, dtype=float)
            med = median_curve(m)
            g = np.arange(med.size, dtype=float)
            x = (g + 1) * n if n else g + 1
            none = np.full(med.shape, np.nan)  # the IQR band as a plain fill: its dashed edges
            line_with_band(ax, x, med, none, none, color,  # would read as a group size's style
                           f"{_robots(k)} (n={m.shape[0]})", STYLES.get(k, "-."), lw=1.3)
            if m.shape[0] > 1:
                q1, q3 = np.percentile(m, [25.0, 75.0], axis=0)
                ax.fill_between(x, q1, q3, facecolor=color, alpha=0.13, lw=0)
            if k not in sizes:
                sizes.append(k)
        rank = _rank(c, info)
        ax.set_title(config_name(c, info) + (f", rank {rank}" if rank is not None else ""))
        ax.grid(alpha=0.3)
        ax.set_ylim(bottom=0.0)
    for ax in axes[-1]:
        ax.set_xlabel("evaluations")
    for row in axes:
        row[0].set_ylabel("performance\n(median fitness)")
    handles = [
        Line2D([], [], color="0.2", ls=STYLES.get(k, "-."),
               label=_robots(k) + ("" if k == 1 else f" (N/{k} each)"))
        for k in sorted(sizes)
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), frameon=False,
               title="x: evaluations the group has spent by the end of each generation; line "
                     "style: group size; colour: configuration; band: IQR over runs")
    fig.suptitle(title)
    return fig


def plot_curves(
    curves: Mapping[Hashable, Mapping[int, Any]],
    path: str | Path,
    info: Info | None = None,
) -> list[Path]:
    """Fitness curves as PNG, SVG and PDF; see :func:`curves_figure`."""
    return save_figure(curves_figure(curves, info), path, tight=False)


__all__ = [
    "config_name",
    "curves_figure",
    "lsi_figure",
    "lsi_pairs_figure",
    "plot_curves",
    "plot_lsi",
    "plot_lsi_pairs",
    "plot_quality",
    "plot_ratios",
    "plot_strips",
    "quality_figure",
    "ratios_figure",
    "strips_figure",
]
