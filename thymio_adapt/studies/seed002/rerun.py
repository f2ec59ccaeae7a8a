"""
``thymio-adapt rerun BAG`` for a seed-002 bag: the repetition again from its config and seed.

The bag holds the repetition's experiment (its seed set); it is run again into a temporary
folder with one evaluation worker (results do not depend on the number of workers) and every
evaluation and generation-best record is compared field by field, in record order.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from thymio_adapt.config import ConfigError
from thymio_adapt.running.rerun import RerunReport, compare_records, version_note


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

    return compare_records(report, records(run), records(again))
