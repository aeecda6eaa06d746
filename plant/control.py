r"""Cascaded flight controller: position PID -> thrust vector -> attitude -> torques -> rotors.

Position loop (ground frame, per axis, with ``e_r = r_r - r``, ``e_v = v_r - v``
and the integral ``xi`` of ``e_r``):

.. math::
    a_d = a_r + K_p e_r + K_v e_v + K_i \xi, \quad
    F_d = m (a_d - g_g) = m (a_d + g e_3)

``F_d`` is the desired thrust vector. Its vertical part is clipped to
``[0.3, 0.9] T_max`` and its horizontal part to ``F_z tan(tilt_max)`` (tilt
limit). The desired body z axis is ``b_3 = F_d / |F_d|``; because
``R(alpha) e_3 = (sin theta, -sin phi cos theta, cos phi cos theta)`` depends on
roll and pitch only, the desired attitude is exactly the Euler triple

.. math::
    \theta_d = \arcsin b_{3x}, \quad \phi_d = \operatorname{atan2}(-b_{3y}, b_{3z}),
    \quad \psi_d = \psi_r

so the heading command is the 1-2-3 yaw that the plant reports. The thrust is
the projection ``T = F_d . R e_3`` on the actual body z axis (Lee et al.,
2010), which backs off while the attitude is still far from the desired one.

Attitude loop (body frame), tilt-prioritised (Brescianini, Hehn and
D'Andrea, 2013): the error quaternion ``q_e = q^* (x) q_d = (w, x, y, z)``,
the rotation from the actual to the desired body frame, is split into a
tilt part and a yaw part about the body z axis, ``q_e = q_{tilt} (x) q_{yaw}``,

.. math::
    q_{yaw} = (w, 0, 0, z) / n, \quad
    q_{tilt} = (n, (w x - y z) / n, (w y + x z) / n, 0), \quad
    n = \sqrt{w^2 + z^2}

and ``e = 2 (q_{tilt,x}, q_{tilt,y}, sgn(w) q_{yaw,z})`` (the rotation
vector for small errors; the sign takes the short way round in yaw, the
tilt part does not depend on the sign of ``q_e``). A large heading error
therefore never tilts the vehicle:

.. math::
    \tau = J (K_R e - K_\omega (\omega - \omega_d) + \dot\omega_d)
            + \omega \times J \omega, \quad
    \omega_d = (0, 0, \dot\psi_r), \; \dot\omega_d = (0, 0, \ddot\psi_r)

(``omega_d`` is exact for a pure change of the last Euler angle). The
gyroscopic term is cancelled, so each axis is linearised to a double
integrator ``e'' = u``. ``RotorSet.allocate`` turns ``(T, tau)`` into rotor
speed commands.

The controller runs once per integration step and its output is held over
the step (zero-order hold), like a flight controller running at the IMU rate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from plant.config import VehicleParams
from plant.dynamics import POS, QUAT, RATE, VEL
from plant.guidance import Reference
from plant.rotations import body_z_axis, quat_conjugate, quat_from_euler, quat_multiply
from plant.rotors import RotorSet


@dataclass(frozen=True)
class ControlGains:
    """Controller gains, set by pole placement.

    The gains are in acceleration units, so they do not depend on mass or
    inertia. Each loop is placed on the linearised model, then checked with
    python-control (``tests/test_plant.py``) including the 0.01 s motor lag
    and the half-step delay of the zero-order hold at 100 Hz.

    Position (each ground axis): the error obeys
    ``s^3 + K_v s^2 + K_p s + K_i = 0``, placed at
    ``(s + a)(s^2 + 2 zeta w s + w^2)`` with ``w = 2 rad/s``, ``zeta = 0.8``,
    ``a = 0.5 1/s``: ``K_v = 3.7 1/s``, ``K_p = 5.6 1/s^2``, ``K_i = 2.0
    1/s^3``. 2 rad/s is 7 times slower than the attitude loop, so the cascade
    separates; the slow integral pole removes the steady offset that the
    disturbance force causes without adding overshoot.

    Attitude (each body axis): ``s^2 + K_w s + K_R = 0`` at
    ``w_n = 15 rad/s``, ``zeta = 0.8`` for roll and pitch (``K_R = 225 1/s^2``,
    ``K_w = 24 1/s``) and ``w_n = 5 rad/s``, ``zeta = 0.9`` for yaw
    (``K_R = 25``, ``K_w = 9``). 15 rad/s is about as fast as the motor lag
    (pole at 100 rad/s) and the hold (5 ms delay) allow: the roll/pitch loop
    keeps 48 deg of phase margin and a gain margin of 8 (crossover 25 rad/s);
    yaw is slower (65 deg) because its torque (rotor drag, ``km / kf =
    0.02 m``) saturates first. The position loop, closed around the attitude
    loop, has 68 deg of phase margin at 4 rad/s.

    Attributes
    ----------
    pos_frequency, pos_damping, pos_integral_pole : float
        ``w`` (rad/s), ``zeta`` and ``a`` (1/s) of the position loop.
    integral_limit : float
        Largest acceleration the integral may command per axis, m/s^2 (anti-windup).
    att_frequency, att_damping : float
        ``w_n`` (rad/s) and ``zeta`` of the roll and pitch loops.
    yaw_frequency, yaw_damping : float
        ``w_n`` (rad/s) and ``zeta`` of the yaw loop.
    """

    pos_frequency: float = 2.0
    pos_damping: float = 0.8
    pos_integral_pole: float = 0.5
    integral_limit: float = 2.0
    att_frequency: float = 15.0
    att_damping: float = 0.8
    yaw_frequency: float = 5.0
    yaw_damping: float = 0.9

    @property
    def position(self) -> tuple[float, float, float]:
        """``(K_p, K_v, K_i)`` of the position loop, (1/s^2, 1/s, 1/s^3)."""
        w, z, a = self.pos_frequency, self.pos_damping, self.pos_integral_pole
        return (w * w + 2.0 * z * w * a, 2.0 * z * w + a, a * w * w)

    @property
    def attitude(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """``(K_R, K_omega)`` per body axis x, y, z, (1/s^2, 1/s)."""
        wa, za, wy, zy = self.att_frequency, self.att_damping, self.yaw_frequency, self.yaw_damping
        return ((wa * wa, wa * wa, wy * wy), (2.0 * za * wa, 2.0 * za * wa, 2.0 * zy * wy))


class Controller:
    """The cascaded controller with its integrator state.

    Parameters
    ----------
    vehicle : VehicleParams
        Mass and inertia.
    rotors : RotorSet
        Allocation to rotor speeds.
    g : float
        Gravity magnitude, m/s^2.
    tilt_max : float
        Largest commanded tilt of the thrust axis from the vertical, rad.
    gains : ControlGains
        Loop gains.
    """

    def __init__(
        self,
        vehicle: VehicleParams,
        rotors: RotorSet,
        g: float,
        tilt_max: float,
        gains: ControlGains = ControlGains(),  # noqa: B008 - frozen, immutable
    ) -> None:
        self._rotors = rotors
        self._mass = vehicle.mass
        self._inertia = vehicle.inertia
        self._g = g
        self._tan_tilt = math.tan(tilt_max)
        self._thrust_range = (0.3 * vehicle.max_thrust, 0.9 * vehicle.max_thrust)
        self._kp, self._kv, self._ki = gains.position
        self._k_att, self._k_rate = gains.attitude
        self._integral_max = gains.integral_limit / self._ki
        self.integral = [0.0, 0.0, 0.0]

    def coefficients(self) -> dict[str, Any]:
        """The derived coefficients, named as the fields of the C core's ``PlantController``."""
        return {"mass": self._mass, "inertia": self._inertia, "g": self._g,
                "tan_tilt": self._tan_tilt, "thrust_range": self._thrust_range,
                "kp": self._kp, "kv": self._kv, "ki": self._ki, "k_att": self._k_att,
                "k_rate": self._k_rate, "integral_max": self._integral_max}

    def _thrust_vector(self, x: Sequence[float], ref: Reference, h: float) -> list[float]:
        """Position PID: desired thrust vector ``F_d``, ground frame, N (tilt-limited)."""
        kp, kv, ki, limit = self._kp, self._kv, self._ki, self._integral_max
        e_pos = [r - p for r, p in zip(ref.position, x[POS], strict=True)]
        self.integral = [
            min(max(i + e * h, -limit), limit) for i, e in zip(self.integral, e_pos, strict=True)
        ]
        m = self._mass
        fx, fy, fz = (
            m * (a + kp * e + kv * (rv - v) + ki * i)
            for a, e, rv, v, i in zip(ref.accel, e_pos, ref.velocity, x[VEL], self.integral,
                                      strict=True)
        )
        low, high = self._thrust_range
        fz = min(max(fz + m * self._g, low), high)
        horizontal = math.hypot(fx, fy)
        horizontal_max = fz * self._tan_tilt
        if horizontal > horizontal_max:
            scale = horizontal_max / horizontal
            fx, fy = fx * scale, fy * scale
        return [fx, fy, fz]

    def _torque(self, x: Sequence[float], q_d: Sequence[float], ref: Reference) -> list[float]:
        """Tilt-prioritised attitude PD with gyroscopic cancellation: body torques, N m."""
        ew, ex, ey, ez = quat_multiply(quat_conjugate(x[QUAT]), q_d)
        n = math.sqrt(ew * ew + ez * ez)
        if n < 1e-9:  # upside down relative to q_d: the yaw part is undefined
            ew, ez, n = 1.0, 0.0, 1.0
        two_over_n = 2.0 / n
        err = (
            two_over_n * (ew * ex - ey * ez),
            two_over_n * (ew * ey + ex * ez),
            math.copysign(two_over_n, ew) * ez,
        )
        p, q, r = x[RATE]
        rate_err = (p, q, r - ref.heading_rate)
        ff = (0.0, 0.0, ref.heading_accel)
        jx, jy, jz = self._inertia
        alpha = [
            f + k * e - c * w
            for f, k, e, c, w in zip(ff, self._k_att, err, self._k_rate, rate_err, strict=True)
        ]
        return [
            jx * alpha[0] + (jz - jy) * q * r,
            jy * alpha[1] + (jx - jz) * r * p,
            jz * alpha[2] + (jy - jx) * p * q,
        ]

    def command(self, x: Sequence[float], ref: Reference, h: float) -> list[float]:
        """Rotor speed commands for the state ``x`` and the reference ``ref``.

        Parameters
        ----------
        x : sequence of 17 floats
            Plant state (``plant.dynamics``).
        ref : Reference
            Guidance reference at the current time.
        h : float
            Control step (integrator update), s.

        Returns
        -------
        list of float
            Four rotor speed commands, rad/s.
        """
        fx, fy, fz = self._thrust_vector(x, ref, h)
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        theta_d = math.asin(fx / norm)
        phi_d = math.atan2(-fy, fz)
        q_d = quat_from_euler(phi_d, theta_d, ref.heading)
        bx, by, bz = body_z_axis(x[QUAT])
        thrust = fx * bx + fy * by + fz * bz  # T = F_d . R e3
        return self._rotors.allocate(max(thrust, 0.0), *self._torque(x, q_d, ref))
