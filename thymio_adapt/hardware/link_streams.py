"""
Byte streams with time-outs (TCP socket or serial port) under the client libraries.

thymiodirect and tdmclient read and write through a :class:`Stream`: every read polls every
``POLL`` s, so :meth:`Stream.close` ends the libraries' input threads promptly, and a lost
connection is recorded (:attr:`Stream.lost`) instead of blocking. :func:`open_tcp` and
:func:`open_serial` open one within the connection's deadline, or raise
:class:`~.link_errors.RobotUnavailable`.
"""

from __future__ import annotations

import io
import logging
import socket
import threading
import time
from typing import Callable

from thymio_adapt.hardware.link_errors import RobotUnavailable, SERIAL_HINT

# the public module's logger: the whole link logs under one name
log = logging.getLogger("thymio_adapt.hardware.thymio_link")

POLL = 0.05  # s: granularity of blocking reads (how fast close() ends the input threads)


class StreamClosed(TimeoutError):
    """
    Raised by a stream's read once it is closed or lost.

    A TimeoutError, so that thymiodirect's input thread (which ignores those and re-checks its
    running flag) ends.
    """


class Stream(io.RawIOBase):
    """
    A byte stream (TCP socket or serial port) whose ``read(n)`` returns exactly ``n`` bytes.

    Polling every ``POLL`` s so that :meth:`close` ends a blocked reader promptly; end of stream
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
                raise StreamClosed(self.lost or "stream closed")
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
        Stop readers (they return within ``POLL`` s).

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


def open_tcp(
    host: str, port: int, deadline: float, timeout: float, what: str, hint: str
) -> Stream:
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
    sock.settimeout(POLL)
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
        sock.settimeout(max(POLL, timeout))
        try:
            sock.sendall(b)
        finally:
            sock.settimeout(POLL)

    def interrupt() -> None:
        sock.shutdown(socket.SHUT_RDWR)

    return Stream(recv, send, interrupt, sock.close, f"TCP {where}")


def open_serial(serial_port: str | None, timeout: float) -> tuple[Stream, str]:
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
                f"cannot list serial ports: {e}. {SERIAL_HINT}; or pass serial_port=..."
            ) from None
        if not ports:
            raise RobotUnavailable(
                "no Thymio serial port found (tried /dev/ttyACM* and the like). "
                + SERIAL_HINT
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
            serial_port, timeout=POLL, write_timeout=max(POLL, timeout), exclusive=True
        )
    except (serial.SerialException, OSError, ValueError) as e:
        raise RobotUnavailable(
            f"cannot open serial port {serial_port} (tried serial {serial_port}): {e}. "
            f"{SERIAL_HINT}."
        ) from None

    def recv(n: int) -> bytes | None:
        return ser.read(n) or None

    def send(b: bytes) -> None:
        ser.write(b)
        ser.flush()

    def interrupt() -> None:
        if hasattr(ser, "cancel_read"):
            ser.cancel_read()

    return Stream(recv, send, interrupt, ser.close, f"serial {serial_port}"), serial_port
