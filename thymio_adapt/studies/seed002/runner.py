"""
Runs of seed 002 (DLES).

One repetition of a :class:`~.experiment.DlesExperiment` writes one bag; a
rerun of the same command continues an interrupted run from its last finished outer generation.

While repetition r runs, everything lives in ``<bag>.work/``: the checkpoint of
:func:`~.evolution.run_dles` (``dles/``), a journal of the records of every finished
generation (``records.jsonl``), the checkpoint the journal is consistent with (``committed.json``),
the configuration (``config.yaml``) and the bag being written. On resume the bag is rebuilt from
the journal and the run continues from the committed checkpoint (a crash between journal and
checkpoint loses nothing: the journal is cut back to the committed generation). When the run ends
the bag moves to its place and the work folder goes. Records, and so the bag, are the same
whether the run was interrupted or not, and whatever the number of worker processes.

A study runs its repetitions through :func:`~thymio_adapt.running.execute.execute_study`
(:mod:`.plugin`): there the bag is written into the study's staging folder while the work folder
stays next to the bag's final place (``DlesRunSpec.work_dir``), so a rerun, or Ray's retry of a
lost task, continues it.

May import everything but ``ros``.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, Iterable

from thymio_adapt.studies.seed002.evolution import (
    CHECKPOINT,
    DlesEvaluation,
    DlesGenerationBest,
    run_dles,
)
from thymio_adapt.studies.seed002.experiment import (
    DlesExperiment,
    dles_experiment_from_dict,
    is_dles_data,
)
from thymio_adapt.studies.seed002.bag import WORK_SUFFIX, DlesBagWriter, bag_config_yaml
from thymio_adapt.config import ConfigError, read_yaml
from thymio_adapt.running.study import find_config, study_items

JOURNAL = "records.jsonl"
COMMITTED = "committed.json"
CONFIG_FILE = "config.yaml"

OnRecord = Callable[[object, int], None]  # (record, sequence)


# --------------------------------------------------------------------------------------------
# experiments and studies


def is_dles_target(names: Iterable[str | Path]) -> bool:
    """Whether the named experiment/study files are seed-002 ones (judged by the first one)."""
    names = list(names)
    if not names:
        return False
    try:
        path = find_config(names[0])
    except ConfigError:
        return False
    data = read_yaml(path)
    items = study_items(path, data)
    if items is not None:
        data = items[0][1]
    return is_dles_data(data)


#: overrides that only repeat a run or relabel its legend keep the variant's name; every other one,
#: the budget too (budgets are what Table II's ablation compares: a 3x2 run is another variant),
#: renames it ``<name>__<field>-<value>`` as :func:`~thymio_adapt.running.naming.variant_name`
#: does for the other studies
SAME_VARIANT = frozenset({"name", "seed", "repetitions", "label"})
BUDGET = "dles.budget"
_MAX_NAME = 200  # DlesExperiment.name's max_length


def budget_token(budget) -> str:
    """
    Return a budget as one name token: its Table II preset, else pop x gen x pop x gen.

    ``setup3``, or ``8x4x6x3`` (outer population, outer generations, inner population, inner
    generations): one field in the variant name, not four.
    """
    from thymio_adapt.studies.seed002.config import BUDGET_PRESETS

    b = budget.model_dump()
    for name, preset in BUDGET_PRESETS.items():
        if preset == b:
            return name
    return "x".join(
        str(b[k])
        for k in ("outer_population", "outer_generations", "inner_population", "inner_generations")
    )


def _named(data: dict, overrides: list[str] | None, source: str) -> DlesExperiment:
    """Validate one experiment; overrides that make another variant rename it (``--name`` wins)."""
    from thymio_adapt.running.naming import variant_name

    exp = dles_experiment_from_dict(data, overrides, source=source)
    if not overrides:
        return exp
    overrides = list(overrides)
    base = dles_experiment_from_dict(data, None, source=source)
    exp = variant_name(base, exp, overrides, same=SAME_VARIANT | {BUDGET})
    named = any(o.split("=", 1)[0].strip() == "name" for o in overrides)
    if named or exp.dles.budget == base.dles.budget:
        return exp
    name = f"{exp.name}__{BUDGET}-{budget_token(exp.dles.budget)}"
    if len(name) > _MAX_NAME:
        raise ConfigError(
            f"--set makes another variant of {base.name} whose derived name is too long; name "
            "the variant with --name NAME"
        )
    return exp.model_copy(update={"name": name})


def expand_dles(
    names: Iterable[str | Path], overrides: list[str] | None = None
) -> tuple[str, list[DlesExperiment]]:
    """
    Return (study name, experiments) of seed-002 experiment or study files.

    The overrides apply to all; a variant they change is renamed ``<name>__<field>-<value>``
    unless they name it (``name=...``).
    """
    names = list(names)
    study, exps = None, []
    for name in names:
        path = find_config(name)
        data = read_yaml(path)
        items = study_items(path, data)
        if items is None:
            items, this = [(path, data)], None
        else:
            this = str(data.get("name") or path.stem)
        for sub, d in items:
            if not is_dles_data(d):
                raise ConfigError(
                    f"{sub}: not a seed-002 (DLES) experiment (no 'dles' section); "
                    "seed-002 and other experiments cannot be mixed in one run"
                )
            exps.append(_named(d, overrides, str(sub)))
        if this is None:
            this = exps[-1].name
        study = this if study is None else "comparison"
    seen = set()
    for e in exps:
        if e.name in seen:
            raise ConfigError(
                f"two experiments are both named {e.name!r}: variant names must differ"
            )
        seen.add(e.name)
    return study or "dles", exps


# --------------------------------------------------------------------------------------------
# one repetition


@dataclass(frozen=True)
class DlesRunSpec:
    """
    One repetition (seed already set) and its bag.

    ``work_dir`` (default ``<bag>.work``) holds the run while it is unfinished (a study run writes
    its bag in a staging folder but keeps its work folder next to the bag's final place, so an
    interrupted attempt resumes there).
    """

    experiment: DlesExperiment
    bag: Path
    work_dir: Path | None = None

    @property
    def work(self) -> Path:
        if self.work_dir is not None:
            return Path(self.work_dir)
        return self.bag.with_name(self.bag.name + WORK_SUFFIX)

    @property
    def evaluations(self) -> int:
        d = self.experiment.dles
        return d.budget.evaluations(d.learning)


def dles_repetitions(
    exp: DlesExperiment, out_dir: Path, reps: int | None = None
) -> list[DlesRunSpec]:
    """Repetition r runs with seed + r into ``<out>/<name>/repRR_seedS``."""
    count = exp.repetitions if reps is None else reps
    if count < 1:
        raise ConfigError("--reps: must be at least 1")
    return [
        DlesRunSpec(exp.repetition(r), Path(out_dir) / exp.name / f"rep{r:02d}_seed{exp.seed + r}")
        for r in range(count)
    ]


@dataclass
class DlesRunResult:
    bag: Path
    status: str  # "done" (ran now), "resumed", "exists" (bag already complete)
    evaluations: int  # evaluations in the bag
    resumed_evaluations: int
    wall_seconds: float


def _record_to_json(rec) -> str:
    d = asdict(rec)
    d["type"] = "evaluation" if isinstance(rec, DlesEvaluation) else "best"
    return json.dumps(d, sort_keys=True)


def _record_from_json(line: str):
    d = json.loads(line)
    kind = d.pop("type")
    d["descriptor"] = tuple(d["descriptor"])
    if kind == "evaluation":
        return DlesEvaluation(**d)
    d["reasons"] = tuple((str(n), int(c)) for n, c in d["reasons"])
    return DlesGenerationBest(**d)


def _read_journal(work: Path) -> list:
    """Journaled records up to the committed generation (the journal is cut back to it)."""
    journal, committed = work / JOURNAL, work / COMMITTED
    last = json.loads(committed.read_text())["generation"] if committed.exists() else -1
    records = []
    if journal.exists():
        for line in journal.read_text().splitlines():
            if line.strip():
                rec = _record_from_json(line)
                if rec.outer_generation <= last:
                    records.append(rec)
    with open(journal, "w") as f:
        f.writelines(_record_to_json(r) + "\n" for r in records)
    return records


def _prepare_work(spec: DlesRunSpec, yaml_text: str, fresh: bool) -> list:
    work = spec.work
    if fresh and work.exists():
        shutil.rmtree(work)
    if work.exists():
        old = (work / CONFIG_FILE).read_text() if (work / CONFIG_FILE).exists() else None
        if old != yaml_text:
            raise ConfigError(
                f"{work}: an unfinished run of another configuration is there; "
                "rerun with --fresh to discard it, or use another --out"
            )
    work.mkdir(parents=True, exist_ok=True)
    (work / CONFIG_FILE).write_text(yaml_text)
    dles_dir = work / "dles"
    dles_dir.mkdir(exist_ok=True)
    records = _read_journal(work)
    ck = dles_dir / CHECKPOINT
    if (work / COMMITTED).exists():
        shutil.copyfile(work / COMMITTED, ck)
    elif ck.exists():
        ck.unlink()
    return records


def _commit(work: Path, records: list) -> None:
    """Journal one finished generation's records, then mark its checkpoint as committed."""
    with open(work / JOURNAL, "a") as f:
        f.writelines(_record_to_json(r) + "\n" for r in records)
        f.flush()
        os.fsync(f.fileno())
    tmp = work / (COMMITTED + ".tmp")
    shutil.copyfile(work / "dles" / CHECKPOINT, tmp)
    tmp.replace(work / COMMITTED)


