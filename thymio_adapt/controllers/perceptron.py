"""
The seed-000 perceptron controller, vectorised over robots: m = m_max·tanh(Σ w·s).

``controller: {type: perceptron}`` (the default); its memome space is
:class:`~thymio_adapt.adapt.memome.PerceptronMemomeSpace`. The motor commands come from one
numba kernel, :func:`perceptron_kernel`, whether a Python loop calls the controller once per
control step or a world runs a whole evaluation compiled (:meth:`Controllers.compiled`, the
fast path of :meth:`thymio_adapt.running.evaluation.EvaluationCycle.run`): both paths do the same
float operations, so they give the same bits. numba loads on the first call.

May import numpy, numba and the config.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np
from pydantic import Field

from thymio_adapt.config.base import Section
from thymio_adapt.config.registry import register


class PerceptronConfig(Section):
    """Perceptron controller m = m_max·tanh(Σ w·s), s = (v − offset)/scale clipped to [-1, 1]."""

    max_speed: float = Field(
        300.0,
        gt=0.0,
        le=500.0,
        description="m_max in Thymio units (ASSUMPTION 300: the original code uses 0.6 x 500, "
                    "example_parameters_original_code_ICES.py:17, 40; the paper implies it "
                    "through max fitness 105000 = 2 x 300 x 175; hardware max 500)",
    )
    weight_range: float = Field(
        4.0, gt=0.0, le=100.0, description="weights lie in [-r, r] (seed: 4)"
    )
    sensor_offset: float = Field(
        2250.0,
        ge=0.0,
        le=5000.0,
        description="input offset: s = (v - offset)/scale " "(seed: 2250, half the sensor range)",
    )
    sensor_scale: float = Field(2250.0, gt=0.0, le=5000.0, description="input scale (seed: 2250)")
    type: Literal["perceptron"] = Field(  # noqa: A003
        "perceptron", description="controller plug-in"
    )


#: params row of :func:`perceptron_kernel`: (k + 1)×2 weights input-major (w[j, left],
#: w[j, right], bias last), then m_max, offset, scale
def params_width(n_sensors: int) -> int:
    """Length of one robot's params row for ``n_sensors`` inputs."""
    return 2 * (n_sensors + 1) + 3


def _perceptron(i, prox, inputs, params, state, out):
    """
    Robot i's (left, right) = m_max·tanh(Σ_j w_j·s_j + w_bias), s_j = clip((raw_j − o)/scale).

    The sum runs from 0 over the sensors in order, the bias last (as ``np.einsum`` summed it
    before this kernel existed, so runs keep their numbers up to tanh's last bit); tanh is libm's
    (numpy's SIMD tanh differs from it in the last bit and from one CPU to another).
    """
    k = prox.shape[1]
    p = 2 * (k + 1)
    m_max = params[i, p]
    offset = params[i, p + 1]
    scale = params[i, p + 2]
    a0 = 0.0
    a1 = 0.0
    for j in range(k):
        s = (prox[i, j] - offset) / scale
        if s > 1.0:
            s = 1.0
        elif s < -1.0:
            s = -1.0
        a0 += s * params[i, 2 * j]
        a1 += s * params[i, 2 * j + 1]
    a0 += params[i, 2 * k]
    a1 += params[i, 2 * k + 1]
    out[0] = m_max * math.tanh(a0)
    out[1] = m_max * math.tanh(a1)


def _perceptron_all(raw, params, out):
    """(n, 2) commands of every robot through the same kernel (the step-by-step path)."""
    row = np.zeros(2)
    for i in range(raw.shape[0]):
        _PERCEPTRON(i, raw, raw, params, params, row)
        out[i, 0] = row[0]
        out[i, 1] = row[1]


_PERCEPTRON = None
_PERCEPTRON_ALL = None


def _jit(fn):
    """
    Apply ``@njit(cache=True)`` to ``fn``.

    Without the on-disk cache when the package folder is read-only (numba then refuses
    ``cache=True`` at decoration).
    """
    from numba import njit

    try:
        return njit(cache=True)(fn)
    except RuntimeError:  # no cache locator for a read-only install
        return njit(cache=False)(fn)


def perceptron_kernel():
    """
    Return the numba kernel ``ctrl(i, prox, inputs, params, state, out2)``.

    It follows the contract of :meth:`thymio_adapt.world.planar.world.PlanarWorld.run_steps`;
    compiled on first use.
    """
    global _PERCEPTRON, _PERCEPTRON_ALL
    if _PERCEPTRON is None:
        _PERCEPTRON = _jit(_perceptron)
        _PERCEPTRON_ALL = _jit(_perceptron_all)
    return _PERCEPTRON


class CompiledController(NamedTuple):
    """
    A controller's compiled equivalent for a world's compiled loop.

    ``step`` is a numba ``ctrl(i, prox, inputs, params, state, out2)``; ``params`` (n, P) and
    ``state`` (n, S) are the live float64 arrays it reads (``load`` writes into them);
    ``max_output``: no command exceeds it in absolute value; ``n_sensors``: the raw readings per
    robot it expects.
    """

    step: object
    params: np.ndarray
    state: np.ndarray
    max_output: float
    n_sensors: int


class Controllers:
    """
    Motor commands for ``n`` robots with ``n_sensors`` inputs.

    Each robot has its own weights and genome.
    """

    def __init__(self, cfg: PerceptronConfig, n: int, n_sensors: int = 7):
        self.cfg = cfg
        self.n_sensors = n_sensors
        self._params = np.zeros((n, params_width(n_sensors)))
        self._params[:, 2 * (n_sensors + 1):] = cfg.max_speed, cfg.sensor_offset, cfg.sensor_scale
        self._state = np.zeros((n, 1))
        self._out = np.zeros((n, 2))
        # compile / load the kernel now, not in the first control step of a run
        perceptron_kernel()
        _PERCEPTRON_ALL(np.zeros((n, n_sensors)), self._params, self._out)

    def load(self, index: int, weights: np.ndarray, genome: np.ndarray) -> None:
        """Install a memome for robot ``index``; weights of inactive sensors are zeroed."""
        k = self.n_sensors
        w = np.asarray(weights, dtype=float).reshape(2, k + 1).T.copy()
        w[:k][~np.asarray(genome, dtype=bool)] = 0.0
        self._params[index, : 2 * (k + 1)] = w.reshape(-1)

    def __call__(self, raw: np.ndarray) -> np.ndarray:
        """(n, n_sensors) raw proximity → (n, 2) left/right targets in Thymio units."""
        raw = np.ascontiguousarray(raw, dtype=np.float64)
        if raw.shape != (self._params.shape[0], self.n_sensors):
            want = (self._params.shape[0], self.n_sensors)
            raise ValueError(f"expected raw inputs of shape {want}, got {raw.shape}")
        out = np.empty_like(self._out)
        _PERCEPTRON_ALL(raw, self._params, out)
        return out

    def compiled(self) -> CompiledController | None:
        """Return the compiled equivalent of ``__call__`` (None in a subclass that changes it)."""
        if type(self).__call__ is not Controllers.__call__:
            return None
        return CompiledController(
            perceptron_kernel(), self._params, self._state, self.cfg.max_speed, self.n_sensors
        )


def _make(cfg, n: int, robot) -> Controllers:
    return Controllers(cfg.controller, n, robot.n_sensors)


def _memome_space(cfg, robot):
    from thymio_adapt.adapt.memome import PerceptronMemomeSpace

    return PerceptronMemomeSpace(robot.n_sensors, cfg.controller.weight_range)


register("controller", PerceptronConfig, _make, memome_space=_memome_space)
