"""
``thymio-adapt rerun BAG`` for a seed-002 bag: the repetition again, and its bests replayed.

The bag holds the repetition's experiment (its seed set); as the other studies' ``rerun`` does
(:mod:`thymio_adapt.running.rerun`), it is run again into a temporary folder with one evaluation
worker (results do not depend on the number of workers) and every evaluation and generation-best
record (with the controller that earned the best its fitness) is compared field by field, in
record order. Then each generation's best, as the bag recorded it, is evaluated once more with
its recorded controller (:func:`~.show.replay_fitness`, a world of its own): its fitness must be
the recorded one (within :data:`~.show.REPLAY_TOLERANCE`), so what ``show --best`` replays is
what the run assigned.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from thymio_adapt.config import ConfigError
from thymio_adapt.running.rerun import RerunReport, compare_records, require_config, version_note

REPLAY = "generation-best replay"


def replay_bests(report: RerunReport, run) -> RerunReport:
    """Replay every generation best of ``run`` (a DlesRun) into ``report``, keyed by generation."""
    from thymio_adapt.studies.seed002.show import REPLAY_TOLERANCE, replay_fitness, replays

    for b in run.bests:
        report.records += 1
        if b.controller is None:
            report.mismatches.append(
                (REPLAY, b.outer_generation, "the bag stores no controller for this best")
            )
            continue
        f = replay_fitness(run.config.dles, b)
        if replays(b.fitness, f):
            report.matched += 1
        else:
            report.mismatches.append(
                (
                    REPLAY,
                    b.outer_generation,
                    f"fitness {b.fitness!r} (bag) vs {f!r} (replay of its controller; "
                    f"tolerance {REPLAY_TOLERANCE:g})",
                )
            )
    return report


def rerun_seed002(bag: str | Path, workers: int = 1) -> RerunReport:
    """Re-run a seed-002 bag and compare (ConfigError for a bag that cannot be re-run)."""
    from thymio_adapt.bags.bagio import BagReadError, bag_provenance
    from thymio_adapt.studies.seed002.experiment import DlesExperiment
    from thymio_adapt.studies.seed002.load import read_dles_run
    from thymio_adapt.studies.seed002.runner import DlesRunSpec, run_dles_experiment

    bag = Path(bag)
    try:
        run = read_dles_run(bag)
    except BagReadError as exc:
        raise ConfigError(f"rerun: {exc}") from None
    require_config(bag, run.config_yaml)
    if not isinstance(run.config, DlesExperiment):
        raise ConfigError(
            f"rerun: the configuration in {bag} does not validate with this version: "
            f"{run.config_error}"
        )
    report = RerunReport(bag, version_note=version_note(bag_provenance(bag)))
    with tempfile.TemporaryDirectory(prefix="thymio_rerun_") as tmp:
        run_dles_experiment(DlesRunSpec(run.config, Path(tmp) / "bag"), workers=workers)
        again = read_dles_run(Path(tmp) / "bag")

    def records(r):  # keyed by kind and position in the record stream
        out = {("evaluation record", i): e for i, e in enumerate(r.evaluations)}
        out.update({("generation-best record", i): b for i, b in enumerate(r.bests)})
        return out

    compare_records(report, records(run), records(again))
    return replay_bests(report, run)
