"""Scalar rotation helpers: unit quaternions, direction cosine matrices, Euler angles 1-2-3.

Conventions (``PROBLEM.md``):

* A quaternion ``q = (w, x, y, z)`` (scalar first, Hamilton product) is the
  rotation ``R = D^T = D^{g/b}`` that maps body components to ground
  components, ``v_g = R v_b``.
* ``D = D^{b/g}`` maps ground components to body components, ``v_b = D v_g``.
  It is returned row-major as a flat 9-tuple ``(D00, D01, D02, D10, ...)``.
* Euler angles 1-2-3, ``D(alpha) = D3(psi) D2(theta) D1(phi)`` with passive
  elementary rotations; equivalently ``R = Rx(phi) Ry(theta) Rz(psi)`` with
  active ones (scipy's intrinsic ``"XYZ"``).

Everything works on plain Python floats: these run several times per
integration step, where numpy's per-call overhead would dominate.
The plant is bundled alone into an FMU, so it does not share the estimator's helpers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

Quaternion = tuple[float, float, float, float]
Dcm = tuple[float, float, float, float, float, float, float, float, float]

_TWO_PI = 2.0 * math.pi


def wrap_angle(angle: float) -> float:
    """Wrap an angle to the half-open interval (-pi, pi].

    Parameters
    ----------
    angle : float
        Angle, rad.

    Returns
    -------
    float
        The equivalent angle in (-pi, pi], rad.
    """
    wrapped = math.remainder(angle, _TWO_PI)  # in [-pi, pi]
    return wrapped + _TWO_PI if wrapped <= -math.pi else wrapped


def quat_conjugate(q: Sequence[float]) -> Quaternion:
    """Conjugate ``(w, -x, -y, -z)``, the inverse of a unit quaternion."""
    return (q[0], -q[1], -q[2], -q[3])


def quat_multiply(a: Sequence[float], b: Sequence[float]) -> Quaternion:
    """Hamilton product ``a (x) b`` of two quaternions ``(w, x, y, z)``."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_from_euler(phi: float, theta: float, psi: float) -> Quaternion:
    r"""Quaternion of the Euler angles 1-2-3.

    .. math:: q = q_x(\phi) \otimes q_y(\theta) \otimes q_z(\psi),
              \quad R(q) = R_x(\phi) R_y(\theta) R_z(\psi) = D(\alpha)^T

    Parameters
    ----------
    phi, theta, psi : float
        Roll, pitch and yaw of the body with respect to the ground, rad.

    Returns
    -------
    Quaternion
        Unit quaternion ``(w, x, y, z)`` of the body-to-ground rotation.
    """
    cp, sp = math.cos(0.5 * phi), math.sin(0.5 * phi)
    ct, st = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cs, ss = math.cos(0.5 * psi), math.sin(0.5 * psi)
    # m = q_x(phi) (x) q_y(theta), then m (x) q_z(psi).
    mw, mx, my, mz = cp * ct, sp * ct, cp * st, sp * st
    return (mw * cs - mz * ss, mx * cs + my * ss, my * cs - mx * ss, mz * cs + mw * ss)


def quat_to_dcm(q: Sequence[float]) -> Dcm:
    """Direction cosine matrix ``D = D^{b/g} = R(q)^T`` (ground to body), row-major.

    Parameters
    ----------
    q : sequence of 4 floats
        Unit quaternion ``(w, x, y, z)`` of the body-to-ground rotation.

    Returns
    -------
    Dcm
        ``D`` as a flat row-major 9-tuple.
    """
    w, x, y, z = q
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return (
        1.0 - 2.0 * (yy + zz), 2.0 * (xy + wz), 2.0 * (xz - wy),
        2.0 * (xy - wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz + wx),
        2.0 * (xz + wy), 2.0 * (yz - wx), 1.0 - 2.0 * (xx + yy),
    )  # fmt: skip


def dcm_apply(d: Sequence[float], v: Sequence[float]) -> tuple[float, float, float]:
    """Matrix-vector product ``d v`` for a row-major 3x3 matrix ``d``."""
    v0, v1, v2 = v
    return (
        d[0] * v0 + d[1] * v1 + d[2] * v2,
        d[3] * v0 + d[4] * v1 + d[5] * v2,
        d[6] * v0 + d[7] * v1 + d[8] * v2,
    )


def _half_open(angle: float) -> float:
    """Map ``atan2``'s ``-pi`` to ``pi`` so the result lies in (-pi, pi]."""
    return angle + _TWO_PI if angle <= -math.pi else angle


def euler_from_dcm(d: Sequence[float]) -> tuple[float, float, float]:
    r"""Euler angles 1-2-3 of ``D = D3(psi) D2(theta) D1(phi)``.

    .. math::
        \theta = \operatorname{atan2}(D_{20}, \sqrt{D_{00}^2 + D_{10}^2}),\;
        \phi = \operatorname{atan2}(-D_{21}, D_{22}),\;
        \psi = \operatorname{atan2}(-D_{10}, D_{00})

    Parameters
    ----------
    d : sequence of 9 floats
        ``D^{b/g}``, row-major.

    Returns
    -------
    tuple of float
        ``(phi, theta, psi)`` in rad; phi and psi in (-pi, pi], theta in [-pi/2, pi/2].
    """
    theta = math.atan2(d[6], math.hypot(d[0], d[3]))
    phi = _half_open(math.atan2(-d[7], d[8]))
    psi = _half_open(math.atan2(-d[3], d[0]))
    return phi, theta, psi


def heading(q: Sequence[float]) -> float:
    """Euler yaw ``psi`` (1-2-3 sequence) of the quaternion ``q = (w, x, y, z)``, rad."""
    w, x, y, z = q
    return _half_open(math.atan2(-2.0 * (x * y - w * z), 1.0 - 2.0 * (y * y + z * z)))


def body_z_axis(q: Sequence[float]) -> tuple[float, float, float]:
    """Ground components ``R(q) e3`` of the body z axis (the thrust direction)."""
    w, x, y, z = q
    return (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))
