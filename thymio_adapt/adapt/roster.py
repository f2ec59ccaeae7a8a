"""
The run's roster and the rules a message must meet to count in it (ROS-free).

A swarm run has a fixed roster -- its robots, their evaluation budget, the fitness range and an
id (a random token). Everything that arrives from the network is judged against it here, so the
ROS nodes stay thin adapters:

- :class:`Roster`: who may speak, how much, and the run's id; serialised (JSON) on the latched
  ``/experiment/roster`` topic by the supervisor.
- :class:`RecordFilter`: the supervisor's gate in front of the bag. A fitness record counts only
  if its robot is on the roster and equals the topic's namespace, its evaluation counter is
  within the budget and strictly above that robot's previous one, its numbers are finite and its
  fitness within [-max, max], its strings are short and its stamp within a tolerance of the run's
  clock; broadcasts likewise (sender on the roster, evaluation within budget and, per sender and
  kind, strictly above the previous accepted one). Rejects are counted by reason and never
  recorded.
- :class:`RateLimit`: a token bucket per sender (flood resistance before any costly work).
- :func:`control_message` / :func:`parse_control`: ``/experiment/start`` and ``/experiment/stop``
  carry the run's id; a command without it is refused.
- :func:`peek_strings` / :func:`peek_sender`: the leading string fields of serialised CDR bytes
  (the sender of a Genome/Memome/FitnessRecord) without deserialising them, to screen and
  rate-limit a flood cheaply.

May import the standard library, :mod:`.message_rules`, :mod:`thymio_adapt.names` and
:mod:`thymio_adapt.records`.
"""

from __future__ import annotations

import hmac
import json
import math
import secrets
import struct
import time
from collections import Counter, deque
from dataclasses import dataclass, field, replace

from thymio_adapt.adapt import message_rules as rules
from thymio_adapt.adapt.message_rules import MAX_NAME, STALE_COUNTER, Rejected
from thymio_adapt.names import natural_key

#: latched: the run's roster (JSON), published by the supervisor at start
ROSTER_TOPIC = "/experiment/roster"
#: rejects seen by the supervisor, one short line each, capped (see RecordFilter.max_reports)
REJECTS_TOPIC = "/experiment/rejected"
#: bytes of a serialised message the filters look at before giving up (1e6-element arrays)
MAX_MESSAGE_BYTES = 64 * 1024

#: a message that must not be counted or recorded (the rules' one exception)
RejectedRecord = Rejected


class RecordConflict(RejectedRecord):
    """A second, different record under a counter already recorded: one of them is forged."""


#: the fields two records of one evaluation must agree in (a second copy is a replay)
_RECORD_FIELDS = (
    "fitness", "current_fitness", "sigma", "generation", "step_kind", "active_sensors",
    "source_robot", "stamp",
)


def _record_content(msg) -> tuple:
    return tuple(repr(getattr(msg, name, None)) for name in _RECORD_FIELDS)


def new_run_id() -> str:
    """Return a random token identifying one run (128 bits, hex)."""
    return secrets.token_hex(16)


@dataclass(frozen=True)
class Roster:
    """The robots of one run, their budget and the run's id."""

    robots: tuple[str, ...]
    evaluations: int
    max_fitness: float
    run_id: str
    name: str = ""
    seed: int = 0

    def to_json(self) -> str:
        return json.dumps(
            {
                "robots": list(self.robots),
                "evaluations": self.evaluations,
                "max_fitness": self.max_fitness,
                "run_id": self.run_id,
                "name": self.name,
                "seed": self.seed,
            },
            sort_keys=True,
        )

    @classmethod
    def from_json(cls, text: str) -> "Roster":
        if len(text) > 64 * 1024:
            raise RejectedRecord("roster message too long")
        try:
            d = json.loads(text)
            return cls(
                tuple(str(r) for r in d["robots"]),
                int(d["evaluations"]),
                float(d["max_fitness"]),
                str(d["run_id"]),
                str(d.get("name", "")),
                int(d.get("seed", 0)),
            )
        except (ValueError, KeyError, TypeError) as exc:
            raise RejectedRecord(f"not a roster: {exc}") from None

    def __contains__(self, robot: str) -> bool:
        return robot in self.robots


# -- control commands --------------------------------------------------------------------------
def control_message(verb: str, run_id: str, detail: str = "") -> str:
    """Return the text of a start/stop command of run ``run_id``: ``<verb> <run_id> [detail]``."""
    return f"{verb} {run_id} {detail}".strip()


def parse_control(text: str, run_id: str, verb: str) -> str | None:
    """
    Return the detail of a ``verb`` command of run ``run_id``.

    None when the text is not one (another run's, forged, malformed). Constant-time comparison
    of the token.
    """
    if not isinstance(text, str) or len(text) > 1024:
        return None
    parts = text.split(" ", 2)
    if len(parts) < 2 or parts[0] != verb or not run_id:
        return None
    if not hmac.compare_digest(parts[1].encode(), run_id.encode()):
        return None
    return parts[2] if len(parts) > 2 else ""


