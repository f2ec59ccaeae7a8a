"""
Attack suite (issue 9).

Real processes over DDS (loopback only, a ROS domain per test), each attack of the issue run
against a swarm, asserting that the run finishes or fails with a named reason within a deadline,
that every accepted record is genuine, that no process is left and that memory stays bounded.
Numbers in the test names are the issue's attack numbers.
"""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from conftest import new_domain, small_config

rclpy = pytest.importorskip("rclpy")
msgs = pytest.importorskip("thymio_adapt_msgs.msg")

from support.attack_helpers import (  # noqa: E402
    Intruder,
    cli,
    control,
    forged_fitness,
    forged_genome,
    forged_memome,
    graph_pids,
    processes_with,
    rss_mb,
    start_cli,
    wait_all_dead,
)
from support.holds import (  # noqa: E402
    acted,
    held,
    run_held,
    swarm_held,
    wait_until,
    when_progress,
)

from thymio_adapt.bags.bagio import bag_provenance, read_run  # noqa: E402
from thymio_adapt.ros.launcher import DomainBusy, choose_domain, run_graph  # noqa: E402
from thymio_adapt.running.runner import run_swarm  # noqa: E402

#: every test runs a swarm of processes over DDS and attacks it
pytestmark = pytest.mark.slow


def fitness_sequence(records):
    return [
        (r.robot, r.evaluation, r.generation, int(r.step_kind), r.fitness, r.current_fitness)
        for r in records
    ]


def bag_bytes(bag: Path) -> int:
    return sum(f.stat().st_size for f in bag.glob("*") if f.is_file())


