"""
Node ids as pure functions of structure; innovation numbers in the order genes first appeared.

Two numberings, because the seed's code gives them two different jobs:

- **Node ids** (:class:`InnovationRegistry`): the node that splits a given link has the same id
  in every genome, robot, process and machine, derived from the split itself (a keyed BLAKE2b
  hash), so a genome sent to another robot means the same network there and robots agree
  without exchanging a message. Layout (int64, < 2**62): ``depth << 44 | hash44``; ``depth`` is
  how many splits a node is away from the pins. Input pins are negative and outputs 0..n-1 as
  neat-python requires; every hidden node id is >= 2**44. The mutation asks
  :meth:`InnovationRegistry.split_node` (neat-python's counter on the Config, ``node_indexer``,
  is never used).
- **Innovation numbers** (:class:`InnovationHistory`, one per robot): what NEAT4J's compatibility
  and crossover walk compare. NEAT4J numbers every gene, nodes and links alike, from one counter
  in the order the genes first appear (``InnovationDatabase.nextInnovationNumber``): the input
  pins 1..n_in, the output pins, the first links output by output
  (``initialiseInnovations``, InnovationDatabase.java:94-126), then each new link, and for a
  split its node, its lower and its upper link (``NEATMutator.mutateAddNode``). A structure
  keeps its number for the whole run. In the seed's code each robot's mutator holds its own
  database (``NEATGeneticAlgorithm.pluginMutator`` binds the GA's own; ``NEATEvolution`` hands a
  shared one only to the GA, which no longer passes it on), so numbers are per robot; here a
  genome received from another robot has its genes numbered by the receiver, those it has never
  seen in the receiver's order of first appearance (:meth:`InnovationHistory.numbers`). Where the
  seed's robots would give one number to two different genes, we do not.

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
    Deterministic node ids; caches and checks for hash collisions.

    Every instance computes the same ids, so "one global registry" holds across processes; an
    instance only remembers what it has handed out, to warn if two splits ever share an id
    (probability about n²/2⁴⁵ per depth level for n distinct splits).
    """

    def __init__(self) -> None:
        self._nodes: dict[tuple[int, int, int], int] = {}
        self._node_owner: dict[int, tuple[int, int, int]] = {}
        self.collisions = 0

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


class InnovationHistory:
    """
    One robot's innovation numbers, in the order its genes first appeared (see the module).

    Keys are node ids (ints) and links ``(in, out)``. The pins and the first links are numbered
    as NEAT4J's ``initialiseInnovations`` numbers them; :meth:`label` numbers a new key with the
    next number. Deterministic: the same operations in the same order give the same numbers, in
    the batch runner and in a robot's own process alike.
    """

    def __init__(self, num_inputs: int, num_outputs: int) -> None:
        labels: dict = {}
        for j in range(num_inputs):
            labels[-1 - j] = j + 1
        for o in range(num_outputs):
            labels[o] = num_inputs + o + 1
        number = num_inputs + num_outputs + 1
        for o in range(num_outputs):
            for j in range(num_inputs):
                labels[(-1 - j, o)] = number
                number += 1
        self._labels = labels
        self._next = number
        self.pins = num_inputs + num_outputs

    def label(self, key) -> int:
        """Return the number of ``key`` (a node id or a link), numbering it now if it is new."""
        number = self._labels.get(key)
        if number is None:
            number = self._labels[key] = self._next
            self._next += 1
        return number

    def numbers(self, keys) -> list[int]:
        """Return the numbers of ``keys``, numbering the new ones (in order) as :meth:`label`."""
        labels = self._labels
        try:
            return [labels[k] for k in keys]
        except KeyError:
            return [self.label(k) for k in keys]

    def keys(self) -> list:
        """Every numbered key (pins, links, hidden nodes), in the order of their numbers."""
        return list(self._labels)

    @property
    def next_number(self) -> int:
        """Return the number the next new gene will get."""
        return self._next


class HistoryTracker:
    """
    neat-python ``InnovationTracker`` interface backed by one robot's :class:`InnovationHistory`.

    Set on the genome config; neat-python's first links ask it for their numbers.
    """

    def __init__(self, history: InnovationHistory) -> None:
        self.history = history

    def get_innovation_number(
        self, input_node: int, output_node: int, mutation_type: str = "add_connection"
    ) -> int:
        # The mutation type does not matter: a link is the same innovation however it arose,
        # as in the seed's database (``submitLinkInnovation(from, to)``).
        return self.history.label((input_node, output_node))

    def reset_generation(self) -> None:
        """Nothing to reset: numbers are for the whole run, as in the seed."""

    def get_current_innovation_number(self) -> int:
        return self.history.next_number - 1
