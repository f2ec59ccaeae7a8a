#!/usr/bin/env python3
"""
Replay the seed's own NEAT4J (``ci-group/ECAL_SocialLearning``) and store what it does.

    tools/neat4j_replay.py --original <clone or git dir> [--out test/data/neat4j_replay.json]
                           [--check]

Compiles the original's NEAT4J sources (``JBotEvolver/src/evolutionaryrobotics/evolution/neat``)
with this project's harness ``tools/neat4j/Neat4jReplay.java`` (a JDK is needed; nothing of the
original is copied into the project) and runs

- the GA of one robot under a neutral, random fitness, for configurations of population 20, 60
  and 100 of the paper's design (``config/seed001/design_paper.csv``): per run, the mean link
  genes, hidden nodes, species and the threshold at a few generations;
- ``NEATSpecieManager.compatibilityScore`` on random chromosomes, sorted and not.

``test/adapt/neat/test_neat4j_replay.py`` holds the project's NEAT to both. ``--check`` compares a fresh
replay of the compatibility cases (deterministic) with the stored file instead of writing it.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NEAT = "JBotEvolver/src/evolutionaryrobotics/evolution/neat"
PACKAGES = ("core", "ga", "utils", "data", "nn")
CONFIGS = (10, 1, 2)  # population 20, 60, 100
RUNS, GENERATIONS, SEED = 10, 200, 1
CHECKPOINTS = (1, 10, 25, 50, 100, 150, 199)
CASES = 150
NUM_INPUTS, NUM_OUTPUTS = 11, 2  # seed 001's network


def _sources(original: Path) -> tuple[dict[str, str], str]:
    """The NEAT4J sources {path: text} and the commit they come from ('' for a plain tree)."""
    if (original / NEAT).is_dir():
        files = {
            str(p.relative_to(original)): p.read_text(errors="replace")
            for p in sorted((original / NEAT).rglob("*.java"))
        }
        commit = ""
    else:
        git = ["git", "--git-dir", str(original)]
        commit = subprocess.check_output(git + ["rev-parse", "HEAD"], text=True).strip()
        names = subprocess.check_output(
            git + ["ls-tree", "-r", "--name-only", "HEAD", NEAT], text=True
        ).split()
        files = {
            n: subprocess.check_output(git + ["show", f"HEAD:{n}"], text=True, errors="replace")
            for n in names
            if n.endswith(".java")
        }
    files = {
        n: t for n, t in files.items()
        if n[len(NEAT) + 1:].split("/")[0] in PACKAGES and "/core/control/" not in n
    }
    if not files:
        raise SystemExit(f"neat4j_replay: no NEAT4J sources under {original}/{NEAT}")
    return files, commit


def _compile(files: dict[str, str], work: Path) -> Path:
    src, out = work / "src", work / "out"
    for name, text in files.items():
        path = src / name[len("JBotEvolver/src/"):]
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    out.mkdir()
    harness = ROOT / "tools" / "neat4j" / "Neat4jReplay.java"
    subprocess.run(
        ["javac", "-nowarn", "-d", str(out), "-sourcepath", str(src), str(harness)],
        check=True, stderr=subprocess.DEVNULL,
    )
    return out


def _design_row(config_id: int) -> dict:
    with open(ROOT / "config" / "seed001" / "design_paper.csv") as f:
        for row in csv.DictReader(f):
            if int(row["config_id"]) == config_id:
                return {k: v for k, v in row.items() if k != "config_id"}
    raise SystemExit(f"neat4j_replay: no configuration {config_id}")


def _java(out: Path, mode: str, **props) -> list[str]:
    args = [f"{k}={v}" for k, v in props.items()]
    text = subprocess.check_output(["java", "-cp", str(out), "Neat4jReplay", mode] + args,
                                   text=True)
    return text.splitlines()


def replay_ga(out: Path, config_id: int) -> dict:
    lines = _java(out, "ga", **_design_row(config_id), runs=RUNS, generations=GENERATIONS,
                  seed=SEED, inputs=NUM_INPUTS, outputs=NUM_OUTPUTS)
    runs: dict[int, dict] = {}
    failed = []
    for line in lines:
        if line.startswith("#"):
            failed.append(line[2:])
            continue
        run, g, _, links, _, hidden, species, threshold = line.split()
        if int(g) in CHECKPOINTS:
            runs.setdefault(int(run), {})[g] = [float(links), float(hidden), int(species),
                                                float(threshold)]
    return {"runs": [runs[r] for r in sorted(runs)], "failed": failed}


def replay_compat(out: Path) -> list:
    cases = []
    for line in _java(out, "compat", cases=CASES, seed=SEED):
        head, a, b, score = line.split(" | ")
        ce, cd, cw = (float(x) for x in head.split())

        def chromo(text):
            v = text.split()
            n = int(v[0])
            return [[int(x) for x in v[1:1 + n]],
                    [None if x == "NaN" else float(x) for x in v[1 + n:]]]

        cases.append({"coefficients": [ce, cd, cw], "a": chromo(a), "b": chromo(b),
                      "score": float(score)})
    return cases


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--original", type=Path, required=True,
                    help="a clone of ci-group/ECAL_SocialLearning, or its git directory")
    ap.add_argument("--out", type=Path, default=ROOT / "test" / "data" / "neat4j_replay.json")
    ap.add_argument("--check", action="store_true",
                    help="compare a fresh compatibility replay with the stored file")
    args = ap.parse_args(argv)
    files, commit = _sources(args.original)
    digest = hashlib.sha256("".join(files[n] for n in sorted(files)).encode()).hexdigest()
    with tempfile.TemporaryDirectory(prefix="neat4j-") as tmp:
        out = _compile(files, Path(tmp))
        compat = replay_compat(out)
        if args.check:
            stored = json.loads(args.out.read_text())
            same = stored["compat"] == compat and stored["source"]["sha256"] == digest
            print("neat4j_replay: " + ("the stored replay holds" if same else "DIFFERS"))
            return 0 if same else 1
        data = {
            "source": {"repository": "ci-group/ECAL_SocialLearning", "commit": commit,
                       "files": len(files), "sha256": digest},
            "harness": "tools/neat4j/Neat4jReplay.java",
            "fitness": "uniform random (java.util.Random), a neutral control",
            "network": [NUM_INPUTS, NUM_OUTPUTS],
            "runs": RUNS, "generations": GENERATIONS, "checkpoints": list(CHECKPOINTS),
            "columns": ["link genes", "hidden nodes", "species", "threshold"],
            "ga": {str(c): replay_ga(out, c) for c in CONFIGS},
            "compat": compat,
        }
    args.out.write_text(json.dumps(data, indent=None, separators=(",", ":")) + "\n")
    print(f"neat4j_replay: wrote {args.out} ({sum(len(v['failed']) for v in data['ga'].values())}"
          f" failed GA runs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
