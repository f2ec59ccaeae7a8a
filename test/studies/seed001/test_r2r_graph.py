"""
Seed 001 as a ROS 2 graph (``thymio-adapt swarm seed001_...``).

r2r nodes, each holding its robot's arena, exchange NEAT genomes over ``/swarm/neat_genome``;
the supervisor records the bag. Each graph runs in a ROS domain of its own (conftest), loopback
discovery only.
"""

import json
import math
import re
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import new_domain

rclpy = pytest.importorskip("rclpy")
msgs = pytest.importorskip("thymio_adapt_msgs.msg")

from thymio_adapt.adapt.neat.reproduction import copy_genome  # noqa: E402
from thymio_adapt.bags.bagio import bag_provenance  # noqa: E402
from thymio_adapt.studies.seed001.bag import read_neat_run  # noqa: E402
from thymio_adapt.cli import main  # noqa: E402
from thymio_adapt.config import config_from_dict  # noqa: E402
from thymio_adapt.ros.launcher import run_graph  # noqa: E402
from thymio_adapt.studies.seed001.graph import PLAN  # noqa: E402
from thymio_adapt.studies.seed001.node import OfferInbox, _genome_qos  # noqa: E402
from thymio_adapt.studies.seed001.runner import make_robot, run_r2r  # noqa: E402
from thymio_adapt.running.study import expand  # noqa: E402

TINY = ["evaluations=60", "task.steps=100", "learning.population_size=20"]


def _cfg(robots=2, seed=5):
    _, (cfg,) = expand("seed001_foraging", TINY + [f"robots={robots}", f"seed={seed}"])
    return cfg


def _batch(cfg, tmp_path):
    run_r2r(cfg, tmp_path / "batch_bag")
    return read_neat_run(tmp_path / "batch_bag")


def _assert_same_run(graph, batch):
    """Record by record: every fitness field (stamps included) and every exchange."""
    assert graph.robots == batch.robots
    assert graph.fitness.size == batch.fitness.size > 0
    for name in graph.fitness.dtype.names:
        assert np.array_equal(graph.fitness[name], batch.fitness[name]), name
    assert len(graph.exchanges) == len(batch.exchanges) > 0
    for a, b in zip(graph.exchanges, batch.exchanges):
        assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


@pytest.mark.slow
@pytest.mark.parametrize("robots", [2, 4])
def test_swarm_cli_gives_the_batch_runners_run(tmp_path, capsys, robots):
    out = tmp_path / "swarm"
    code = main(["swarm", "seed001_foraging", "--robots", str(robots), "--evaluations", "60",
                 "--seed", "5", "--set", "task.steps=100", "--set", "learning.population_size=20",
                 "--out", str(out), "--quiet", "--domain-id", str(new_domain())])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "tainted" not in err                                 # only the run's nodes wrote
    (bag,) = [p.parent for p in out.glob("*/rep00_seed5/metadata.yaml")]
    data = read_neat_run(bag)
    assert data.meta["source"] == "ros_graph" and data.meta["generations"] == 3
    assert "[SeedGenome]" in data.meta["neat_ini"]
    cfg = config_from_dict(data.config)
    assert cfg.robots == robots and cfg.seed == 5
    _assert_same_run(data, _batch(cfg, tmp_path))
    assert (out / "summary.json").is_file()                  # the launcher analysed the bag
    capsys.readouterr()
    assert main(["analyze", str(bag.parent), "--out", str(tmp_path / "again")]) == 0
    assert "SR" in capsys.readouterr().out


def _hostile(sender: str, generation: int, genome: dict):
    m = msgs.NeatGenome(sender=sender, receiver="", generation=generation, fitness=5.0,
                        replaced_fitness=math.nan, genome_key=int(genome["key"]))
    m.node_keys = [n["key"] for n in genome["nodes"]]
    m.node_bias = [float(n["bias"]) for n in genome["nodes"]]
    m.node_response = [float(n["response"]) for n in genome["nodes"]]
    m.node_activation = [n["activation"] for n in genome["nodes"]]
    m.node_aggregation = [n["aggregation"] for n in genome["nodes"]]
    m.conn_in = [c["in"] for c in genome["connections"]]
    m.conn_out = [c["out"] for c in genome["connections"]]
    m.conn_innovation = [c["innovation"] for c in genome["connections"]]
    m.conn_weight = [float(c["weight"]) for c in genome["connections"]]
    m.conn_enabled = [bool(c["enabled"]) for c in genome["connections"]]
    return m


