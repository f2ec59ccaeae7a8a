"""
The HAL node's link to one real Thymio II: read ``prox.horizontal``, write the wheel targets.

Open one with :func:`connect`; it returns a :class:`ThymioLink` or raises
:class:`RobotUnavailable` within ``timeout`` seconds (it never hangs: every connect, read and write
is bounded). Backends (``kind``):

=======================  ==========================================================================
kind                     what it reaches
=======================  ==========================================================================
``thymiodirect-serial``  a robot on USB (cable or wireless dongle): ``thymiodirect`` speaking the
                         Aseba binary protocol on the serial port ``serial_port`` (default: the
                         first ``/dev/ttyACM*``). Thymio Suite / the TDM must not hold the port.
``thymiodirect-tcp``     an Aseba node behind a TCP switch (asebaswitch, the Thymio simulator,
                         :mod:`~thymio_adapt.hardware.fake_thymio`) at ``host:port`` (default port
                         33333).
``tdm``                  a robot managed by the Thymio Device Manager (what Thymio Suite runs),
                         through ``tdmclient`` over the TDM's TCP port (default 8596): the node is
                         locked for this program and its variables watched.
``thymiodirect``         ``-serial`` when ``serial_port`` is given or ``port`` is not, else
                         ``-tcp``.
=======================  ==========================================================================

Both client libraries are used unmodified, but not their blocking helpers (``thymiodirect.Thymio.
connect`` and tdmclient's coroutines wait forever): the backends drive their protocol objects
(``thymiodirect.Connection``, ``tdmclient.ClientAsync``) over the link's own socket / serial stream
(:mod:`.link_streams`), which has connect and read time-outs and ends their input threads on
:meth:`ThymioLink.close`.

Data flow. thymiodirect (:mod:`.link_aseba`): the library polls ``prox.horizontal``
(GET_VARIABLES) every ``refresh_period`` s; each reply lands in the link's cache, and
:meth:`ThymioLink.read_proximity` returns the latest sample without waiting, or raises
:class:`RobotUnavailable` if the robot has not answered for ``stale_after`` s (default
``timeout``) or the library dropped the node (3 s of silence). A wheel write is one SET_VARIABLES
covering both targets (adjacent on a Thymio II). tdm (:mod:`.link_tdm`): the TDM pushes variable
changes; reads process the queued packets and return the cached value (the TDM sends nothing while
values stay constant, so only a lost connection or a node reported disconnected is detected);
writes are SET_VARIABLES requests whose result is checked on later calls.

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

This module is the public face (:func:`connect`, :class:`ThymioLink`, :func:`clip_target`,
:data:`KINDS`, :class:`RobotUnavailable`); the pieces live in ``link_*`` modules next to it.
"""

from __future__ import annotations

import logging
import math
import threading
import time

import numpy as np

from thymio_adapt.hardware.link_aseba import AsebaBackend
from thymio_adapt.hardware.link_backend import Backend, N_PROX
from thymio_adapt.hardware.link_errors import (
    ASEBA_TCP_HINT,
    RobotUnavailable,
    SERIAL_HINT,
    TDM_HINT,
)
from thymio_adapt.hardware.link_streams import open_serial, open_tcp
from thymio_adapt.hardware.link_tdm import TDMBackend
from thymio_adapt.robots.thymio import MAX_SPEED_UNITS

__all__ = ["KINDS", "RobotUnavailable", "ThymioLink", "clip_target", "connect"]

log = logging.getLogger(__name__)

MAX_TARGET = int(MAX_SPEED_UNITS)
DEFAULT_ASEBA_TCP_PORT = 33333
DEFAULT_TDM_PORT = 8596
KINDS = ("thymiodirect", "thymiodirect-serial", "thymiodirect-tcp", "tdm")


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

    def __init__(self, backend: "Backend"):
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
        stream, where = open_serial(serial_port, timeout)
        backend: Backend = AsebaBackend(
            stream,
            f"thymiodirect serial {where}",
            kind,
            deadline,
            timeout,
            node_id=_aseba_node_id(node_id),
            refresh_period=refresh_period,
            stale_after=stale,
            hint=SERIAL_HINT,
            watchdog=watchdog,
        )
    elif kind == "thymiodirect-tcp":
        p = DEFAULT_ASEBA_TCP_PORT if port is None else port
        stream = open_tcp(
            host, p, deadline, timeout, "an Aseba TCP switch / Thymio simulator", ASEBA_TCP_HINT
        )
        backend = AsebaBackend(
            stream,
            f"thymiodirect tcp {host}:{p}",
            kind,
            deadline,
            timeout,
            node_id=_aseba_node_id(node_id),
            refresh_period=refresh_period,
            stale_after=stale,
            hint=ASEBA_TCP_HINT,
            watchdog=watchdog,
        )
    else:
        p = DEFAULT_TDM_PORT if port is None else port
        stream = open_tcp(host, p, deadline, timeout, "a Thymio Device Manager", TDM_HINT)
        backend = TDMBackend(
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


def _aseba_node_id(node_id: int | str | None) -> int | None:
    if node_id is None:
        return None
    try:
        return int(node_id)
    except (TypeError, ValueError):
        raise ValueError(
            f"node_id for thymiodirect must be an int (Aseba node id), not {node_id!r}"
        ) from None