# -- 1, 2 (stop), 3, 4 (second swarm): hostile messages
# ------------------------------------------------
@pytest.mark.moment
def test_1_2_3_4_hostile_messages_and_a_second_swarm_leave_a_genuine_run(tmp_path):
    # at any machine speed: the arena is held (holds.held) from the start until the intruder
    # hears every robot, and the attack is made with the run held (holds.run_held)
    cfg = small_config(evaluations=30, evolution={"enabled": True, "lifetime": 4})
    domain = new_domain()
    intruder = Intruder(domain)
    done = {}

    captured = []  # genuine genomes, for a replay (a counter that does not advance)
    genomes = intruder.node.create_subscription(
        msgs.Genome, "/swarm/genome", captured.append, 100
    )
    from std_msgs.msg import String

    from thymio_adapt.adapt.roster import ROSTER_TOPIC, Roster
    from thymio_adapt.ros import topics as t

    rosters = []  # 1: what an outsider can learn of the run's id
    intruder.node.create_subscription(String, ROSTER_TOPIC, rosters.append, t.LATCHED_QOS)

    def genuine():  # a genome of thymio_1's own (the intruder hears its hostile ones too)
        return [m for m in captured if m.sender == "thymio_1" and m.stamp.sec > 0]

    def attack(graph):
        def worker():
            try:
                with held([graph.procs["arena"].pid]):  # no tick before the intruder hears all
                    assert intruder.wait_for_subscribers(
                        "/swarm/memome", msgs.Memome, cfg.robots + 1
                    ), "the swarm's readers did not match the intruder"
                    end = time.monotonic() + 60
                    while genomes.get_publisher_count() < cfg.robots:
                        assert time.monotonic() < end, "the intruder does not hear every robot"
                        time.sleep(0.02)
                end = time.monotonic() + 60
                while not genuine() and time.monotonic() < end:
                    intruder.executor.spin_once(timeout_sec=0.01)
                with run_held(graph) as progress:
                    done["held_at"] = progress
                    hostile_attack(graph)
            except Exception as exc:  # asserted by the test thread
                done["error"] = f"{type(exc).__name__}: {exc}"

        done["thread"] = threading.Thread(target=worker, daemon=True)
        done["thread"].start()

    def hostile_attack(graph):
        M, G, S = "/swarm/memome", "/swarm/genome", "/experiment/stop"
        Stamp = type(msgs.Memome().stamp)
        big = 105000.0
        hostile = [
            (M, forged_memome(sender="thymio_1", stamp=Stamp(sec=-5))),  # 1
            (G, forged_genome(sender="thymio_1", stamp=Stamp(sec=-5))),  # 1
            (M, forged_memome(sender="thymio_2", stamp=Stamp(sec=10**9))),  # future
            (M, forged_memome(sender="x" * 5000)),  # long sender
            (M, forged_memome(sender="thymio_1", weights=[1e6] * 1_000_000)),  # 8 MB
            (M, forged_memome(sender="thymio_1", fitness=1.9 * big)),  # 2 x max
            (G, forged_genome(sender="thymio_2", evaluation=2**32 - 1)),
            ("/thymio_0/fitness", forged_fitness("thymio_0")),  # 3: 2^32-1
            (
                "/thymio_0/fitness",
                forged_fitness("thymio_1", evaluation=1, fitness=1.0, current_fitness=1.0),
            ),
            ("/thymio_1/fitness", forged_fitness("thymio_1", evaluation=3, fitness=1.9 * big)),
            ("/thymio_2/fitness", forged_fitness("intruder", evaluation=2)),
            (S, control("stop")),  # 2
            (S, control("stop 0123456789abcdef0123456789abcdef")),
        ]
        from thymio_adapt.ros import topics as t

        for topic, msg in hostile:  # each with the QoS its subscribers accept
            qos = (
                t.FITNESS_QOS if topic.endswith("fitness") else t.LATCHED_QOS if topic == S else 10
            )
            intruder.pub(topic, type(msg), qos).publish(msg)
        # a forged loss report can only take away the run's claim to be reproducible
        from std_msgs.msg import UInt32

        lost = intruder.pub("/thymio_2/" + t.LOST_BROADCASTS, UInt32, t.LATCHED_QOS)
        lost.publish(UInt32(data=7))
        # 3: replay a genuine genome of thymio_1, unchanged (whichever copy a reader takes first,
        # the others carry a counter that does not advance)
        original = genuine()[0]
        for _ in range(3):
            intruder.pub(G, msgs.Genome, 10).publish(original)
        try:  # 4: a second swarm on this domain must be refused
            choose_domain(domain, wait=6.0)  # discovery is slow under load
            done["second"] = "accepted"
        except DomainBusy as exc:
            done["second"] = str(exc)

    try:
        code, graph = run_graph(
            cfg, tmp_path, show_progress=False, domain_id=domain, deadline=240, on_start=attack
        )
    finally:
        intruder.close()
    assert code == 0, graph.reason
    done["thread"].join(5)
    assert "error" not in done, done["error"]
    assert rosters and {Roster.from_json(m.data).run_id for m in rosters} == {""}
    # the intruder's writers were seen: the run says it is tainted, and so does its bag
    for topic in ("/swarm/memome", "/swarm/genome", "/thymio_0/fitness", "/experiment/stop"):
        assert f"/intruder writes on {topic}," in graph.tainted, graph.tainted
    assert "/intruder writes on /swarm/memome" in bag_provenance(graph.bag)["tainted"]
    assert graph.not_reproducible.endswith("taken as lost by thymio_2 (7)"), graph.not_reproducible
    assert bag_provenance(graph.bag)["not_reproducible"] == graph.not_reproducible
    assert done["held_at"] < cfg.robots * (cfg.evaluations - 1), "held too late to count"
    assert "another swarm" in done["second"]
    run = read_run(graph.bag)
    # every accepted record is genuine: the very run the in-process runner makes, nothing more
    assert fitness_sequence(run.fitness) == fitness_sequence(
        sorted(run_swarm(cfg).records, key=lambda r: (r.robot, r.evaluation))
    )
    assert all(m.sender in run.robots and m.stamp >= 0 for m in run.genomes + run.memomes)
    # the replayed genome was not recorded again: one genome per robot and evaluation
    keys = [(m.sender, m.evaluation) for m in run.genomes]
    assert len(keys) == len(set(keys)) and len(keys) >= len(run.fitness) - cfg.robots
    assert all(len(m.weights) == 16 and max(abs(w) for w in m.weights) <= 4 for m in run.memomes)
    assert bag_bytes(graph.bag) < 300_000
    sup = (graph.logs / "supervisor.log").read_text()
    import re

    for why in ("not on the roster", "is not a time of the run", "ahead of the run's clock"):
        assert why in sup, why
    assert "is not after its previous one" in sup  # the replay
    assert (
        int(re.search(r"(\d+) rejected", sup).group(1)) >= 11
    )  # every hostile broadcast and record
    arena = (graph.logs / "arena.log").read_text()
    assert "ignored a stop command without this run's id" in arena
    assert not wait_all_dead(graph_pids(graph), 5)