def _genome(weight=0.5, out=0):
    node = {"bias": 0.0, "response": 1.0, "activation": "sigmoid", "aggregation": "sum"}
    return {"key": 999, "nodes": [dict(node, key=0), dict(node, key=1)],
            "connections": [{"in": -1, "out": out, "innovation": 1, "weight": weight,
                             "enabled": True}]}


class Attacker:
    """An outside node publishing forged offers (reliable, transient-local: late joiners too)."""

    def __init__(self, domain: int):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("attacker", context=self.context)
        self.pub = self.node.create_publisher(msgs.NeatGenome, "/swarm/neat_genome", _genome_qos())

    def attack(self) -> None:
        """Publish the forgeries: kept by the writer, every reader gets them when it matches."""
        for m in (_hostile("epuck_1", 0, _genome(out=77)),            # dangling connection
                  _hostile("epuck_1", 0, _genome(weight=math.nan)),   # NaN weight
                  _hostile("epuck_0", 10**6, _genome())):             # robot 0's own id
            self.pub.publish(m)

    def matched(self, readers: int, timeout=30.0) -> bool:
        """Wait until ``readers`` subscriptions are matched."""
        end = time.monotonic() + timeout
        while self.pub.get_subscription_count() < readers and time.monotonic() < end:
            time.sleep(0.02)
        return self.pub.get_subscription_count() >= readers

    def close(self):
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def _rejects(log: Path) -> dict:
    """Return the reject counts the node printed as it exited (after the last message it took)."""
    found = re.findall(r"rejected (\d+) (\{.*\})", log.read_text())
    assert found, log.read_text()[-2000:]
    return eval(found[-1][1], {})  # noqa: S307 (our own log line: a dict of str -> int)


@pytest.mark.slow
@pytest.mark.moment
def test_hostile_genomes_are_rejected_counted_and_the_run_is_unchanged(tmp_path):
    cfg = _cfg()
    domain = new_domain()
    attacker = Attacker(domain)
    matched = []
    try:
        # published before the graph exists: each robot's reader gets them as a late joiner
        # (transient local) when it matches the attacker, during discovery; a sample sent to a
        # reader that has not matched the writer yet comes with the writer's next heartbeat (3 s
        # in Fast DDS), and the run starts 4 s after all robots are up
        attacker.attack()
        code, graph = run_graph(cfg, tmp_path / "g", show_progress=False, domain_id=domain,
                                timeout=50, check_domain=False, plan=PLAN,
                                supervisor_params={"start_delay": 4.0},
                                on_start=lambda g: matched.append(attacker.matched(3)))
    finally:
        attacker.close()
    assert code == 0, graph.reason
    assert matched == [True]                                # 2 robots and the supervisor
    assert graph.tainted.startswith("/attacker writes on /swarm/neat_genome"), graph.tainted
    assert "/attacker writes" in bag_provenance(graph.bag)["tainted"]
    r0 = _rejects(graph.logs / "epuck_0_r2r.log")
    r1 = _rejects(graph.logs / "epuck_1_r2r.log")
    assert r0 == {"dangling": 1, "non_finite": 1, "bad_generation": 1}  # refused by its head
    assert r1 == {"own_message": 2, "bad_generation": 1}    # the first two claim to be robot 1
    data = read_neat_run(graph.bag)
    _assert_same_run(data, _batch(cfg, tmp_path))           # nothing forged was adopted
    for e in data.exchanges:
        assert e["genome"]["key"] != 999 and e["reason"] == ""


