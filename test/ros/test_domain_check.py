"""
The launcher's domain check: a swarm already on the domain is found even behind an observer.

Discovery is gradual; an observer node (a listener, rviz) often shows up before a swarm's
nodes, and the check must keep looking for the swarm for its whole wait, not stop at the
first node it sees.
"""

import threading
import time

import pytest
from conftest import new_domain
from support.node_waits import PATIENCE

rclpy = pytest.importorskip("rclpy")

from thymio_adapt.ros import launcher  # noqa: E402
from thymio_adapt.ros.launcher import DomainBusy, choose_domain, domain_nodes  # noqa: E402


class Nodes:
    """Nodes of another party on ``domain``, each in a context of its own."""

    def __init__(self, domain: int):
        self.domain = domain
        self.contexts = []

    def add(self, name: str, namespace: str = ""):
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=self.domain)
        node = rclpy.create_node(name, namespace=namespace, context=context)
        self.contexts.append((context, node))

    def close(self):
        for context, node in self.contexts:
            node.destroy_node()
            rclpy.shutdown(context=context)


def _watched_domain_nodes(monkeypatch) -> list[list[str]]:
    """Let the domain check run as it is; return what it sees each time it looks (filled on)."""
    seen: list[list[str]] = []
    real = launcher.domain_nodes

    def watched(domain_id, wait=1.5, enough=None):
        def look(found):
            seen.append(list(found))
            return (enough or bool)(found)

        return real(domain_id, wait, look)

    monkeypatch.setattr(launcher, "domain_nodes", watched)
    return seen


@pytest.mark.moment
def test_a_swarm_appearing_after_an_observer_is_refused(monkeypatch):
    domain = new_domain()
    others = Nodes(domain)
    try:
        others.add("listener")
        assert domain_nodes(domain, wait=PATIENCE) == ["/listener"]     # seen first, alone
        seen = _watched_domain_nodes(monkeypatch)

        def swarm_after_the_observer():  # not after a time: once the check has seen the listener
            deadline = time.monotonic() + PATIENCE
            while not any("/listener" in found for found in seen):
                if time.monotonic() > deadline:
                    return
                time.sleep(0.01)
            others.add("supervisor")

        late = threading.Thread(target=swarm_after_the_observer, daemon=True)
        late.start()
        t = time.monotonic()
        with pytest.raises(DomainBusy, match="in use by another swarm.*/supervisor"):
            choose_domain(domain, wait=PATIENCE)
        assert time.monotonic() - t < PATIENCE                       # early once the swarm shows
        late.join(PATIENCE)
        first = next(found for found in seen if found)
        assert first == ["/listener"], seen  # the observer alone first, then the swarm
    finally:
        others.close()


def test_observers_alone_are_welcome(capsys):
    domain = new_domain()
    others = Nodes(domain)
    try:
        others.add("listener")
        others.add("rviz", "/tools")
        # every check takes the domain; one that discovered the observers within its 1.5 s (not
        # given on a loaded machine: checked again then) names them
        deadline = time.monotonic() + PATIENCE
        err = ""
        while "also holds" not in err and time.monotonic() < deadline:
            assert choose_domain(domain, wait=1.5) == domain
            err = capsys.readouterr().err
        assert "also holds" in err and "/listener" in err, err
    finally:
        others.close()
