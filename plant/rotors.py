r"""Four rotors in X configuration: forces and torques, motor lag, control allocation.

Body axes: x forward, y left, z up (along the thrust). Rotor ``i`` (1..4) sits
at azimuth ``45 + 90 (i - 1)`` deg from the body x axis (front-left,
rear-left, rear-right, front-right), at distance ``arm`` from the centre of
mass. Rotors 1 and 3 spin counter-clockwise seen from above, so their
reaction torque on the body is ``-km w^2`` about z; rotors 2 and 4 spin
clockwise, ``+km w^2``.

With per-rotor thrusts ``f_i = kf w_i^2`` the collective thrust and the body
torques are

.. math::
    \begin{bmatrix} T \\ \tau_x \\ \tau_y \\ \tau_z \end{bmatrix}
    = M f, \quad
    M = \begin{bmatrix} 1 & 1 & 1 & 1 \\ y_1 & y_2 & y_3 & y_4 \\
        -x_1 & -x_2 & -x_3 & -x_4 \\ s_1 c & s_2 c & s_3 c & s_4 c \end{bmatrix},
    \quad c = k_m / k_f

and the motors follow ``dw_i/dt = (w_cmd_i - w_i) / tau_m`` (``motor_lag``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from plant.config import VehicleParams

#: Sign of each rotor's reaction torque about the body z axis.
SPIN = (-1.0, 1.0, -1.0, 1.0)


def _max_scale(base: Sequence[float], direction: Sequence[float], upper: float) -> float:
    """Largest ``k`` in [0, 1] with ``0 <= base + k direction <= upper`` element-wise.

    ``base`` must already lie inside the bounds.
    """
    k = 1.0
    for b, d in zip(base, direction, strict=True):
        if d > 0.0:
            k = min(k, (upper - b) / d)
        elif d < 0.0:
            k = min(k, -b / d)
    return max(k, 0.0)


class RotorSet:
    """Rotor geometry and coefficients, with the allocation matrix inverted once.

    Parameters
    ----------
    vehicle : VehicleParams
        Arm length, ``kf``, ``km``, motor time constant and speed limit.
    """

    __slots__ = ("_kf", "_inv_tau", "_max_speed", "_max_force", "_mix", "_roll_pitch", "_yaw")

    def __init__(self, vehicle: VehicleParams) -> None:
        azimuths = [math.pi / 4.0 + k * math.pi / 2.0 for k in range(4)]
        xs = [vehicle.arm * math.cos(a) for a in azimuths]
        ys = [vehicle.arm * math.sin(a) for a in azimuths]
        ratio = vehicle.torque_coeff / vehicle.thrust_coeff
        mix = np.array([[1.0] * 4, ys, [-x for x in xs], [s * ratio for s in SPIN]])
        unmix = np.linalg.inv(mix)
        self._kf = vehicle.thrust_coeff
        self._inv_tau = 1.0 / vehicle.motor_time_constant
        self._max_speed = vehicle.max_speed
        self._max_force = vehicle.thrust_coeff * vehicle.max_speed**2
        self._mix = tuple(tuple(row) for row in mix.tolist())
        # Columns of M^-1 for tau_x, tau_y and tau_z; the thrust column is 1/4 each.
        self._roll_pitch = tuple(tuple(row[1:3]) for row in unmix.tolist())
        self._yaw = tuple(row[3] for row in unmix.tolist())

    def coefficients(self) -> dict[str, Any]:
        """The derived coefficients, named as the fields of the C core's ``PlantRotors``."""
        return {"kf": self._kf, "inv_tau": self._inv_tau, "max_speed": self._max_speed,
                "max_force": self._max_force, "mix": self._mix, "roll_pitch": self._roll_pitch,
                "yaw": self._yaw}

    def wrench(self, speeds: Sequence[float]) -> tuple[float, float, float, float]:
        """Collective thrust and body torques of the rotors at ``speeds``.

        Parameters
        ----------
        speeds : sequence of 4 floats
            Rotor speeds, rad/s.

        Returns
        -------
        tuple of float
            ``(T, tau_x, tau_y, tau_z)``: thrust along body z (N) and torques
            about the body axes (N m).
        """
        kf = self._kf
        f = [kf * w * w for w in speeds]
        m = self._mix
        return (
            f[0] + f[1] + f[2] + f[3],
            m[1][0] * f[0] + m[1][1] * f[1] + m[1][2] * f[2] + m[1][3] * f[3],
            m[2][0] * f[0] + m[2][1] * f[1] + m[2][2] * f[2] + m[2][3] * f[3],
            m[3][0] * f[0] + m[3][1] * f[1] + m[3][2] * f[2] + m[3][3] * f[3],
        )

    def motor_lag(self, speeds: Sequence[float], commands: Sequence[float]) -> list[float]:
        """Rotor accelerations ``(w_cmd - w) / tau_m``, rad/s^2."""
        inv_tau = self._inv_tau
        return [(c - w) * inv_tau for w, c in zip(speeds, commands, strict=True)]

    def allocate(self, thrust: float, tau_x: float, tau_y: float, tau_z: float) -> list[float]:
        """Rotor speed commands for a demanded thrust and torques, with saturation handling.

        Priorities, highest first: roll and pitch torque (they keep the
        vehicle upright), collective thrust, yaw torque. The roll/pitch part
        of ``M^-1 [T, tau]`` is shrunk only if it alone does not fit in
        ``[0, f_max]``; the collective is then clipped to the range that
        leaves room for it, and the yaw part is scaled down until every rotor
        fits. Roll/pitch and yaw parts sum to zero over the rotors, so the
        thrust is kept whenever the collective fits.

        Parameters
        ----------
        thrust : float
            Demanded collective thrust, N.
        tau_x, tau_y, tau_z : float
            Demanded body torques, N m.

        Returns
        -------
        list of float
            Four rotor speed commands in [0, max_speed], rad/s.
        """
        f_max = self._max_force
        rp = [a * tau_x + b * tau_y for a, b in self._roll_pitch]
        low, high = min(rp), max(rp)
        if high - low > f_max:
            shrink = f_max / (high - low)
            rp = [r * shrink for r in rp]
            low, high = low * shrink, high * shrink
        collective = min(max(0.25 * thrust, -low), f_max - high)
        base = [collective + r for r in rp]
        yaw = [c * tau_z for c in self._yaw]
        k = _max_scale(base, yaw, f_max)
        inv_kf = 1.0 / self._kf
        max_speed = self._max_speed
        return [
            min(math.sqrt(max(b + k * y, 0.0) * inv_kf), max_speed)
            for b, y in zip(base, yaw, strict=True)
        ]