def test_offer_inbox_screens_offers():
    """The node's screening without ROS: echo, forgery, bad generation, first valid offer kept."""
    cfg = _cfg()
    robot = make_robot(cfg, 0)
    inbox = OfferInbox(robot, ["epuck_0", "epuck_1"], 3)
    own = _genome()
    inbox.sent(0, own, 1.0)
    assert inbox.offer("epuck_0", 0, own, 1.0) == "echo"
    assert inbox.offer("epuck_0", 0, own, 2.0) == "own_message"
    assert inbox.offer("epuck_9", 0, own, 1.0) == "unknown_sender"
    assert inbox.offer("epuck_1", 3, own, 1.0) == "bad_generation"
    assert inbox.offer("epuck_1", 0, _genome(out=5), 1.0) == "dangling"
    assert inbox.offer("epuck_1", 0, own, 4.0) == "accepted"
    assert inbox.offer("epuck_1", 0, _genome(weight=0.1), 9.0) == "duplicate"
    assert robot.rejected_total == 4 and robot.rejected["own_message"] == 1
    assert inbox.take("epuck_1", 1) is None
    assert inbox.take("epuck_1", 0) == (own, 4.0) and inbox.take("epuck_1", 0) is None


def test_offer_inbox_refuses_what_no_genuine_offer_can_be():
    """
    Refuse what no genuine offer can be, each by its reason; at the bounds an offer passes.

    Fitness beyond what an evaluation can score, more genes than g reproductions can make,
    hidden ids outside the registry's range.
    """
    import random

    from thymio_adapt.adapt.neat.serialize import genome_to_dict

    cfg = _cfg()
    robot = make_robot(cfg, 0)
    inbox = OfferInbox(robot, ["epuck_0", "epuck_1"], 10, fitness_bound=1000.0)
    gc = robot.learner.neat_config.genome_config
    base = robot.learner.population()[0][1]
    assert inbox.offer("epuck_1", 0, genome_to_dict(base), 1e299) == "out_of_range"
    assert inbox.offer("epuck_1", 0, genome_to_dict(base), -1.0) == "out_of_range"
    assert inbox.offer("epuck_1", 0, genome_to_dict(base), math.nan) == "out_of_range"
    split = copy_genome(base)
    random.seed(1)
    split.mutate_add_node(gc)  # one node and one link more than a first genome
    assert inbox.offer("epuck_1", 0, genome_to_dict(split), 1000.0) == "too_large"
    assert inbox.offer("epuck_1", 1, genome_to_dict(split), 1000.0) == "accepted"
    low = genome_to_dict(split)
    hidden = next(n for n in low["nodes"] if n["key"] >= 2)
    old, hidden["key"] = hidden["key"], 5
    for c in low["connections"]:
        c["in"] = 5 if c["in"] == old else c["in"]
        c["out"] = 5 if c["out"] == old else c["out"]
    assert inbox.offer("epuck_1", 2, low, 1.0) == "bad_node"
    assert robot.rejected["out_of_range"] == 3 and robot.rejected["too_large"] == 1


def test_the_head_screen_skips_or_refuses_before_reading_and_caps_a_flood():
    """Outcomes, old generations and kept offers skipped; strangers refused; a flood capped."""
    cfg = _cfg()
    robot = make_robot(cfg, 0)
    inbox = OfferInbox(robot, ["epuck_0", "epuck_1"], 3)
    assert inbox.screen("epuck_1", "epuck_0", 0) == "outcome"
    assert inbox.screen("epuck_9", "", 0) == "unknown_sender"
    assert inbox.screen("epuck_1", "", 3) == "bad_generation"
    assert inbox.screen("epuck_1", "", 0) is None and inbox.screen("epuck_0", "", 0) is None
    assert robot.rejected_total == 2  # skipping costs the records nothing
    for k in range(OfferInbox.flood_after):  # forged offers that fail validation, one sender
        assert inbox.screen("epuck_1", "", 1) is None
        assert inbox.offer("epuck_1", 1, _genome(out=5), 1.0) == "dangling"
    assert inbox.screen("epuck_1", "", 1) == "flood"  # the rest unread
    assert inbox.screen("epuck_1", "", 2) is None  # another generation has its own budget
    assert inbox.offer("epuck_1", 0, _genome(), 4.0) == "accepted"
    assert inbox.screen("epuck_1", "", 0) == "duplicate"  # the first valid one is kept
    assert robot.rejected["flood"] == 1
    assert inbox.take("epuck_1", 2) is None and inbox.take("epuck_1", 0) == (_genome(), 4.0)


