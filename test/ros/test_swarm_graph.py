"""
End-to-end tests of the ROS 2 graph: separate processes talking over DDS (loopback only).

Each test runs the real arena, robot and supervisor processes in a ROS domain of its own.
"""

import math
import multiprocessing as mp
import os
import re
import signal
import subprocess
import sys
import threading
import time

import pytest
from conftest import OutsideNode, new_domain, small_config
from support.holds import acted, run_held, swarm_held, when_progress

rclpy = pytest.importorskip("rclpy")
msgs = pytest.importorskip("thymio_adapt_msgs.msg")


from thymio_adapt.analysis import analyze  # noqa: E402
from thymio_adapt.bags.bagio import bag_provenance, read_run  # noqa: E402
from thymio_adapt.ros.launcher import run_graph  # noqa: E402
from thymio_adapt.running.runner import run_swarm  # noqa: E402

#: every test runs a swarm of processes over DDS
pytestmark = pytest.mark.slow


def fitness_sequence(records):
    return [
        (r.robot, r.evaluation, r.generation, int(r.step_kind), r.fitness, r.current_fitness)
        for r in records
    ]


class Listener(OutsideNode):
    """A plain rclpy node of an outside tool, in its own context, spun in a thread."""

    def __init__(self, domain: int, subscriptions, qos=None):
        self.received = []
        self._wanted = (subscriptions, qos)
        super().__init__(domain, "outside_tool")

    def setup(self, node):
        subscriptions, qos = self._wanted
        self.subs = [
            node.create_subscription(msg_type, topic, self.received.append, qos or 100)
            for msg_type, topic in subscriptions
        ]


