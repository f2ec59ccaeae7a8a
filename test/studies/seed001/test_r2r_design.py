"""
Our pyDOE3 design of experiments for seed 001 (config/seed001/design_pydoe3.csv).

Made by tools/make_seed001_design.py; the studies' default is the paper's design
(test_seed001_paper_design.py).

50 configurations, every value one of its parameter's levels, full rank for main effects plus
squares, roughly balanced levels, and a deterministic generator.
"""

from __future__ import annotations

import csv
import hashlib
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[3]
CSV = ROOT / "config" / "seed001" / "design_pydoe3.csv"
META = ROOT / "config" / "seed001" / "design_pydoe3.json"


def _tool():
    spec = importlib.util.spec_from_file_location(
        "make_seed001_design", ROOT / "tools" / "make_seed001_design.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


tool = _tool()

# the seed's appendix, transcribed here independently of the tool
APPENDIX = {
    "p_xover": (0.05, 0.20, 0.35),
    "p_mutation": (0.1, 0.25, 0.4),
    "p_weight_replaced": (0.0, 0.25, 0.5),
    "max_perturb": (0.25, 0.5, 0.75),
    "p_add_link": (0.01, 0.05, 0.1),
    "p_add_node": (0.01, 0.03, 0.05),
    "species_count": (3, 6, 9),
    "max_species_age": (6, 18, 30),
    "excess_coeff": (0.5, 1.0, 1.5),
    "disjoint_coeff": (0.5, 1.0, 1.5),
    "weight_coeff": (0.1, 0.4, 0.7),
    "threshold": (0.3, 0.5, 0.7),
    "threshold_change": (0.01, 0.1, 0.2),
    "species_age_threshold": (0.7, 0.75, 0.8),
    "species_youth_threshold": (0.2, 0.25, 0.3),
    "age_penalty": (0.5, 0.7, 0.9),
    "youth_boost": (1.1, 1.25, 1.4),
    "population_size": (20, 60, 100),
    "survival_threshold": (0.1, 0.45, 0.8),
    "copy_best": (True, False),
    "keep_best_ever": (True, False),
}


def _parse(text: str):
    if text in ("true", "false"):
        return text == "true"
    return float(text)


def _rows():
    with CSV.open() as f:
        reader = csv.DictReader(f)
        return reader.fieldnames, list(reader)


def test_shipped_design_uses_only_the_seeds_levels():
    fields, rows = _rows()
    assert fields == ["config_id", *APPENDIX]
    assert len(rows) == 50 and [int(r["config_id"]) for r in rows] == list(range(1, 51))
    for r in rows:
        for name, levels in APPENDIX.items():
            assert _parse(r[name]) in levels, (r["config_id"], name, r[name])
    assert len({tuple(r[n] for n in APPENDIX) for r in rows}) == 50  # no configuration twice


def test_shipped_design_is_full_rank_and_roughly_balanced():
    _, rows = _rows()
    coded = np.array(
        [
            [
                (
                    (APPENDIX[n].index(_parse(r[n])) - 1)
                    if len(APPENDIX[n]) == 3
                    else (1 if _parse(r[n]) else -1)
                )
                for n in APPENDIX
            ]
            for r in rows
        ],
        dtype=float,
    )
    x3, x2 = coded[:, :19], coded[:, 19:]
    X = np.column_stack([np.ones(50), np.sqrt(1.5) * x3, x2, (3 * x3**2 - 2) / np.sqrt(2)])
    assert np.linalg.matrix_rank(X) == 41  # every main effect and every square estimable
    d_eff = 100 * np.linalg.det(X.T @ X / 50) ** (1 / 41)
    print(f"D-efficiency of the shipped design: {d_eff:.2f} %")
    meta = json.loads(META.read_text())
    assert d_eff == pytest.approx(meta["d_efficiency_percent"], abs=1e-3) and d_eff > 70.0
    for j, name in enumerate(APPENDIX):
        counts = [int(np.sum(coded[:, j] == c)) for c in np.unique(coded[:, j])]
        assert len(counts) == len(APPENDIX[name]) and min(counts) >= 8, (
            name,
            counts,
        )  # every level used often
    # main effects nearly orthogonal: no two linear columns correlate strongly
    corr = np.corrcoef(coded.T)
    assert np.max(np.abs(corr - np.eye(21))) < 0.5


def test_metadata_states_the_seed_and_matches_the_csv():
    meta = json.loads(META.read_text())
    assert meta["seed"] == tool.SEED and meta["candidates"] == tool.N_CANDIDATES
    assert meta["csv_sha256"] == hashlib.sha256(CSV.read_bytes()).hexdigest()
    assert meta["library"].startswith("pyDOE3 ") and meta["criterion"] == "D"
    assert {n: tuple(p["levels"]) for n, p in meta["parameters"].items()} == APPENDIX


def test_generator_is_deterministic_and_seed_dependent():
    a = tool.render(*tool.generate(seed=7, n_candidates=120))
    b = tool.render(*tool.generate(seed=7, n_candidates=120))
    c = tool.render(*tool.generate(seed=8, n_candidates=120))
    assert a == b
    assert a[0] != c[0]


def test_names_and_levels_match_the_neat_parameter_config():
    params = pytest.importorskip("thymio_adapt.adapt.neat.params")
    assert dict(params.LEVELS) == APPENDIX
    assert list(params.LEVELS) == list(APPENDIX)  # same order as the design's columns


@pytest.mark.slow
def test_regenerating_gives_the_shipped_files(capsys):
    assert tool.main(["--check", "--out", str(CSV.parent)]) == 0
    assert "D-efficiency" in capsys.readouterr().out
