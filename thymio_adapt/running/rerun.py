"""
``thymio-adapt rerun BAG``: re-run a recorded run and say, record by record, whether it matches.

The bag holds everything a run depends on: the full configuration (with its seed) on
``/experiment/config`` and the software that made it in its metadata
(:mod:`thymio_adapt.provenance`). The run is repeated with the batch runner -- the ROS graph gives
the same records number for number (test_swarm_graph), so a graph bag is checked the same way;
``--graph`` re-runs it through the graph instead. Every fitness record (robot, evaluation) is
compared field by field, and the broadcasts by count; a different package version or commit is
named first, since it explains a mismatch.

The report, :func:`compare_records` and :func:`print_report` serve every study's ``rerun``.
May import the config, the bags, :mod:`.runner` and :mod:`thymio_adapt.provenance`.
"""

from __future__ import annotations

import dataclasses
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from thymio_adapt.config import ConfigError, ExperimentConfig


@dataclass
class RerunReport:
    """What a re-run found: ``mismatches`` lists (robot, evaluation, what differs)."""

    bag: Path
    records: int = 0
    matched: int = 0
    mismatches: list[tuple[str, int, str]] = field(default_factory=list)
    version_note: str = ""
    broadcasts_note: str = ""
    #: live parameter changes the bag recorded and the re-run made again
    live_changes: int = 0

    @property
    def ok(self) -> bool:
        return not self.mismatches and not self.broadcasts_note and self.records > 0


def _differences(a, b) -> str:
    if a is None:
        return "missing in the bag"
    if b is None:
        return "missing in the re-run"
    diffs = [
        f"{f.name}: {getattr(a, f.name)!r} (bag) vs {getattr(b, f.name)!r} (re-run)"
        for f in dataclasses.fields(a)
        if getattr(a, f.name) != getattr(b, f.name)
    ]
    return "; ".join(diffs)


def version_note(recorded: dict[str, str]) -> str:
    """'' when the bag was made by this version and commit, else a sentence naming both."""
    from thymio_adapt.provenance import provenance

    now = provenance()
    if not recorded:
        return "the bag records no software version (made before provenance was recorded)"
    parts = []
    if recorded.get("version") != now["version"]:
        parts.append(f"version {recorded.get('version')} (bag) vs {now['version']} (this install)")
    if recorded.get("commit") and now["commit"] and recorded["commit"] != now["commit"]:
        parts.append(f"commit {recorded['commit']} (bag) vs {now['commit']} (this source tree)")
    return ("software differs: " + ", ".join(parts)) if parts else ""


def require_config(path: Path, config_yaml: str) -> None:
    """
    Refuse a bag whose embedded configuration is empty.

    An empty mapping validates as the default experiment, which is not the run that was recorded.
    """
    from thymio_adapt.config.safe_yaml import YamlError, load_text

    try:
        config = load_text(config_yaml)
    except YamlError:
        config = None
    if not config:
        raise ConfigError(
            f"rerun: {path} holds an empty /experiment/config; the run it recorded cannot be "
            "known, so it is not re-run (the default experiment would be)"
        )


