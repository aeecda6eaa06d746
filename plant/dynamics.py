r"""Rigid-body 6-DOF dynamics of the quadcopter and a fixed-step RK4 integrator.

State vector ``x`` (17 floats, a plain list):

==========  =========================  ======================================
indices     quantity                   frame, unit
==========  =========================  ======================================
0:3         position ``r``             ground ENU, m
3:6         velocity ``v``             ground ENU, m/s
6:10        quaternion ``q``           body to ground, ``(w, x, y, z)``
10:13       angular velocity ``w``     body axes, rad/s
13:17       rotor speeds ``Omega``     rad/s
==========  =========================  ======================================

Equations (``J`` diagonal, ``T`` and ``tau`` from ``RotorSet.wrench``, ``f_d``
a ground-frame disturbance force, ``tau_d`` a body-frame disturbance torque):

.. math::
    \dot r = v, \quad
    m \dot v = T R(q) e_3 + f_d + m g_g, \quad g_g = -g e_3

    \dot q = \tfrac12 q \otimes (0, \omega), \quad
    J \dot\omega = \tau + \tau_d + J\omega \times \omega, \quad
    \dot\Omega_i = (\Omega_{cmd,i} - \Omega_i) / \tau_m

The rotors' own angular momentum is neglected.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from plant.config import VehicleParams
from plant.rotations import body_z_axis
from plant.rotors import RotorSet

STATE_SIZE = 17
POS, VEL, QUAT, RATE, ROTOR = slice(0, 3), slice(3, 6), slice(6, 10), slice(10, 13), slice(13, 17)

#: Inputs held over one step: rotor speed commands (4), disturbance force
#: (3, ground, N), disturbance torque (3, body, N m).
Inputs = tuple[Sequence[float], Sequence[float], Sequence[float]]


class RigidBody:
    """Right-hand side ``dx/dt = f(x, u)`` of the quadcopter.

    Parameters
    ----------
    vehicle : VehicleParams
        Mass and inertia.
    rotors : RotorSet
        Rotor forces, torques and motor lag.
    g : float
        Gravity magnitude, m/s^2.
    """

    __slots__ = ("_rotors", "_inv_mass", "_g", "_jx", "_jy", "_jz")

    def __init__(self, vehicle: VehicleParams, rotors: RotorSet, g: float) -> None:
        self._rotors = rotors
        self._inv_mass = 1.0 / vehicle.mass
        self._g = g
        self._jx, self._jy, self._jz = vehicle.inertia

    def coefficients(self) -> dict[str, float]:
        """The derived coefficients, named as the fields of the C core's ``PlantBody``."""
        return {"inv_mass": self._inv_mass, "g": self._g,
                "jx": self._jx, "jy": self._jy, "jz": self._jz}

    def _velocity_rate(
        self, thrust: float, q: Sequence[float], force: Sequence[float]
    ) -> tuple[float, float, float]:
        """``dv/dt = (T R(q) e3 + f_d) / m - g e3``, ground components, m/s^2."""
        inv_m = self._inv_mass
        bx, by, bz = body_z_axis(q)
        return (
            (thrust * bx + force[0]) * inv_m,
            (thrust * by + force[1]) * inv_m,
            (thrust * bz + force[2]) * inv_m - self._g,
        )

    def acceleration(
        self, x: Sequence[float], force: Sequence[float]
    ) -> tuple[float, float, float]:
        """Translational acceleration ``dv/dt`` of the state ``x``, ground components, m/s^2.

        Parameters
        ----------
        x : sequence of 17 floats
            State vector.
        force : sequence of 3 floats
            Disturbance force, ground components, N.
        """
        return self._velocity_rate(self._rotors.wrench(x[ROTOR])[0], x[QUAT], force)

    def derivative(self, x: Sequence[float], u: Inputs) -> list[float]:
        """State derivative ``dx/dt`` (see the module docstring).

        Parameters
        ----------
        x : sequence of 17 floats
            State vector.
        u : Inputs
            ``(rotor speed commands, disturbance force, disturbance torque)``.

        Returns
        -------
        list of float
            ``dx/dt``, 17 floats.
        """
        commands, force, torque = u
        speeds = x[ROTOR]
        thrust, tx, ty, tz = self._rotors.wrench(speeds)
        quat = x[QUAT]
        qw, qx, qy, qz = quat
        p, q, r = x[RATE]
        jx, jy, jz = self._jx, self._jy, self._jz
        return [
            x[3], x[4], x[5],
            *self._velocity_rate(thrust, quat, force),
            -0.5 * (qx * p + qy * q + qz * r),
            0.5 * (qw * p + qy * r - qz * q),
            0.5 * (qw * q + qz * p - qx * r),
            0.5 * (qw * r + qx * q - qy * p),
            (tx + torque[0] + (jy - jz) * q * r) / jx,
            (ty + torque[1] + (jz - jx) * r * p) / jy,
            (tz + torque[2] + (jx - jy) * p * q) / jz,
            *self._rotors.motor_lag(speeds, commands),
        ]  # fmt: skip


def rk4_step(
    f: Callable[[Sequence[float], Inputs], list[float]], x: list[float], u: Inputs, h: float
) -> list[float]:
    """One classical Runge-Kutta step of ``dx/dt = f(x, u)`` with ``u`` held constant.

    Parameters
    ----------
    f : callable
        Right-hand side ``f(x, u)``.
    x : list of float
        State at the start of the step.
    u : Inputs
        Inputs held over the step.
    h : float
        Step, s.

    Returns
    -------
    list of float
        State at the end of the step.
    """
    half = 0.5 * h
    k1 = f(x, u)
    k2 = f([a + half * b for a, b in zip(x, k1, strict=True)], u)
    k3 = f([a + half * b for a, b in zip(x, k2, strict=True)], u)
    k4 = f([a + h * b for a, b in zip(x, k3, strict=True)], u)
    sixth = h / 6.0
    return [
        a + sixth * (b1 + 2.0 * (b2 + b3) + b4)
        for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)
    ]
