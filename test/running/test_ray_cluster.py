"""
Studies on a real two-node Ray cluster on this machine, loopback only.

Studies on a real two-node Ray cluster on this machine (head and second node both on 127.0.0.1,
inside a private network namespace that has only a loopback interface): the same summary.json as
the local process pool (byte for byte but for its provenance: host, command, date), no socket
outside loopback, nothing left running or written into $HOME, and a worker node killed mid-study
costs only its unfinished runs.

One cluster session (module fixture) runs both studies, the undisturbed one first; the tests
check its report.
"""

import json
import os
import sqlite3

import pytest
from support.ray_helpers import (
    is_loopback,
    pids_mentioning,
    private_netns_problem,
    run_in_private_netns,
    study_cli,
)

from thymio_adapt.cli import main
from thymio_adapt.studies.seed000.plugin import summary_results

_problem = private_netns_problem()
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        _problem is not None, reason=f"no loopback-only network namespace: {_problem}"
    ),
]

SMALL = {"reps": 3, "evaluations": 4}  # 6 runs
KILLED = {"reps": 4, "evaluations": 12}  # 8 runs, the worker node killed while it runs one


def pool_reference(out, **size) -> bytes:
    """
    Return the study's summary.json from the process pool.

    The summary.json (but its provenance) of the study run by ``thymio-adapt run`` on the process
    pool.
    """
    assert main(study_cli(out, **size)[3:]) == 0
    return summary_results(out)


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cluster")
    # the second study's worker node is killed as soon as it is running one of the runs, with
    # every Ray worker held (SIGSTOP) while it is killed: provably mid-study (ray_netns.py)
    spec = {
        "root": str(tmp / "netns"),
        "nodes": 2,
        "drivers": [
            {"argv": study_cli(tmp / "ray", **SMALL)},
            {
                "argv": study_cli(tmp / "killed", **KILLED),
                "watch": str(tmp / "killed"),
                "kill_worker_after_rows": 0,
            },
        ],
    }
    report = run_in_private_netns(spec, tmp)
    return {
        "tmp": tmp,
        "report": report,
        "expected": {
            "ray": pool_reference(tmp / "pool_small", **SMALL),
            "killed": pool_reference(tmp / "pool_killed", **KILLED),
        },
    }


def rows(out) -> list[str]:
    with sqlite3.connect(f"file:{out / 'results.sqlite'}?mode=ro", uri=True) as db:
        return [r[0] for r in db.execute("SELECT run_id FROM runs ORDER BY run_id")]


def test_two_node_cluster_gives_the_summary_of_the_process_pool(session):
    d = session["report"]["drivers"][0]
    out = session["tmp"] / "ray"
    assert d["returncode"] == 0, d["stderr"]
    assert "6 run(s) done on 2 node(s)" in d["stderr"]  # both nodes took runs
    assert summary_results(out) == session["expected"]["ray"]
    assert len(rows(out)) == 6


def test_the_cluster_binds_loopback_only_and_leaves_nothing(session):
    report = session["report"]
    assert "error" not in report, report.get("error")
    assert report["interfaces"] == ["lo"], report["interfaces"]
    sockets = report["sockets"]
    assert len(sockets) >= 6, sockets  # GCS, raylets, object managers, workers...
    outside = {a: p for a, p in sockets.items() if not is_loopback(a)}
    assert not outside, f"bound outside loopback: {outside}"
    assert report["left"] == [] and pids_mentioning(report["cluster_root"]) == [], report.get(
        "left_what", report["left"]
    )
    assert report["home"] == [], f"written into $HOME: {report['home']}"
    assert not os.path.exists(report["cluster_root"])  # its session files are gone


@pytest.mark.moment
def test_killing_the_worker_node_mid_study_loses_nothing(session):
    d = session["report"]["drivers"][1]
    out = session["tmp"] / "killed"
    assert d["returncode"] == 0, d["stderr"]
    assert d["rows_at_kill"] is not None and d["rows_at_kill"] < 8, d.get("kill_error")
    assert d["runs_left_at_kill"] > 0  # killed mid-study: all workers held, runs left to do
    manifest = json.loads((out / "manifest.json").read_text())
    assert len(manifest["runs"]) == 8 and {r["status"] for r in manifest["runs"]} == {"done"}
    assert rows(out) == sorted(r["run_id"] for r in manifest["runs"])  # every run once
    assert summary_results(out) == session["expected"]["killed"]
