"""
Seed 001's studies: design-of-experiments study files expanded into runs, and the run function.

A seed-001 study file names a base experiment and the design instead of listing 50 files::

    name: seed001_baseline
    base: ../experiments/seed001_foraging.yaml  # every run starts from this experiment
    design: ../seed001/design_paper.csv  # learning.* per configuration (column config_id)
    # configurations: all | [ids] | {ranking: STUDY, ranks: [[1, 10], [21, 30]]}
    configurations: all
    robots: [1]  # group sizes (paper: 1; then 2 and 4)
    # runs per configuration and group size (seeds seed .. seed+19)
    repetitions: 20
    set: []  # overrides for every run, e.g. [evaluations=2000]

``configurations: {ranking: seed001_baseline, ranks: ...}`` takes the configurations at those
ranks of another study's ranking (its ``summary.json``; the study directory is
``<parent of this study's directory>/<ranking>`` unless given, e.g. ``--baseline DIR``) -- the
paper's best 10 and median 10 (ranks 21-30) with 2 and 4 robots. An experiment file whose
``learning.type`` is ``neat`` is also a seed-001 study of one variant (its ``repetitions``).

Every run is a :class:`~thymio_adapt.running.manifest.StudyRun` whose ``config`` holds
``experiment`` (the resolved :class:`~thymio_adapt.config.ExperimentConfig`) and ``seed001``
(config id, design file and hash); ids ``seed001_cNN_rK/repRR_seedS``. Everything is validated
while expanding, before anything runs (a parameter off its levels or an unknown NEAT key:
ConfigError naming it). :func:`run_seed001` is the picklable unit of work for
:func:`~thymio_adapt.running.execute.execute_study` (local processes or Ray).

May import the config, :mod:`.runner`, the study manifest and the seed-001 analysis.
"""

from __future__ import annotations

import csv
import hashlib
import json
from pathlib import Path
from typing import Any

from thymio_adapt.config import ConfigError, ExperimentConfig, config_from_dict, read_yaml
from thymio_adapt.config.safe_yaml import load_text
from thymio_adapt.running.manifest import StudyRun
from thymio_adapt.running.study import find_config

STUDY_KEYS = ("name", "base", "design", "configurations", "robots", "repetitions", "set", "seed")
FITNESS_TOPICS = "/*/fitness"


def is_r2r_study_data(data: Any) -> bool:
    """Tell whether ``data`` is a seed-001 design study file (a mapping with ``design``)."""
    return isinstance(data, dict) and "design" in data


def is_r2r_config_data(data: Any) -> bool:
    """Tell whether ``data`` is an experiment mapping whose learner is NEAT (seed 001)."""
    return (
        isinstance(data, dict)
        and isinstance(data.get("learning"), dict)
        and data["learning"].get("type") == "neat"
    )


def claims(name: str | Path) -> bool:
    """Whether the named file is a seed-001 study or experiment (False for anything unreadable)."""
    try:
        data = read_yaml(find_config(name))
    except ConfigError:
        return False
    return is_r2r_study_data(data) or is_r2r_config_data(data)


# ------------------------------------------------------------------ the design


