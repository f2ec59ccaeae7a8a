"""
The arena's lock-step through shared memory and pipes instead of DDS (robots on the same host).

Why: one DDS message costs two thread wake-ups plus Fast DDS's and rclpy's work; on this 2-core
machine a DDS round trip between two Python nodes takes about 0.7 ms, a pipe round trip about
30 us. With six robots the graph spent nine tenths of a tick in DDS. Here the tick and the answers
go through one memory-mapped block; a one-byte write to a named pipe (FIFO) per robot says "a new
tick" and one per answer says "answered". Each side has a waiter thread blocked on its pipes
that handles the tick or the answers itself, holding a lock the node's own callbacks also take
(the arena's watchdog lock; the robot process's callback lock, :mod:`.callback_lock`), so nothing
interleaves with them and the run stays the same; without such a lock (a HAL alone) the handling
is handed to the node's executor (:func:`.topics.post`). The arena's waiter acts once per tick,
when every live robot has answered, instead of once per answer.

Everything else stays on DDS (start and stop, records, broadcasts, TF, /clock, diagnostics), and
the DDS lock-step (``/arena/tick``, ``sim/wheels``) stays the default of ``ros2 launch`` and of
robots in processes of their own; the swarm launcher makes the directory (:func:`create`) and
hands it to the arena and to the robot processes as the ``lockstep_dir`` parameter.

Layout of ``block`` (little-endian 8-byte words): a header (tick, sec, nanosec, robots, sensors,
broadcasts: the swarm's sent count, as over DDS in ``ArenaTick``), then one slot per robot: ready
(the robot is attached), answered tick, left, right, broadcasts (the robot's sent count, as in
``SimWheels``), then the robot's proximity values. Pipes: ``tick_<i>`` (arena to robot i),
``wheels_<i>`` (robot i to the arena). Both sides open every pipe read-write, so opening never
blocks and never fails whoever comes first, and a dead peer cannot make a write fail (a robot that
stops answering is found by the arena's tick timeout, as over DDS).
"""

from __future__ import annotations

import mmap
import os
import select
import threading
from pathlib import Path

import numpy as np

HEADER = 6  # tick, sec, nanosec, robots, sensors, broadcasts
SLOT_FIXED = 5  # ready, answered tick, left, right, broadcasts
_DRAIN = 4096


def slot_size(n_sensors: int) -> int:
    return SLOT_FIXED + n_sensors


def block_words(n_robots: int, n_sensors: int) -> int:
    return HEADER + n_robots * slot_size(n_sensors)