@pytest.mark.parametrize("sender", ["epuck_0", "e", "epuck_10x", "ü" * 32])
@pytest.mark.parametrize("receiver", ["", "epuck_1", "abc"])
def test_peek_offer_reads_the_head_of_every_genuine_message(sender, receiver):
    """Every alignment of the two names; truncations and junk give None, never an error."""
    import random

    from rclpy.serialization import serialize_message

    from thymio_adapt.studies.seed001.node import peek_offer

    msg = msgs.NeatGenome(sender=sender, receiver=receiver, generation=4_000_000_007 % 2**32)
    raw = serialize_message(msg)
    assert peek_offer(raw) == (sender, receiver, msg.generation)
    head = (sender, receiver, msg.generation)
    cut = [peek_offer(raw[:n]) for n in range(len(raw))]  # a cut head is no head
    short = 16 + len(sender.encode()) + 1 + 4 + len(receiver.encode()) + 1 + 4
    assert all(h is None for h in cut[:short]) and all(h in (None, head) for h in cut)
    rng = random.Random(len(sender) * 7 + len(receiver))
    for _ in range(200):
        junk = bytearray(raw)
        junk[rng.randrange(len(junk))] = rng.randrange(256)
        head = peek_offer(bytes(junk))
        assert head is None or isinstance(head[2], int)
    assert peek_offer(serialize_message(msgs.NeatGenome(sender="x" * 65))) is None


def test_a_bad_robot_index_fails_clearly(tmp_path):
    """The node refuses to start with a clear message (exit 2), no traceback."""
    import subprocess
    import sys

    exp = tmp_path / "exp.yaml"
    exp.write_text(_cfg().to_yaml())
    env = dict(__import__("os").environ, ROS_DOMAIN_ID=str(new_domain()))
    p = subprocess.run([sys.executable, "-m", "thymio_adapt.studies.seed001.node", "--ros-args",
                        "-p", "robot_index:=5", "-p", f"experiment:={exp}"],
                       env=env, capture_output=True, text=True, timeout=30)
    assert p.returncode == 2 and "robot_index: 5 outside 0..1" in p.stderr
    assert "Traceback" not in p.stderr


def test_the_byte_screen_passes_every_genuine_message_and_not_more():
    """Fit a message at the last generation's gene bound in ``offer_bytes_bound``, not twice it."""
    import dataclasses

    from rclpy.serialization import serialize_message

    from thymio_adapt.studies.seed001.bag import genome_fields
    from thymio_adapt.studies.seed001.exchange import ExchangeRecord
    from thymio_adapt.studies.seed001.node import offer_bytes_bound

    n_in, n_out, generations = 11, 2, 1000
    g = generations - 1
    hidden = [2**44 + k for k in range(g)]
    nodes = [{"key": k, "bias": 0.1, "response": 0.2, "activation": "neat4j_sigmoid" * 4,
              "aggregation": "maxabs"} for k in list(range(n_out)) + hidden]
    ends = [(-1 - j, o) for o in range(n_out) for j in range(n_in)]
    ends += [(hidden[k % g], hidden[(k * 7) % g]) for k in range(2 * g)]
    conns = [{"in": i, "out": o, "innovation": 10**9 + k, "weight": -0.5, "enabled": True}
             for k, (i, o) in enumerate(ends)]
    genome = {"key": 2**40, "nodes": nodes, "connections": conns,
              "chromosome": list(range(len(conns))) + [-1 - n for n in range(n_out, len(nodes))]}
    rec = ExchangeRecord(generation=g, sender="epuck_10", receiver="epuck_11", fitness=1000.0,
                         replaced_fitness=999.0, accepted=True, genome=genome,
                         reason="bad_chromosome")
    raw = serialize_message(msgs.NeatGenome(**genome_fields(rec)))
    bound = offer_bytes_bound(n_in, n_out, generations)
    assert len(raw) <= bound < 1.5 * len(raw)  # 64-character names, where these have 56
    twice = dataclasses.replace(rec, genome=dict(genome, nodes=nodes * 2, connections=conns * 2))
    assert len(serialize_message(msgs.NeatGenome(**genome_fields(twice)))) > bound
