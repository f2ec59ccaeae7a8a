"""
Who learned from whom: the source of every social-learning step (seed 000 fidelity, issue 7).

Each SOCIAL fitness record names the robot whose memome was recombined (``source_robot``) and
that robot's evaluation (``source_evaluation``). Per run this gives a receiver × source count
matrix and ``max_source_share``: the share of the run's social steps whose memome came from its
most-used source (1/n for an even swarm of n senders, 1.0 for a fixed star). Per variant the
matrices are summed and the shares averaged over runs (robot names are the same in every run,
so the summed matrix shows the variant's typical pattern; the share is computed per run because
"the most-used source" is a property of one run).

May import numpy, matplotlib (lazily, for the figure), :mod:`thymio_adapt.names`,
:mod:`thymio_adapt.records` and :mod:`thymio_adapt.analysis`.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from ..names import natural_key
from ..records import FitnessRecord, StepKind


def social_sources(records: Iterable[FitnessRecord]) -> Counter[tuple[str, str]]:
    """(receiver, source) → number of social steps, over the records of one run."""
    out: Counter[tuple[str, str]] = Counter()
    for rec in records:
        if rec.step_kind is StepKind.SOCIAL and rec.source_robot:
            out[(rec.robot, rec.source_robot)] += 1
    return out


def max_source_share(pairs: Counter[tuple[str, str]]) -> float | None:
    """Share of the social steps whose memome came from the most-used source; None without any."""
    per_source: Counter[str] = Counter()
    for (_, src), k in pairs.items():
        per_source[src] += k
    total = sum(per_source.values())
    return max(per_source.values()) / total if total else None


def variant_sources(runs_records: list[list[FitnessRecord]]) -> dict[str, Any]:
    """
    Per-variant source data for summary.json.

    Robots, summed matrix (rows receivers, columns sources), per-run and mean ``max_source_share``.
    """
    per_run = [social_sources(recs) for recs in runs_records]
    robots = sorted({r.robot for recs in runs_records for r in recs}
                    | {s for pairs in per_run for (_, s) in pairs}, key=natural_key)
    index = {r: i for i, r in enumerate(robots)}
    matrix = np.zeros((len(robots), len(robots)), dtype=int)
    for pairs in per_run:
        for (rcv, src), k in pairs.items():
            matrix[index[rcv], index[src]] += k
    shares = [max_source_share(p) for p in per_run]
    valid = [s for s in shares if s is not None]
    return {
        "robots": robots,
        "matrix": matrix.tolist(),
        "social_steps": int(matrix.sum()),
        "max_source_share": float(np.mean(valid)) if valid else None,
        "max_source_share_per_run": shares,
    }


def plot_sources(variants: dict[str, dict[str, Any]], path: Path) -> list[Path] | None:
    """
    One heat map per variant with social learning.

    Row = receiver, column = source, cell = share of the receiver's social steps (summed over
    runs). None when no variant has any.
    """
    from .figures import _new, save_figure, styled

    names = [n for n in sorted(variants) if (variants[n].get("sources") or {}).get("social_steps")]
    if not names:
        return None

    @styled
    def draw():
        cols = len(names)
        fig, axes = _new(1, cols, height=2.6, squeeze=False)
        image = None
        for ax, name in zip(axes[0], names):
            src = variants[name]["sources"]
            m = np.asarray(src["matrix"], dtype=float)
            rows = m.sum(axis=1, keepdims=True)
            share = np.divide(m, rows, out=np.zeros_like(m), where=rows > 0)
            image = ax.imshow(share, vmin=0.0, vmax=1.0, cmap="viridis")
            ticks = range(len(src["robots"]))
            short = [r.rsplit("_", 1)[-1] for r in src["robots"]]
            ax.set_xticks(list(ticks), short)
            ax.set_yticks(list(ticks), short)
            ax.set_xlabel("source robot")
            if ax is axes[0][0]:
                ax.set_ylabel("learning robot")
            mss = src["max_source_share"]
            label = variants[name].get("label") or name
            ax.set_title(f"{label}\nn={variants[name]['n']}, max source share "
                         f"{'n/a' if mss is None else f'{mss:.2f}'}", fontsize=7)
        fig.colorbar(image, ax=list(axes[0]), shrink=0.8, label="share of the row's social steps")
        fig.suptitle("Who learned from whom (social-learning steps)")
        return save_figure(fig, path, tight=False)

    return draw()


__all__ = ["max_source_share", "plot_sources", "social_sources", "variant_sources"]