def rerun(bag: str | Path, *, graph: bool = False, run_graph=None) -> RerunReport:
    """
    Re-run ``bag``'s configuration and compare.

    ``graph``: through the ROS graph, with ``run_graph`` (the caller's graph runner,
    :func:`thymio_adapt.ros.launcher.run_graph`); else with the batch runner.

    The live parameter changes the bag records are made again at the same evaluations.
    Raises ConfigError for a bag that cannot be re-run: unreadable, or a configuration that no
    longer validates.
    """
    from thymio_adapt.bags.bagio import BagReadError, bag_provenance, find_bags, read_run
    from thymio_adapt.running.runner import run_swarm

    bag = Path(bag)
    try:
        (path,) = find_bags([bag]) if bag.exists() else [bag]
        run = read_run(path)
    except (BagReadError, FileNotFoundError, ValueError) as exc:
        raise ConfigError(f"rerun: {exc}") from None
    require_config(path, run.config_yaml)
    if not isinstance(run.config, ExperimentConfig):
        raise ConfigError(
            f"rerun: the configuration in {path} does not validate with this version: "
            f"{run.config_error}"
        )
    cfg = run.config
    report = RerunReport(path, version_note=version_note(bag_provenance(path)))
    report.live_changes = len(run.param_changes)
    with tempfile.TemporaryDirectory(prefix="thymio_rerun_") as tmp:
        if graph and run.param_changes:
            raise ConfigError(
                f"rerun --graph: {path} records {len(run.param_changes)} live parameter "
                "change(s), which the graph cannot make again at the same evaluations; the "
                "batch re-run (without --graph) replays them"
            )
        if graph and run_graph is None:
            raise ConfigError("rerun --graph: no graph runner given (this caller runs batches)")
        if graph:
            code, g = run_graph(cfg, Path(tmp), show_progress=False, timeout=3600)
            if code != 0:
                raise ConfigError(f"rerun --graph: the graph exited with code {code}")
            again = read_run(g.bag)
        else:
            run_swarm(cfg, Path(tmp) / "bag", live_changes=run.param_changes)
            again = read_run(Path(tmp) / "bag")
    records, genomes, memomes = again.fitness, again.genomes, again.memomes
    key = lambda r: (r.robot, r.evaluation)  # noqa: E731
    from thymio_adapt.names import natural_key

    compare_records(report, {key(r): r for r in run.fitness}, {key(r): r for r in records},
                    order=lambda k: (natural_key(k[0]), k[1]))
    if (genomes, memomes) != (run.genomes, run.memomes):
        same = sum(a == b for a, b in zip(run.genomes + run.memomes, genomes + memomes))
        report.broadcasts_note = (
            f"broadcasts: {len(run.genomes)} genomes / {len(run.memomes)} memomes in the "
            f"bag, {len(genomes)} / {len(memomes)} in the re-run, {same} identical"
        )
    return report


def compare_records(report: RerunReport, old: dict, new: dict, order=None) -> RerunReport:
    """
    Compare two runs' records, keyed ``(robot, evaluation)``, into ``report``.

    ``old`` and ``new`` map keys to comparable records (dataclasses are compared field by field,
    anything else as a whole); a key on one side only is a mismatch.
    """
    for k in sorted(set(old) | set(new), key=order):
        a, b = old.get(k), new.get(k)
        report.records += 1
        if a == b:
            report.matched += 1
        elif a is None or b is None or not dataclasses.is_dataclass(a):
            what = "missing in the bag" if a is None else "missing in the re-run" if b is None \
                else f"{a!r} (bag) vs {b!r} (re-run)"
            report.mismatches.append((k[0], k[1], what))
        else:
            report.mismatches.append((k[0], k[1], _differences(a, b)))
    return report


def rerun_command(args, rerun_bag, graph: bool = False) -> int:
    """
    Run ``thymio-adapt rerun``: ``rerun_bag(bag, graph=...)`` (or ``rerun_bag(bag)``), printed.

    ``graph``: whether the study can re-run a bag through its ROS graph; if not, ``--graph`` is
    refused. Returns the exit code: 0 when every record matched.
    """
    if getattr(args, "graph", False) and not graph:
        raise ConfigError("rerun --graph: this study's bags are re-run by the batch runner only")
    report = rerun_bag(args.bag, graph=args.graph) if graph else rerun_bag(args.bag)
    print_report(report)
    return 0 if report.ok else 1


def print_report(report: RerunReport, out=None, limit: int = 20) -> None:
    out = out or sys.stdout
    if report.version_note:
        print(f"rerun: {report.version_note}", file=out)
    for robot, evaluation, what in report.mismatches[:limit]:
        print(f"MISMATCH {robot} evaluation {evaluation}: {what}", file=out)
    if len(report.mismatches) > limit:
        print(f"... and {len(report.mismatches) - limit} more mismatching records", file=out)
    if report.broadcasts_note:
        print(f"MISMATCH {report.broadcasts_note}", file=out)
    verdict = "MATCH" if report.ok else "DIFFERENT"
    live = (
        f", with the {report.live_changes} live parameter change(s) it records made again"
        if report.live_changes
        else ""
    )
    print(
        f"{verdict}: {report.matched} of {report.records} fitness records of {report.bag} re-ran "
        f"identically{live}",
        file=out,
    )
