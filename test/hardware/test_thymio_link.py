"""ThymioLink through the real, unmodified client libraries against FakeThymio (127.0.0.1 only)."""

from __future__ import annotations

import asyncio
import glob
import socket
import sys
import threading
import time

import numpy as np
import pytest

pytest.importorskip(
    "thymiodirect", reason="the robot link needs thymiodirect (pip install thymiodirect)"
)

from thymio_adapt.hardware.fake_thymio import FakeThymio  # noqa: E402
from thymio_adapt.hardware.thymio_link import (  # noqa: E402
    KINDS,
    RobotUnavailable,
    ThymioLink,
    clip_target,
    connect,
)

PROX = [0, 120, 2300, 4500, 7, 1000, 3999]


def wait_until(predicate, timeout: float = 2.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.01)
    return predicate()


def free_port() -> int:
    """Return a loopback port with nothing listening (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def no_thread_leak():
    before = set(threading.enumerate())
    yield
    assert wait_until(
        lambda: not (set(threading.enumerate()) - before), 3.0
    ), f"threads left running: {[t.name for t in set(threading.enumerate()) - before]}"


@pytest.fixture(params=["aseba", "tdm"])
def protocol(request):
    if request.param == "tdm":
        pytest.importorskip("tdmclient")
    return request.param


@pytest.fixture
def fake(protocol, no_thread_leak):
    with FakeThymio(protocol=protocol, proximity=PROX) as f:
        yield f
    assert not f.threads


@pytest.fixture
def link(fake, protocol):
    kind = "thymiodirect-tcp" if protocol == "aseba" else "tdm"
    with connect(kind, port=fake.port, timeout=3.0) as lnk:
        yield lnk


# ------------------------------------------------------------------------------------------------
# through the link, both backends


def test_reads_the_fakes_proximity_and_follows_changes(link, fake):
    prox = link.read_proximity()
    assert isinstance(prox, np.ndarray) and prox.shape == (7,) and prox.dtype == float
    assert prox.tolist() == PROX
    new = [4000, 3000, 2000, 1000, 500, 250, 1]
    fake.set_proximity(new)
    assert wait_until(lambda: link.read_proximity().tolist() == new, 2.0)


def test_wheel_targets_reach_the_fake_clipped_and_rounded(link, fake):
    assert link.set_wheel_targets(123.4, -77.6) == (123, -78)
    assert fake.wait_for(lambda f: f.motor_targets == (123, -78))
    assert link.set_wheel_targets(900, -1e9) == (500, -500)
    assert fake.wait_for(lambda f: f.motor_targets == (500, -500))
    assert link.set_wheel_targets(float("nan"), float("inf")) == (0, 500)
    assert fake.wait_for(lambda f: f.motor_targets == (0, 500))
    assert link.last_targets == (0, 500)
    names = {w.name for w in fake.writes}
    assert names == {
        "motor.left.target",
        "motor.right.target",
    }, "the link writes the wheel targets only"
    assert all(-500 <= w.values[0] <= 500 for w in fake.writes)


def test_close_stops_the_motors_and_is_idempotent(fake, protocol):
    kind = "thymiodirect-tcp" if protocol == "aseba" else "tdm"
    lnk = connect(kind, port=fake.port, timeout=3.0)
    lnk.set_wheel_targets(250, -250)
    assert fake.wait_for(lambda f: f.motor_targets == (250, -250))
    lnk.close()
    # the stop is sent (and, on TCP, delivered before the connection's end) by close()
    assert fake.wait_for(lambda f: f.motor_targets == (0, 0), 1.0), "close() must stop the motors"
    assert fake.writes[-1].values == (0,)
    lnk.close()
    assert lnk.closed
    with pytest.raises(RuntimeError, match="closed"):
        lnk.read_proximity()
    with pytest.raises(RuntimeError, match="closed"):
        lnk.set_wheel_targets(1, 1)
    assert fake.wait_for(lambda f: f.connection_count == 0)


def test_context_manager_stops_and_stop_sends_zero(fake, protocol):
    kind = "thymiodirect-tcp" if protocol == "aseba" else "tdm"
    with connect(kind, port=fake.port, timeout=3.0) as lnk:
        lnk.set_wheel_targets(-100, 100)
        assert fake.wait_for(lambda f: f.motor_targets == (-100, 100))
        lnk.stop()
        assert fake.wait_for(lambda f: f.motor_targets == (0, 0))
        lnk.set_wheel_targets(42, 42)
        assert fake.wait_for(lambda f: f.motor_targets == (42, 42))
    assert fake.wait_for(lambda f: f.motor_targets == (0, 0), 1.0)


def test_concurrent_reads_and_writes_from_threads(link, fake):
    errors: list[BaseException] = []
    stop = threading.Event()
    done = [0, 0, 0]  # calls made by each thread: they overlap while all go on

    def reader():
        try:
            while not stop.is_set():
                assert link.read_proximity().shape == (7,)
                done[0] += 1
        except BaseException as e:  # pragma: no cover - reported below
            errors.append(e)

    def writer(sign):
        try:
            i = 0
            while not stop.is_set():
                link.set_wheel_targets(sign * (i % 500), -sign * (i % 500))
                i += 1
                done[1 if sign > 0 else 2] = i
                time.sleep(0.001)
        except BaseException as e:  # pragma: no cover
            errors.append(e)

    threads = [
        threading.Thread(target=reader),
        threading.Thread(target=writer, args=(1,)),
        threading.Thread(target=writer, args=(-1,)),
    ]
    for t in threads:
        t.start()
    # until each thread made 100 calls while the others ran (not a time: a loaded machine runs
    # fewer calls per second)
    assert wait_until(lambda: min(done) >= 100 or errors, 30.0), f"calls made: {done}"
    stop.set()
    for t in threads:
        t.join(5)
    assert not errors
    assert not any(t.is_alive() for t in threads)
    link.set_wheel_targets(7, -7)
    assert fake.wait_for(lambda f: f.motor_targets == (7, -7))


def test_robot_disappearing_raises_robot_unavailable(fake, protocol):
    kind = "thymiodirect-tcp" if protocol == "aseba" else "tdm"
    lnk = connect(kind, port=fake.port, timeout=3.0)
    fake.stop()  # connection closed by the robot's side
    t0 = time.monotonic()

    def raises() -> bool:
        try:
            lnk.read_proximity()
            lnk.set_wheel_targets(10, 10)
        except RobotUnavailable:
            return True
        return False

    assert wait_until(raises, 2.0)
    assert time.monotonic() - t0 < 2.0
    lnk.close()  # must not raise although the motors cannot be stopped any more
    assert lnk.closed


# ------------------------------------------------------------------------------------------------
# failures: never hang


@pytest.mark.parametrize("kind", ["thymiodirect-tcp", "tdm"])
def test_nothing_listening_raises_within_the_timeout(kind, no_thread_leak):
    port = free_port()
    t0 = time.monotonic()
    with pytest.raises(RobotUnavailable) as info:
        connect(kind, host="127.0.0.1", port=port, timeout=1.0)
    assert time.monotonic() - t0 < 1.0 + 2.0
    assert f"127.0.0.1:{port}" in str(info.value)
    assert "refused" in str(info.value)


@pytest.mark.parametrize("protocol_", ["aseba", "tdm"])
def test_silent_endpoint_times_out(protocol_, no_thread_leak):
    if protocol_ == "tdm":
        pytest.importorskip("tdmclient")
    kind = "thymiodirect-tcp" if protocol_ == "aseba" else "tdm"
    with FakeThymio(protocol=protocol_, responsive=False) as fake:
        t0 = time.monotonic()
        with pytest.raises(RobotUnavailable) as info:
            connect(kind, port=fake.port, timeout=1.0)
        elapsed = time.monotonic() - t0
        assert 0.9 < elapsed < 1.0 + 2.0
        assert f"127.0.0.1:{fake.port}" in str(info.value)
        assert fake.wait_for(
            lambda f: f.connection_count == 0
        ), "a failed connect must not leave its socket open"


def test_robot_that_stops_answering_is_reported_by_reads(no_thread_leak):
    with FakeThymio(proximity=PROX) as fake:
        with connect("thymiodirect-tcp", port=fake.port, timeout=1.0) as lnk:
            assert lnk.read_proximity().tolist() == PROX
            fake.responsive = False  # hung robot: the connection stays, nothing answers
            t0 = time.monotonic()
            assert wait_until(lambda: _raises(lnk.read_proximity), 3.0)
            assert time.monotonic() - t0 < 1.0 + 1.0
            with pytest.raises(RobotUnavailable, match="no prox.horizontal"):
                lnk.read_proximity()


def _raises(fn) -> bool:
    try:
        fn()
    except RobotUnavailable:
        return True
    return False


def test_missing_serial_port_raises_quickly(no_thread_leak):
    t0 = time.monotonic()
    with pytest.raises(RobotUnavailable) as info:
        connect(
            "thymiodirect-serial", serial_port="/dev/ttyACM-thymio-does-not-exist", timeout=5.0
        )
    assert time.monotonic() - t0 < 1.0
    assert "/dev/ttyACM-thymio-does-not-exist" in str(info.value)
    # kind "thymiodirect" with a serial port goes to the serial backend
    with pytest.raises(RobotUnavailable, match="serial"):
        connect("thymiodirect", serial_port="/dev/ttyACM-thymio-does-not-exist")


@pytest.mark.skipif(
    bool(glob.glob("/dev/ttyACM*")) or not sys.platform.startswith("linux"),
    reason="auto-detection would find a real robot here",
)
def test_default_kind_without_a_serial_port_raises(no_thread_leak):
    t0 = time.monotonic()
    with pytest.raises(RobotUnavailable, match="no Thymio serial port found"):
        connect()  # kind "thymiodirect" without port: the first /dev/ttyACM*
    assert time.monotonic() - t0 < 1.0


@pytest.mark.skipif(not hasattr(__import__("os"), "openpty"), reason="needs pseudo-terminals")
def test_serial_backend_through_pyserial_on_a_pty(no_thread_leak):
    with FakeThymio(proximity=PROX, serial=True) as fake:
        port = fake.serial_port
        with connect("thymiodirect", serial_port=port, timeout=3.0) as lnk:
            assert lnk.kind == "thymiodirect-serial" and port in lnk.description
            assert lnk.read_proximity().tolist() == PROX
            fake.set_proximity([5] * 7)
            assert wait_until(lambda: lnk.read_proximity().tolist() == [5] * 7)
            lnk.set_wheel_targets(-499.6, 321)
            assert fake.wait_for(lambda f: f.motor_targets == (-500, 321))
            t0 = time.monotonic()
            with pytest.raises(RobotUnavailable, match=port):  # the port is held exclusively
                connect("thymiodirect-serial", serial_port=port, timeout=3.0)
            assert time.monotonic() - t0 < 1.0
        assert fake.wait_for(lambda f: f.motor_targets == (0, 0), 1.0)
        with connect("thymiodirect-serial", serial_port=port, timeout=3.0) as again:  # released
            assert again.read_proximity().tolist() == [5] * 7


def test_wrong_node_id_lists_the_nodes_that_answered(no_thread_leak):
    with FakeThymio(node_id=1234) as fake:
        with pytest.raises(RobotUnavailable, match=r"no node 99 .*\[1234\]"):
            connect("thymiodirect-tcp", port=fake.port, node_id=99, timeout=1.0)
        with connect("thymiodirect", port=fake.port, node_id=1234, timeout=2.0) as lnk:
            assert lnk.kind == "thymiodirect-tcp" and "node 1234" in lnk.description


def test_bad_arguments():
    with pytest.raises(ValueError, match="unknown Thymio link kind"):
        connect("bluetooth")
    assert "tdm" in KINDS and "thymiodirect-serial" in KINDS
    assert [clip_target(v) for v in (-501, -0.4, 0.6, 499.5, 1e6, float("nan"))] == [
        -500,
        0,
        1,
        500,
        500,
        0,
    ]
    assert issubclass(RobotUnavailable, RuntimeError) and ThymioLink.__enter__


# ------------------------------------------------------------------------------------------------
# the fake itself, with the libraries' own high-level APIs


def test_fake_serves_thymiodirects_own_thymio_class(no_thread_leak):
    from thymiodirect import Thymio

    with FakeThymio(proximity=PROX) as fake:
        # its loop only sees received messages when it wakes up: discover often, for a fast test
        th = Thymio(
            use_tcp=True,
            host="127.0.0.1",
            tcp_port=fake.port,
            loop=asyncio.new_event_loop(),
            refreshing_coverage={"prox.horizontal"},
            discover_rate=0.1,
        )
        connector = threading.Thread(
            target=th.connect, daemon=True
        )  # Thymio.connect has no time-out
        connector.start()
        connector.join(5.0)
        assert not connector.is_alive()
        node = th.first_node()
        assert node == fake.node_id
        assert (
            len(th.variables(node)) == len(fake.variable_names)
            and th.variable_size(node, "prox.horizontal") == 7
        )
        assert wait_until(lambda: th[node]["prox.horizontal"] == PROX)
        th[node]["motor.left.target"] = -321
        th[node]["motor.right.target"] = 123
        assert fake.wait_for(lambda f: f.motor_targets == (-321, 123))
        assert fake.get_variable("motor.left.speed") == [-321]
        connection = th.thymio_proxy.connection
        connection.shutdown()  # its refresh task sends once more, then stops the library's loop
        th.thread.join(3.0)
        assert not th.thread.is_alive()
        connection.io.socket.shutdown(
            socket.SHUT_RDWR
        )  # its input thread waits in recv(): wake it
        connection.input_thread.join(2.0)
        assert not connection.input_thread.is_alive()
    loop = th.thymio_proxy.loop  # stopped by the library on shutdown; end its tasks quietly
    for task in asyncio.all_tasks(loop):
        task.cancel()
    loop.run_until_complete(asyncio.sleep(0))
    loop.close()


def test_fake_serves_tdmclients_own_client(no_thread_leak):
    tdmclient = pytest.importorskip("tdmclient")
    with FakeThymio(protocol="tdm", proximity=PROX, name="alpha") as fake:
        client = tdmclient.ClientAsync(tdm_addr="127.0.0.1", tdm_port=fake.port)
        result = {}

        async def prog():
            node = await client.wait_for_node(timeout=3.0)
            result["name"] = node.props["name"]
            await node.lock()
            await node.wait_for_variables({"prox.horizontal"})
            result["prox"] = list(node.v.prox.horizontal)
            result["set"] = await node.set_variables(
                {"motor.left.target": [-5], "motor.right.target": [6]}
            )
            result["unlock"] = await node.unlock()

        runner = threading.Thread(target=client.run_async_program, args=(prog,), daemon=True)
        runner.start()
        runner.join(5.0)
        assert not runner.is_alive()
        assert result == {"name": "alpha", "prox": PROX, "set": None, "unlock": None}
        assert fake.motor_targets == (-5, 6)
        client.disconnect()


def test_tdm_lock_is_exclusive_and_released_when_the_client_leaves(no_thread_leak):
    pytest.importorskip("tdmclient")
    with FakeThymio(protocol="tdm") as fake:
        first = connect("tdm", port=fake.port, timeout=2.0)
        with pytest.raises(RobotUnavailable, match="locked by another client"):
            connect("tdm", port=fake.port, timeout=0.5)
        first.close()  # unlocks
        with connect("tdm", port=fake.port, timeout=2.0) as second:
            assert second.read_proximity().shape == (7,)
            second._backend._transport.stream.release()  # the client vanishes without unlocking
        assert fake.wait_for(lambda f: f.connection_count == 0)
        with connect("tdm", port=fake.port, timeout=2.0) as third:
            assert third.read_proximity().shape == (7,)


def test_fake_port_binding_and_clean_stop(no_thread_leak):
    fake = FakeThymio()
    fake.start()
    assert fake.port > 0 and fake.address == ("127.0.0.1", fake.port)
    listener = list(fake.threads)
    assert listener and all(t.daemon for t in listener)
    with socket.create_connection(fake.address, timeout=1.0):
        assert fake.wait_for(lambda f: f.connection_count == 1)
        fake.stop()
    assert not fake.threads and not fake.running
    fake.stop()  # idempotent
    with pytest.raises(ValueError):
        fake.set_proximity([1, 2, 3])
