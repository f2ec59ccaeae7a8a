"""
``python -m thymio_adapt.ros.lifeline MODULE`` ends a node stopped while it still starts.

It is how ``thymio-adapt swarm`` starts every node. A SIGINT that reaches a node before it handles
signals itself (sent to it directly while it imports) ends it with one line on stderr and exit
code 130, never a traceback; a node that handles SIGINT itself is not touched.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import pytest

#: a node whose import takes long: it says so, then sleeps (a stand-in for numba and rclpy)
SLOW_IMPORT = textwrap.dedent("""
    import sys, time
    print("importing", flush=True)
    time.sleep(60)
""")

#: a node that handles SIGINT itself once started, and exits 0 with its own line
OWN_HANDLER = textwrap.dedent("""
    import signal, sys, time
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    print("started", flush=True)
    while not stop:
        time.sleep(0.01)
    print("stopped by itself", file=sys.stderr)
""")


def _start(tmp_path, source: str) -> subprocess.Popen:
    (tmp_path / "node_under_test.py").write_text(source)
    env = dict(os.environ, PYTHONPATH=f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    return subprocess.Popen(
        [sys.executable, "-m", "thymio_adapt.ros.lifeline", "node_under_test"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )


@pytest.mark.moment
def test_a_node_interrupted_while_it_imports_exits_130_with_one_line(tmp_path):
    p = _start(tmp_path, SLOW_IMPORT)
    assert p.stdout.readline().strip() == "importing"  # held: it is inside its import now
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 130
    assert err.strip() == "node_under_test: interrupted before it could stop by itself"


@pytest.mark.moment
def test_a_node_that_handles_sigint_itself_ends_its_own_way(tmp_path):
    p = _start(tmp_path, OWN_HANDLER)
    assert p.stdout.readline().strip() == "started"
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 0 and err.strip() == "stopped by itself"