# -- 2: a dead HAL with a process per node; 7: a flood from t = 0
# ---------------------------------------
@pytest.mark.moment
@pytest.mark.slow
def test_2_dead_hal_with_process_per_node_ends_the_run_with_the_robot_lost(tmp_path):
    cfg = small_config(robots=2, evaluations=5, evolution={"enabled": False})
    t0 = time.monotonic()
    moment = {}

    def on_start(graph):
        hal = graph.procs["thymio_1/hal"]
        when_progress(graph, 2, lambda: hal.send_signal(signal.SIGKILL), moment)

    code, graph = run_graph(
        cfg,
        tmp_path,
        show_progress=False,
        domain_id=new_domain(),
        deadline=200,
        per_robot_process=False,
        on_start=on_start,
        supervisor_params={"stall_min": 10.0, "lost_after": 3.0},
    )
    assert code == 0, graph.reason
    acted(moment)
    assert time.monotonic() - t0 < 200
    run = read_run(graph.bag)
    assert len([r for r in run.fitness if r.robot == "thymio_0"]) == cfg.evaluations
    assert "thymio_1 lost" in (graph.logs / "supervisor.log").read_text()
    assert not wait_all_dead(graph_pids(graph), 5)


@pytest.mark.moment
@pytest.mark.slow
def test_2_7_a_junk_flood_from_the_start_neither_hangs_the_run_nor_grows_memory(tmp_path):
    cfg = small_config(robots=3, evaluations=5, evolution={"enabled": False})
    domain = new_domain()
    intruder = Intruder(domain)
    rss = []
    floods = [
        intruder.flood(
            "/swarm/memome", forged_memome(sender="thymio_1", weights=[9.0] * 16), 2500
        ),
        intruder.flood("/swarm/memome", forged_memome(sender="junk", weights=[0.0] * 3), 2500),
    ]
    t0 = time.monotonic()

    moment = {}

    def on_start(graph):
        robots = [p.pid for k, p in graph.procs.items() if "robot" in k]
        when_progress(graph, 6, lambda: rss.extend(map(rss_mb, robots)), moment)

    try:
        code, graph = run_graph(
            cfg, tmp_path, show_progress=False, domain_id=domain, deadline=240, on_start=on_start
        )
        rate = intruder.sent / (time.monotonic() - t0)
    finally:
        intruder.close()
    assert floods and code == 0, graph.reason
    acted(moment)
    assert rate > 3000, f"the flood reached only {rate:.0f} Hz"
    run = read_run(graph.bag)
    assert {r: len([x for x in run.fitness if x.robot == r]) for r in run.robots} == {
        f"thymio_{i}": cfg.evaluations for i in range(cfg.robots)
    }
    assert all(m.weights[0] != 9.0 for m in run.memomes)  # no flooded message recorded
    assert rss and max(rss) < 400, rss
    assert bag_bytes(graph.bag) < 300_000