# -- rate limit --------------------------------------------------------------------------------
class RateLimit:
    """
    Token bucket per sender: ``rate`` messages per second on average, bursts of ``burst``.

    At most ``max_senders`` buckets are kept (the oldest forgotten), so forged senders cannot grow
    it.
    """

    def __init__(self, rate: float, burst: float, max_senders: int = 256, clock=time.monotonic):
        self.rate = float(rate)
        self.burst = float(burst)
        self.max_senders = max_senders
        self.clock = clock
        self._buckets: dict[str, list[float]] = {}
        self.dropped = 0

    def allow(self, sender: str) -> bool:
        now = self.clock()
        b = self._buckets.get(sender)
        if b is None:
            if len(self._buckets) >= self.max_senders:
                self._buckets.pop(next(iter(self._buckets)))
            b = self._buckets[sender] = [self.burst, now]
        b[0] = min(self.burst, b[0] + (now - b[1]) * self.rate)
        b[1] = now
        if b[0] >= 1.0:
            b[0] -= 1.0
            return True
        self.dropped += 1
        return False


# -- cheap look into CDR bytes ------------------------------------------------------------------
def peek_strings(raw: bytes, count: int) -> tuple[list[str], int] | None:
    """
    Return the first ``count`` string fields after the stamp of CDR bytes, and where they end.

    Layout: 4 bytes of encapsulation header, builtin_interfaces/Time (8 bytes), then each string
    as a uint32 length (with the NUL), the bytes and the NUL, aligned to 4 from the end of the
    header. None when the bytes cannot hold them: too short, an unknown encapsulation, a length
    of 0 or above a robot name's, a missing NUL or bytes that are not UTF-8. The returned
    position is that of the next 4-aligned field.
    """
    if len(raw) < 16 or raw[0] != 0 or raw[1] not in (0, 1):
        return None
    u32 = struct.Struct("<I" if raw[1] == 1 else ">I")
    pos, strings = 12, []
    for _ in range(count):
        if pos + 4 > len(raw):
            return None
        (n,) = u32.unpack_from(raw, pos)
        if not 1 <= n <= MAX_NAME + 1 or pos + 4 + n > len(raw) or raw[pos + 3 + n] != 0:
            return None
        try:
            strings.append(bytes(raw[pos + 4:pos + 3 + n]).decode("utf-8"))
        except UnicodeDecodeError:
            return None
        pos = 4 + ((pos + n + 3) & ~3)  # pos + 4 + n, aligned from the end of the header
    return strings, pos


def peek_sender(raw: bytes) -> str | None:
    """
    Return the ``sender`` / ``robot`` field of a CDR-serialised Genome, Memome or FitnessRecord.

    It is the first string field after the stamp (:func:`peek_strings`); None when the bytes
    cannot hold one.
    """
    got = peek_strings(raw, 1)
    return None if got is None else got[0][0]


