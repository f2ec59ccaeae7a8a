"""
Which node may write on which topic of a run, and who else does: the graph's writer audit.

Jazzy's rclpy hands a subscriber no publisher identity with a message, so a forged message that
passes every content check cannot be told from a genuine one as it arrives. What the graph does
show is every writer of a topic (its node's name and namespace). The supervisor compares them,
about once a second, with the writers the run entitles (``/<robot>/fitness`` only from that
robot's engine, ``/swarm/*`` only from the social nodes, ``/experiment/start|stop`` only from the
supervisor, ``/arena/tick`` only from the arena, ...). A writer from any other node, or a second
writer under an entitled node's name (a squatter), taints the run: it is logged, counted and
written into the bag, so a result is never reported as clean when messages could have been
forged. SROS2 (DDS Security) is what refuses such writers outright where it is available.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Mapping

#: lists a topic's writers, one fully qualified node name per publisher (repeats kept)
ListWriters = Callable[[str], list[str]]
#: in the name rmw gives a writer whose node is not known yet (``_NODE_NAME_UNKNOWN_``)
UNKNOWN = "_UNKNOWN_"


def node_writers(node) -> ListWriters:
    """Return the writer lister of an rclpy node's view of the graph."""

    def writers(topic: str) -> list[str]:
        return [
            f"{p.node_namespace.rstrip('/')}/{p.node_name}"
            for p in node.get_publishers_info_by_topic(topic)
        ]

    return writers


def seed000_entitled(robots: Iterable[str]) -> dict[str, frozenset[str]]:
    """Return topic -> nodes entitled to write it, for the swarm of the three-tier engine."""
    from thymio_adapt import names
    from thymio_adapt.adapt.roster import ROSTER_TOPIC

    robots = list(robots)
    social = frozenset(f"/{r}/social" for r in robots)
    out: dict[str, frozenset[str]] = {
        names.GENOME: social,
        names.MEMOME: social,
        names.START: frozenset({"/supervisor"}),
        names.STOP: frozenset({"/supervisor"}),
        ROSTER_TOPIC: frozenset({"/supervisor"}),
        names.ARENA_TICK: frozenset({"/arena"}),
        names.CLOCK: frozenset({"/arena"}),
        names.PARAM_CHANGES: frozenset(f"/{r}/engine" for r in robots),
    }
    own = names.robot_topic
    for r in robots:
        engine = (
            names.FITNESS,
            names.WHEEL_TARGETS,
            names.OUTBOX_GENOME,
            names.OUTBOX_MEMOME,
            names.LOST_BROADCASTS,
        )
        for topic in engine:
            out[own(r, topic)] = frozenset({f"/{r}/engine"})
        for topic in (names.SIM_WHEELS, names.PROXIMITY_RAW):
            out[own(r, topic)] = frozenset({f"/{r}/hal"})
        for topic in (
            names.INBOX_GENOME,
            names.INBOX_MEMOME,
            names.SOCIAL_PROGRESS,
            names.SOCIAL_READY,
        ):
            out[own(r, topic)] = frozenset({f"/{r}/social"})
    return out


class WriterAudit:
    """
    Compare each audited topic's writers with the entitled ones; remember what was found.

    The run's nodes have one publisher each on a topic, so an entitled name seen with more
    than :attr:`per_node` is a second node under that name. A writer whose node DDS has not
    named yet is given :attr:`patience` checks.
    """

    per_node = 1
    #: checks in a row a writer may stay without a node name before it counts as an intruder
    patience = 3

    def __init__(self, entitled: Mapping[str, Iterable[str]]) -> None:
        self.entitled = {t: frozenset(n) for t, n in entitled.items()}
        #: (topic, writer) -> what is wrong, in the order found
        self.findings: dict[tuple[str, str], str] = {}
        #: entitled node names another node writes under
        self.twins: set[str] = set()
        self._unnamed: Counter[str] = Counter()  # consecutive checks a topic had unnamed writers

    def check(self, writers: ListWriters) -> list[str]:
        """Look at the graph once; return the new findings, one sentence each."""
        new = []
        for topic, allowed in self.entitled.items():
            seen = Counter(writers(topic))
            # DDS shows a new writer before its node's name: unnamed for a moment is normal
            unnamed = [w for w in seen if UNKNOWN in w]
            self._unnamed[topic] = self._unnamed[topic] + 1 if unnamed else 0
            if self._unnamed[topic] < self.patience:
                for w in unnamed:
                    del seen[w]
            for writer, count in seen.items():
                if writer not in allowed:
                    why = f"{writer} writes on {topic}, which only {_names(allowed)} may"
                elif count > self.per_node:
                    why = f"a second node named {writer} writes on {topic} ({count} writers)"
                    self.twins.add(writer)
                else:
                    continue
                if (topic, writer) not in self.findings:
                    self.findings[(topic, writer)] = why
                    new.append(why)
        return new

    @property
    def tainted(self) -> bool:
        return bool(self.findings)

    def summary(self) -> str:
        """Return the findings in one line ("" when none)."""
        return "; ".join(self.findings.values())


def _names(nodes: frozenset[str]) -> str:
    shown = sorted(nodes)
    return ", ".join(shown[:3]) + (f" (and {len(shown) - 3} more)" if len(shown) > 3 else "")