def load_design(path: str | Path) -> dict[int, dict[str, Any]]:
    """config_id -> learning parameters of a design CSV (cells read as YAML: 0.05, 60, true)."""
    path = Path(path)
    try:
        with path.open(newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as exc:
        raise ConfigError(f"cannot read design {path}: {exc.strerror or exc}") from None
    if not rows or "config_id" not in rows[0]:
        raise ConfigError(f"design {path}: needs a header with config_id and the NEAT parameters")
    out: dict[int, dict[str, Any]] = {}
    for n, row in enumerate(rows, start=2):
        try:
            cid = int(row.pop("config_id"))
            params = {k: load_text(v) for k, v in row.items()}
        except (TypeError, ValueError) as exc:  # YamlError is a ValueError
            raise ConfigError(f"design {path} line {n}: {exc}") from None
        if cid in out:
            raise ConfigError(f"design {path} line {n}: config_id {cid} appears twice")
        out[cid] = params
    return out


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def variant_name(config_id, robots: int) -> str:
    cid = f"{config_id:02d}" if isinstance(config_id, int) else str(config_id)
    return f"seed001_c{cid}_r{robots}"


# ------------------------------------------------------------------ ranking of another study


def read_ranking(study_dir: Path, design_sha256: str | None = None) -> list:
    """
    Return the 1-robot ranking of an analysed seed-001 study directory.

    Config ids, rank 1 first. With ``design_sha256``, the ranked study's runs must all come from
    that design (its ``summary.json`` names the designs): a config id of another design is
    another configuration.
    """
    summary = study_dir / "summary.json"
    if not summary.is_file():
        if study_dir.is_dir() and any(study_dir.rglob("metadata.yaml")):
            from thymio_adapt.studies.seed001.analysis import analyze_r2r

            analyze_r2r([study_dir], study_dir, figures=False)
        else:
            raise ConfigError(
                f"no ranking: {summary} does not exist (run the baseline study first, "
                f"e.g. thymio-adapt run seed001_baseline, or pass --baseline DIR)"
            )
    try:
        data = json.loads(summary.read_text())
        ranking = data["ranking"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"{summary}: no seed-001 ranking in it ({exc})") from None
    if not isinstance(ranking, list) or not ranking:
        raise ConfigError(f"{summary}: the ranking is empty")
    if design_sha256 is not None:
        designs = data.get("design_sha256")
        if not isinstance(designs, list):
            raise ConfigError(
                f"{summary}: it does not say which design its runs come from (analysed by an "
                f"older version): run thymio-adapt analyze {study_dir} --out {study_dir} first"
            )
        if designs != [design_sha256]:
            shown = ", ".join(str(d)[:12] for d in designs) or "none"
            raise ConfigError(
                f"{summary}: its ranking comes from design {shown}, this study's design is "
                f"{design_sha256[:12]}: rank the configurations of this design (run the "
                "baseline on it) or use that design"
            )
    return ranking


def _ranking_dir(spec, study_out: Path, baseline) -> Path | None:
    """Return the ranked study's directory: ``--baseline``, else ``configurations.ranking``."""
    if baseline is not None:
        return Path(baseline)
    if isinstance(spec, dict) and "ranking" in spec:
        return study_out.parent / str(spec["ranking"])
    return None


def _rank_list(spec, source: str) -> list[int]:
    ranks: list[int] = []
    for item in spec:
        if isinstance(item, int) and not isinstance(item, bool):
            ranks.append(item)
        elif (
            isinstance(item, (list, tuple))
            and len(item) == 2
            and all(isinstance(v, int) for v in item)
        ):
            ranks.extend(range(item[0], item[1] + 1))
        else:
            raise ConfigError(
                f"{source}: configurations.ranks: expected ranks or [first, last] pairs, got "
                f"{item!r}"
            )
    if not ranks or min(ranks) < 1:
        raise ConfigError(f"{source}: configurations.ranks must be ranks >= 1")
    return ranks


def select_configurations(
    spec, design: dict, source: str, ranking_dir: Path | None, design_sha256: str | None = None
) -> tuple[list, dict]:
    """(config ids, how they were chosen) for the ``configurations`` entry (see read_ranking)."""
    if spec in (None, "all"):
        return sorted(design), {"configurations": "all"}
    if isinstance(spec, list):
        bad = [c for c in spec if c not in design]
        if bad:
            raise ConfigError(
                f"{source}: configurations {bad} are not in the design (ids "
                f"{min(design)}..{max(design)})"
            )
        return list(spec), {"configurations": list(spec)}
    if isinstance(spec, dict) and set(spec) <= {"ranking", "ranks"} and "ranking" in spec:
        ranks = _rank_list(spec.get("ranks", [[1, 10], [21, 30]]), source)
        if ranking_dir is None:
            raise ConfigError(
                f"{source}: configurations.ranking needs the ranked study's directory"
            )
        ranking = read_ranking(ranking_dir, design_sha256)
        if max(ranks) > len(ranking):
            raise ConfigError(
                f"{source}: rank {max(ranks)} asked for, {ranking_dir} ranks {len(ranking)} "
                "configurations"
            )
        chosen = [ranking[r - 1] for r in ranks]
        bad = [c for c in chosen if c not in design]
        if bad:
            raise ConfigError(f"{source}: ranked configurations {bad} are not in the design")
        return chosen, {
            "ranking": str(ranking_dir),
            "ranks": ranks,
            "ranked": {str(r): c for r, c in zip(ranks, chosen)},
        }
    raise ConfigError(
        f"{source}: configurations must be 'all', a list of config ids or "
        f"{{ranking: STUDY, ranks: [...]}}, got {spec!r}"
    )


# ------------------------------------------------------------------ expansion


def _named(
    base: ExperimentConfig, cfg: ExperimentConfig, overrides: list[str]
) -> ExperimentConfig:
    """
    Apply command-line overrides; another variant is renamed.

    Command-line overrides that make another variant rename it (:mod:`.naming`: results are never
    filed under the name of the configuration they did not run).
    """
    from thymio_adapt.running.naming import variant_name

    return variant_name(base, cfg, list(overrides)) if overrides else cfg


def _run(cfg: ExperimentConfig, rep: int, seed001: dict) -> StudyRun:
    from thymio_adapt.studies.seed001.runner import check_seed001, total_evaluations

    check_seed001(cfg)
    run_id = f"{cfg.name}/rep{rep:02d}_seed{cfg.seed}"
    return StudyRun(
        run_id=run_id,
        variant=cfg.name,
        seed=int(cfg.seed),
        config={"experiment": cfg.to_dict(), "seed001": seed001},
        bag=run_id,
        expected_records={FITNESS_TOPICS: total_evaluations(cfg)},
    )


def _repeat(cfg: ExperimentConfig, count: int, seed001: dict) -> list[StudyRun]:
    return [
        _run(cfg.model_copy(update={"seed": cfg.seed + r, "repetitions": 1}), r, seed001)
        for r in range(count)
    ]


def expand_r2r(
    names: list[str],
    overrides: list[str] | None = None,
    study_dir: str | Path | None = None,
    reps: int | None = None,
    baseline: str | Path | None = None,
) -> tuple[str, Path, list[StudyRun]]:
    """(study name, study directory, runs) for seed-001 study/experiment files (all validated)."""
    overrides = list(overrides or [])
    if not names:
        raise ConfigError("name a seed-001 study, e.g. seed001_quick")
    study_name, runs = None, []
    out = Path(study_dir) if study_dir is not None else None
    for name in names:
        path = find_config(name)
        data = read_yaml(path)
        if is_r2r_study_data(data):
            s, r = _expand_study(path, data, overrides, out, reps, baseline)
        elif is_r2r_config_data(data):
            cfg = _named(
                config_from_dict(data, [], source=str(path)),
                config_from_dict(data, overrides, source=str(path)),
                overrides,
            )
            s, r = cfg.name, _repeat(cfg, reps or cfg.repetitions, {"config_id": None})
        else:
            raise ConfigError(
                f"{path}: not a seed-001 study or experiment (no design, learning.type is not "
                "neat)"
            )
        study_name = s if study_name is None else "comparison"
        runs.extend(r)
    seen = set()
    for r in runs:
        if r.run_id in seen:
            raise ConfigError(f"two runs are both {r.run_id!r}: the studies overlap")
        seen.add(r.run_id)
    return study_name, out or Path("runs") / study_name, runs


def _expand_study(
    path: Path, data: dict, overrides: list[str], out: Path | None, reps: int | None, baseline
) -> tuple[str, list[StudyRun]]:
    source = str(path)
    extra = sorted(set(data) - set(STUDY_KEYS))
    if extra:
        raise ConfigError(
            f"study {path}: unknown key(s) {extra}; allowed: {', '.join(STUDY_KEYS)}"
        )
    name = str(data.get("name") or path.stem)
    if "base" not in data:
        raise ConfigError(f"study {path}: base (the experiment every run starts from) is missing")
    base_path = (path.parent / str(data["base"])).resolve()
    base = read_yaml(base_path)
    if not isinstance(base, dict):
        raise ConfigError(f"{base_path}: top level must be a mapping")
    design_path = (path.parent / str(data["design"])).resolve()
    design = load_design(design_path)
    robots = data.get("robots", [1])
    if (
        not isinstance(robots, list)
        or not robots
        or not all(isinstance(k, int) and k >= 1 for k in robots)
    ):
        raise ConfigError(
            f"study {path}: robots must be a list of group sizes >= 1, got {robots!r}"
        )
    count = reps if reps is not None else data.get("repetitions", base.get("repetitions", 1))
    if not isinstance(count, int) or count < 1:
        raise ConfigError(f"study {path}: repetitions must be an integer >= 1, got {count!r}")
    study_set = data.get("set", [])
    if not isinstance(study_set, list) or not all(isinstance(s, str) for s in study_set):
        raise ConfigError(f"study {path}: set must be a list of KEY=VALUE overrides")
    study_out = out if out is not None else Path("runs") / name
    spec = data.get("configurations", "all")
    digest = _sha256(design_path)
    ids, _ = select_configurations(
        spec, design, source, _ranking_dir(spec, study_out, baseline), digest
    )
    runs = []
    for cid in ids:
        for k in robots:
            cfg_data = {
                **base,
                "name": variant_name(cid, k),
                "robots": k,
                "learning": {**(base.get("learning") or {}), "type": "neat", **design[cid]},
            }
            if "seed" in data:
                cfg_data["seed"] = data["seed"]
            where = f"{source} configuration {cid}, {k} robot(s)"
            cfg = _named(
                config_from_dict(cfg_data, study_set, source=where),
                config_from_dict(cfg_data, study_set + overrides, source=where),
                overrides,
            )
            seed001 = {
                "config_id": cid,
                "design": design_path.name,
                "design_sha256": digest,
                "study": name,
            }
            runs.extend(_repeat(cfg, count, seed001))
    return name, runs


def selection(names: list[str], out: Path, baseline=None) -> dict:
    """How each named study chose its configurations (for the summary)."""
    info = {}
    for name in names:
        path = find_config(name)
        data = read_yaml(path)
        if is_r2r_study_data(data):
            design_path = (path.parent / str(data["design"])).resolve()
            design = load_design(design_path)
            spec = data.get("configurations", "all")
            info[str(data.get("name") or path.stem)] = select_configurations(
                spec, design, str(path), _ranking_dir(spec, out, baseline), _sha256(design_path)
            )[1]
    return info


# ------------------------------------------------------------------ the unit of work


def run_seed001(run: StudyRun, bag: Path | None) -> dict[str, Any]:
    """
    One seed-001 repetition (in whatever process or Ray node executes it).

    The run, its bag, and its per-run measures (final-generation fitness pooled over robots,
    performance curve).
    """
    from thymio_adapt.studies.seed001.analysis import run_measures
    from thymio_adapt.studies.seed001.runner import run_r2r

    cfg = config_from_dict(run.config["experiment"], source=run.run_id)
    meta = dict(run.config.get("seed001") or {})
    res = run_r2r(cfg, bag, meta=meta)
    measures = run_measures(res.records, cfg.robots)
    measures.update(
        config_id=meta.get("config_id"),
        variant=cfg.name,
        robots=cfg.robots,
        accepted_exchanges=int(sum(e.accepted for e in res.exchanges)),
        exchanges=len(res.exchanges),
        robot_steps=res.robot_steps,
        neat_seconds=res.neat_seconds,
    )
    return {
        "measures": measures,
        "sim_seconds": float(res.sim_seconds),
        "wall_seconds": float(res.wall_seconds),
    }


__all__ = [
    "claims",
    "expand_r2r",
    "is_r2r_config_data",
    "is_r2r_study_data",
    "load_design",
    "read_ranking",
    "run_seed001",
    "select_configurations",
    "selection",
    "variant_name",
]