# -- the supervisor's filter ---------------------------------------------------------------------
@dataclass
class RecordFilter:
    """
    Which fitness records and broadcasts of the swarm count in the run (the bag's gate).

    ``stamp_tolerance``: seconds a stamp may lie ahead of the run's clock (``now``, the
    supervisor's sim time) -- genuine records are stamped at the simulated instant they were made.
    ``n_sensors``/``n_weights``: expected lengths (None: not checked here; the robots' social
    filters check them for what they adopt).
    """

    roster: Roster
    stamp_tolerance: float = 30.0
    n_sensors: int | None = None
    n_weights: int | None = None
    weight_range: float | None = None
    max_reports: int = 100
    rejected: Counter = field(default_factory=Counter)
    accepted: int = 0
    reports: deque = field(default_factory=lambda: deque(maxlen=20))
    reported: int = 0
    #: robot -> evaluation of its last accepted fitness record
    last_evaluation: dict = field(default_factory=dict)
    #: robot -> what its last accepted fitness record said (a differing copy is a conflict)
    last_content: dict = field(default_factory=dict)
    #: (kind, sender) -> evaluation of its last accepted broadcast of that kind
    last_broadcast: dict = field(default_factory=dict)

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def _common(self, sender: str, evaluation, stamp: float, now: float | None, active) -> int:
        rules.name("sender", sender)
        rules.on_roster(sender, self.roster.robots)
        ev = rules.within_budget(evaluation, self.roster.evaluations)
        rules.stamp_of_run(stamp, now, self.stamp_tolerance)
        rules.active_sensors(active, self.n_sensors)
        return ev

    def _fitness(self, name: str, v) -> None:
        rules.bounded(name, v, self.roster.max_fitness)

    def check_fitness(self, topic_robot: str, msg, stamp: float, now: float | None = None) -> None:
        """
        Raise RejectedRecord unless ``msg`` is a genuine next record of that robot.

        ``msg`` is a FitnessRecord message or record, published on ``/<topic_robot>/fitness``; on
        success the robot's counter advances. Its evaluation must be the robot's next one (a
        robot records every evaluation, in order); one that repeats the last evaluation with
        other content raises :class:`RecordConflict` (one of the two is forged: the run cannot
        tell which, and fails).
        """
        robot = rules.name("robot", msg.robot)
        if robot != topic_robot:
            raise RejectedRecord(
                f"robot {robot!r} published on the fitness topic of {topic_robot!r}",
                "wrong_topic",
            )
        ev = self._common(robot, msg.evaluation, stamp, now, msg.active_sensors)
        if ev >= self.roster.evaluations:  # a record is of an evaluation of the budget
            raise RejectedRecord(
                f"evaluation {ev} outside the budget 0..{self.roster.evaluations - 1}",
                "outside_budget",
            )
        for name in ("fitness", "current_fitness"):
            self._fitness(name, getattr(msg, name))
        rules.bounded("sigma", msg.sigma, math.inf)
        mf = rules.bounded("max_fitness", msg.max_fitness, math.inf)
        if mf != self.roster.max_fitness:
            raise RejectedRecord(
                f"max_fitness {mf} is not the run's {self.roster.max_fitness}", "out_of_range"
            )
        if len(getattr(msg, "source_robot", "") or "") > MAX_NAME:
            raise RejectedRecord("source_robot too long", "bad_name")
        last = self.last_evaluation.get(robot, -1)
        if ev == last and _record_content(msg) != self.last_content.get(robot):
            raise RecordConflict(
                f"a second, different record of evaluation {ev} of {robot}: one of the two is "
                "forged", "counter_conflict"
            )
        if ev <= last:
            raise RejectedRecord(
                f"evaluation {ev} of {robot} is not after its previous one ({last})", STALE_COUNTER
            )
        if ev != last + 1:  # a robot records every evaluation, in order
            raise RejectedRecord(
                f"evaluation {ev} of {robot} is not its next one ({last + 1})", "counter_gap"
            )
        self.last_evaluation[robot] = ev
        self.last_content[robot] = _record_content(msg)

    def check_broadcast(
        self, msg, stamp: float, now: float | None = None, kind: str | None = None
    ) -> None:
        """
        Raise RejectedRecord unless ``msg`` may have come from a robot of the run.

        ``msg`` is a Genome or Memome. The evaluation may equal the budget (a broadcast after the
        last evaluation). Its evaluation counter must be strictly above the sender's last accepted
        broadcast of the same ``kind`` (default: ``memome`` if it has weights, else ``genome``): a
        robot sends at most one broadcast of each kind per evaluation, all stamped with that
        evaluation's index (adapt/engine.py), so a repeated or older counter is a replay; on
        success it advances.
        """
        weights = getattr(msg, "weights", None)
        kind = kind or ("genome" if weights is None else "memome")
        ev = self._common(msg.sender, msg.evaluation, stamp, now, msg.active_sensors)
        key = (kind, msg.sender)
        rules.advances(self.last_broadcast.get(key), ev, msg.sender, kind)
        self._fitness("fitness", msg.fitness)
        if weights is not None:
            rules.weights(weights, self.n_weights, self.weight_range)
        self.last_broadcast[key] = ev

    def count(self, kind: str, exc: BaseException, who: str = "") -> str:
        """Count a reject; returns a one-line report (bounded in size)."""
        reason = str(exc)[:200]
        self.rejected[f"{kind}: {rules.reason_of(exc)}"] += 1
        line = f"{kind} from {who[:MAX_NAME]!r}: {reason}"
        self.reports.append(line)
        return line

    def should_report(self) -> bool:
        """Whether one more reject may go out on the capped rejects topic."""
        if self.reported >= self.max_reports:
            return False
        self.reported += 1
        return True

    def summary(self) -> str:
        top = ", ".join(
            f"{k} x{v}" for k, v in sorted(self.rejected.items(), key=lambda kv: -kv[1])[:8]
        )
        return f"{self.accepted} accepted, {self.rejected_total} rejected" + (
            f" ({top})" if top else ""
        )


def public_roster(roster: Roster, given: bool) -> str:
    """
    Return the roster as the supervisor publishes it (latched, readable by any node).

    The run id goes out only when the supervisor made it up itself (``given`` False: a graph
    started by hand, whose nodes learn the id from the roster); a launcher that handed every
    process the id keeps it off the graph, so no outsider can read it and stop the run.
    """
    return (roster if not given else replace(roster, run_id="")).to_json()


def roster_for(cfg, run_id: str, prefix: str | None = None) -> Roster:
    """Return the roster of a configuration's run."""
    from thymio_adapt.names import ROBOT_PREFIX, robot_names

    robots = tuple(sorted(robot_names(cfg.robots, prefix or ROBOT_PREFIX), key=natural_key))
    return Roster(
        robots, int(cfg.evaluations), float(cfg.task.max_fitness), run_id, cfg.name, int(cfg.seed)
    )
