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

rclpy = pytest.importorskip("rclpy")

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


def test_a_swarm_appearing_after_an_observer_is_refused():
    domain = new_domain()
    others = Nodes(domain)
    try:
        others.add("listener")
        assert domain_nodes(domain, wait=5.0) == ["/listener"]     # seen first, alone
        late = threading.Timer(0.8, others.add, ("supervisor",))
        late.start()
        t = time.monotonic()
        with pytest.raises(DomainBusy, match="in use by another swarm.*/supervisor"):
            choose_domain(domain, wait=8.0)
        assert time.monotonic() - t < 8.0                           # early once the swarm shows
        late.join()
    finally:
        others.close()


def test_observers_alone_are_welcome(capsys):
    domain = new_domain()
    others = Nodes(domain)
    try:
        others.add("listener")
        others.add("rviz", "/tools")
        assert choose_domain(domain, wait=1.5) == domain
        assert "also holds" in capsys.readouterr().err
    finally:
        others.close()
