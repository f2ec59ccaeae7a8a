"""Seed 001 behind the study face: design studies and NEAT experiments, NeatFitnessRecord bags."""

from __future__ import annotations

from pathlib import Path

from thymio_adapt.studies.protocol import Study


class Seed001(Study):
    """Robot-to-robot learning with NEAT on foraging."""

    name = "seed001"
    title = "seed 001 (robot-to-robot learning with NEAT)"
    commands = "thymio_adapt.studies.seed001.commands"

    def claims_config(self, name) -> bool:
        from thymio_adapt.studies.seed001.plugin import claims

        return claims(name)

    def claims_bag(self, bag: Path) -> bool:
        from thymio_adapt.studies.seed001.bag import is_neat_bag

        return is_neat_bag(bag)

    def bench_section(self, quick: bool) -> None:
        from thymio_adapt.studies.seed001.bench import bench_seed001

        bench_seed001(quick=quick)

    def graph_plan(self):
        from thymio_adapt.studies.seed001.graph import PLAN

        return PLAN


STUDY = Seed001()