def run_dles_experiment(
    spec: DlesRunSpec,
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
    *,
    evaluator: str | None = None,
    fresh: bool = False,
    on_record: OnRecord | None = None,
) -> DlesRunResult:
    """
    Run (or continue) one repetition.

    ``progress(n)`` is told every ``n`` evaluations done, ``on_record(record, sequence)`` every
    record (the ROS node publishes there).
    """
    exp = spec.experiment
    yaml_text = exp.to_yaml()
    start = time.perf_counter()
    if spec.bag.exists():
        if not fresh and bag_config_yaml(spec.bag) == yaml_text:
            if progress:
                progress(spec.evaluations)
            return DlesRunResult(spec.bag, "exists", spec.evaluations, spec.evaluations, 0.0)
        if not fresh:
            raise ConfigError(
                f"{spec.bag}: a finished run of another configuration is there; "
                "rerun with --fresh to replace it, or use another --out"
            )
        shutil.rmtree(spec.bag)
    records = _prepare_work(spec, yaml_text, fresh)
    resumed = sum(isinstance(r, DlesEvaluation) for r in records)
    partial = spec.work / spec.bag.name
    if partial.exists():
        shutil.rmtree(partial)
    d = exp.dles
    per_job = d.budget.inner_population * d.budget.inner_generations + 1 if d.learning else 1
    seq = 0
    with DlesBagWriter(partial, yaml_text, exp.name) as bag:
        for rec in records:
            bag.write(rec, seq)
            seq += 1
        if progress and resumed:
            progress(resumed)
        pending: list = []

        def jobs_done(_gen, _done, _total):
            if progress:
                progress(per_job)

        for rec in run_dles(
            d,
            spec.work / "dles",
            workers=workers,
            progress=jobs_done,
            seed=exp.seed,
            evaluator=evaluator,
            resume=True,
        ):
            bag.write(rec, seq)
            if on_record:
                on_record(rec, seq)
            seq += 1
            pending.append(rec)
            if isinstance(rec, DlesGenerationBest):
                _commit(spec.work, pending)
                pending = []
    spec.bag.parent.mkdir(parents=True, exist_ok=True)
    os.replace(partial, spec.bag)
    shutil.rmtree(spec.work)
    return DlesRunResult(
        spec.bag,
        "resumed" if resumed else "done",
        spec.evaluations,
        resumed,
        time.perf_counter() - start,
    )


__all__ = [
    "DlesRunResult",
    "DlesRunSpec",
    "dles_repetitions",
    "expand_dles",
    "is_dles_target",
    "run_dles_experiment",
]
