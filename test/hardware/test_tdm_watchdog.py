"""
The robot-side watchdog over the Thymio Device Manager (issue 9).

The TDM link compiles and runs the watchdog's Aseba source through tdmclient's real protocol,
the fake TDM compiles it and runs it on the fake robot's VM, and the robot stops itself 0.5 s
after the last command -- also when the process holding the link is killed. 127.0.0.1 only.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest

pytest.importorskip("tdmclient")

from thymio_adapt.hardware.aseba_vm import (  # noqa: E402
    EVENT_INIT,
    WATCHDOG_ASM,
    WATCHDOG_LIMIT,
    WATCHDOG_SOURCE,
    AsebaVM,
    CompileError,
    compile_aseba,
)
from thymio_adapt.hardware.fake_thymio import (  # noqa: E402
    THYMIO_II_EVENTS,
    THYMIO_II_VARIABLES,
    FakeThymio,
)
from thymio_adapt.hardware.thymio_link import connect  # noqa: E402
from support.node_waits import feed_watchdog, wait_for  # noqa: E402


def layout():
    variables, off = {}, 0
    for name, size in THYMIO_II_VARIABLES:
        variables[name] = (off, size)
        off += size
    events = {name: 0xFFFE - i for i, (name, _) in enumerate(THYMIO_II_EVENTS)}
    return variables, events, off


def assembled_watchdog(variables, events, user_start) -> list[int]:
    """WATCHDOG_ASM assembled by thymiodirect's assembler, as the Aseba link loads it."""
    from thymiodirect.assembler import Assembler
    from thymiodirect.connection import RemoteNode

    remote = RemoteNode(1, 7)
    for name, (_, size) in variables.items():
        remote.add_var(name, size)
    assert remote.var_total_size == user_start
    remote.max_var_size = 620
    remote.local_events = list(events)
    return Assembler(remote, WATCHDOG_ASM).assemble()


def trace(code: list[int], variables, events, wd_address: int) -> list[tuple[int, int, int]]:
    """(left, right, wd_age) after each step of one scenario: commands, silences, commands."""
    mem = [0] * 620
    vm = AsebaVM(mem, bytecode=[0] * 1534)
    vm.load(0, code)
    left, right = variables["motor.left.target"][0], variables["motor.right.target"][0]
    out = []
    assert vm.run_event(EVENT_INIT) and vm.error is None
    out.append((mem[variables["timer.period"][0]], 0, mem[wd_address]))
    steps = ["cmd"] + ["tick"] * 5 + ["cmd"] + ["tick"] * (WATCHDOG_LIMIT + 3)
    steps += ["cmd", "tick", "tick"]
    for step in steps:
        if step == "cmd":                       # what the link sends: reset, then the targets
            mem[wd_address] = 0
            mem[left], mem[right] = 300, (-242) & 0xFFFF
        else:
            assert vm.run_event(events["timer0"]) and vm.error is None
        out.append((mem[left], mem[right], mem[wd_address]))
    return out


def test_the_watchdog_source_compiles_to_a_program_that_behaves_like_the_assembly():
    variables, events, user_start = layout()
    code, own = compile_aseba(WATCHDOG_SOURCE, variables, events, user_start, 620 - user_start)
    assert own == {"wd_age": (user_start, 1)}
    asm = assembled_watchdog(variables, events, user_start)
    expected = trace(asm, variables, events, user_start)
    assert trace(code, variables, events, user_start) == expected
    # the scenario does exercise the stop: zero after WATCHDOG_LIMIT silent periods, not before
    after_silence = expected[1 + 1 + 5 + 1:][:WATCHDOG_LIMIT + 3]
    assert [s[0] for s in after_silence] == [300] * (WATCHDOG_LIMIT - 1) + [0] * 4
    assert expected[0][0] == 50                  # timer.period[0] = 50 ms


@pytest.mark.parametrize("source, line, what", [
    ("var a\nwhile a < 3 do\nend\n", 2, "not supported"),
    ("var a\ncall math.fill(a, 0)\n", 2, "not supported"),
    ("var a\na = b\n", 2, "not a variable"),
    ("onevent timer0\n  if nosuch > 1 then\n  end\n", 2, "nosuch"),
    ("var a\nif a < 1 then\n  a = 2\n", 3, "without 'end'"),
    ("onevent nosuch\n", 1, "unknown event"),
    ("var a\nvar a\n", 2, "new name"),
    ("prox.horizontal = 3\n", 1, "array"),
    ("timer.period[2] = 3\n", 1, "out of"),
])
def test_the_compiler_refuses_what_it_does_not_take_naming_the_line(source, line, what):
    variables, events, user_start = layout()
    with pytest.raises(CompileError, match=what) as err:
        compile_aseba(source, variables, events, user_start, 620 - user_start)
    assert err.value.line == line


