#!/usr/bin/env python3
"""Generate our own design of experiments for seed 001: 50 configurations of the 21 NEAT parameters
of the seed's appendix (19 at three levels, 2 booleans), a D-optimal design made with pyDOE3.

The studies run the paper's own 50 configurations (``config/seed001/design_paper.csv``, from the
original's forage.conf by tools/make_seed001_paper_design.py); this design is the option
``design: ../seed001/design_pydoe3.csv`` (study ``seed001_baseline_pydoe3``).

The seed used JMP's custom (D-optimal) designer with 50 runs; JMP's default model for continuous
three-level factors is main effects plus their squares, so the model here is the same: intercept,
21 linear terms and 19 quadratic terms (41 parameters), coded with orthonormal contrasts
(linear sqrt(3/2)·x, quadratic (3x² − 2)/sqrt(2) for x in {−1, 0, 1}; ±1 for the booleans) so that
the D-efficiency 100·det(XᵀX/n)^(1/p) is relative to an ideal orthogonal design (100 %).

pyDOE3 picks the 50 points from a candidate set (the full factorial, 3¹⁹·2², is too large): a
random set of ``--candidates`` points whose every column holds its levels equally often, drawn
from ``numpy.random.default_rng(--seed)``; then pyDOE3's sequential (Dykstra) start and its
Wynn–Mitchell simple exchange, with a small augmentation (``alpha``) so that the greedy start,
which has fewer points than model terms, compares well-defined determinants.

Writes ``config/seed001/design_pydoe3.csv`` (``config_id`` 1..50, then the parameters in the seed's
order with the levels' actual values) and ``config/seed001/design_pydoe3.json`` (seed, library version,
method, model, D-/A-efficiency, rank, level counts, each parameter's levels and where they come
from). Same arguments ⇒ byte-identical files. ``--check`` regenerates in memory and fails if the
shipped files differ.

Usage: .venv/bin/python tools/make_seed001_design.py [--out DIR] [--seed N] [--candidates N] [--check]
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT_DIR = ROOT / "config" / "seed001"
CSV_NAME, JSON_NAME = "design_pydoe3.csv", "design_pydoe3.json"
SEED = 20190304  # the seed paper's publication date; any fixed number would do
N_CONFIGS = 50  # seed sec. 2: "an experimental design of 50 different configurations"
N_CANDIDATES = 1000
ALPHA = 0.1  # pyDOE3 augmentation: XᵀX + alpha·X0ᵀX0/N0 (X0: candidates); 0.1 against n = 50
METHOD = "simple_exchange"

# name, (low, mid, high) or (true, false), the seed's code name, description. Names: the field
# names of thymio_adapt/adapt/neat/params.py (the seed's code names, forage.conf, in snake_case;
# the appendix prints coeffExcess/ageBoost/copyBestEver for excessCoeff/youthBoost/keepBestEver).
# Levels: the seed's appendix table. The original code's design (ECAL_SocialLearning,
# EvolutionAutomator/forage.conf) used the centre of the range as mid level for two of them:
# p_add_link 0.055 (table: 0.05) and threshold_change 0.105 (table: 0.1); we keep the table.
PARAMETERS: list[tuple[str, tuple, str, str]] = [
    ("p_xover", (0.05, 0.20, 0.35), "pXover", "chance to apply crossover"),
    ("p_mutation", (0.1, 0.25, 0.4), "pMutation", "chance to apply mutation on each node/link"),
    ("p_weight_replaced", (0.0, 0.25, 0.5), "pWeightReplaced", "chance to replace weight"),
    ("max_perturb", (0.25, 0.5, 0.75), "maxPerturb", "maximum allowed change on weight"),
    ("p_add_link", (0.01, 0.05, 0.1), "pAddLink", "chance to add a link"),
    ("p_add_node", (0.01, 0.03, 0.05), "pAddNode", "chance to add a node"),
    ("species_count", (3, 6, 9), "specieCount", "maximum number of species"),
    ("max_species_age", (6, 18, 30), "maxSpecieAge", "maximum age of species"),
    ("excess_coeff", (0.5, 1.0, 1.5), "excessCoeff", "species compatibility: excess genes"),
    ("disjoint_coeff", (0.5, 1.0, 1.5), "disjointCoeff", "species compatibility: disjoint genes"),
    ("weight_coeff", (0.1, 0.4, 0.7), "weightCoeff", "species compatibility: weight differences"),
    ("threshold", (0.3, 0.5, 0.7), "threshold", "species compatibility threshold"),
    ("threshold_change", (0.01, 0.1, 0.2), "thresholdChange", "step to change the threshold"),
    ("species_age_threshold", (0.7, 0.75, 0.8), "specieAgeThreshold", "share of age to count as old"),
    ("species_youth_threshold", (0.2, 0.25, 0.3), "specieYouthThreshold", "share of age to count as young"),
    ("age_penalty", (0.5, 0.7, 0.9), "agePenalty", "fitness multiplier for old individuals"),
    ("youth_boost", (1.1, 1.25, 1.4), "youthBoost", "fitness multiplier for young individuals"),
    ("population_size", (20, 60, 100), "size", "population size of one robot"),
    ("survival_threshold", (0.1, 0.45, 0.8), "survialThreshold", "top share of individuals that can be parents"),
    ("copy_best", (True, False), "copyBest", "clone the best individual of the previous generation"),
    ("keep_best_ever", (True, False), "keepBestEver", "clone the best individual so far"),
]
NAMES = [p[0] for p in PARAMETERS]
THREE = [p for p in PARAMETERS if len(p[1]) == 3]
TWO = [p for p in PARAMETERS if len(p[1]) == 2]


def candidates(rng: np.random.Generator, n: int) -> np.ndarray:
    """n coded points (−1/0/+1, booleans −1/+1), each column balanced, duplicates removed."""
    cols = [rng.permuted(np.resize(np.array([-1.0, 0.0, 1.0]), n)) for _ in THREE]
    cols += [rng.permuted(np.resize(np.array([-1.0, 1.0]), n)) for _ in TWO]
    return np.unique(np.column_stack(cols), axis=0)


def model_columns(coded: np.ndarray) -> np.ndarray:
    """The model's columns without intercept (pyDOE3 adds it with degree 1): orthonormal linear
    and quadratic contrasts of the three-level factors, ±1 for the booleans."""
    k3 = len(THREE)
    x3, x2 = coded[:, :k3], coded[:, k3:]
    return np.column_stack([np.sqrt(1.5) * x3, x2, (3.0 * x3**2 - 2.0) / np.sqrt(2.0)])


def decode(model: np.ndarray) -> np.ndarray:
    """Coded levels back from the model columns (the linear and boolean columns)."""
    k3 = len(THREE)
    x3 = np.rint(model[:, :k3] / np.sqrt(1.5))
    x2 = np.rint(model[:, k3:k3 + len(TWO)])
    return np.column_stack([x3, x2])


def level_value(param: tuple, code: float):
    levels = param[1]
    if len(levels) == 2:
        return levels[0] if code > 0 else levels[1]  # +1 = true
    return levels[int(code) + 1]


def fmt(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value)


def generate(seed: int = SEED, n_candidates: int = N_CANDIDATES, n_runs: int = N_CONFIGS,
             alpha: float = ALPHA, method: str = METHOD):
    """(coded design n_runs × 21, info dict). Rows sorted lexicographically for a stable order."""
    import pyDOE3
    from pyDOE3.doe_optimal import a_efficiency, build_design_matrix, d_efficiency, optimal_design

    rng = np.random.default_rng(seed)
    cand = candidates(rng, n_candidates)
    t0 = time.perf_counter()
    design, _ = optimal_design(model_columns(cand), n_runs, 1, criterion="D", method=method, alpha=alpha)
    seconds = time.perf_counter() - t0
    coded = decode(design)
    coded = coded[np.lexsort(coded.T[::-1])]
    X = build_design_matrix(model_columns(coded), 1)
    info = {
        "library": f"pyDOE3 {pyDOE3.__version__}",
        "function": "pyDOE3.doe_optimal.optimal_design",
        "criterion": "D",
        "method": method,
        "alpha": alpha,
        "seed": seed,
        "candidates": int(cand.shape[0]),
        "candidate_set": "random, every column balanced over its levels, numpy.random.default_rng(seed)",
        "model": "intercept + 21 linear + 19 quadratic terms, orthonormal contrasts",
        "model_terms": int(X.shape[1]),
        "runs": int(X.shape[0]),
        "rank": int(np.linalg.matrix_rank(X)),
        "d_efficiency_percent": round(float(d_efficiency(X)), 4),
        "a_efficiency_percent": round(float(a_efficiency(X)), 4),
        "distinct_rows": int(np.unique(coded, axis=0).shape[0]),
        "_seconds": seconds,
    }
    return coded, info


def level_counts(coded: np.ndarray) -> dict[str, dict[str, int]]:
    out = {}
    for j, p in enumerate(PARAMETERS):
        out[p[0]] = {fmt(level_value(p, c)): int(np.sum(coded[:, j] == c))
                     for c in ((-1.0, 0.0, 1.0) if len(p[1]) == 3 else (1.0, -1.0))}
    return out


def render(coded: np.ndarray, info: dict) -> tuple[str, str]:
    """(design_pydoe3.csv text, design_pydoe3.json text)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["config_id", *NAMES])
    for i, row in enumerate(coded, start=1):
        w.writerow([i, *(fmt(level_value(p, c)) for p, c in zip(PARAMETERS, row))])
    text = buf.getvalue()
    meta = {k: v for k, v in info.items() if not k.startswith("_")}
    meta.update({
        "generator": "tools/make_seed001_design.py",
        "csv": CSV_NAME,
        "csv_sha256": hashlib.sha256(text.encode()).hexdigest(),
        "level_counts": level_counts(coded),
        "parameters": {
            p[0]: {"levels": list(p[1]), "level_names": ["low", "mid", "high"] if len(p[1]) == 3 else ["true", "false"],
                   "seed_name": p[2], "description": p[3],
                   "source": "seed 001, appendix (NEAT parameters, low/mid/high)"}
            for p in PARAMETERS
        },
        "note": ("The seed's own 50 configurations (JMP 11.1) are in the original code, "
                 "ci-group/ECAL_SocialLearning EvolutionAutomator/forage.conf, shipped as "
                 "design_paper.csv (tools/make_seed001_paper_design.py, the studies' default); "
                 "this design is ours, made the same way (D-optimal, 50 runs, 19 three-level + "
                 "2 two-level factors)."),
    })
    return text, json.dumps(meta, indent=2, sort_keys=True) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=OUT_DIR, help="output folder (default config/seed001)")
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--candidates", type=int, default=N_CANDIDATES)
    ap.add_argument("--check", action="store_true", help="fail if the files in --out differ from a regeneration")
    args = ap.parse_args(argv)
    if args.candidates < 2 * N_CONFIGS:
        ap.error(f"--candidates must be at least {2 * N_CONFIGS}, got {args.candidates}")
    coded, info = generate(args.seed, args.candidates)
    csv_text, json_text = render(coded, info)
    print(f"{info['runs']} configurations, {info['model_terms']} model terms, rank {info['rank']}, "
          f"D-efficiency {info['d_efficiency_percent']:.2f} %, A-efficiency {info['a_efficiency_percent']:.2f} %, "
          f"{info['distinct_rows']} distinct rows, {info['_seconds']:.1f} s")
    return write_or_check(args.out, {CSV_NAME: csv_text, JSON_NAME: json_text}, args.check,
                          "design files")


def write_or_check(out: Path, files: dict[str, str], check: bool, what: str) -> int:
    """Write ``files`` (name -> text) into ``out``, or with ``check`` only compare them (exit code)."""
    if check:
        same = all((out / name).is_file() and (out / name).read_text() == text
                   for name, text in files.items())
        print(f"{what} match a regeneration" if same else f"{what} in {out} differ from a regeneration")
        return 0 if same else 1
    out.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (out / name).write_text(text)
    print("wrote " + " and ".join(str(out / name) for name in files))
    return 0


if __name__ == "__main__":
    sys.exit(main())