# -- 4: orphans
# ------------------------------------------------------------------------------------------
@pytest.mark.moment
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGHUP])
def test_4_killing_or_hanging_up_the_launcher_leaves_no_process(tmp_path, sig):
    env = dict(os.environ, ROS_DOMAIN_ID=str(new_domain()))
    proc = start_cli(
        "swarm",
        "seed000_learning_sl0",
        "--robots",
        2,
        "--evaluations",
        40,
        "--out",
        tmp_path,
        "--quiet",
        env=env,
    )
    with swarm_held(tmp_path):  # the signal lands mid-run, at any speed
        children = processes_with(str(tmp_path))
        assert len(children) >= 4, children
        proc.send_signal(sig)
    try:
        proc.communicate(timeout=40)
    finally:
        left = wait_all_dead(children, 20)
        for p in left:
            os.kill(p, signal.SIGKILL)
    assert not left, f"orphans after {signal.Signals(sig).name}: {left}"
    if sig == signal.SIGHUP:  # a closed terminal: a clean stop, the bag readable
        assert proc.returncode == 128 + signal.SIGHUP
        read_run(tmp_path / "seed000_learning_sl0" / "rep00_seed0")


def run_acting_at(cfg, out, domain, progress, action, per_tick):
    """Run the graph; once ``progress`` evaluations are in, hold it and call ``action(graph)``."""
    moment: dict = {}

    def on_start(g):
        when_progress(g, progress, lambda: action(g), moment, per_tick=per_tick)

    code, graph = run_graph(
        cfg, out, show_progress=False, domain_id=domain, deadline=240, on_start=on_start
    )
    acted(moment)
    return code, graph


# -- 2: forged fitness records that pass every value check
# ---------------------------------------------------------------------------
@pytest.mark.moment
@pytest.mark.parametrize("forgery", ["ahead", "conflict"])
def test_2_a_forged_record_of_a_robot_is_refused_or_fails_the_run_by_name(tmp_path, forgery):
    import copy

    cfg = small_config(evaluations=30)
    domain = new_domain()
    intruder = Intruder(domain)
    heard = []
    from thymio_adapt.ros import topics as t

    intruder.node.create_subscription(
        msgs.FitnessRecord, "/thymio_0/fitness", heard.append, t.FITNESS_QOS
    )
    pub = intruder.pub("/thymio_0/fitness", msgs.FitnessRecord, t.FITNESS_QOS)

    def forge():
        end = time.monotonic() + 30
        while not heard and time.monotonic() < end:  # the genuine records reach the intruder
            intruder.executor.spin_once(timeout_sec=0.05)
        assert heard, "no genuine record heard"
        for _ in range(20):  # take in what is out already: the latest genuine record
            intruder.executor.spin_once(timeout_sec=0.01)
        fake = copy.deepcopy(max(heard, key=lambda m: m.evaluation))
        fake.fitness = fake.current_fitness = fake.fitness * 0.5 + 1.0  # in range, plausible
        if forgery == "ahead":  # a jump ahead: the genuine ones in between must still count
            fake.evaluation += 8
        pub.publish(fake)
        assert wait_until(lambda: pub.get_subscription_count() >= 2, 10)
        time.sleep(1.5)  # with the run held, until the supervisor has read it

    try:
        code, graph = run_acting_at(cfg, tmp_path, domain, 6, lambda g: forge(), cfg.robots * 10)
    finally:
        intruder.close()
    sup = (graph.logs / "supervisor.log").read_text()
    assert "/intruder writes on /thymio_0/fitness" in graph.tainted
    if forgery == "ahead":  # refused; the run is the control's, record for record
        assert code == 0, graph.reason
        assert "is not its next one" in sup
        assert fitness_sequence(read_run(graph.bag).fitness) == fitness_sequence(
            sorted(run_swarm(cfg).records, key=lambda r: (r.robot, r.evaluation))
        )
    else:  # two different records of one evaluation: the run cannot tell which is genuine
        assert code == 3, graph.reason
        assert "a second, different record of evaluation" in graph.reason


