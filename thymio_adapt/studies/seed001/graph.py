"""
Seed 001's ROS graph, for :func:`thymio_adapt.ros.launcher.run_graph` and ``thymio-adapt swarm``.

One ``r2r`` node per robot (its learner and its own arena) and the seed-001 supervisor.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

from thymio_adapt.config import ConfigError
from thymio_adapt.ros.launcher import GraphPlan

NODE = "thymio_adapt.studies.seed001.node"
SUPERVISOR = "thymio_adapt.studies.seed001.supervisor"


class R2rGraph(GraphPlan):
    """The robots' r2r nodes and their supervisor; seed 001's analysis of the bag."""

    def total_evaluations(self, cfg) -> int:
        from thymio_adapt.studies.seed001.runner import total_evaluations

        return total_evaluations(cfg)

    def spawn(self, graph, supervisor_args: list[str]) -> subprocess.Popen:
        from thymio_adapt.studies.seed001.runner import check_seed001, robot_names

        check_seed001(graph.cfg)
        exp = graph.out / "experiment.yaml"
        try:
            exp.write_text(graph.cfg.to_yaml())
        except OSError as exc:
            raise ConfigError(
                f"--out {graph.out}: cannot write there ({exc.strerror or exc})"
            ) from None
        extra = [*supervisor_args, "-p", f"experiment:={exp}"]
        for i, name in enumerate(robot_names(graph.cfg)):
            ros_args = ["-r", f"__ns:=/{name}", "-p", f"robot_index:={i}", *extra[-2:]]
            graph._spawn(f"{name}/r2r", NODE, ros_args)
        return graph._spawn(
            "supervisor", SUPERVISOR, ["-p", f"bag:={graph.bag}", *extra], stdout=subprocess.PIPE
        )

    def analyze(self, bags: list[Path], out: Path) -> None:
        from thymio_adapt.studies.seed001.analysis import analyze_r2r

        analyze_r2r(bags, out)


PLAN = R2rGraph()
