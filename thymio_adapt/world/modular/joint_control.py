"""
Leg joint targets of seed 002 from the network's commands: one rule for every physics backend.

``leg_targets`` is plain arithmetic on the previous target and the time, so the pybullet world
(``sim``) and the MuJoCo world (``mujoco_sim``) give bit-identical target sequences for the same
commands; only how a motor follows its target differs between them.
May import numpy.
"""

from __future__ import annotations

import numpy as np


def leg_targets(motors, legs, previous, t: float, control_period: float) -> np.ndarray:
    """
    Return the leg joints' target angles [rad] for this control step.

    ``motors`` is a ``DlesMotorConfig``; ``legs`` the leg commands in [-1, 1]; ``previous`` the
    targets of the last step (zeros at the start of an evaluation); ``t`` the time of this step
    (0 at the first). ``oscillatory`` (AREF morphneuro parameters.csv:105 jointControllerType 2,
    Morphology.cpp:41-48, coppelia_communication.cpp:208-217, misc/utilities.cpp:57-69): the
    target moves from the previous target (not the measured angle) by A f dt cos(f t), clipped to
    +-min(A, joint_range), with A = ``oscillator_amplitude`` and f = ``oscillator_max_frequency``
    / 2 (command + 1). The original adds A f 0.1 cos(f t) at its 0.1 s step
    (parameters.csv:44); dt = ``control_period`` keeps the target near A sin(f t) at our period.
    ``position`` (AREF DIRECT, coppelia_communication.cpp:193-196): command x joint_range.
    """
    legs = np.asarray(legs, float)
    if motors.joint_control != "oscillatory":
        return legs * motors.joint_range
    amp = motors.oscillator_amplitude
    freq = (legs + 1.0) * (motors.oscillator_max_frequency / 2.0)
    step = amp * freq * control_period * np.cos(freq * t)
    bound = min(amp, motors.joint_range)
    return np.clip(np.asarray(previous, float) + step, -bound, bound)
