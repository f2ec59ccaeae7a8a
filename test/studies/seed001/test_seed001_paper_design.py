"""
The paper's own design of experiments for seed 001 (config/seed001/design_paper.csv).

Rows are Parameter_setting1..50 of the original's EvolutionAutomator/forage.conf (checked against
the original when its git directory is here: ``THYMIO_ADAPT_SEED001_ORIGINAL`` or the project's
mirror), the provenance json matches the csv, the design has the paper's balance, every value is
accepted by the NEAT config, and the seed-001 studies and the bench use it.
"""

from __future__ import annotations

import csv
import hashlib
import importlib.util
import io
import json
import os
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[3]
CSV = ROOT / "config" / "seed001" / "design_paper.csv"
META = ROOT / "config" / "seed001" / "design_paper.json"
PYDOE3 = ROOT / "config" / "seed001" / "design_pydoe3.csv"
STUDIES = ROOT / "config" / "studies"
ORIGINAL = Path(
    os.environ.get(
        "THYMIO_ADAPT_SEED001_ORIGINAL", "/work/.mirror/ci-group+ECAL_SocialLearning/repo"
    )
)

# forage.conf's code names -> the design's columns, transcribed here independently of the tool
CODE_NAMES = {
    "pXover": "p_xover",
    "pMutation": "p_mutation",
    "pWeightReplaced": "p_weight_replaced",
    "maxPerturb": "max_perturb",
    "pAddLink": "p_add_link",
    "pAddNode": "p_add_node",
    "specieCount": "species_count",
    "maxSpecieAge": "max_species_age",
    "excessCoeff": "excess_coeff",
    "disjointCoeff": "disjoint_coeff",
    "weightCoeff": "weight_coeff",
    "threshold": "threshold",
    "thresholdChange": "threshold_change",
    "specieAgeThreshold": "species_age_threshold",
    "specieYouthThreshold": "species_youth_threshold",
    "agePenalty": "age_penalty",
    "youthBoost": "youth_boost",
    "size": "population_size",
    "survialThreshold": "survival_threshold",
    "copyBest": "copy_best",
    "keepBestEver": "keep_best_ever",
}
BOOLEANS = ("copy_best", "keep_best_ever")


