"""
The ROS-domain reservation: two launchers can never take the same domain, however close together.

Another process holds the lock here (a real second interpreter, as a second launcher would);
the lock folder is a temporary one of the test's, so nothing else on the machine is touched.
"""

import os
import signal
import subprocess
import sys
import tempfile

import pytest

from thymio_adapt.ros import domain_lock

HOLD = (
    "import sys\n"
    "from thymio_adapt.ros import domain_lock as d\n"
    "for x in map(int, sys.argv[1:]):\n"
    "    assert d.reserve(x), x\n"
    "print('held', flush=True)\n"
    "sys.stdin.read()\n"
)


@pytest.fixture
def lock_dir(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    yield tmp_path
    for d in domain_lock.reserved_here():
        while d in domain_lock.reserved_here():
            domain_lock.release(d)


def hold(*domains: int) -> subprocess.Popen:
    """Start a second process that reserves ``domains`` and keeps them until its stdin closes."""
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLD, *map(str, domains)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout.readline().strip() == "held"
    return proc


def end(proc: subprocess.Popen, kill: bool = False) -> None:
    if kill:
        os.kill(proc.pid, signal.SIGKILL)
    else:
        proc.stdin.close()
    proc.wait(10)


@pytest.mark.parametrize("kill", [False, True], ids=["exit", "sigkill"])
def test_a_domain_held_by_another_process_is_refused_until_it_ends(lock_dir, kill):
    other = hold(150)
    try:
        assert not domain_lock.reserve(150)
        assert domain_lock.reserve(151)  # its neighbour is free
        assert domain_lock.holder(150) == str(other.pid)
    finally:
        end(other, kill)
    assert domain_lock.reserve(150)  # the kernel dropped the lock with the process


def test_a_process_may_reserve_its_domain_again_and_the_last_release_frees_it(lock_dir):
    assert domain_lock.reserve(120) and domain_lock.reserve(120)
    domain_lock.release(120)
    probe = subprocess.run(
        [sys.executable, "-c", HOLD, "120"], input="", capture_output=True, text=True
    )
    assert probe.returncode != 0  # still held once here
    domain_lock.release(120)
    end(hold(120))  # now a second process gets it


def test_a_planted_link_is_never_followed(lock_dir):
    target = lock_dir / "victim"
    lock_dir.joinpath("thymio-adapt-ros-domain-130.lock").symlink_to(target)
    assert not domain_lock.reserve(130)
    assert not target.exists()


def test_the_launcher_refuses_a_reserved_domain_naming_its_owner(lock_dir):
    pytest.importorskip("rclpy")
    from thymio_adapt.ros.launcher import DomainBusy, choose_domain

    other = hold(140)
    try:
        owner = f"reserved by another thymio-adapt launcher.*pid {other.pid}"
        with pytest.raises(DomainBusy, match=owner):
            choose_domain(140, wait=0.2)
    finally:
        end(other)


def test_a_free_domain_is_picked_past_the_reserved_ones(lock_dir, monkeypatch):
    pytest.importorskip("rclpy")
    monkeypatch.delenv("ROS_DOMAIN_ID")
    from thymio_adapt.ros.launcher import choose_domain

    free = 177
    other = hold(*(d for d in range(100, 200) if d != free))
    try:
        assert choose_domain(None, wait=0.3, tries=100) == free
        assert free in domain_lock.reserved_here()
    finally:
        end(other)