def test_graph_records_every_evaluation_reaches_outside_tools_and_matches_the_runner(tmp_path):
    # long enough for the outside tool's DDS discovery (a few seconds) to happen during the run
    cfg = small_config(evaluations=30, evolution={"enabled": True, "lifetime": 10})
    domain = new_domain()
    # like a tool that may join late: TRANSIENT_LOCAL gets the records published before it matched
    from rclpy.qos import DurabilityPolicy, QoSProfile

    qos = QoSProfile(depth=1000, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    listener = Listener(
        domain, [(msgs.FitnessRecord, f"/thymio_{i}/fitness") for i in range(cfg.robots)], qos
    )
    matched = []
    try:
        code, graph = run_graph(
            cfg,
            tmp_path / "a",
            show_progress=False,
            domain_id=domain,
            timeout=180,
            on_start=lambda g: matched.append(listener.wait_matched()),
        )
    finally:
        listener.close()
    assert matched == [True]
    assert code == 0
    assert graph.tainted == ""  # an outside reader writes nothing: the run stays clean
    assert "tainted" not in bag_provenance(graph.bag)
    run = read_run(graph.bag)
    by_robot = {r: sorted(x.evaluation for x in run.fitness if x.robot == r) for r in run.robots}
    assert by_robot == {f"thymio_{i}": list(range(cfg.evaluations)) for i in range(cfg.robots)}
    assert {x.generation for x in run.fitness} == {0, 1, 2}  # lifetime 10 of 30 evaluations
    assert len(run.genomes) == cfg.robots * cfg.evaluations
    assert run.config == cfg
    heard = {(m.robot, m.evaluation) for m in listener.received}
    assert heard == {(x.robot, x.evaluation) for x in run.fitness}
    # the same engine and world as the in-process runner: the same run, number for number
    assert fitness_sequence(run.fitness) == fitness_sequence(
        sorted(run_swarm(cfg).records, key=lambda r: (r.robot, r.evaluation))
    )
    summary = analyze([graph.bag], tmp_path / "analysis")
    assert summary["variants"]["graph_test"]["n"] == 1


def _hog(seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pass


def _runners_run(cfg):
    return fitness_sequence(sorted(run_swarm(cfg).records, key=lambda r: (r.robot, r.evaluation)))


def _assert_graph_gives(reference, cfg, out, **layout):
    """Run ``cfg`` through the graph: the runner's records, no broadcast or controller lost."""
    code, graph = run_graph(
        cfg, out, show_progress=False, domain_id=new_domain(), timeout=180, **layout
    )
    assert code == 0
    logs = "".join(p.read_text() for p in (graph.out / "logs").glob("thymio_*.log"))
    # what would change a run, named before the records are compared
    bad = [
        line
        for line in logs.splitlines()
        if any(w in line for w in ("not heard within", "controller lost", "rejected"))
    ]
    assert not bad, "\n".join(bad[:20])
    assert fitness_sequence(read_run(graph.bag).fitness) == reference, out.name
    # every layout's own nodes write only where they are entitled: the audit finds nothing
    assert graph.tainted == "" and graph.not_reproducible == "", out.name
    return graph


def test_same_seed_same_run_through_the_graph_twice_and_under_load(tmp_path):
    cfg = small_config(robots=2, evaluations=4, seed=5)
    reference = _runners_run(cfg)
    # robot processes: the shared-memory lock-step with both cores kept busy by two other
    # processes, then the lock-step over DDS; then every node in a process of its own (hal,
    # engine and social over DDS: the barrier through the social node's progress reports)
    hogs = [mp.get_context("spawn").Process(target=_hog, args=(60.0,)) for _ in range(2)]
    for h in hogs:
        h.start()
    try:
        graph = _assert_graph_gives(reference, cfg, tmp_path / "loaded", lockstep="shm")
    finally:
        for h in hogs:
            h.terminate()
            h.join()
    assert "shared-memory lock-step" in (graph.out / "logs" / "arena.log").read_text()
    graph = _assert_graph_gives(reference, cfg, tmp_path / "dds", lockstep="dds")
    assert "shared-memory lock-step" not in (graph.out / "logs" / "arena.log").read_text()
    _assert_graph_gives(
        reference, cfg, tmp_path / "per_node", lockstep="dds", per_robot_process=False
    )
    code, graph = run_graph(
        cfg.model_copy(update={"seed": 6}),
        tmp_path / "other",
        show_progress=False,
        domain_id=new_domain(),
        timeout=180,
    )
    assert code == 0
    assert fitness_sequence(read_run(graph.bag).fitness) != reference


@pytest.mark.parametrize(
    "lockstep, per_robot_process",
    [("shm", True), ("dds", True), ("dds", False)],
    ids=["robot-shm", "robot-dds", "process-per-node"],
)
def test_with_evaluations_shorter_than_a_broadcasts_way_the_barrier_keeps_the_run(
    tmp_path, lockstep, per_robot_process
):
    # 3 ticks per evaluation: a boundary every millisecond or so, far less than a broadcast's way
    # through DDS and a 10 ms poll (without the delivery barrier this run differs from the
    # runner's, in every layout)
    cfg = small_config(
        robots=3, evaluations=12, seed=5, timing={"recovery_steps": 0, "evaluation_steps": 3}
    )
    reference = _runners_run(cfg)
    assert any(kind == 2 for _, _, _, kind, _, _ in reference)  # social steps are part of it
    _assert_graph_gives(
        reference, cfg, tmp_path / "run", lockstep=lockstep, per_robot_process=per_robot_process
    )


def test_a_social_node_whose_clock_lags_takes_the_swarms_broadcasts_all_the_same(tmp_path):
    # a social node of its own process takes its clock from /clock, sent every clock_every ticks
    # and handled in turn: here it lags up to 40 ticks (2 s), twice what one short evaluation's
    # tolerance allowed (genuine broadcasts were then rejected as ahead of the clock)
    cfg = small_config(
        robots=3, evaluations=12, seed=5, timing={"recovery_steps": 0, "evaluation_steps": 3}
    )
    _assert_graph_gives(
        _runners_run(cfg),
        cfg,
        tmp_path / "run",
        lockstep="dds",
        per_robot_process=False,
        arena_params={"clock_every": 40},
    )


@pytest.mark.moment
def test_killing_one_robot_the_others_finish_and_the_bag_stays_complete(tmp_path):
    cfg = small_config(evaluations=8, evolution={"enabled": False})
    killed_at = {}

    def kill_robot_1(graph):  # with the run held: the kill lands mid-run at any speed
        procs = graph.robot_processes(1)
        when_progress(graph, 6, lambda: [p.send_signal(signal.SIGKILL) for p in procs], killed_at)

    code, graph = run_graph(
        cfg,
        tmp_path,
        show_progress=False,
        domain_id=new_domain(),
        timeout=240,
        on_start=kill_robot_1,
    )
    assert code == 0
    assert acted(killed_at) >= 6
    run = read_run(graph.bag)
    counts = {r: len([x for x in run.fitness if x.robot == r]) for r in run.robots}
    assert counts["thymio_0"] == counts["thymio_2"] == cfg.evaluations  # survivors kept adapting
    assert counts["thymio_1"] < cfg.evaluations
    for r in run.robots:
        assert sorted(x.evaluation for x in run.fitness if x.robot == r) == list(range(counts[r]))
    log = (graph.out / "logs" / "supervisor.log").read_text()
    assert "thymio_1 lost" in log
    summary = analyze([graph.bag], tmp_path / "analysis")
    assert summary["variants"]["graph_test"]["n"] == 1


HOSTILE = [
    ("memome", {"weights": [math.nan] + [0.0] * 15}),
    ("memome", {"weights": [math.inf] * 16}),
    ("memome", {"weights": [0.5] * 15}),
    ("memome", {"weights": [1e9] * 16}),
    ("memome", {"active_sensors": [True] * 8}),
    ("memome", {"fitness": math.nan}),
    ("memome", {"sender": "thymio_0"}),  # a forged sender: the receiver's own id
    ("genome", {"active_sensors": [True] * 3}),
    ("genome", {"fitness": math.inf}),
    ("genome", {"fitness": 1e15}),
    ("genome", {"sender": "thymio_0"}),
]
MARK = 3.25  # weights of hostile memomes, to recognise them if ever adopted
MARK_EVAL = 99999


def hostile_message(kind, fields):
    base = {
        "sender": "intruder",
        "generation": 0,
        "evaluation": MARK_EVAL,
        "active_sensors": [True] * 7,
        "fitness": 1e4,
    }
    if kind == "memome":
        base["weights"] = [MARK] * 16
    base.update(fields)
    return (msgs.Memome if kind == "memome" else msgs.Genome)(**base)


@pytest.mark.moment
def test_hostile_broadcasts_are_rejected_counted_and_never_adopted(tmp_path):
    # long enough for the intruder's DDS discovery (a few seconds) to happen early in the run
    cfg = small_config(
        robots=1,
        evaluations=80,
        social={"enabled": True, "threshold": 0.0, "rate": 1.0},
        evolution={"enabled": True, "lifetime": 20},
    )
    domain = new_domain()
    sent = []
    sent_at_progress = []
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("intruder", context=ctx)
    pubs = {
        "memome": node.create_publisher(msgs.Memome, "/swarm/memome", 100),
        "genome": node.create_publisher(msgs.Genome, "/swarm/genome", 100),
    }

    def attack(graph):
        def worker():
            deadline = time.monotonic() + 60
            # wait for the robot's social node (and the supervisor) to listen
            while (
                min(p.get_subscription_count() for p in pubs.values()) < 2
                and time.monotonic() < deadline
            ):
                time.sleep(0.02)
            try:  # with the run held, at least 5 evaluations before its end, at any speed
                with run_held(graph, per_tick=5) as progress:
                    for kind, fields in HOSTILE:
                        pubs[kind].publish(hostile_message(kind, fields))
                        sent.append(kind)
                    sent_at_progress.append(progress)
            except Exception as exc:  # asserted by the test thread
                sent_at_progress.append(f"{type(exc).__name__}: {exc}")

        threading.Thread(target=worker, daemon=True).start()

    try:
        code, graph = run_graph(
            cfg, tmp_path, show_progress=False, domain_id=domain, timeout=180, on_start=attack
        )
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    assert sent_at_progress and isinstance(sent_at_progress[0], int), sent_at_progress
    assert code == 0 and len(sent) == len(HOSTILE)
    assert sent_at_progress[0] < cfg.evaluations - 5, "attack came too late to be counted"
    run = read_run(graph.bag)
    last = max(run.fitness, key=lambda r: r.evaluation)
    # every hostile message counted once; the robot's own echoes are not counted
    assert last.rejected_messages == len(HOSTILE)
    own = [m for m in run.memomes if m.sender == "thymio_0" and m.evaluation != MARK_EVAL]
    assert own, "the robot broadcast its own memomes"
    for m in own:
        assert all(math.isfinite(w) and abs(w) <= 4.0 for w in m.weights)
        assert not all(w == MARK for w in m.weights)
    log = (graph.out / "logs" / "thymio_0_robot.log").read_text()
    assert "rejected memome from 'thymio_0'" in log


@pytest.mark.moment
@pytest.mark.parametrize("when", ["spawned", "robots_up"])
def test_sigint_while_the_nodes_still_start_stops_every_one_without_a_traceback(tmp_path, when):
    """
    Stopped as soon as the nodes are spawned (most still import), or once every robot is up.

    Whatever each node was doing, the launcher exits 130, every node exits by itself (in one
    line when it could not yet handle the signal) and no log holds a traceback.
    """
    env = dict(os.environ, ROS_DOMAIN_ID=str(new_domain()))
    cmd = [sys.executable, "-m", "thymio_adapt.cli", "swarm", "seed000_learning_sl0",
           "--robots", "3", "--evaluations", "40", "--out", str(tmp_path), "--quiet"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    logs = tmp_path / "logs"

    def ready() -> bool:
        if when == "spawned":
            return (logs / "thymio_2_robot.log").is_file()
        return all("engine ready" in p.read_text() for p in logs.glob("thymio_*_robot.log")) \
            and len(list(logs.glob("thymio_*_robot.log"))) == 3

    deadline = time.monotonic() + 120
    while not ready() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert proc.poll() is None, proc.communicate()[1][-2000:]
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err[-2000:]
    texts = {p.name: p.read_text() for p in logs.glob("*.log")}
    assert len(texts) >= 4 and not [n for n, t in texts.items() if "Traceback" in t], texts
    assert "Traceback" not in err
    bag = tmp_path / "seed000_learning_sl0" / "rep00_seed0"
    assert bag.exists() or "no bag: the run was stopped before it recorded anything" in err


@pytest.mark.moment
def test_sigint_to_the_launcher_leaves_an_analysable_bag(tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(new_domain()))
    cmd = [
        sys.executable,
        "-m",
        "thymio_adapt.cli",
        "swarm",
        "seed000_learning_sl0",
        "--robots",
        "3",
        "--evaluations",
        "40",
        "--out",
        str(tmp_path),
    ]
    proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    seen = 0
    buf = ""
    deadline = time.monotonic() + 120
    while seen < 7 and time.monotonic() < deadline and proc.poll() is None:
        buf += proc.stderr.read(1)
        found = re.findall(r"(\d+)/120", buf[-200:])
        if found:
            seen = int(found[-1])
    assert seen >= 7, buf[-2000:]
    with swarm_held(tmp_path):  # the interrupt lands mid-run, at any speed
        proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err[-2000:]
    bag = tmp_path / "seed000_learning_sl0" / "rep00_seed0"
    run = read_run(bag)
    assert len(run.fitness) >= seen
    for r in run.robots:
        evals = sorted(x.evaluation for x in run.fitness if x.robot == r)
        assert evals == list(range(len(evals)))
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "thymio_adapt.cli",
            "analyze",
            str(bag),
            "--out",
            str(tmp_path / "analysis"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "analysis" / "summary.json").is_file()
