"""
The toy study behind the study face.

``run`` expands a toy config into repetitions and runs them through the core's resumable
:func:`~thymio_adapt.running.execute.execute_study`, one bag per repetition; ``analyze`` reads the
bags back; ``rerun`` re-runs a bag from its config and seed and compares the records.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import yaml

from thymio_adapt.config import ConfigError
from thymio_adapt.studies.protocol import Study

TOPIC = "/toy/evaluation"
STRING = "std_msgs/msg/String"


def _load(name) -> dict:
    from thymio_adapt.running.study import find_config, read_yaml

    data = read_yaml(find_config(name))
    return data if isinstance(data, dict) else {}


def write_bag(path: Path, exp, seed: int, records: list[dict]) -> None:
    """Write one repetition: its config (with its seed), then one JSON record per evaluation."""
    from thymio_adapt.bags.bagio import BagRecorder, serialize, typestore

    String = typestore().types[STRING]
    config = {**exp.to_dict(), "seed": seed}
    with BagRecorder(path, yaml.safe_dump(config, sort_keys=True)) as bag:
        for r in records:
            t_ns = (r["evaluation"] + 1) * 1_000_000
            bag.write_raw(TOPIC, STRING, serialize(String(data=json.dumps(r))), t_ns)


def read_bag(path: Path) -> tuple[dict, list[dict]]:
    """Return (config, records) of a toy bag."""
    from rosbags.highlevel import AnyReader

    config, records = {}, []
    with AnyReader([Path(path)]) as reader:
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == "/experiment/config":
                config = yaml.safe_load(msg.data)
            elif conn.topic == TOPIC:
                records.append(json.loads(msg.data))
    return config, records


def run_toy(run, bag_path) -> dict:
    """Run one repetition into ``bag_path`` (the picklable unit of work of execute_study)."""
    from toy_study.task import ToyExperiment
    from toy_study.task import run as run_task

    exp = ToyExperiment.from_dict(run.config["experiment"])
    records = run_task(exp, run.seed)
    write_bag(Path(bag_path), exp, run.seed, records)
    return {"measures": {"final_best": records[-1]["best"]}, "sim_seconds": 0.0}


class Toy(Study):
    """Random search on a trivial task: the seam's proof."""

    name = "toy"
    title = "the toy study"

    def claims_config(self, name) -> bool:
        try:
            return "toy" in _load(name)
        except ConfigError:
            return False

    def claims_bag(self, bag: Path) -> bool:
        meta = Path(bag) / "metadata.yaml"
        return meta.is_file() and TOPIC in meta.read_text()

    def _runs(self, args):
        from thymio_adapt.running.manifest import StudyRun
        from toy_study.task import ToyExperiment

        if len(args.configs) != 1:
            raise ConfigError("the toy study runs one config at a time")
        data = _load(args.configs[0])
        for item in getattr(args, "overrides", []) or []:
            key, _, value = item.partition("=")
            target = data.setdefault("toy", {}) if key.startswith("toy.") else data
            target[key.removeprefix("toy.")] = yaml.safe_load(value)
        if getattr(args, "seed", None) is not None:
            data["seed"] = args.seed
        if getattr(args, "name", None):
            data["name"] = args.name
        exp = ToyExperiment.from_dict(data)
        reps = args.reps or exp.repetitions
        runs = []
        for r in range(reps):
            bag = f"{exp.name}/rep{r:02d}_seed{exp.seed + r}"
            runs.append(StudyRun(run_id=bag, variant=exp.name, seed=exp.seed + r,
                                 config={"experiment": exp.to_dict()}, bag=bag,
                                 expected_records={TOPIC: exp.evaluations}))
        return exp, runs

    def run(self, args) -> int:
        from thymio_adapt.running.execute import execute_study
        from thymio_adapt.running.manifest import check_study_dir
        from thymio_adapt.running.ray_pool import make_executor

        exp, runs = self._runs(args)
        out = args.out or Path("runs") / exp.name
        check_study_dir(out, exp.name, runs, force=getattr(args, "force", False))
        res = execute_study(runs, run_toy, out, make_executor(args.jobs, args.ray),
                            progress=not args.quiet, study=exp.name)
        print(f"{len(res.ran)} run(s) done, {len(res.skipped)} already finished", file=sys.stderr)
        args.dirs, args.out = [out], out
        return self.analyze(args)

    def analyze(self, args) -> int:
        from thymio_adapt.analysis.stats import mean_ci
        from thymio_adapt.bags.bagio import find_bags

        out = Path(args.out or args.dirs[0])
        finals: dict[str, list[float]] = {}
        for bag in find_bags(args.dirs):
            if self.claims_bag(bag):
                config, records = read_bag(bag)
                finals.setdefault(config["name"], []).append(records[-1]["best"])
        if not finals:
            raise ConfigError(f"no toy bags under {', '.join(map(str, args.dirs))}")
        summary = {"variants": {}}
        for name, values in sorted(finals.items()):
            mean, lo, hi = mean_ci(values)
            summary["variants"][name] = {"n": len(values), "final_best_mean": mean,
                                         "final_best_ci90": [lo, hi] if len(values) > 1 else None}
            print(f"{name}: n={len(values)} final best {mean:.4f}")
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=True))
        return 0

    def rerun(self, args) -> int:
        from toy_study.task import ToyExperiment
        from toy_study.task import run as run_task

        config, recorded = read_bag(args.bag)
        exp = ToyExperiment.from_dict(config)
        again = run_task(exp, exp.seed)
        same = sum(a == b for a, b in zip(recorded, again))
        ok = same == len(recorded) == len(again)
        print(f"{'MATCH' if ok else 'DIFFERENT'}: {same} of {len(recorded)} records")
        return 0 if ok else 1


STUDY = Toy()
