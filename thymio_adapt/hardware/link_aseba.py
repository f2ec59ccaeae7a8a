"""
The thymiodirect backend: the Aseba binary protocol over a serial port or TCP.

:class:`AsebaBackend` drives thymiodirect's ``Connection`` over a
:class:`~.link_streams.Stream`, with an asyncio loop in a thread of its own: it discovers the
node, caches each polled ``prox.horizontal`` with its arrival time (reads are stale after
``stale_after`` s), loads the robot-side watchdog and writes the wheel targets.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import functools
import logging
import threading
import time
from typing import Any, Callable

from thymio_adapt.hardware.link_backend import Backend, LEFT_VAR, N_PROX, PROX_VAR, RIGHT_VAR
from thymio_adapt.hardware.link_errors import RobotUnavailable
from thymio_adapt.hardware.link_streams import POLL, Stream

# the public module's logger: the whole link logs under one name
log = logging.getLogger("thymio_adapt.hardware.thymio_link")

_LIST_NODES_EVERY = 1.0  # s: LIST_NODES is re-sent while no node has answered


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


class AsebaBackend(Backend):
    """
    thymiodirect ``Connection`` over a :class:`Stream`.

    Driven by an asyncio loop in a thread of the link's own.
    """

    def __init__(
        self,
        stream: Stream,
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
                self._cond.wait(min(POLL, max(0.0, deadline - now)))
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
            conn.input_thread.join(1.0 + 2 * POLL)
            if conn.input_thread.is_alive():
                log.warning("%s: thymiodirect input thread did not stop", self.where)
        if self._loop_thread.is_alive():
            try:
                self._loop.call_soon_threadsafe(self._loop.stop)
            except RuntimeError:
                pass
            self._loop_thread.join(2.0)
        self._stream.release()