# -- 7: swarms started at the same moment on one domain
# ---------------------------------------------------------------------------
@pytest.mark.moment
def test_7_of_three_swarms_started_at_once_on_one_domain_one_runs_and_two_are_refused(tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(new_domain()))
    args = ("seed000_learning_sl0", "--robots", 2, "--evaluations", 6, "--quiet")
    procs = [start_cli("swarm", *args, "--out", tmp_path / str(i), env=env) for i in range(3)]
    try:
        outcomes = [(p.wait(180), p.communicate()[1]) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
    codes = sorted(code for code, _ in outcomes)
    assert codes == [0, 2, 2], outcomes
    refused = [err for code, err in outcomes if code == 2]
    assert all("reserved by another thymio-adapt launcher" in err for err in refused), refused
    assert not wait_all_dead(processes_with(str(tmp_path)), 10)


@pytest.mark.moment
@pytest.mark.parametrize("writes", [False, True], ids=["silent", "writing"])
def test_7_a_node_squatting_the_arenas_name_ends_the_run_only_if_it_writes(tmp_path, writes):
    cfg = small_config(evaluations=20)
    domain = new_domain()
    squatters = []

    def squat(graph):
        log = graph.logs / "supervisor.log"
        squatter = Intruder(domain, name="arena")
        squatters.append(squatter)
        if writes:
            squatter.pub("/arena/tick", msgs.ArenaTick, 10)
        seen = "under the name of /arena" if writes else "a second node named /arena joined"
        assert wait_until(lambda: log.is_file() and seen in log.read_text(), 30), seen

    try:
        code, graph = run_acting_at(cfg, tmp_path, domain, 3, squat, per_tick=6)
    finally:
        for squatter in squatters:
            squatter.close()
    if writes:  # a second writer under the arena's name: its ticks would mix with the arena's
        assert code == 3 and "another graph shares this ROS domain" in graph.reason
        assert "second node named /arena writes on /arena/tick" in graph.tainted
    else:  # reported, and the run is the control's, record for record
        assert code == 0, graph.reason
        assert graph.tainted == ""
        assert fitness_sequence(read_run(graph.bag).fitness) == fitness_sequence(
            sorted(run_swarm(cfg).records, key=lambda r: (r.robot, r.evaluation))
        )


# -- 5: real motors stop on the robot's own timer
# --------------------------------------------------------
@pytest.mark.moment
def test_5_the_robot_zeroes_its_motors_when_the_hal_is_killed(tmp_path):
    from thymio_adapt.hardware.fake_thymio import FakeThymio
    from thymio_adapt.ros import topics

    domain = new_domain()
    with FakeThymio() as fake:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1")
        log = open(tmp_path / "hal.log", "w")
        hal = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "thymio_adapt.ros.hal_node",
                "--ros-args",
                "-r",
                "__ns:=/t5",
                "-p",
                "backend:=thymio",
                "-p",
                "link:=thymiodirect-tcp",
                "-p",
                f"port:={fake.port}",
                "-p",
                "connect_timeout:=5.0",
            ],
            env=env,
            stdout=log,
            stderr=log,
            start_new_session=True,
        )
        node = Intruder(domain, "controller")
        pub = node.pub("/t5/" + topics.WHEEL_TARGETS, msgs.WheelTargets, topics.CONTROL_QOS)
        try:
            end = time.monotonic() + 30
            while time.monotonic() < end and fake.motor_targets != (300, 242):
                pub.publish(msgs.WheelTargets(left=300.0, right=242.0))
                time.sleep(0.05)
            assert fake.motor_targets == (300, 242), (tmp_path / "hal.log").read_text()[-2000:]
            assert fake.program_running  # the watchdog runs on the robot
            for _ in range(10):
                pub.publish(msgs.WheelTargets(left=300.0, right=242.0))
                time.sleep(0.05)
            hal.send_signal(signal.SIGKILL)
            t_kill = time.monotonic()
            assert fake.wait_for(lambda f: f.motor_targets == (0, 0), timeout=3.0)
            stopped_after = time.monotonic() - t_kill
        finally:
            node.close()
            if hal.poll() is None:
                hal.kill()
            hal.wait(5)
            log.close()
    assert (
        stopped_after <= 0.6
    ), f"motors at zero only {stopped_after:.2f} s after SIGKILL of the HAL"


