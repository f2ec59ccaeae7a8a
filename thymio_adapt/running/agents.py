"""
Assembling robot agents from a configuration (used by the batch runner and the ROS nodes).

May import the config, ``adapt`` and :mod:`.evaluation`.
"""

from __future__ import annotations

from thymio_adapt.adapt.agent import RobotAgent
from thymio_adapt.adapt.channel import MessageLoss
from thymio_adapt.adapt.engine import make_engine
from thymio_adapt.adapt.social import SocialFilter
from thymio_adapt.config import ExperimentConfig
from thymio_adapt.names import robot_name
from thymio_adapt.running.evaluation import EvaluationCycle
from thymio_adapt.running.seeding import delivery_rng, robot_rng


def make_agent(
    cfg: ExperimentConfig,
    index: int,
    name: str | None = None,
    *,
    with_filter: bool = True,
    with_cycle: bool = False,
) -> RobotAgent:
    """
    Robot ``index`` of ``cfg``.

    Its engine (seeded stream ``index``), its delivery order (its own seeded stream), its social
    filter (``with_filter``; the ROS engine node leaves it to the social node) and, ``with_cycle``,
    an evaluation cycle of its own (the ROS engine node; the runner evaluates all robots at once).
    """
    name = name or robot_name(index)
    engine = make_engine(cfg, name, robot_rng(cfg.seed, index))
    flt = SocialFilter.for_config(cfg, name, engine.parts.space) if with_filter else None
    cycle = EvaluationCycle(cfg, 1) if with_cycle else None
    p = cfg.social.message_loss
    loss = MessageLoss(cfg.seed, index, p) if p > 0.0 else None
    return RobotAgent(engine, flt, cycle, delivery_rng=delivery_rng(cfg.seed, index), loss=loss)