def _tool():
    spec = importlib.util.spec_from_file_location(
        "make_seed001_paper_design", ROOT / "tools" / "make_seed001_paper_design.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


tool = _tool()


def _rows() -> tuple[list[str], list[dict]]:
    with CSV.open() as f:
        reader = csv.DictReader(f)
        return reader.fieldnames, list(reader)


def _value(text: str):
    return yaml.safe_load(text)


def _numbers(rows) -> np.ndarray:
    names = list(CODE_NAMES.values())
    return np.array([[float(_value(r[n])) for n in names] for r in rows])


def _original_conf() -> bytes:
    """forage.conf at the commit the json names, from the original's git directory (or skip)."""
    meta = json.loads(META.read_text())
    if not ORIGINAL.exists():
        pytest.skip(f"no copy of {meta['source']['repository']} at {ORIGINAL} "
                    "(set THYMIO_ADAPT_SEED001_ORIGINAL to its git directory)")
    if ORIGINAL.is_file():
        return ORIGINAL.read_bytes()
    res = subprocess.run(
        ["git", "-C", str(ORIGINAL), "show",
         f"{meta['source']['commit']}:{meta['source']['path']}"],
        capture_output=True,
    )
    if res.returncode != 0:
        pytest.skip(f"{ORIGINAL} has no {meta['source']['path']} at {meta['source']['commit']}")
    return res.stdout


def _synthetic_conf(rows, change=None) -> str:
    """Write a forage.conf-like text with ``rows`` (Main.java's block syntax), shuffled keys."""
    rng = np.random.default_rng(5)
    inv = {v: k for k, v in CODE_NAMES.items()}
    out = ["%runs:1", "", "--environment classname=X, steps=1000", "",
           "#Parameter_setting_base{", "\t--population size=50, specieAgeThreshold=80", "}", ""]
    for r in rows:
        kv = {inv[c]: r[c] for c in CODE_NAMES.values()}
        kv = {k: ("1" if v == "true" else "0") if v in ("true", "false") else v
              for k, v in kv.items()}
        if change and change[0] == int(r["config_id"]):
            kv[change[1]] = change[2]
        items = [f"{k}={v}" for k, v in kv.items()]
        items = [items[i] for i in rng.permutation(len(items))]
        fixed = ("classname=evolutionaryrobotics.populations.NEATNPopulation, generations=200, "
                 "samples=1, numberPopulations=1, socialLearning=0, ")
        out += [f"#Parameter_setting{r['config_id']}{{ ",
                "\t--population " + fixed + ", ".join(items), "}", ""]
    return "\n".join(out)


# ------------------------------------------------------------------ against the original


def test_every_row_is_the_originals_setting_n():
    conf = _original_conf()
    meta = json.loads(META.read_text())
    assert hashlib.sha256(conf).hexdigest() == meta["source"]["sha256"]
    lines = conf.decode().split("\n")
    _, rows = _rows()
    for r in rows:
        n = int(r["config_id"])
        info = meta["configurations"][str(n)]
        assert info["setting"] == f"Parameter_setting{n}"
        # the json's line: the --population line right after the block's header
        assert lines[info["line"] - 2].strip() == f"#Parameter_setting{n}{{"
        line = lines[info["line"] - 1]
        assert hashlib.sha256(line.encode()).hexdigest() == info["line_sha256"]
        items = [i for i in line.strip()[len("--population"):].split(",") if i.strip()]
        kv = {k.strip(): v.strip() for k, v in (i.split("=", 1) for i in items)}
        for code, col in CODE_NAMES.items():
            want = (kv[code] == "1") if col in BOOLEANS else float(kv[code])
            assert _value(r[col]) == want, (n, code, kv[code], r[col])
        assert kv["generations"] == "200" and kv["socialLearning"] == "0"


def test_regenerating_from_the_original_gives_the_shipped_files():
    conf = _original_conf()
    csv_text, json_text = tool.render(conf, json.loads(META.read_text())["source"]["commit"])
    assert csv_text == CSV.read_text()
    assert json_text == META.read_text()


# ------------------------------------------------------------------ without the original


def test_provenance_json_matches_the_csv():
    meta = json.loads(META.read_text())
    assert meta["csv_sha256"] == hashlib.sha256(CSV.read_bytes()).hexdigest()
    assert meta["source"]["repository"] == "ci-group/ECAL_SocialLearning"
    assert meta["source"]["path"] == "EvolutionAutomator/forage.conf"
    assert re.fullmatch(r"[0-9a-f]{40}", meta["source"]["commit"])
    assert re.fullmatch(r"[0-9a-f]{64}", meta["source"]["sha256"])
    assert sorted(map(int, meta["configurations"])) == list(range(1, 51))
    lines = [c["line"] for _, c in sorted(meta["configurations"].items(), key=lambda x: int(x[0]))]
    assert np.all(np.diff(lines) > 0)  # settings 1..50 in the file's order
    _, rows = _rows()
    for col in CODE_NAMES.values():
        counts = {}
        for r in rows:
            counts[r[col]] = counts.get(r[col], 0) + 1
        assert meta["level_counts"][col] == counts, col
    corr = np.corrcoef(_numbers(rows).T)
    assert meta["max_abs_correlation"] == pytest.approx(
        np.max(np.abs(corr - np.eye(len(CODE_NAMES)))), abs=1e-4
    )
    assert meta["same_in_every_setting"]["generations"] == "200"


def test_columns_are_those_of_the_pydoe3_design_and_the_neat_config():
    fields, rows = _rows()
    with PYDOE3.open() as f:
        assert fields == next(csv.reader(f))
    assert fields == ["config_id", *CODE_NAMES.values()]
    params = pytest.importorskip("thymio_adapt.adapt.neat.params")
    assert list(params.LEVELS) == fields[1:]
    assert [int(r["config_id"]) for r in rows] == list(range(1, 51))
    assert len({tuple(r[c] for c in fields[1:]) for r in rows}) == 50


def test_the_papers_balance():
    """Every middle level 4 times, extremes 23 times, sizes 23 × 20 / 4 × 60 / 23 × 100."""
    _, rows = _rows()
    x = _numbers(rows)
    names = list(CODE_NAMES.values())
    for j, col in enumerate(names):
        levels, counts = np.unique(x[:, j], return_counts=True)
        if col in BOOLEANS:
            assert list(counts) == [25, 25], col
        else:
            assert len(levels) == 3 and list(counts) == [23, 4, 23], (col, levels, counts)
            assert levels[1] == pytest.approx((levels[0] + levels[2]) / 2)  # equidistant
    sizes = dict(zip(*np.unique(x[:, names.index("population_size")], return_counts=True)))
    assert sizes == {20: 23, 60: 4, 100: 23}
    corr = np.corrcoef(x.T)
    assert np.max(np.abs(corr - np.eye(len(names)))) <= 0.05


def test_every_value_is_accepted_by_the_neat_config():
    params = pytest.importorskip("thymio_adapt.adapt.neat.params")
    _, rows = _rows()
    rejected = []
    for r in rows:
        values = {k: _value(v) for k, v in r.items() if k != "config_id"}
        try:
            params.NeatLearnerConfig(**values)
        except Exception as exc:  # pydantic's ValidationError names the field and value
            rejected.append((r["config_id"], str(exc).splitlines()[1:3]))
    assert not rejected, rejected


def test_the_tool_reads_what_a_forage_conf_says(tmp_path):
    """Round trip through Main.java's block syntax; one changed value changes one cell."""
    fields, rows = _rows()
    text = _synthetic_conf(rows)
    csv_text, json_text = tool.render(text.encode(), None)
    assert csv_text == CSV.read_text()
    meta = json.loads(json_text)
    assert meta["population_size_counts"] == {"20": 23, "60": 4, "100": 23}
    changed, _ = tool.render(_synthetic_conf(rows, (7, "maxSpecieAge", "30")).encode(), None)
    got = list(csv.DictReader(io.StringIO(changed)))
    diff = [(r["config_id"], c) for r, s in zip(got, rows) for c in fields if r[c] != s[c]]
    assert rows[6]["max_species_age"] != "30" and diff == [("7", "max_species_age")]
    with pytest.raises(ValueError, match="appears twice"):
        tool.render(_synthetic_conf(rows, (3, "size", "20, size=20")).encode(), None)
    with pytest.raises(ValueError, match="Parameter_setting1..50"):
        tool.render(_synthetic_conf(rows[:49]).encode(), None)
    conf = tmp_path / "forage.conf"
    conf.write_text(text)
    out = tmp_path / "out"
    assert tool.main(["--original", str(conf), "--out", str(out)]) == 0
    assert (out / "design_paper.csv").read_text() == CSV.read_text()
    assert tool.main(["--original", str(conf), "--out", str(out), "--check"]) == 0
    (out / "design_paper.csv").write_text(CSV.read_text().replace("\n1,", "\n1,9", 1))
    assert tool.main(["--original", str(conf), "--out", str(out), "--check"]) == 1


# ------------------------------------------------------------------ who uses it


def test_the_seed001_studies_run_the_papers_design():
    for name in ("seed001_baseline", "seed001_robot_to_robot", "seed001_quick"):
        data = yaml.safe_load((STUDIES / f"{name}.yaml").read_text())
        assert (STUDIES / data["design"]).resolve() == CSV.resolve(), name
    pydoe3 = yaml.safe_load((STUDIES / "seed001_baseline_pydoe3.yaml").read_text())
    assert (STUDIES / pydoe3["design"]).resolve() == PYDOE3.resolve()
    quick = yaml.safe_load((STUDIES / "seed001_quick.yaml").read_text())
    _, rows = _rows()
    size = {int(r["config_id"]): int(r["population_size"]) for r in rows}
    assert {size[c] for c in quick["configurations"]} == {20, 60, 100}


def test_the_bench_takes_one_paper_configuration_per_population_size():
    from thymio_adapt.studies.seed001 import bench

    _, rows = _rows()
    size = {int(r["config_id"]): int(r["population_size"]) for r in rows}
    assert sorted(bench.SIZE_EXAMPLES) == [20, 60, 100]
    assert all(size[cid] == s for s, cid in bench.SIZE_EXAMPLES.items())
    assert bench._size_mix() == {20: 23, 60: 4, 100: 23}
    assert bench._size_mix("seed001_baseline_pydoe3") == {
        s: sum(1 for r in csv.DictReader(PYDOE3.open()) if int(r["population_size"]) == s)
        for s in (20, 60, 100)
    }
