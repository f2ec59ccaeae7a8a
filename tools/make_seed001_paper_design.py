#!/usr/bin/env python3
"""Extract seed 001's own design of experiments (the paper's 50 configurations) from the original.

The paper's 50 configurations (JMP's custom designer, sec. 2) are in the original code,
ci-group/ECAL_SocialLearning ``EvolutionAutomator/forage.conf``: blocks ``#Parameter_settingN{``
(N = 1..50), each holding one ``--population`` line with the 21 parameters under their code
names. This tool reads them as ``EvolutionAutomator/src/Main.java`` does (Main.java:54-55 and
152-170: a line starting with ``#`` opens a block named by the line without ``#`` and ``{``; its
lines up to a line ``}`` are the block's configuration) and writes

- ``config/seed001/design_paper.csv``: ``config_id`` N = ``Parameter_settingN``, then the
  columns of ``design_pydoe3.csv`` (the names of ``thymio_adapt/adapt/neat/params.py``; the map
  from the code names is ``make_seed001_design.PARAMETERS``: survialThreshold ->
  survival_threshold, specieCount -> species_count, size -> population_size, ...); booleans
  ``true``/``false`` (NEATEvolution.java:447-449: ``== 1`` is true);
- ``config/seed001/design_paper.json``: the source (repository, commit, path, sha256 of
  forage.conf), for every configuration the forage.conf line of its ``--population`` line (and
  that line's sha256), the keys every setting fixes (generations, samples, numberPopulations,
  socialLearning), level counts, population-size counts, the largest absolute Pearson
  correlation between two parameter columns, the D-efficiency under the model of
  ``make_seed001_design.py`` (intercept, main effects, squares) and the values off the paper's
  appendix table.

``Parameter_setting_base`` (forage.conf:79-81, size 50, specieAgeThreshold 80) is no
configuration of the design and is left out. Same input => byte-identical files; ``--check``
regenerates in memory and fails if the shipped files differ.

Usage (the original as a git directory, e.g. the bare mirror fetched for this project, or a
forage.conf file; ``--rev`` picks the commit of a git directory)::

    .venv/bin/python tools/make_seed001_paper_design.py \
        --original /work/.mirror/ci-group+ECAL_SocialLearning/repo \
        [--rev HEAD] [--out DIR] [--check]
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import importlib.util
import io
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT_DIR = ROOT / "config" / "seed001"
REPO = "ci-group/ECAL_SocialLearning"
CONF_PATH = "EvolutionAutomator/forage.conf"
N_CONFIGS = 50
CSV_NAME, JSON_NAME = "design_paper.csv", "design_paper.json"
#: keys of the --population lines that are no parameter of the design
OTHER_KEYS = ("classname", "generations", "samples", "numberPopulations", "socialLearning")


def _design_tool():
    spec = importlib.util.spec_from_file_location(
        "make_seed001_design", Path(__file__).resolve().parent / "make_seed001_design.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


_DT = _design_tool()
#: (column, appendix levels, code name in forage.conf, description), in the columns' order
PARAMETERS = _DT.PARAMETERS
NAMES = [p[0] for p in PARAMETERS]
BY_CODE = {p[2]: p for p in PARAMETERS}


def read_original(original: Path, rev: str = "HEAD") -> tuple[bytes, str | None]:
    """(forage.conf bytes, commit or None) from a git directory or a forage.conf file."""
    if original.is_file():
        return original.read_bytes(), None
    git = ["git", "--git-dir", str(original)]
    if (original / ".git").exists():
        git = ["git", "-C", str(original)]
    commit = subprocess.run(
        [*git, "rev-parse", "--verify", f"{rev}^{{commit}}"],
        check=True, capture_output=True, text=True,
    ).stdout.strip()
    data = subprocess.run(
        [*git, "show", f"{commit}:{CONF_PATH}"], check=True, capture_output=True
    ).stdout
    return data, commit


def blocks(text: str) -> list[tuple[str, int, list[tuple[int, str]]]]:
    """Split into ``#name{`` blocks as Main.parseController does: (name, line, [(line, text)])."""
    lines = text.split("\n")
    out, i = [], 0
    while i < len(lines):
        if lines[i].startswith("#"):
            name = lines[i].replace("#", "").replace("{", "").strip()
            start, body = i + 1, []
            i += 1
            while i < len(lines) and lines[i] != "}":
                body.append((i + 1, lines[i]))
                i += 1
            out.append((name, start, body))
        i += 1
    return out


