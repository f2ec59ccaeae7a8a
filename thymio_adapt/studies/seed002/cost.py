"""
What a seed-002 study will cost, said before it starts: core-hours by variant.

Each (arena, physics) of the study is timed once on generation-0 bodies that can move (the
bench's sample, :func:`~.bench._bodies`), each evaluated for the full evaluation time with its own
controller; a variant's cost is its evaluations times the median wall seconds of one. An upper
bound: a real run stops an evaluation at the target, scores a body without actuators unsimulated
and simulates each distinct controller of a job once (:class:`~.learner.SameControllerMemo`).
``thymio-adapt run`` prints it for a study of at least :data:`PROJECT_ABOVE` evaluations.
May import numpy, neat-python and the world plug-ins (a tool, not a library part).
"""

from __future__ import annotations

import statistics
from collections import defaultdict

#: studies of at least this many evaluations get a projection before they start (timing it
#: costs about a second per arena and physics setting)
PROJECT_ABOVE = 20_000
#: bodies timed per (arena, physics)
SAMPLE = 3


def seconds_per_evaluation(cfg, n_bodies: int = SAMPLE, seed: int = 0) -> float:
    """Median wall seconds of one full evaluation of ``cfg``'s generation-0 bodies that move."""
    from thymio_adapt.studies.seed002.bench import _bodies
    from thymio_adapt.world.modular.evaluator import timed_evaluation

    return statistics.median(
        timed_evaluation(cfg, body, d["brain"])[1] for d, body in _bodies(cfg, n_bodies, seed)
    )


def projection(specs, timer=None) -> list[dict]:
    """
    One row per variant: runs, evaluations, seconds per evaluation and core-hours.

    ``specs``: the study's :class:`~.runner.DlesRunSpec`; ``timer(cfg) -> seconds`` is called once
    per (arena, physics), default :func:`seconds_per_evaluation`.
    """
    timer = timer or seconds_per_evaluation
    seconds: dict = {}
    rows: dict = defaultdict(lambda: {"runs": 0, "evaluations": 0})
    for spec in specs:
        dles = spec.experiment.dles
        key = (dles.arena, dles.physics.model_dump_json())
        if key not in seconds:
            seconds[key] = timer(dles)
        row = rows[spec.experiment.name]
        row["runs"] += 1
        row["evaluations"] += spec.evaluations
        row["seconds_per_evaluation"] = seconds[key]
    out = []
    for name, row in rows.items():
        hours = row["evaluations"] * row["seconds_per_evaluation"] / 3600.0
        out.append({"variant": name, **row, "core_hours": hours})
    return out


def projection_text(rows) -> str:
    """Say the projection in lines: each variant, then the total."""
    lines = ["cost projection (upper bound: full-length evaluations of generation-0 bodies, "
             "timed here now):"]
    for r in rows:
        lines.append(
            f"  {r['variant']}: {r['runs']} run(s), {r['evaluations']} evaluations x "
            f"{r['seconds_per_evaluation']:.2f} s = {r['core_hours']:.1f} core-hours"
        )
    lines.append(f"  total: {sum(r['core_hours'] for r in rows):.1f} core-hours")
    return "\n".join(lines)
