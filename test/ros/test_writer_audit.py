"""
The writer audit: the graph's writers of each topic against the ones the run entitles.

The graph is given as a table (topic -> writers), as ``node_writers`` reads it from rclpy; the
test of it on a live swarm is in ``test_attacks.py`` and ``test_swarm_graph.py``.
"""

from thymio_adapt.ros.writer_audit import UNKNOWN, WriterAudit, seed000_entitled

ROBOTS = ["thymio_0", "thymio_1"]
UNNAMED = f"_NODE_NAMESPACE{UNKNOWN}/_NODE_NAME{UNKNOWN}"


def genuine() -> dict[str, list[str]]:
    """Every topic written by exactly its entitled nodes, once each."""
    return {t: sorted(nodes) for t, nodes in seed000_entitled(ROBOTS).items()}


def graph(table):
    return lambda topic: list(table.get(topic, []))


def test_the_genuine_graph_taints_nothing():
    audit = WriterAudit(seed000_entitled(ROBOTS))
    for _ in range(5):
        assert audit.check(graph(genuine())) == []
    assert not audit.tainted and audit.summary() == "" and not audit.twins


def test_each_topic_has_its_own_writers():
    entitled = seed000_entitled(ROBOTS)
    assert entitled["/thymio_0/fitness"] == {"/thymio_0/engine"}
    assert entitled["/swarm/memome"] == {"/thymio_0/social", "/thymio_1/social"}
    assert entitled["/experiment/stop"] == {"/supervisor"}
    assert entitled["/arena/tick"] == {"/arena"}
    assert entitled["/thymio_1/social/inbox/memome"] == {"/thymio_1/social"}
    assert entitled["/thymio_1/sim/wheels"] == {"/thymio_1/hal"}


def test_a_node_writing_where_another_is_entitled_taints_once_by_name():
    table = genuine()
    # a robot's own social node on another robot's fitness topic is as wrong as an outsider
    table["/thymio_0/fitness"] = ["/thymio_0/engine", "/thymio_1/social"]
    table["/experiment/stop"] = ["/supervisor", "/intruder"]
    audit = WriterAudit(seed000_entitled(ROBOTS))
    new = audit.check(graph(table))
    assert sorted(new) == [
        "/intruder writes on /experiment/stop, which only /supervisor may",
        "/thymio_1/social writes on /thymio_0/fitness, which only /thymio_0/engine may",
    ]
    assert audit.check(graph(table)) == []  # reported once
    assert audit.tainted and not audit.twins
    assert set(audit.findings) == {
        ("/thymio_0/fitness", "/thymio_1/social"),
        ("/experiment/stop", "/intruder"),
    }


def test_a_second_node_under_an_entitled_name_is_a_twin():
    table = genuine()
    table["/arena/tick"] = ["/arena", "/arena"]
    audit = WriterAudit(seed000_entitled(ROBOTS))
    twin = "a second node named /arena writes on /arena/tick (2 writers)"
    assert audit.check(graph(table)) == [twin]
    assert audit.twins == {"/arena"}


def test_a_writer_dds_has_not_named_yet_gets_patience_then_counts():
    table = genuine()
    table["/swarm/memome"] = [*table["/swarm/memome"], UNNAMED]
    audit = WriterAudit(seed000_entitled(ROBOTS))
    for _ in range(audit.patience - 1):
        assert audit.check(graph(table)) == []
    named = dict(table, **{"/swarm/memome": genuine()["/swarm/memome"]})
    assert audit.check(graph(named)) == []  # it got its name (a genuine one): the wait restarts
    for _ in range(audit.patience - 1):
        assert audit.check(graph(table)) == []
    assert audit.check(graph(table)) == [
        f"{UNNAMED} writes on /swarm/memome, which only /thymio_0/social, /thymio_1/social may"
    ]