def parse_population(line: str) -> dict[str, str]:
    """Map key -> value text of one ``--population k=v, k=v`` line (a key twice: ValueError)."""
    rest = line.strip()
    if not rest.startswith("--population"):
        raise ValueError(f"not a --population line: {line[:40]!r}")
    out: dict[str, str] = {}
    for item in rest[len("--population"):].split(","):
        if not item.strip():
            continue
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not key or not value:
            raise ValueError(f"cannot read {item!r}")
        if key in out:
            raise ValueError(f"{key} appears twice")
        out[key] = value
    return out


def convert(param: tuple, text: str):
    """Read a forage.conf value as the design column's type (int / float / bool)."""
    levels = param[1]
    if isinstance(levels[0], bool):
        if text not in ("0", "1"):
            raise ValueError(f"{param[2]}={text}: expected 0 or 1")
        return text == "1"  # NEATEvolution.java:447-449
    value = float(text)
    if isinstance(levels[0], int):
        if not value.is_integer():
            raise ValueError(f"{param[2]}={text}: expected an integer")
        return int(value)
    return value


def settings(text: str) -> dict[int, dict]:
    """N -> {"line", "line_sha256", "values", "other"} for Parameter_setting1..50."""
    found: dict[int, dict] = {}
    for name, _, body in blocks(text):
        m = re.fullmatch(r"Parameter_setting(\d+)", name)
        if not m:
            continue
        n = int(m.group(1))
        pops = [(ln, t) for ln, t in body if t.strip().startswith("--population")]
        if len(pops) != 1:
            raise ValueError(f"{name}: {len(pops)} --population lines, expected 1")
        line_no, line = pops[0]
        kv = parse_population(line)
        unknown = sorted(set(kv) - set(BY_CODE) - set(OTHER_KEYS))
        missing = sorted(set(BY_CODE) - set(kv))
        if unknown or missing:
            raise ValueError(f"{name} (line {line_no}): unknown {unknown}, missing {missing}")
        values = {BY_CODE[k][0]: convert(BY_CODE[k], v) for k, v in kv.items() if k in BY_CODE}
        if n in found:
            raise ValueError(f"{name} appears twice")
        found[n] = {
            "line": line_no,
            "line_sha256": hashlib.sha256(line.encode()).hexdigest(),
            "values": {c: values[c] for c in NAMES},
            "other": {k: kv[k] for k in OTHER_KEYS if k in kv},
        }
    if sorted(found) != list(range(1, N_CONFIGS + 1)):
        raise ValueError(f"expected Parameter_setting1..{N_CONFIGS}, found {sorted(found)}")
    return dict(sorted(found.items()))


def fmt(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value)


def matrix(rows: list[dict]) -> np.ndarray:
    """Rows × columns as numbers (booleans 1/0)."""
    return np.array([[float(r[c]) for c in NAMES] for r in rows])


def coded(values: np.ndarray) -> np.ndarray:
    """−1/0/+1 by rank among a column's distinct values (booleans −1/+1)."""
    out = np.empty_like(values)
    for j in range(values.shape[1]):
        levels = np.unique(values[:, j])
        idx = np.searchsorted(levels, values[:, j])
        out[:, j] = idx - 1 if len(levels) == 3 else 2 * idx - 1
    return out


