"""Seed 000 behind the study face: every config and bag no other study claims."""

from __future__ import annotations

from thymio_adapt.studies.protocol import Study


class Seed000(Study):
    """Evolution, individual and social learning in a swarm of Thymio II robots."""

    name = "seed000"
    title = "seed 000 (evolution, individual and social learning)"
    commands = "thymio_adapt.studies.seed000.commands"

    def claims_config(self, name) -> bool:
        return True  # the default study: judged last

    def graph_plan(self):
        from thymio_adapt.ros.launcher import SWARM

        return SWARM


STUDY = Seed000()