def create(directory: Path, n_robots: int, n_sensors: int) -> Path:
    """Make the block and the pipes for ``n_robots`` (the launcher, before any node starts)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    words = np.zeros(block_words(n_robots, n_sensors), dtype="<i8")
    words[3] = n_robots
    words[4] = n_sensors
    for i in range(n_robots):
        words[HEADER + i * slot_size(n_sensors) + 1] = -1  # no tick answered yet
    (directory / "block").write_bytes(words.tobytes())
    for i in range(n_robots):
        for name in (f"tick_{i}", f"wheels_{i}"):
            path = directory / name
            if not path.exists():
                os.mkfifo(path, 0o600)
    return directory


class _Block:
    """The mapped block: integer and float views of the same words."""

    def __init__(self, directory: Path, n_robots: int | None, n_sensors: int):
        path = Path(directory) / "block"
        fd = os.open(path, os.O_RDWR)
        try:
            size = os.fstat(fd).st_size
            if n_robots is None:  # as the launcher wrote it
                head = np.frombuffer(os.pread(fd, 8 * HEADER, 0), dtype="<i8")
                n_robots = int(head[3]) if len(head) == HEADER else 0
            want = 8 * block_words(n_robots, n_sensors)
            if size != want:
                raise ValueError(
                    f"lock-step block {path} has {size} bytes; {n_robots} robots with "
                    f"{n_sensors} sensors need {want}"
                )
            self.map = mmap.mmap(fd, size)
        finally:
            os.close(fd)
        self.ints = np.frombuffer(self.map, dtype="<i8")
        self.floats = np.frombuffer(self.map, dtype="<f8")
        self.n_robots = n_robots
        self.n_sensors = n_sensors
        self.slot = slot_size(n_sensors)

    def base(self, i: int) -> int:
        return HEADER + i * self.slot

    def close(self) -> None:
        self.ints = self.floats = None
        try:
            self.map.close()
        except BufferError:  # a view still held somewhere: the map goes with the process
            pass


def _open_pipe(path: Path) -> int:
    return os.open(path, os.O_RDWR | os.O_NONBLOCK)


def _signal(fd: int) -> None:
    try:
        os.write(fd, b"x")
    except BlockingIOError:  # the pipe is full of unread signals: the peer has enough of them
        pass


def _drain(fd: int) -> None:
    try:
        while len(os.read(fd, _DRAIN)) == _DRAIN:
            pass
    except BlockingIOError:
        pass


class ArenaSide:
    """
    The arena's end: publish a tick to every robot, learn when every live robot has answered.

    ``on_all_answered`` is called from the waiter thread once per tick; :meth:`answer` then
    reads robot i's answer. ``alive``: the caller's list of live robots (shared, so a robot it
    declares lost is no longer awaited); default: all.
    """

    def __init__(
        self, directory: Path, n_robots: int, n_sensors: int, on_all_answered, alive=None
    ):
        self.block = _Block(directory, n_robots, n_sensors)
        self.n = n_robots
        d = Path(directory)
        self.tick_fds = [_open_pipe(d / f"tick_{i}") for i in range(n_robots)]
        self.wheel_fds = [_open_pipe(d / f"wheels_{i}") for i in range(n_robots)]
        self._fd_robot = {fd: i for i, fd in enumerate(self.wheel_fds)}
        self.tick = -1  # the tick whose answers are awaited (-1: none)
        self.alive = [True] * n_robots if alive is None else alive
        self._notified = -1
        self._on_all = on_all_answered
        self._stop = threading.Event()
        self._poll = select.poll()
        for fd in self.wheel_fds:
            self._poll.register(fd, select.POLLIN)
        self._thread = threading.Thread(target=self._wait, name="lockstep-arena", daemon=True)
        self._thread.start()

    def ready(self) -> list[bool]:
        """Which robots have attached (their HAL and engine are up)."""
        ints, b = self.block.ints, self.block.base
        return [bool(ints[b(i)]) for i in range(self.n)]

    def publish(
        self, tick: int, sec: int, nanosec: int, readings: np.ndarray, broadcasts: int = 0
    ) -> None:
        """Write the tick's header and every robot's readings, then signal every robot."""
        blk = self.block
        ints, floats, k = blk.ints, blk.floats, blk.n_sensors
        ints[0] = tick
        ints[1] = sec
        ints[2] = nanosec
        ints[5] = broadcasts
        for i in range(self.n):
            b = blk.base(i) + SLOT_FIXED
            floats[b:b + k] = readings[i]
        self.tick = tick
        for fd in self.tick_fds:
            _signal(fd)

    def answer(self, i: int) -> tuple[int, float, float, int]:
        """(answered tick, left, right, broadcasts) of robot i."""
        b = self.block.base(i)
        ints, floats = self.block.ints, self.block.floats
        return int(ints[b + 1]), float(floats[b + 2]), float(floats[b + 3]), int(ints[b + 4])

    def _all_answered(self) -> bool:
        ints, b, t = self.block.ints, self.block.base, self.tick
        alive = self.alive
        return t >= 0 and any(alive) and all(
            not alive[i] or ints[b(i) + 1] == t for i in range(self.n)
        )

    def _wait(self) -> None:
        while not self._stop.is_set():
            try:
                events = self._poll.poll(50)
            except (OSError, ValueError):  # closed underneath us
                return
            for fd, _ in events:
                _drain(fd)
            t = self.tick
            if t != self._notified and self._all_answered():
                self._notified = t
                self._on_all()

    def renotify(self) -> None:
        """Forget that this tick was reported (a re-sent tick may complete it again)."""
        self._notified = -1

    def close(self) -> None:
        self._stop.set()
        self._thread.join(1.0)
        for fd in self.tick_fds + self.wheel_fds:
            try:
                os.close(fd)
            except OSError:
                pass
        self.block.close()


class RobotSide:
    """
    Robot i's end: learn of each tick, read its row, answer.

    ``on_tick`` is called from the waiter thread when a tick was signalled; :meth:`read` then
    returns (sec, nanosec, tick, values).
    """

    def __init__(self, directory: Path, index: int, n_sensors: int, on_tick):
        self.block = _Block(directory, None, n_sensors)
        if not 0 <= index < self.block.n_robots:
            raise ValueError(
                f"robot index {index} outside the lock-step block's {self.block.n_robots} robots"
            )
        d = Path(directory)
        self.i = index
        self.base = self.block.base(index)
        self.tick_fd = _open_pipe(d / f"tick_{index}")
        self.wheels_fd = _open_pipe(d / f"wheels_{index}")
        self._on_tick = on_tick
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._wait, name="lockstep-robot", daemon=True)
        self._thread.start()

    def set_ready(self, ready: bool = True) -> None:
        self.block.ints[self.base] = 1 if ready else 0

    def read(self) -> tuple[int, int, int, list[float], int]:
        """(sec, nanosec, tick, this robot's readings, the swarm's broadcasts) of the tick."""
        blk = self.block
        ints = blk.ints
        b = self.base + SLOT_FIXED
        return (
            int(ints[1]),
            int(ints[2]),
            int(ints[0]),
            blk.floats[b:b + blk.n_sensors].tolist(),
            int(ints[5]),
        )

    def answer(self, tick: int, left: float, right: float, broadcasts: int = 0) -> None:
        blk, b = self.block, self.base
        if blk.ints is None:  # closed (the HAL shut down)
            return
        blk.floats[b + 2] = left
        blk.floats[b + 3] = right
        blk.ints[b + 4] = broadcasts
        blk.ints[b + 1] = tick  # last: the arena reads the speeds once it sees the tick
        _signal(self.wheels_fd)

    def _wait(self) -> None:
        poller = select.poll()
        poller.register(self.tick_fd, select.POLLIN)
        while not self._stop.is_set():
            try:
                events = poller.poll(50)
            except (OSError, ValueError):
                return
            if events:
                _drain(self.tick_fd)
                self._on_tick()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(1.0)
        for fd in (self.tick_fd, self.wheels_fd):
            try:
                os.close(fd)
            except OSError:
                pass
        self.block.close()


__all__ = ["ArenaSide", "RobotSide", "block_words", "create", "slot_size"]
