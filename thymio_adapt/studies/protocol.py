"""
The face every study shows the command line.

What it claims, and its ``run``, ``analyze``, ``config``, ``show``, ``bench``, ``rerun`` and ROS
graph. A study subclasses :class:`Study` and overrides what it can do; what it cannot do is refused
with one clear line naming the study (a :class:`~thymio_adapt.config.ConfigError`, exit 2), never
silently done another way. The command handlers take the parsed ``argparse`` namespace and return
the exit code.
"""

from __future__ import annotations

from pathlib import Path

from thymio_adapt.config import ConfigError


class Study:
    """One study: a paper's experiments on the core, behind one face."""

    #: the registry key (``seed000``) and what a user calls it
    name = ""
    title = ""
    #: the module holding the study's command handlers ``cmd_run``, ``cmd_analyze``, ``cmd_dump``
    #: (``config``), ``cmd_show``, ``cmd_bench``, ``cmd_rerun``: each one it defines is used
    commands = ""

    def claims_config(self, name: str | Path) -> bool:
        """Tell whether the named experiment or study file belongs to this study."""
        return False

    def claims_bag(self, bag: Path) -> bool:
        """Tell whether this study recorded the bag (reads its metadata only)."""
        return False

    def _refuse(self, command: str) -> int:
        raise ConfigError(f"{command}: not available for {self.title} configs and bags")

    def _command(self, handler: str, command: str, args) -> int:
        """Call the handler the study's commands module defines, or refuse ``command``."""
        import importlib

        fn = getattr(importlib.import_module(self.commands), handler, None) if self.commands \
            else None
        return fn(args) if fn is not None else self._refuse(command)

    def run(self, args) -> int:
        """Expand the configs into runs, do them (resumable) and analyse them."""
        return self._command("cmd_run", "run", args)

    def analyze(self, args) -> int:
        """Analyse bags (``thymio-adapt analyze``): figures and summary.json."""
        return self._command("cmd_analyze", "analyze", args)

    def config(self, args) -> int:
        """Print the resolved experiments (``thymio-adapt config``)."""
        return self._command("cmd_dump", "config", args)

    def show(self, args) -> int:
        """Show a recorded run (``thymio-adapt show BAG``)."""
        return self._command("cmd_show", "show", args)

    def bench(self, args) -> int:
        """Benchmark a config (``thymio-adapt bench CONFIG``)."""
        return self._command("cmd_bench", "bench CONFIG", args)

    def bench_section(self, quick: bool) -> None:
        """Print this study's section of the whole ``thymio-adapt bench`` (default: none)."""

    def graph_plan(self):
        """Return the :class:`~thymio_adapt.ros.launcher.GraphPlan` of ``thymio-adapt swarm``."""
        return self._refuse("swarm")

    def rerun(self, args) -> int:
        """Re-run a bag from its config and seed and compare the records (``rerun BAG``)."""
        return self._command("cmd_rerun", "rerun", args)