# -- 6: killed supervisor, full disk
# -------------------------------------------------------------------
@pytest.mark.moment
def test_6_a_killed_supervisor_loses_at_most_seconds_and_the_bag_is_recovered(tmp_path):
    cfg = small_config(evaluations=20, evolution={"enabled": False})
    moment = {}

    def on_start(graph):
        def kill():  # the run held: its evaluations so far counted, its broadcasts all sent
            time.sleep(1.5)  # more than one flush period of the supervisor (1 s)
            graph.procs["supervisor"].send_signal(signal.SIGKILL)

        when_progress(graph, 9, kill, moment)

    code, graph = run_graph(
        cfg, tmp_path, show_progress=False, domain_id=new_domain(), deadline=200, on_start=on_start
    )
    assert code == 3 and "supervisor exited" in graph.reason, graph.reason
    progress = acted(moment)
    assert not (graph.bag / "metadata.yaml").exists()
    run = read_run(graph.bag)
    assert run.recovered and "recovered" in run.recovered
    # every evaluation it reported is in the bag (flushed before its PROGRESS line)
    assert len(run.fitness) >= progress
    res = cli("analyze", graph.bag, "--out", tmp_path / "analysis")
    assert res.returncode == 0, res.stderr
    assert "recovered" in res.stderr and "Traceback" not in res.stderr
    assert not wait_all_dead(graph_pids(graph), 5)


@pytest.mark.moment
def test_6_a_full_disk_stops_the_run_with_a_clear_message_and_the_bag_stays_readable(tmp_path):
    cfg = small_config(evaluations=30, evolution={"enabled": False})

    moment = {}

    def on_start(graph):
        def limit():
            size = sum(f.stat().st_size for f in graph.bag.glob("*.mcap"))
            resource.prlimit(
                graph.procs["supervisor"].pid, resource.RLIMIT_FSIZE, (size + 6000, size + 6000)
            )

        when_progress(graph, 3, limit, moment)

    code, graph = run_graph(
        cfg, tmp_path, show_progress=False, domain_id=new_domain(), deadline=200, on_start=on_start
    )
    assert code == 3 and "cannot write the bag" in graph.reason, graph.reason
    acted(moment)
    run = read_run(graph.bag)
    assert 3 <= len(run.fitness) < cfg.robots * cfg.evaluations
    for r in run.robots:
        evals = sorted(x.evaluation for x in run.fitness if x.robot == r)
        assert evals == list(range(len(evals)))
    assert not wait_all_dead(graph_pids(graph), 5)


# -- 8: bad files and arguments; a mid-run arena death; a second Ctrl-C
# ------------------------------------
BAD_FILES = {
    "alias_bomb.yaml": (
        "a: &a [x,x,x,x,x,x,x,x,x]\nb: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]\n"
        "c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]\nd: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]\n"
        "e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]\nf: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]\n"
        "g: &g [*f,*f,*f,*f,*f,*f,*f,*f,*f]\nh: &h [*g,*g,*g,*g,*g,*g,*g,*g,*g]\n"
        "i: &i [*h,*h,*h,*h,*h,*h,*h,*h,*h]\nj: &j [*i,*i,*i,*i,*i,*i,*i,*i,*i]\n"
        "k: &k [*j,*j,*j,*j,*j,*j,*j,*j,*j]\nl: &l [*k,*k,*k,*k,*k,*k,*k,*k,*k]\n"
        "social: {rate: *l}\n"
    ).encode(),
    "latin1.yaml": b"name: caf\xe9\n",
    "deep.yaml": ("robots: " + "[" * 5000 + "]" * 5000 + "\n").encode(),
    "duplicate.yaml": b"robots: 3\nrobots: 4\n",
}


