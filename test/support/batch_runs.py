"""
Small batch runs for tests: a six-robot planar swarm, and taps on the agents it builds.

``runner.run_swarm`` builds each agent through :func:`tap_agents`'s tap, so a test can watch what
every robot takes in without changing the runner.
"""

from __future__ import annotations

from thymio_adapt.config import config_from_dict
from thymio_adapt.running import runner


def six_robots(name: str, evaluations: int, seed: int, timing: dict, **sections):
    """Return a six-robot swarm on the planar world with social learning at threshold 0."""
    social = {"threshold": 0.0, **sections.pop("social", {})}
    return config_from_dict(
        {
            "name": name,
            "robots": 6,
            "evaluations": evaluations,
            "seed": seed,
            "timing": timing,
            "world": {"backend": "planar"},
            "social": social,
            **sections,
        }
    )


def tap_agents(monkeypatch, tap) -> None:
    """Make ``runner.run_swarm`` pass every agent it builds to ``tap(agent)`` first."""
    make_agent = runner.make_agent

    def tapped(cfg, index, *args, **kwargs):
        agent = make_agent(cfg, index, *args, **kwargs)
        tap(agent)
        return agent

    monkeypatch.setattr(runner, "make_agent", tapped)