def statistics(rows: list[dict]) -> dict:
    """Level counts, population sizes, largest correlation, D-efficiency, off-table values."""
    x = matrix(rows)
    corr = np.corrcoef(x.T)
    off = np.abs(corr - np.eye(len(NAMES)))
    i, j = np.unravel_index(np.argmax(off), off.shape)
    c = coded(x)
    three = [k for k, p in enumerate(PARAMETERS) if len(p[1]) == 3]
    two = [k for k, p in enumerate(PARAMETERS) if len(p[1]) == 2]
    if any(len(np.unique(c[:, k])) != 3 for k in three):
        raise ValueError("a three-level parameter does not use three levels")
    x3, x2 = c[:, three], c[:, two]
    X = np.column_stack([np.ones(len(rows)), np.sqrt(1.5) * x3, x2, (3 * x3**2 - 2) / np.sqrt(2)])
    rank = int(np.linalg.matrix_rank(X))
    det = float(np.linalg.det(X.T @ X / len(rows)))
    counts = {}
    off_table = {}
    for p in PARAMETERS:
        vals = [r[p[0]] for r in rows]
        levels = sorted(set(vals), key=float)
        counts[p[0]] = {fmt(v): vals.count(v) for v in levels}
        bad = {fmt(v): vals.count(v) for v in levels
               if not any(np.isclose(float(v), float(a), rtol=0, atol=1e-9) for a in p[1])}
        if bad:
            off_table[p[0]] = {"values": bad, "appendix_levels": list(p[1])}
    return {
        "level_counts": counts,
        "population_size_counts": counts["population_size"],
        "max_abs_correlation": round(float(off[i, j]), 4),
        "max_abs_correlation_pair": [NAMES[i], NAMES[j]],
        "correlation": "Pearson between the 21 value columns (booleans 1/0)",
        "model": "intercept + 21 linear + 19 quadratic terms, orthonormal contrasts "
                 "(as tools/make_seed001_design.py)",
        "model_terms": int(X.shape[1]),
        "rank": rank,
        "d_efficiency_percent": round(100 * det ** (1 / X.shape[1]), 4) if det > 0 else 0.0,
        "distinct_rows": len({tuple(r[c] for c in NAMES) for r in rows}),
        "off_appendix_table": off_table,
    }


def render(conf: bytes, commit: str | None) -> tuple[str, str]:
    """(design_paper.csv text, design_paper.json text) from forage.conf's bytes."""
    found = settings(conf.decode("utf-8"))
    rows = [s["values"] for s in found.values()]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["config_id", *NAMES])
    for n, s in found.items():
        w.writerow([n, *(fmt(s["values"][c]) for c in NAMES)])
    text = buf.getvalue()
    others = {k: sorted({s["other"].get(k, "") for s in found.values()}) for k in OTHER_KEYS}
    meta = {
        "generator": "tools/make_seed001_paper_design.py",
        "source": {
            "repository": REPO,
            "commit": commit,
            "path": CONF_PATH,
            "sha256": hashlib.sha256(conf).hexdigest(),
            "blocks": "#Parameter_settingN{ ... } (EvolutionAutomator/src/Main.java:54-55, "
                      "152-170); Parameter_setting_base left out",
        },
        "csv": CSV_NAME,
        "csv_sha256": hashlib.sha256(text.encode()).hexdigest(),
        "columns": {p[0]: p[2] for p in PARAMETERS},
        "configurations": {
            str(n): {"setting": f"Parameter_setting{n}", "line": s["line"],
                     "line_sha256": s["line_sha256"]}
            for n, s in found.items()
        },
        "same_in_every_setting": {k: v[0] if len(v) == 1 else v for k, v in others.items()},
        **statistics(rows),
        "note": ("forage.conf gives every setting generations=200 (4 000 / 12 000 / 20 000 "
                 "evaluations for size 20 / 60 / 100 as written); the paper (sec. 4) runs 20 000 "
                 "evaluations, i.e. 1 000 / 334 / 200 generations. The studies' budget is the "
                 "experiment's `evaluations`, not this file."),
    }
    return text, json.dumps(meta, indent=2, sort_keys=True) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--original", type=Path, required=True,
                    help=f"{REPO} as a git directory (bare or not), or its forage.conf")
    ap.add_argument("--rev", default="HEAD", help="commit of a git --original (default HEAD)")
    ap.add_argument("--out", type=Path, default=OUT_DIR,
                    help="output folder (default config/seed001)")
    ap.add_argument("--check", action="store_true",
                    help="fail if the files in --out differ from a regeneration")
    args = ap.parse_args(argv)
    conf, commit = read_original(args.original, args.rev)
    csv_text, json_text = render(conf, commit)
    meta = json.loads(json_text)
    print(f"{N_CONFIGS} configurations from {REPO}@{(commit or 'unknown')[:12]}:{CONF_PATH}, "
          f"population sizes {meta['population_size_counts']}, largest |correlation| "
          f"{meta['max_abs_correlation']} ({' / '.join(meta['max_abs_correlation_pair'])}), "
          f"D-efficiency {meta['d_efficiency_percent']:.2f} % (rank {meta['rank']})")
    return _DT.write_or_check(args.out, {CSV_NAME: csv_text, JSON_NAME: json_text}, args.check,
                              "paper design files")


if __name__ == "__main__":
    sys.exit(main())