@pytest.mark.parametrize(
    "args",
    [
        ["config", "{alias_bomb.yaml}"],
        ["config", "{latin1.yaml}"],
        ["config", "{deep.yaml}"],
        ["config", "{duplicate.yaml}"],
        ["config", "/dev/zero"],
        ["config", "--set", "robots=true"],
        ["config", "--set", "timing.control_period=1e-300"],
        ["run", "--jobs", "0"],
        ["run", "--jobs", "-1"],
        ["swarm", "seed000_learning_sl0", "--out", "{file}"],
        ["swarm", "seed000_learning_sl0", "--out", "/proc/x"],
        ["analyze", "{missing}"],
        ["analyze", "{file}"],
        ["swarm", "seed000_learning_sl0", "--deadline", "-1"],
    ],
    ids=lambda a: "-".join(a)[:40],
)
def test_8_bad_files_and_arguments_give_a_short_message(tmp_path, args):
    for name, data in BAD_FILES.items():
        (tmp_path / name).write_bytes(data)
    (tmp_path / "file").write_text("not a directory\n")
    names = {
        **{n: tmp_path / n for n in BAD_FILES},
        "file": tmp_path / "file",
        "missing": tmp_path / "nope",
    }
    args = [str(names[a[1:-1]]) if a.startswith("{") else a for a in args]
    t0 = time.monotonic()
    res = cli(*args, timeout=60)
    assert res.returncode not in (0, None), res.stdout[-500:]
    assert "Traceback" not in res.stderr
    assert len(res.stderr) < 4000
    assert time.monotonic() - t0 < 20
    lowered = res.stderr.lower()
    assert any(
        w in lowered
        for w in (
            "robots",
            "control_period",
            "jobs",
            "--out",
            "utf-8",
            "alias",
            "nested",
            "duplicate",
            "regular file",
            "no such",
            "no bags",
            "deadline",
            "number",
            "valid",
        )
    ), res.stderr


@pytest.mark.moment
def test_8_a_mid_run_arena_death_is_a_failure_with_its_reason(tmp_path):
    cfg = small_config(evaluations=12, evolution={"enabled": False})

    moment = {}

    def on_start(graph):
        arena = graph.procs["arena"]
        when_progress(graph, 3, lambda: arena.send_signal(signal.SIGKILL), moment)

    t0 = time.monotonic()
    code, graph = run_graph(
        cfg, tmp_path, show_progress=False, domain_id=new_domain(), deadline=200, on_start=on_start
    )
    assert code != 0 and time.monotonic() - t0 < 120
    acted(moment)
    assert (
        "arena" in graph.reason and "before the experiment started" not in graph.reason
    ), graph.reason
    assert "evaluations" in graph.reason
    read_run(graph.bag)
    assert not wait_all_dead(graph_pids(graph), 5)


@pytest.mark.moment
@pytest.mark.slow
def test_8_a_second_ctrl_c_is_a_faster_stop_not_a_crash(tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(new_domain()))
    proc = start_cli(
        "swarm",
        "seed000_learning_sl0",
        "--robots",
        2,
        "--evaluations",
        40,
        "--out",
        tmp_path,
        "--quiet",
        env=env,
    )
    with swarm_held(tmp_path):  # both interrupts land mid-run, at any speed
        children = processes_with(str(tmp_path))
        proc.send_signal(signal.SIGINT)
        time.sleep(0.2)  # two key presses
        proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=40)
    assert proc.returncode == 130, err[-2000:]
    assert "Traceback" not in err
    assert not wait_all_dead(children, 15)
    read_run(tmp_path / "seed000_learning_sl0" / "rep00_seed0")
