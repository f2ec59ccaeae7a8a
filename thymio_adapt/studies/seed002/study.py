"""Seed 002 behind the study face: DLES experiments and studies, bags of DLES evaluations."""

from __future__ import annotations

from pathlib import Path

from thymio_adapt.studies.protocol import Study


class Seed002(Study):
    """DLES: bodies and brains evolved outside, controllers learned inside."""

    name = "seed002"
    title = "seed 002 (DLES)"
    commands = "thymio_adapt.studies.seed002.commands"

    def claims_config(self, name) -> bool:
        from thymio_adapt.studies.seed002.runner import is_dles_target

        return is_dles_target([name])

    def claims_bag(self, bag: Path) -> bool:
        from thymio_adapt.studies.seed002.bag import is_dles_bag

        return is_dles_bag(bag)


STUDY = Seed002()