def test_tdmclients_own_compile_run_and_set_variables_drive_the_fake():
    """
    Drive the fake TDM with tdmclient's coroutine API (compile, run, set_variables).

    The program runs, its variable is set by name, a bad program comes back as a failure.
    """
    import tdmclient

    with FakeThymio(protocol="tdm") as fake:
        client = tdmclient.ClientAsync(tdm_addr="127.0.0.1", tdm_port=fake.port)
        result = {}

        async def prog():
            node = await client.wait_for_node(timeout=3.0)
            await node.lock()
            result["bad"] = await node.compile("var a\nwhile a < 3 do\nend\n")
            result["compile"] = await node.compile(WATCHDOG_SOURCE)
            result["run"] = await node.run()
            result["set"] = await node.set_variables({"wd_age": [0], "motor.left.target": [120]})

        runner = threading.Thread(target=client.run_async_program, args=(prog,), daemon=True)
        runner.start()
        runner.join(5.0)
        client.disconnect()
        assert not runner.is_alive()
        assert result["bad"]["error_line"] == 2 and "not supported" in result["bad"]["error_msg"]
        assert result["compile"] is None and result["run"] is None and result["set"] is None
        assert fake.program_source == WATCHDOG_SOURCE and fake.program_running
        assert fake.get_variable("timer.period") == [50, 0]
        assert fake.wait_for(lambda f: f.motor_targets == (0, 0), 2.0)      # nobody resets it


def test_the_tdm_link_loads_the_watchdog_and_the_robot_stops_itself():
    with FakeThymio(protocol="tdm") as fake:
        with connect("tdm", port=fake.port, timeout=5) as link:
            assert "watchdog" in link.description
            assert fake.program_source == WATCHDOG_SOURCE and fake.program_running
            link.set_wheel_targets(200, -100)
            assert fake.wait_for(lambda f: f.motor_targets == (200, -100), 10.0)
            # commands keep it going; the stop is timed from the last one, not from a moment
            # after a sleep
            last = feed_watchdog(fake, link, (200, -100), also=link.read_proximity)
            assert fake.wait_for(lambda f: f.motor_targets == (0, 0), 2.0)
            assert 0.4 < time.monotonic() - last <= 0.6
    with FakeThymio(protocol="tdm") as fake:       # without it nothing stops the motors
        with connect("tdm", port=fake.port, timeout=5, watchdog=False) as link:
            link.set_wheel_targets(200, -100)
            link.read_proximity()
            assert fake.wait_for(lambda f: f.motor_targets == (200, -100), 10.0)
            time.sleep(0.8)  # longer than the watchdog's 0.5 s: nothing may stop them meanwhile
            assert fake.motor_targets == (200, -100) and fake.program_source is None


DRIVER = """
import sys, time
from thymio_adapt.hardware.thymio_link import connect
link = connect("tdm", port=int(sys.argv[1]), timeout=5)
print("connected", flush=True)
n = 0
while True:
    link.set_wheel_targets(300, 242)
    link.read_proximity()
    n += 1
    print("sent", n, flush=True)
    time.sleep(0.05)
"""


@pytest.mark.moment
def test_a_killed_tdm_client_leaves_a_robot_that_stops_within_half_a_second():
    with FakeThymio(protocol="tdm") as fake:
        proc = subprocess.Popen([sys.executable, "-c", DRIVER, str(fake.port)],
                                stdout=subprocess.PIPE, text=True, env=dict(os.environ))
        lines: list[str] = []

        def read():
            for line in proc.stdout:
                lines.append(line)

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        try:
            wait_for(lambda: lines or proc.poll() is not None, what="the driver connected")
            assert lines and lines[0].strip() == "connected", lines
            assert fake.wait_for(lambda f: f.motor_targets == (300, 242), 10.0)
            # killed in its command loop: it has fed the watchdog a few times, and goes on
            wait_for(lambda: len(lines) > 3 or proc.poll() is not None, what="3 commands sent")
            assert proc.poll() is None and fake.motor_targets == (300, 242), lines
            proc.send_signal(signal.SIGKILL)
            t = time.monotonic()
            assert fake.wait_for(lambda f: f.motor_targets == (0, 0), 3.0)
            assert time.monotonic() - t <= 0.6
        finally:
            proc.kill()
            proc.wait(5)
            reader.join(5)
