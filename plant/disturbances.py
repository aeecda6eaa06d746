r"""Random force and torque disturbances: a first-order Gauss-Markov process per axis.

Each of the six components (force along the ground x, y, z axes, torque about
the body x, y, z axes) is an Ornstein-Uhlenbeck process

.. math:: \dot d = -d / \tau_c + \sigma \sqrt{2 / \tau_c}\, w(t)

with stationary standard deviation ``sigma`` and correlation time ``tau_c``.
It is held constant over each integration step and advanced with the exact
discretisation

.. math:: d_{k+1} = a\, d_k + \sigma \sqrt{1 - a^2}\, n_k, \quad a = e^{-h/\tau_c},
          \quad n_k \sim N(0, 1)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

#: Standard normal draws per step, one per component.
GUST_DRAWS = 6


@dataclass(frozen=True)
class DisturbanceParams:
    """Levels of the force and torque disturbances.

    Attributes
    ----------
    force_std : float
        Stationary sigma of each ground-frame force component, N.
    force_time : float
        Correlation time of the force, s.
    torque_std : float
        Stationary sigma of each body-frame torque component, N m.
    torque_time : float
        Correlation time of the torque, s.
    """

    force_std: float = 0.05
    force_time: float = 2.0
    torque_std: float = 0.002
    torque_time: float = 1.0


class GaussMarkov:
    """Six-axis Ornstein-Uhlenbeck disturbance (3 forces, then 3 torques).

    Parameters
    ----------
    params : DisturbanceParams
        Levels and correlation times.
    """

    __slots__ = ("_params",)

    def __init__(self, params: DisturbanceParams) -> None:
        self._params = params

    def step(self, values: Sequence[float], normals: Sequence[float], h: float) -> list[float]:
        """Advance the six components over ``h`` seconds.

        Parameters
        ----------
        values : sequence of 6 floats
            Force (N, ground) and torque (N m, body) at the start of the step.
        normals : sequence of ``GUST_DRAWS`` floats
            Independent standard normal draws.
        h : float
            Step, s.

        Returns
        -------
        list of float
            The six components at the end of the step.
        """
        p = self._params
        a_f = math.exp(-h / p.force_time)
        a_t = math.exp(-h / p.torque_time)
        b_f = p.force_std * math.sqrt(1.0 - a_f * a_f)
        b_t = p.torque_std * math.sqrt(1.0 - a_t * a_t)
        coeffs = ((a_f, b_f),) * 3 + ((a_t, b_t),) * 3
        return [a * d + b * n for (a, b), d, n in zip(coeffs, values, normals, strict=True)]
