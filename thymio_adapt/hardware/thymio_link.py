"""
The HAL node's link to one real Thymio II: read ``prox.horizontal``, write the wheel targets.

Open one with :func:`connect`; it returns a :class:`ThymioLink` or raises
:class:`RobotUnavailable` within ``timeout`` seconds (it never hangs: every connect, read and write
is bounded). Backends (``kind``):

=======================
=========================================================================== kind
what it reaches =======================
=========================================================================== ``thymiodirect-serial``
a robot on USB (cable or wireless dongle): ``thymiodirect`` speaking the
                         Aseba binary protocol on the serial port ``serial_port`` (default: the
                         first ``/dev/ttyACM*``). Thymio Suite / the TDM must not hold the port.
``thymiodirect-tcp``     an Aseba node behind a TCP switch (asebaswitch, the Thymio simulator,
                         :mod:`~thymio_adapt.hardware.fake_thymio`) at ``host:port`` (default port
                         33333).
``tdm``                  a robot managed by the Thymio Device Manager (what Thymio Suite runs),
through
                         ``tdmclient`` over the TDM's TCP port (default 8596): the node is locked
                         for this program and its variables watched.
``thymiodirect``         ``-serial`` when ``serial_port`` is given or ``port`` is not, else
``-tcp``. =======================
===========================================================================

Both client libraries are used unmodified, but not their blocking helpers (``thymiodirect.Thymio.
connect`` and tdmclient's coroutines wait forever): this module drives their protocol objects
(``thymiodirect.Connection``, ``tdmclient.ClientAsync``) over its own socket / serial stream, which
has connect and read time-outs and ends their input threads on :meth:`ThymioLink.close`.

Data flow. thymiodirect: the library polls ``prox.horizontal`` (GET_VARIABLES) every
``refresh_period`` s; each reply lands in the link's cache, and :meth:`ThymioLink.read_proximity`
returns the latest sample without waiting, or raises :class:`RobotUnavailable` if the robot has not
answered for ``stale_after`` s (default ``timeout``) or the library dropped the node (3 s of
silence). A wheel write is one SET_VARIABLES covering both targets (adjacent on a Thymio II). tdm:
the TDM pushes variable changes; reads process the queued packets and return the cached value (the
TDM sends nothing while values stay constant, so only a lost connection or a node reported
disconnected is detected); writes are SET_VARIABLES requests whose result is checked on later
calls.

Robot-side watchdog (``watchdog=True``, the default): thymiodirect loads
:data:`~thymio_adapt.hardware.aseba_vm.WATCHDOG_ASM` (assembled against the robot's description);
over the TDM, which takes source code, the link sends :data:`~thymio_adapt.hardware.aseba_vm.
WATCHDOG_SOURCE` with tdmclient's compile request (what ``ClientAsyncNode.compile`` sends) and
starts it with the run request (``ClientAsyncNode.run``), both with deadlines. Every wheel command
then first resets the program's ``wd_age`` (its own request, so it reaches the robot before the
targets), and the robot zeroes its motors 0.5 s after the last one, on its own timer.

Thread-safety: every public method takes the link's lock, so a ROS timer and a subscription
callback (in one thread or in several) can share a link. The libraries' own threads (thymiodirect's
input thread and the asyncio loop the link runs for it; the TDM transport's input thread) only
exchange data with the link through locked state and the loop's thread-safe calls.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import functools
import io
import logging
import math
import queue
import socket
import threading
import time
from typing import Any, Callable

import numpy as np

from thymio_adapt.robots.thymio import MAX_SPEED_UNITS, SENSOR_NAMES

log = logging.getLogger(__name__)

PROX_VAR = "prox.horizontal"
LEFT_VAR = "motor.left.target"
RIGHT_VAR = "motor.right.target"
N_PROX = len(SENSOR_NAMES)
MAX_TARGET = int(MAX_SPEED_UNITS)
DEFAULT_ASEBA_TCP_PORT = 33333
DEFAULT_TDM_PORT = 8596
KINDS = ("thymiodirect", "thymiodirect-serial", "thymiodirect-tcp", "tdm")

_POLL = 0.05  # s: granularity of blocking reads (how fast close() ends the input threads)
_LIST_NODES_EVERY = 1.0  # s: LIST_NODES is re-sent while no node has answered


class RobotUnavailable(RuntimeError):
    """
    No Thymio answered (or it stopped answering).

    The message says what was tried and how to fix it.
    """


# ------------------------------------------------------------------------------------------------
# public API


def clip_target(value: float) -> int:
    """
    Return a wheel target as the robot takes it: clipped to [-500, 500], rounded to an int.

    NaN -> 0.
    """
    v = float(value)
    if math.isnan(v):
        return 0
    return int(round(min(max(v, -MAX_TARGET), MAX_TARGET)))


class ThymioLink:
    """
    A connection to one Thymio II (make one with :func:`connect`).

    Thread-safe; a context manager (leaving it calls :meth:`close`, which stops the motors).
    """

    def __init__(self, backend: "_Backend"):
        self._backend = backend
        self._lock = threading.RLock()
        self._closed = False
        self._targets = (0, 0)

    @property
    def description(self) -> str:
        """
        Return what this link is connected to.

        For example ``thymiodirect tcp 127.0.0.1:33333, node 52006``.
        """
        return self._backend.description

    @property
    def kind(self) -> str:
        return self._backend.kind

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def last_targets(self) -> tuple[int, int]:
        """Return the (left, right) wheel targets last sent."""
        return self._targets

    def read_proximity(self) -> np.ndarray:
        """
        Return the latest ``prox.horizontal``.

        7 floats (left, center-left, center, center-right, right, rear-left, rear-right; 0 ...
        ~4500). Does not block; raises :class:`RobotUnavailable` if the robot stopped answering.
        """
        with self._lock:
            self._check_open()
            values = self._backend.read_proximity()
        return np.asarray(values, dtype=float).reshape(N_PROX).copy()

    def set_wheel_targets(self, left: float, right: float) -> tuple[int, int]:
        """
        Send the wheel targets ``motor.left.target`` / ``motor.right.target``.

        Clipped to +-500, rounded; NaN is sent as 0. Returns the values sent. Raises
        :class:`RobotUnavailable` if the robot is gone.
        """
        targets = (clip_target(left), clip_target(right))
        with self._lock:
            self._check_open()
            self._backend.write_targets(*targets)
            self._targets = targets
        return targets

    def stop(self) -> None:
        """Wheel targets 0."""
        self.set_wheel_targets(0, 0)

    def close(self) -> None:
        """
        Stop the motors (if the robot still answers), then release the robot and every thread.

        Idempotent.
        """
        with self._lock:
            if self._closed:
                return
            try:
                self._backend.write_targets(0, 0)
                self._targets = (0, 0)
            except Exception as e:  # the robot may be gone already: still release everything
                log.warning("could not stop the motors of %s on close: %s", self.description, e)
            self._closed = True
            self._backend.close()

    def __enter__(self) -> "ThymioLink":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"<ThymioLink {self.description}{' (closed)' if self._closed else ''}>"

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"{self!r} is closed")


def connect(
    kind: str = "thymiodirect",
    *,
    serial_port: str | None = None,
    host: str = "127.0.0.1",
    port: int | None = None,
    timeout: float = 5.0,
    node_id: int | str | None = None,
    robot_name: str | None = None,
    refresh_period: float = 0.05,
    stale_after: float | None = None,
    tdm_password: str | None = None,
    watchdog: bool = True,
) -> ThymioLink:
    """
    Connect to a Thymio II and wait until its first ``prox.horizontal`` arrived.

    ``kind``: see the module doc (:data:`KINDS`). ``serial_port``: for the serial backend
    (``None``: the first ``/dev/ttyACM*``). ``host`` / ``port``: for the TCP backends (port default
    33333 for ``thymiodirect-tcp``, 8596 for ``tdm``). ``timeout``: seconds for the whole
    connection (TCP connect, node discovery, description, lock, first sample). ``node_id``: which
    robot when several answer (Aseba node id; for ``tdm`` the node's id string), default the first
    (lowest id). ``robot_name``: ``tdm`` only, pick the robot by name. ``refresh_period``:
    thymiodirect's polling period of ``prox.horizontal``. ``stale_after``: thymiodirect, seconds
    without a reply after which reads raise (default ``timeout``). ``watchdog``: load and run the
    robot-side watchdog program (:data:`~thymio_adapt.hardware.aseba_vm.WATCHDOG_ASM` for
    thymiodirect; its Aseba source, ``WATCHDOG_SOURCE``, compiled by the TDM for ``tdm``): the
    robot zeroes its own motors 0.5 s after the last wheel command (every write resets it).

    Raises :class:`RobotUnavailable` (within ``timeout`` plus a fraction of a second) when no robot
    answers, :class:`ValueError` for a bad ``kind``, :class:`ImportError` if the backend's library
    is not installed.
    """
    if kind not in KINDS:
        raise ValueError(f"unknown Thymio link kind {kind!r}; use one of {', '.join(KINDS)}")
    if not timeout > 0:
        raise ValueError(f"timeout must be > 0, not {timeout}")
    if kind == "thymiodirect":
        kind = (
            "thymiodirect-serial"
            if serial_port is not None or port is None
            else "thymiodirect-tcp"
        )
    deadline = time.monotonic() + timeout
    stale = timeout if stale_after is None else stale_after
    if kind == "thymiodirect-serial":
        stream, where = _open_serial(serial_port, timeout)
        backend: _Backend = _AsebaBackend(
            stream,
            f"thymiodirect serial {where}",
            kind,
            deadline,
            timeout,
            node_id=_aseba_node_id(node_id),
            refresh_period=refresh_period,
            stale_after=stale,
            hint=_SERIAL_HINT,
            watchdog=watchdog,
        )
    elif kind == "thymiodirect-tcp":
        p = DEFAULT_ASEBA_TCP_PORT if port is None else port
        stream = _open_tcp(
            host, p, deadline, timeout, "an Aseba TCP switch / Thymio simulator", _ASEBA_TCP_HINT
        )
        backend = _AsebaBackend(
            stream,
            f"thymiodirect tcp {host}:{p}",
            kind,
            deadline,
            timeout,
            node_id=_aseba_node_id(node_id),
            refresh_period=refresh_period,
            stale_after=stale,
            hint=_ASEBA_TCP_HINT,
            watchdog=watchdog,
        )
    else:
        p = DEFAULT_TDM_PORT if port is None else port
        stream = _open_tcp(host, p, deadline, timeout, "a Thymio Device Manager", _TDM_HINT)
        backend = _TDMBackend(
            stream,
            f"tdm {host}:{p}",
            deadline,
            timeout,
            node_id=None if node_id is None else str(node_id),
            robot_name=robot_name,
            password=tdm_password,
            watchdog=watchdog,
        )
    link = ThymioLink(backend)
    log.info("connected to %s", link.description)
    return link


# ------------------------------------------------------------------------------------------------
# messages

_FAKE_HINT = "to dry-run without a robot: python -m thymio_adapt.hardware.fake_thymio --port 33333"
_SERIAL_HINT = (
    "Check that the robot (or its wireless dongle) is plugged in and switched on, the port name "
    "(ls /dev/ttyACM*), that you may open it (group 'dialout'), and that no other program (Thymio "
    "Suite, its Device Manager, another HAL node) holds it; with Thymio Suite running use "
    "kind='tdm'"
)
_ASEBA_TCP_HINT = (
    "Is the Aseba switch / Thymio simulator running and listening on that host and port? For a "
    "robot on USB use kind='thymiodirect-serial', through Thymio Suite use "
    "kind='tdm'; " + _FAKE_HINT
)
_TDM_HINT = (
    "Is Thymio Suite (which runs the Thymio Device Manager) running, with the robot switched on "
    "and listed? The TDM's TCP port is 8596 unless configured otherwise (python -m tdmclient list "
    "shows the robots); for a robot on USB without Thymio Suite use kind='thymiodirect-serial'"
)


def _aseba_node_id(node_id: int | str | None) -> int | None:
    if node_id is None:
        return None
    try:
        return int(node_id)
    except (TypeError, ValueError):
        raise ValueError(
            f"node_id for thymiodirect must be an int (Aseba node id), not {node_id!r}"
        ) from None


# ------------------------------------------------------------------------------------------------
# streams with time-outs


class _StreamClosed(TimeoutError):
    """
    Raised by a stream's read once it is closed or lost.

    A TimeoutError, so that thymiodirect's input thread (which ignores those and re-checks its
    running flag) ends.
    """


class _Stream(io.RawIOBase):
    """
    A byte stream (TCP socket or serial port) whose ``read(n)`` returns exactly ``n`` bytes.

    Polling every ``_POLL`` s so that :meth:`close` ends a blocked reader promptly; end of stream
    or an I/O error marks it lost. Drop-in for thymiodirect's ``io`` object.
    """

    def __init__(
        self,
        recv: Callable[[int], bytes | None],
        send: Callable[[bytes], None],
        interrupt: Callable[[], None],
        release: Callable[[], None],
        where: str,
    ):
        super().__init__()
        self._recv = recv
        self._send = send
        self._interrupt = interrupt
        self._release = release
        self.where = where
        self._closing = threading.Event()
        self._lost_lock = threading.Lock()
        self.lost: str | None = None
        self.on_lost: Callable[[str], None] | None = None
        self._released = False

    def readable(self) -> bool:
        return True

    def writable(self) -> bool:
        return True

    def read(self, n: int = -1) -> bytes:
        if n is None or n <= 0:
            return b""
        buf = bytearray()
        while len(buf) < n:
            if (
                self._closing.is_set()
                or self.lost is not None
                or not threading.main_thread().is_alive()
            ):
                self._end_reader()
                raise _StreamClosed(self.lost or "stream closed")
            try:
                chunk = self._recv(n - len(buf))
            except (OSError, EOFError) as e:
                self._mark_lost(f"{type(e).__name__}: {e}" if str(e) else type(e).__name__)
                continue
            if chunk:
                buf += chunk
        return bytes(buf)

    def write(self, b: bytes) -> int:  # type: ignore[override]
        if self._closing.is_set():
            raise OSError(f"{self.where}: stream closed")
        if self.lost is not None:
            raise OSError(f"{self.where}: {self.lost}")
        try:
            self._send(bytes(b))
        except OSError as e:
            self._mark_lost(f"write failed: {e}")
            raise
        return len(b)

    def close(self) -> None:
        """
        Stop readers (they return within ``_POLL`` s).

        The OS handle is freed by :meth:`release`, once the reader threads are joined.
        """
        if not self._closing.is_set():
            self._closing.set()
            try:
                self._interrupt()
            except OSError:
                pass
        super().close()

    def release(self) -> None:
        self.close()
        if not self._released:
            self._released = True
            try:
                self._release()
            except OSError:
                pass

    def _mark_lost(self, why: str) -> None:
        with self._lost_lock:
            if self.lost is not None or self._closing.is_set():
                return
            self.lost = why
        log.debug("%s lost: %s", self.where, why)
        if self.on_lost is not None:
            self.on_lost(why)

    @staticmethod
    def _end_reader() -> None:
        # thymiodirect's InputThread ignores TimeoutError and loops while .running: end it here
        t = threading.current_thread()
        if hasattr(t, "running") and callable(getattr(t, "terminate", None)):
            t.terminate()


def _open_tcp(
    host: str, port: int, deadline: float, timeout: float, what: str, hint: str
) -> _Stream:
    where = f"{host}:{port}"
    budget = max(0.05, deadline - time.monotonic())
    try:
        sock = socket.create_connection((host, port), timeout=budget)
    except socket.timeout:
        raise RobotUnavailable(
            f"no TCP connection to {what} at {where} within {timeout:g} s (tried TCP {where}). "
            f"{hint}."
        ) from None
    except ConnectionRefusedError:
        raise RobotUnavailable(
            f"nothing listens at {where}: the connection to {what} was refused (tried TCP "
            f"{where}). {hint}."
        ) from None
    except OSError as e:
        raise RobotUnavailable(
            f"cannot reach {what} at {where}: {e} (tried TCP {where}). {hint}."
        ) from None
    sock.settimeout(_POLL)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def recv(n: int) -> bytes | None:
        try:
            data = sock.recv(n)
        except socket.timeout:
            return None
        if not data:
            raise EOFError("the peer closed the connection")
        return data

    def send(b: bytes) -> None:
        sock.settimeout(max(_POLL, timeout))
        try:
            sock.sendall(b)
        finally:
            sock.settimeout(_POLL)

    def interrupt() -> None:
        sock.shutdown(socket.SHUT_RDWR)

    return _Stream(recv, send, interrupt, sock.close, f"TCP {where}")


def _open_serial(serial_port: str | None, timeout: float) -> tuple[_Stream, str]:
    try:
        import serial  # pyserial, a dependency of thymiodirect
    except ImportError as e:
        raise ImportError(
            "kind='thymiodirect-serial' needs pyserial: pip install thymiodirect"
        ) from e
    if serial_port is None:
        from thymiodirect import Connection

        try:
            ports = Connection.serial_ports()
        except Exception as e:
            raise RobotUnavailable(
                f"cannot list serial ports: {e}. {_SERIAL_HINT}; or pass serial_port=..."
            ) from None
        if not ports:
            raise RobotUnavailable(
                "no Thymio serial port found (tried /dev/ttyACM* and the like). "
                + _SERIAL_HINT
                + "; or pass serial_port=... (or use kind='thymiodirect-tcp' / 'tdm')."
            )
        serial_port = sorted(ports)[0]
        if len(ports) > 1:
            log.info(
                "several serial ports %s: using %s (pass serial_port= to choose)",
                sorted(ports),
                serial_port,
            )
    try:
        ser = serial.Serial(
            serial_port, timeout=_POLL, write_timeout=max(_POLL, timeout), exclusive=True
        )
    except (serial.SerialException, OSError, ValueError) as e:
        raise RobotUnavailable(
            f"cannot open serial port {serial_port} (tried serial {serial_port}): {e}. "
            f"{_SERIAL_HINT}."
        ) from None

    def recv(n: int) -> bytes | None:
        return ser.read(n) or None

    def send(b: bytes) -> None:
        ser.write(b)
        ser.flush()

    def interrupt() -> None:
        if hasattr(ser, "cancel_read"):
            ser.cancel_read()

    return _Stream(recv, send, interrupt, ser.close, f"serial {serial_port}"), serial_port


# ------------------------------------------------------------------------------------------------
# backends


class _Backend:
    kind: str
    description: str

    def read_proximity(self) -> list[float]:
        raise NotImplementedError

    def write_targets(self, left: int, right: int) -> None:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError


class _ThreadSafeLoop(asyncio.SelectorEventLoop):
    """
    An event loop whose ``create_task`` is safe to call from another thread.

    thymiodirect's input thread schedules each received message with ``asyncio.ensure_future( ...,
    loop=loop)`` from its own thread, which asyncio does not support (the loop neither notices nor
    is safe against it). Here ``create_task`` from another thread goes through
    ``call_soon_threadsafe``.
    """

    owner: int | None = None

    def create_task(self, coro, **kwargs):  # type: ignore[override]
        if self.owner is None or threading.get_ident() == self.owner:
            return super().create_task(coro, **kwargs)
        try:
            self.call_soon_threadsafe(functools.partial(super().create_task, coro, **kwargs))
        except RuntimeError:  # loop closed: the link is closing
            coro.close()
        return None


def _loop_exception_handler(loop: asyncio.AbstractEventLoop, context: dict[str, Any]) -> None:
    # thymiodirect's tasks fail noisily once a node is dropped (KeyError in its refresh task);
    # the link reports the loss itself
    log.debug(
        "thymiodirect event loop: %s", context.get("message"), exc_info=context.get("exception")
    )


class _AsebaBackend(_Backend):
    """
    thymiodirect ``Connection`` over a :class:`_Stream`.

    Driven by an asyncio loop in a thread of the link's own.
    """

    def __init__(
        self,
        stream: _Stream,
        where: str,
        kind: str,
        deadline: float,
        timeout: float,
        *,
        node_id: int | None,
        refresh_period: float,
        stale_after: float,
        hint: str,
        watchdog: bool = True,
    ):
        try:
            from thymiodirect import Connection
        except ImportError as e:
            stream.release()
            raise ImportError(
                "kind='thymiodirect-*' needs thymiodirect: pip install thymiodirect"
            ) from e
        self.kind = kind
        self.where = where
        self.description = where
        self._stream = stream
        self._hint = hint
        self._stale_after = stale_after
        self._cond = threading.Condition()
        self._present: set[int] = set()
        self._node: int | None = None
        self._prox: list[int] | None = None
        self._last_sample = 0.0
        self._lost: str | None = None
        stream.on_lost = self._on_stream_lost

        self._loop = _ThreadSafeLoop()
        self._loop.set_exception_handler(_loop_exception_handler)
        started = threading.Event()
        self._loop_thread = threading.Thread(
            target=self._run_loop,
            args=(started,),
            name=f"ThymioLink-aseba-loop[{where}]",
            daemon=True,
        )
        self._loop_thread.start()
        started.wait()
        self._conn = None
        self._watchdog_addr: int | None = None
        try:
            self._conn = Connection(
                stream,
                refreshing_rate=refresh_period,
                refreshing_coverage={PROX_VAR},
                discover_rate=None,
                loop=self._loop,
            )
            self._conn.on_connection_changed = self._on_connection_changed
            self._conn.on_variables_received = self._on_variables_received
            self._conn.on_comm_error = lambda error: log.debug("%s: %s", where, error)
            self._handshake(node_id, deadline, timeout)
            if watchdog:
                self._load_watchdog()
        except BaseException:
            self.close()
            raise

    def _load_watchdog(self) -> None:
        """
        Load the watchdog: the robot zeroes its motors 0.5 s after the last command.

        Assemble :data:`~.aseba_vm.WATCHDOG_ASM` against the robot's own description
        (thymiodirect's assembler), load it and run it: from now on the robot zeroes its motors 0.5
        s after the last command, whatever happens to this computer.
        """
        from thymiodirect.assembler import Assembler

        from thymio_adapt.hardware.aseba_vm import WATCHDOG_ASM

        node = self._node
        remote = self._call_in_loop(lambda: self._conn.remote_nodes[node])
        bytecode = Assembler(remote, WATCHDOG_ASM).assemble()
        self._watchdog_addr = int(remote.var_total_size)  # wd_age: the first user variable
        try:
            self._conn.set_variables(node, self._watchdog_addr, [0])
            self._conn.set_bytecode(node, bytecode)
            self._conn.reset(node)
            self._conn.run(node)
        except OSError as e:
            raise RobotUnavailable(
                f"{self.description}: cannot load the watchdog program: {e}. {self._hint}."
            ) from None
        self.description += ", watchdog 0.5 s"

    # -- loop thread

    def _run_loop(self, started: threading.Event) -> None:
        loop = self._loop
        asyncio.set_event_loop(loop)
        loop.owner = threading.get_ident()
        started.set()
        try:
            loop.run_forever()
        finally:
            tasks = asyncio.all_tasks(loop)
            for task in tasks:
                task.cancel()
            if tasks:
                loop.run_until_complete(asyncio.gather(*tasks, return_exceptions=True))
            loop.close()

    def _call_in_loop(self, fn: Callable[[], Any], timeout: float = 2.0) -> Any:
        fut: concurrent.futures.Future = concurrent.futures.Future()

        def run() -> None:
            try:
                fut.set_result(fn())
            except BaseException as e:
                fut.set_exception(e)

        self._loop.call_soon_threadsafe(run)
        return fut.result(timeout)

    async def _on_connection_changed(self, node_id: int, connected: bool) -> None:
        with self._cond:
            if connected:
                self._present.add(node_id)
            else:
                self._present.discard(node_id)
                if node_id == self._node and self._lost is None:
                    self._lost = "the library dropped the node: no message from it for 3 s"
            self._cond.notify_all()

    async def _on_variables_received(self, node_id: int) -> None:
        if node_id != self._node or self._conn is None:
            return
        values = self._conn.remote_nodes[node_id].get_var_array(PROX_VAR)  # in the loop thread
        with self._cond:
            self._prox = [((v + 0x8000) & 0xFFFF) - 0x8000 for v in values]  # words are int16
            self._last_sample = time.monotonic()
            self._cond.notify_all()

    def _on_stream_lost(self, why: str) -> None:
        with self._cond:
            if self._lost is None:
                self._lost = f"connection lost ({why})"
            self._cond.notify_all()

    # -- connection

    def _handshake(self, node_id: int | None, deadline: float, timeout: float) -> None:
        assert self._conn is not None
        next_list = 0.0
        with self._cond:
            while True:
                now = time.monotonic()
                if self._lost is not None:
                    raise RobotUnavailable(
                        f"{self.where}: {self._lost} while connecting. {self._hint}."
                    )
                if self._node is None:
                    candidates = sorted(
                        self._present if node_id is None else self._present & {node_id}
                    )
                    if candidates:
                        self._node = candidates[0]
                        # thymiodirect polls the covered span; this reply becomes the first sample
                elif self._prox is not None:
                    break
                if now >= deadline:
                    raise RobotUnavailable(self._handshake_failure(node_id, timeout))
                if self._node is None and now >= next_list:
                    next_list = now + _LIST_NODES_EVERY
                    self._cond.release()
                    try:
                        self._conn.handshake()  # LIST_NODES; NODE_PRESENT triggers the description
                    except OSError as e:
                        raise RobotUnavailable(
                            f"{self.where}: cannot send: {e}. {self._hint}."
                        ) from None
                    finally:
                        self._cond.acquire()
                self._cond.wait(min(_POLL, max(0.0, deadline - now)))
        node = self._node
        names = self._call_in_loop(lambda: dict(self._conn.remote_nodes[node].var_offset))
        sizes = self._call_in_loop(lambda: dict(self._conn.remote_nodes[node].var_size))
        missing = [n for n in (PROX_VAR, LEFT_VAR, RIGHT_VAR) if n not in names]
        if missing or sizes.get(PROX_VAR) != N_PROX:
            raise RobotUnavailable(
                f"{self.where}: node {node} is not a Thymio II (variables {missing} missing "
                f"or {PROX_VAR} not of size {N_PROX})"
            )
        self._left = names[LEFT_VAR]
        self._right = names[RIGHT_VAR]
        self.description = f"{self.where}, node {node}"

    def _handshake_failure(self, node_id: int | None, timeout: float) -> str:
        try:
            seen = sorted(self._call_in_loop(lambda: list(self._conn.remote_nodes), 0.5))
        except Exception:
            seen = []
        if node_id is not None and (self._present or seen):
            return (
                f"{self.where}: no node {node_id} within {timeout:g} s; nodes that answered: "
                f"{sorted(self._present | set(seen))} (pass node_id=None for the first one)."
            )
        if self._node is not None:
            return (
                f"{self.where}: node {self._node} answered but sent no {PROX_VAR} within "
                f"{timeout:g} s (robot busy or link too slow; try a larger timeout). {self._hint}."
            )
        if seen:
            return (
                f"{self.where}: node(s) {seen} announced themselves but their description did not "
                f"complete within {timeout:g} s (try a larger timeout). {self._hint}."
            )
        return (
            f"{self.where}: connected, but no Thymio answered the Aseba LIST_NODES request within "
            f"{timeout:g} s (robot switched off or out of radio range, or not an Aseba endpoint). "
            f"{self._hint}."
        )

    # -- I/O

    def read_proximity(self) -> list[float]:
        with self._cond:
            if self._lost is not None:
                raise RobotUnavailable(f"{self.description}: {self._lost}. {self._hint}.")
            age = time.monotonic() - self._last_sample
            if age > self._stale_after:
                raise RobotUnavailable(
                    f"{self.description}: no {PROX_VAR} from the robot for {age:.1f} s "
                    f"(switched off, out of range or hung?). {self._hint}."
                )
            assert self._prox is not None
            return list(self._prox)

    def write_targets(self, left: int, right: int) -> None:
        assert self._conn is not None and self._node is not None
        with self._cond:
            lost = self._lost
        if lost is not None:
            raise RobotUnavailable(f"{self.description}: {lost}. {self._hint}.")
        try:
            if self._watchdog_addr is not None:  # a command: the robot's watchdog starts again
                self._conn.set_variables(self._node, self._watchdog_addr, [0])
            if self._right == self._left + 1:  # one message, both wheels at once
                self._conn.set_variables(self._node, self._left, [left & 0xFFFF, right & 0xFFFF])
            else:
                self._conn.set_variables(self._node, self._left, [left & 0xFFFF])
                self._conn.set_variables(self._node, self._right, [right & 0xFFFF])
        except OSError as e:
            raise RobotUnavailable(
                f"{self.description}: cannot send the wheel targets: {e}. {self._hint}."
            ) from None

    def close(self) -> None:
        conn = self._conn
        if conn is not None:
            conn.shutdown()  # its tasks end, its input thread ends at the next read
        self._stream.close()
        if conn is not None:
            conn.input_thread.join(1.0 + 2 * _POLL)
            if conn.input_thread.is_alive():
                log.warning("%s: thymiodirect input thread did not stop", self.where)
        if self._loop_thread.is_alive():
            try:
                self._loop.call_soon_threadsafe(self._loop.stop)
            except RuntimeError:
                pass
            self._loop_thread.join(2.0)
        self._stream.release()


class _TDMTransport:
    """
    Drop-in for ``tdmclient.TDMConnection`` over a :class:`_Stream`.

    Packets with a uint32 little-endian length prefix on TCP, with an input thread that ends on
    :meth:`close`.
    """

    def __init__(self, stream: _Stream):
        self.stream = stream
        self._queue: queue.Queue[bytes] = queue.Queue()
        self._out = threading.Lock()
        self.comm_error: str | None = None
        self.on_comm_error = None
        self._thread = threading.Thread(
            target=self._run, name=f"ThymioLink-tdm-input[{stream.where}]", daemon=True
        )
        self._thread.start()

    def _run(self) -> None:
        while True:
            try:
                length = int.from_bytes(self.stream.read(4), "little")
                packet = self.stream.read(length) if length else b""
            except TimeoutError:  # _StreamClosed: closed or lost
                return
            self._queue.put(packet)

    def send_packet(self, packet: bytes) -> None:
        with self._out:
            self.stream.write(len(packet).to_bytes(4, "little") + packet)

    def receive_packet(self) -> bytes | None:
        try:
            return self._queue.get_nowait()
        except queue.Empty:
            return None

    def request_shutdown(self, on_terminated: Callable[[], None] | None = None) -> None:
        self.close()
        if on_terminated is not None:
            on_terminated()

    def close(self) -> None:
        self.stream.close()
        if self._thread is not threading.current_thread():
            self._thread.join(1.0 + 2 * _POLL)
        self.stream.release()


class _TDMBackend(_Backend):
    """
    tdmclient's ``ClientAsync`` state machine.

    Pumped by the link with deadlines (its coroutines wait without time-out).
    """

    kind = "tdm"

    def __init__(
        self,
        stream: _Stream,
        where: str,
        deadline: float,
        timeout: float,
        *,
        node_id: str | None,
        robot_name: str | None,
        password: str | None,
        watchdog: bool = True,
    ):
        try:
            from tdmclient import ClientAsync, ThymioFB
        except ImportError as e:
            stream.release()
            raise ImportError("kind='tdm' needs tdmclient: pip install tdmclient") from e
        self.FB = ThymioFB
        self.where = where
        self.description = where
        self._transport = _TDMTransport(stream)
        self._node = None
        self._locked = False
        self._write_error: str | None = None
        self._watchdog = False
        try:
            try:
                self._client = ClientAsync(
                    tdm_transport=self._transport, password=password
                )  # sends handshake
            except OSError as e:
                raise RobotUnavailable(
                    f"{where}: cannot send the TDM handshake: {e}. {_TDM_HINT}."
                ) from None
            self._connect(node_id, robot_name, deadline, timeout)
            if watchdog:
                self._load_watchdog(deadline, timeout)
        except BaseException:
            self._transport.close()
            raise

    def _pump(self) -> None:
        if self._transport.stream.lost is not None:
            raise RobotUnavailable(
                f"{self.description}: connection to the TDM lost "
                f"({self._transport.stream.lost}). {_TDM_HINT}."
            )
        try:
            self._client.process_waiting_messages()
        except RobotUnavailable:
            raise
        except Exception as e:
            raise RobotUnavailable(
                f"{self.description}: bad message from the TDM: {e!r}"
            ) from None

    def _pump_until(self, done: Callable[[], bool], deadline: float) -> bool:
        while True:
            self._pump()
            if done():
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.01)

    def _request(self, send: Callable[..., None], deadline: float) -> tuple[bool, Any]:
        result: list[Any] = []
        send(request_id_notify=result.append)
        ok = self._pump_until(lambda: bool(result), deadline)
        return ok, (result[0] if result else None)

    def _error_text(self, result: Any) -> str:
        code = result.get("error_code") if isinstance(result, dict) else None
        return self.FB.ERROR_MSG_DICT.get(code, str(result))

    def _connect(
        self, node_id: str | None, robot_name: str | None, deadline: float, timeout: float
    ) -> None:
        FB = self.FB

        def matching() -> list[Any]:
            return list(
                self._client.filter_nodes(
                    self._client.nodes, node_id=node_id, node_name=robot_name
                )
            )

        def available() -> bool:
            return any(n.status == FB.NODE_STATUS_AVAILABLE for n in matching())

        if not self._pump_until(available, deadline):
            nodes = [(n.props.get("name"), n.id_str, n.status) for n in self._client.nodes]
            if not nodes:
                what = (
                    "the TDM did not answer the handshake"
                    if self._client.protocol_version is None
                    else "the TDM lists no robot"
                )
                raise RobotUnavailable(f"{self.where}: {what} within {timeout:g} s. {_TDM_HINT}.")
            busy = [n for n in matching() if n.status == FB.NODE_STATUS_BUSY]
            if busy:
                raise RobotUnavailable(
                    f"{self.where}: robot {busy[0].props.get('name')!r} is locked by another "
                    "client of the TDM (Thymio Suite, another program): release it and retry."
                )
            raise RobotUnavailable(
                f"{self.where}: no available robot matching node_id={node_id!r}, "
                f"robot_name={robot_name!r} within {timeout:g} s; the TDM lists "
                f"(name, id, status): {nodes}."
            )
        node = next(n for n in matching() if n.status == FB.NODE_STATUS_AVAILABLE)
        self._node = node
        self.description = f"{self.where}, robot {node.props.get('name')!r} ({node.id_str})"
        ok, result = self._request(node.send_lock_node, deadline)
        if not ok:
            raise RobotUnavailable(
                f"{self.description}: the TDM did not confirm the lock within {timeout:g} s."
            )
        if result is not None:
            raise RobotUnavailable(
                f"{self.description}: the TDM refused to lock the robot: "
                f"{self._error_text(result)}."
            )
        self._locked = True
        ok, result = self._request(
            functools.partial(node.watch_node, FB.WATCHABLE_INFO_VARIABLES), deadline
        )
        if not ok or result is not None:
            raise RobotUnavailable(
                f"{self.description}: watching the robot's variables failed: "
                f"{'time-out' if not ok else self._error_text(result)}."
            )
        if not self._pump_until(lambda: PROX_VAR in node.var, deadline):
            raise RobotUnavailable(
                f"{self.description}: the TDM sent no {PROX_VAR} within {timeout:g} s."
            )

    def _load_watchdog(self, deadline: float, timeout: float) -> None:
        """
        Load the watchdog: the robot zeroes its motors 0.5 s after the last command.

        Compile and load :data:`~.aseba_vm.WATCHDOG_SOURCE` on the locked robot (the TDM compiles
        it), then run it: from now on the robot zeroes its motors 0.5 s after the last command,
        whatever happens to this computer or the TDM.
        """
        from thymio_adapt.hardware.aseba_vm import WATCHDOG_SOURCE

        node = self._node
        ok, result = self._request(
            functools.partial(node.send_program, WATCHDOG_SOURCE, True), deadline
        )
        if not ok:
            raise RobotUnavailable(
                f"{self.description}: the TDM sent no compilation result for the watchdog "
                f"program within {timeout:g} s."
            )
        if result is not None:
            where = (
                f" (line {result.get('error_line')})"
                if isinstance(result, dict) and "error_line" in result
                else ""
            )
            what = (
                result.get("error_msg")
                if isinstance(result, dict) and "error_msg" in result
                else self._error_text(result)
            )
            raise RobotUnavailable(
                f"{self.description}: the TDM could not compile the watchdog program: "
                f"{what}{where}."
            )
        ok, result = self._request(
            functools.partial(node.set_vm_execution_state, self.FB.VM_EXECUTION_STATE_COMMAND_RUN),
            deadline,
        )
        if not ok or result is not None:
            raise RobotUnavailable(
                f"{self.description}: starting the watchdog program failed: "
                f"{'time-out' if not ok else self._error_text(result)}."
            )
        self._watchdog = True
        self.description += ", watchdog 0.5 s"

    def _check_node(self) -> None:
        if self._node.status in (self.FB.NODE_STATUS_DISCONNECTED, self.FB.NODE_STATUS_UNKNOWN):
            raise RobotUnavailable(
                f"{self.description}: the TDM reports the robot disconnected. {_TDM_HINT}."
            )
        if self._write_error is not None:
            err, self._write_error = self._write_error, None
            raise RobotUnavailable(f"{self.description}: setting the wheel targets failed: {err}.")

    def read_proximity(self) -> list[float]:
        self._pump()
        self._check_node()
        values = self._node.var[PROX_VAR]
        return [float(v) for v in values]

    def _on_write_result(self, result: Any) -> None:
        if result is not None:
            self._write_error = self._error_text(result)

    def write_targets(self, left: int, right: int) -> None:
        self._pump()
        self._check_node()
        try:
            if self._watchdog:  # a command: the robot's watchdog starts again (before the targets)
                from thymio_adapt.hardware.aseba_vm import WATCHDOG_VARIABLE

                self._node.send_set_variables(
                    {WATCHDOG_VARIABLE: [0]}, request_id_notify=self._on_write_result
                )
            self._node.send_set_variables(
                {LEFT_VAR: [left], RIGHT_VAR: [right]}, request_id_notify=self._on_write_result
            )
        except OSError as e:
            raise RobotUnavailable(
                f"{self.description}: cannot send the wheel targets: {e}. {_TDM_HINT}."
            ) from None

    def close(self) -> None:
        try:
            if self._locked and self._transport.stream.lost is None:
                # wait (briefly) for the unlock: the TDM then has processed the final stop too
                self._request(self._node.send_unlock_node, time.monotonic() + 1.0)
        except Exception as e:
            log.debug("%s: unlock on close failed: %s", self.description, e)
        finally:
            self._locked = False
            self._transport.close()
            self._client.tdm = None
