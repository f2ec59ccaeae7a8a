"""
The global innovation registry: node ids and innovation numbers as pure functions of structure.

The seed keeps "a centralized global innovation database" (paper, Sec. 3.3); its NEAT4J code
(``InnovationDatabase.java``) gives a link (from, to) the same innovation number for the whole run
and the node that splits a given link the same node id, whichever robot asks first. We keep those
semantics but derive the numbers from the structural key itself (a keyed BLAKE2b hash), so robots
in one process, in several processes or on several machines agree without exchanging a message,
and the numbers never depend on who asked first (same seed ⇒ same run in any arrival order).

Layout of a number (int64, < 2**62): ``depth << 44 | hash44``. ``depth`` is how many splits a node
is away from the input/output pins (pins have depth 0; a node splitting (i, o) has depth
``max(depth(i), depth(o)) + 1``; a connection has the depth of its deeper end). Numbers therefore
grow with structural novelty, which is what NEAT's excess/disjoint distinction needs (genes newer
than all of the other genome's genes are "excess"). Input pins are negative and outputs are
0..n-1 as neat-python requires; every hidden node id is >= 2**44.

Hooks into neat-python: :class:`RegistryTracker` stands in for the reproduction's
``InnovationTracker`` (``get_innovation_number``), and the genome's ``mutate_add_node`` asks
:meth:`InnovationRegistry.split_node` for the new node id (neat-python's counter on the Config,
``node_indexer``, is never used, so pickling a Config no longer changes a run).

May import the standard library only.
"""

from __future__ import annotations

import hashlib
import warnings

DEPTH_SHIFT = 44
HASH_MASK = (1 << DEPTH_SHIFT) - 1
MAX_DEPTH = (1 << (62 - DEPTH_SHIFT)) - 1
_KEY = b"thymio_adapt.neat.v1"


def node_depth(node_id: int) -> int:
    """Return the splits between this node and the pins (0 for input and output pins)."""
    return node_id >> DEPTH_SHIFT if node_id > HASH_MASK else 0


def _hash44(text: str) -> int:
    digest = hashlib.blake2b(text.encode(), digest_size=8, key=_KEY).digest()
    return int.from_bytes(digest, "little") & HASH_MASK


class InnovationRegistry:
    """
    Deterministic node ids and innovation numbers; caches and checks for hash collisions.

    Every instance computes the same numbers, so "one global registry" holds across processes;
    an instance only remembers what it has handed out, to warn if two structures ever share a
    number (probability about n²/2⁴⁵ per depth level for n distinct structures).
    """

    def __init__(self) -> None:
        self._connections: dict[tuple[int, int], int] = {}
        self._conn_owner: dict[int, tuple[int, int]] = {}
        self._nodes: dict[tuple[int, int, int], int] = {}
        self._node_owner: dict[int, tuple[int, int, int]] = {}
        self.collisions = 0

    def connection_innovation(self, in_node: int, out_node: int) -> int:
        """Innovation number of connection (in_node -> out_node), the same everywhere."""
        key = (in_node, out_node)
        number = self._connections.get(key)
        if number is None:
            depth = max(node_depth(in_node), node_depth(out_node))
            number = self._compose(depth, _hash44(f"c:{in_node}:{out_node}"))
            owner = self._conn_owner.setdefault(number, key)
            if owner != key:
                self._collision("innovation", number, owner, key)
            self._connections[key] = number
        return number

    def split_node(self, in_node: int, out_node: int, existing=()) -> int:
        """
        Id of the node that splits connection (in_node -> out_node).

        The same split gets the same id in every genome and process. If a genome already holds that
        id (it split the same connection before, which neat-python allows), the next variant
        ``k = 1, 2, ...`` of the same split is used, again the same everywhere.
        """
        k = 0
        while True:
            node = self._split_variant(in_node, out_node, k)
            if node not in existing:
                return node
            k += 1

    def _split_variant(self, in_node: int, out_node: int, k: int) -> int:
        key = (in_node, out_node, k)
        node = self._nodes.get(key)
        if node is None:
            depth = max(node_depth(in_node), node_depth(out_node)) + 1
            node = self._compose(depth, _hash44(f"n:{in_node}:{out_node}:{k}"))
            owner = self._node_owner.setdefault(node, key)
            if owner != key:
                self._collision("node id", node, owner, key)
            self._nodes[key] = node
        return node

    @staticmethod
    def _compose(depth: int, h: int) -> int:
        if depth > MAX_DEPTH:
            raise OverflowError(f"network deeper than {MAX_DEPTH} splits")
        return (depth << DEPTH_SHIFT) | h

    def _collision(self, what: str, number: int, first, second) -> None:
        self.collisions += 1
        warnings.warn(
            f"{what} {number} derived for both {first} and {second}", RuntimeWarning, stacklevel=3
        )


#: the process-wide registry (all instances agree anyway; one instance shares the caches)
REGISTRY = InnovationRegistry()


class RegistryTracker:
    """
    neat-python ``InnovationTracker`` interface backed by the registry.

    Set on the reproduction.
    """

    def __init__(self, registry: InnovationRegistry = REGISTRY) -> None:
        self.registry = registry

    def get_innovation_number(
        self, input_node: int, output_node: int, mutation_type: str = "add_connection"
    ) -> int:
        # The mutation type does not matter: a connection is the same innovation however it arose,
        # as in the seed's database (``submitLinkInnovation(from, to)``).
        return self.registry.connection_innovation(input_node, output_node)

    def reset_generation(self) -> None:
        """Nothing to reset: numbers are for the whole run, as in the seed."""

    def get_current_innovation_number(self) -> int:
        return max(self.registry._conn_owner, default=0)
