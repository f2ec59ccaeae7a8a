"""
``thymio-adapt rerun BAG`` for a seed-001 bag: the run again from its config, record by record.

The bag holds the resolved experiment (seed included) and the design's facts; the re-run uses the
batch runner (the ROS graph gives the same records). Every evaluation record (robot, evaluation)
is compared field by field, and the exchanges in order.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from thymio_adapt.config import ConfigError
from thymio_adapt.running.rerun import RerunReport, compare_records, require_config, version_note


def rerun_seed001(bag: str | Path) -> RerunReport:
    """Re-run a seed-001 bag and compare (ConfigError for a bag that cannot be re-run)."""
    from thymio_adapt.bags.bagio import BagReadError, bag_provenance
    from thymio_adapt.config import config_from_dict
    from thymio_adapt.studies.seed001.bag import read_neat_run
    from thymio_adapt.studies.seed001.runner import run_r2r

    bag = Path(bag)
    try:
        run = read_neat_run(bag)
    except BagReadError as exc:
        raise ConfigError(f"rerun: {exc}") from None
    require_config(bag, run.config_yaml)
    cfg = config_from_dict(run.config, source=f"{bag} /experiment/config")
    report = RerunReport(bag, version_note=version_note(bag_provenance(bag)))
    with tempfile.TemporaryDirectory(prefix="thymio_rerun_") as tmp:
        meta = {k: run.meta[k] for k in ("config_id", "design") if k in run.meta}
        run_r2r(cfg, Path(tmp) / "bag", meta=meta)
        again = read_neat_run(Path(tmp) / "bag")

    def rows(data):
        return {(data.robots[r["robot"]], int(r["evaluation"])): r.tolist() for r in data.fitness}

    compare_records(report, rows(run), rows(again))
    if run.exchanges != again.exchanges:
        same = sum(a == b for a, b in zip(run.exchanges, again.exchanges))
        report.broadcasts_note = (
            f"exchanges: {len(run.exchanges)} in the bag, {len(again.exchanges)} in the re-run, "
            f"{same} identical"
        )
    return report
