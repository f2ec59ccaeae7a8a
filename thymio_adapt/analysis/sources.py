"""
Who learned from whom: the source of every social-learning step (seed 000 fidelity).

Each SOCIAL fitness record names the robot whose memome was recombined (``source_robot``) and
that robot's evaluation (``source_evaluation``). Per run this gives a receiver × source count
matrix and two views of it:

- per receiver (what mixing means): ``max_source_share_per_receiver``, the largest share one
  source has among one receiver's social steps (about 1/(n-1) when each robot learns evenly from
  the n-1 others, 1.0 when it copies one robot only), and the Shannon entropy of the receiver's
  sources in bits (log2(n-1) at most);
- pooled (``max_source_share``): the share of all the run's social steps whose memome came from
  the most-used source; 1/n for an even swarm, but also 1/n for a ring where every robot copies
  only its successor, so it shows a star, not the absence of mixing.

Per variant the matrices are summed and the per-run values averaged over runs (robot names are
the same in every run, so the summed matrix shows the variant's typical pattern; the shares are
computed per run because a source's weight is a property of one run).

May import numpy, matplotlib (lazily, for the figure), :mod:`thymio_adapt.names`,
:mod:`thymio_adapt.records` and :mod:`thymio_adapt.analysis`.
"""

from __future__ import annotations

import textwrap
from collections import Counter
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from thymio_adapt.names import natural_key
from thymio_adapt.records import FitnessRecord, StepKind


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


def per_receiver(pairs: Counter[tuple[str, str]]) -> dict[str, dict[str, float]]:
    """
    Receiver → its ``max_source_share`` and ``entropy_bits`` over its social steps.

    Receivers without a social step are left out.
    """
    steps: dict[str, Counter[str]] = {}
    for (rcv, src), k in pairs.items():
        if k:
            steps.setdefault(rcv, Counter())[src] += k
    out = {}
    for rcv, sources in steps.items():
        p = np.array(list(sources.values()), dtype=float)
        p /= p.sum()
        out[rcv] = {
            "max_source_share": float(p.max()),
            "entropy_bits": float(-(p * np.log2(p)).sum()) + 0.0,
        }
    return out


def _mean_over_receivers(receivers: dict[str, dict[str, float]], key: str) -> float | None:
    values = [v[key] for v in receivers.values()]
    return float(np.mean(values)) if values else None


def _mean(values) -> float | None:
    valid = [v for v in values if v is not None]
    return float(np.mean(valid)) if valid else None


def variant_sources(runs_records: list[list[FitnessRecord]]) -> dict[str, Any]:
    """
    Per-variant source data for summary.json.

    Robots, summed matrix (rows receivers, columns sources), per-run and mean
    ``max_source_share`` (pooled), per-run and mean ``max_source_share_per_receiver`` and
    ``source_entropy_per_receiver`` (each run's mean over its receivers), and the entropy an even
    choice among the other robots would give (``source_entropy_even``).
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
    receivers = [per_receiver(p) for p in per_run]
    receiver_shares = [_mean_over_receivers(r, "max_source_share") for r in receivers]
    entropies = [_mean_over_receivers(r, "entropy_bits") for r in receivers]
    return {
        "robots": robots,
        "matrix": matrix.tolist(),
        "social_steps": int(matrix.sum()),
        "max_source_share": _mean(shares),
        "max_source_share_per_run": shares,
        "max_source_share_per_receiver": _mean(receiver_shares),
        "max_source_share_per_receiver_per_run": receiver_shares,
        "source_entropy_per_receiver": _mean(entropies),
        "source_entropy_per_receiver_per_run": entropies,
        "source_entropy_even": float(np.log2(len(robots) - 1)) if len(robots) > 1 else None,
    }


#: the per-variant keys of summary.json copied from :func:`variant_sources`
SUMMARY_KEYS = ("max_source_share", "max_source_share_per_receiver", "source_entropy_per_receiver")


def attach_sources(summary: dict[str, Any], records: dict[str, list[list[FitnessRecord]]]) -> None:
    """Add each variant's source data (``sources`` and :data:`SUMMARY_KEYS`) to ``summary``."""
    for name, runs_records in records.items():
        src = variant_sources(runs_records)
        summary["variants"][name]["sources"] = src
        for key in SUMMARY_KEYS:
            summary["variants"][name][key] = src[key]


def plot_sources(variants: dict[str, dict[str, Any]], path: Path) -> list[Path] | None:
    """
    One heat map per variant with social learning.

    Row = receiver, column = source, cell = share of the receiver's social steps (summed over
    runs). None when no variant has any.
    """
    from thymio_adapt.analysis.figures import new_figure, save_figure, styled

    names = [n for n in sorted(variants) if (variants[n].get("sources") or {}).get("social_steps")]
    if not names:
        return None

    @styled
    def draw():
        cols = min(len(names), 2)
        rows = -(-len(names) // cols)
        fig, axes = new_figure(
            rows, cols, height=2.9 * rows + 0.5, squeeze=False, layout="constrained"
        )
        for ax in axes.ravel()[len(names):]:
            ax.set_visible(False)
        image = None
        for ax, name in zip(axes.ravel(), names):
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
            ax.set_ylabel("learning robot")
            mss = src.get("max_source_share_per_receiver")
            label = variants[name].get("label") or name
            share_txt = "n/a" if mss is None else f"{mss:.2f}"
            ax.set_title(
                textwrap.fill(label, 44)
                + f"\nn={variants[name]['n']} runs, largest source share per receiver {share_txt}",
                fontsize=7,
            )
        fig.colorbar(
            image, ax=list(axes.ravel()), shrink=0.8, label="share of the row's social steps"
        )
        fig.suptitle("Who learned from whom (social-learning steps)")
        return save_figure(fig, path, tight=False)

    return draw()


__all__ = [
    "SUMMARY_KEYS",
    "attach_sources",
    "max_source_share",
    "per_receiver",
    "plot_sources",
    "social_sources",
    "variant_sources",
]
