"""
One client connection of the fake robot: a TCP socket, or the master end of a pseudo-terminal.

:class:`ClientConn` serialises sends (replies and pushes come from two threads); :class:`PtyEnd`
gives a pseudo-terminal the socket methods it uses, so the fake serves a "serial port" like a
socket.
"""

from __future__ import annotations

import errno
import os
import select
import socket
import threading
from typing import Any

POLL = 0.05  # seconds: how often blocked server threads look at the stop flag


class ClientConn:
    """One accepted client: its socket, a send lock (replies and pushes come from two threads)."""

    def __init__(self, sock: Any, peer: Any, index: int, is_pty: bool = False):
        self.sock = sock
        self.peer = peer
        self.index = index
        self.is_pty = is_pty
        self.send_lock = threading.Lock()
        self.thread: threading.Thread | None = None
        self.alive = True
        self.state: dict[str, Any] = {}

    def send(self, data: bytes) -> None:
        with self.send_lock:
            if not self.alive:
                return
            try:
                self.sock.sendall(data)
            except OSError:
                self.alive = False


class PtyEnd:
    """
    The master side of a pseudo-terminal with the socket methods :class:`ClientConn` uses.

    Writes never block (bytes nobody reads are dropped, like on a serial line); the slave stays
    open here, so that clients may open and close the port at will.
    """

    def __init__(self) -> None:
        import tty

        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)
        self._closed = False

    def recv(self, n: int) -> bytes:
        if self._closed:
            raise OSError(errno.EBADF, "pty closed")
        ready, _, _ = select.select([self.master], [], [], POLL)
        if not ready:
            raise socket.timeout()
        try:
            return os.read(self.master, n)
        except BlockingIOError:
            raise socket.timeout() from None

    def sendall(self, data: bytes) -> None:
        view = memoryview(data)
        while view and not self._closed:
            try:
                view = view[os.write(self.master, view):]
            except BlockingIOError:
                return  # nobody reads the port: drop, like a serial line

    def shutdown(self, how: int) -> None:
        self._closed = True

    def close(self) -> None:
        self._closed = True
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass
