"""Rotation utilities on SO(3) and for the Euler 1-2-3 parametrisation.

All functions accept a single vector (shape ``(3,)``) or a stack of them
(shape ``(..., 3)``) and return matching stacks, so the filters can treat
sigma points and ensemble members as one array.

Conventions (``PROBLEM.md``): ``D = D^{b/g}`` maps ground components to body
components; the Euler angles ``alpha = (phi, theta, psi)`` give
``D(alpha) = D3(psi) D2(theta) D1(phi)``. A body angular velocity ``omega``
(rad/s, body axes) moves the attitude as ``dD/dt = -[omega]x D``.
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * np.pi


def assemble(rows: list[list], lead: tuple[int, ...]) -> np.ndarray:
    """A 3 x 3 matrix, or a stack of shape ``lead + (3, 3)``, from nested rows.

    Entries are scalars or arrays of shape ``lead``. (``np.stack`` would do the
    same but costs several microseconds per call on the filters' hot path.)
    """
    if not lead:
        return np.array(rows, dtype=float)
    out = np.empty(lead + (3, 3))
    for i, row in enumerate(rows):
        for j, value in enumerate(row):
            out[..., i, j] = value
    return out


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix ``[v]x`` with ``[v]x a = v x a``; shape ``(..., 3, 3)``."""
    v = np.asarray(v, dtype=float)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return assemble([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]], v.shape[:-1])


def _norm(v: np.ndarray) -> np.ndarray | float:
    if v.ndim == 1:
        x, y, z = v.tolist()
        return math.sqrt(x * x + y * y + z * z)
    return np.linalg.norm(v, axis=-1)


def _series_ratio(angle, small, exact, series) -> np.ndarray | float:
    """``exact(angle)``, or its Taylor ``series(angle^2)`` below 1e-4 rad (avoids 0/0)."""
    if isinstance(angle, float):
        return series(angle * angle) if angle < 1e-4 else float(exact(angle))
    safe = np.where(small, 1.0, angle)
    return np.where(small, series(angle * angle), exact(safe))


def _rodrigues(phi: np.ndarray, a_of, b_of) -> np.ndarray:
    """``I + a [phi]x + b [phi]x^2`` written out entry by entry, for one or many vectors."""
    phi = np.asarray(phi, dtype=float)
    angle = _norm(phi)
    small = None if isinstance(angle, float) else angle < 1e-4
    a, b = _series_ratio(angle, small, *a_of), _series_ratio(angle, small, *b_of)
    x, y, z = phi.tolist() if phi.ndim == 1 else (phi[..., 0], phi[..., 1], phi[..., 2])
    d = 1.0 - b * angle * angle  # [phi]x^2 = phi phi' - |phi|^2 I
    return assemble(
        [
            [d + b * x * x, b * x * y - a * z, b * x * z + a * y],
            [b * x * y + a * z, d + b * y * y, b * y * z - a * x],
            [b * x * z - a * y, b * y * z + a * x, d + b * z * z],
        ],
        phi.shape[:-1],
    )


_SIN_RATIO = (lambda t: np.sin(t) / t, lambda t2: 1.0 - t2 / 6.0)
_COS_RATIO = (lambda t: (1.0 - np.cos(t)) / (t * t), lambda t2: 0.5 - t2 / 24.0)
_SINC_RATIO = (lambda t: (t - np.sin(t)) / (t * t * t), lambda t2: 1.0 / 6.0 - t2 / 120.0)


def so3_exp(phi: np.ndarray) -> np.ndarray:
    """Rotation matrix ``exp([phi]x)`` (Rodrigues' formula) of a rotation vector (rad)."""
    return _rodrigues(phi, _SIN_RATIO, _COS_RATIO)


def so3_left_jacobian(phi: np.ndarray) -> np.ndarray:
    r"""Left Jacobian of SO(3), :math:`J(\phi) = \int_0^1 \exp(s[\phi]_\times)\,ds`."""
    return _rodrigues(phi, _COS_RATIO, _SINC_RATIO)


def so3_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector ``phi`` (rad, ``|phi| <= pi``) with ``exp([phi]x) = R``; inverts so3_exp.

    The angle is ``atan2(|s|, c)`` from ``s = vee(R - R')/2 = sin(angle) axis``
    and ``c = (trace R - 1)/2``. Beyond 170 deg, where ``s`` loses the axis,
    the axis comes from the symmetric part ``(R + R')/2 - c I = (1 - c) axis axis'``
    (its largest diagonal entry's column), signed by ``s``.
    """
    R = np.asarray(R, dtype=float)
    s = 0.5 * np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0],
                        R[..., 1, 0] - R[..., 0, 1]], axis=-1)
    c = np.clip(0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0), -1.0, 1.0)
    sin = np.linalg.norm(s, axis=-1)
    angle = np.arctan2(sin, c)
    ratio = np.where(angle < 1e-4, 1.0 + angle**2 / 6.0, angle / np.where(sin > 0, sin, 1.0))
    phi = ratio[..., None] * s
    near_pi = c < math.cos(math.radians(170.0))
    if not np.any(near_pi):
        return phi
    symmetric = 0.5 * (R + np.swapaxes(R, -1, -2)) - c[..., None, None] * np.eye(3)
    column = np.argmax(np.diagonal(symmetric, axis1=-2, axis2=-1), axis=-1)
    axis = np.take_along_axis(symmetric, column[..., None, None], axis=-1)[..., 0]
    norm = np.linalg.norm(axis, axis=-1, keepdims=True)  # 0 only where not near_pi
    axis = axis / np.where(norm > 0, norm, 1.0)
    axis = np.where((np.sum(axis * s, axis=-1) < 0)[..., None], -axis, axis)
    return np.where(near_pi[..., None], angle[..., None] * axis, phi)


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Wrap angles (rad) to ``(-pi, pi]``."""
    wrapped = np.mod(np.asarray(angle, dtype=float) + np.pi, TWO_PI) - np.pi
    return np.where(wrapped == -np.pi, np.pi, wrapped)


def euler_from_dcm(D: np.ndarray) -> np.ndarray:
    """Euler angles 1-2-3 of ``D = D3(psi) D2(theta) D1(phi)``, canonical branch.

    Returns ``(..., 3)`` with phi, psi in ``(-pi, pi]`` and theta in
    ``[-pi/2, pi/2]``. At ``theta = +-pi/2`` only ``phi -+ psi`` is defined;
    the split returned there is whatever ``atan2`` gives.
    """
    D = np.asarray(D, dtype=float)
    if D.ndim == 2:
        (d00, _, _), (d10, _, _), (d20, d21, d22) = D.tolist()
        phi, psi = math.atan2(-d21, d22), math.atan2(-d10, d00)
        theta = math.atan2(d20, math.hypot(d00, d10))
        return np.array([math.pi if phi == -math.pi else phi, theta,
                         math.pi if psi == -math.pi else psi])
    theta = np.arctan2(D[..., 2, 0], np.hypot(D[..., 0, 0], D[..., 1, 0]))
    phi = np.arctan2(-D[..., 2, 1], D[..., 2, 2])
    psi = np.arctan2(-D[..., 1, 0], D[..., 0, 0])
    return wrap_angle(np.stack([phi, theta, psi], axis=-1))


def other_branch(alpha: np.ndarray) -> np.ndarray:
    """The second Euler triple of the same attitude: ``(phi+pi, pi-theta, psi+pi)``.

    The map is smooth; its Jacobian is ``diag(1, -1, 1)``.
    """
    alpha = np.asarray(alpha, dtype=float)
    return np.stack([alpha[..., 0] + np.pi, np.pi - alpha[..., 1], alpha[..., 2] + np.pi], -1)


def nearest_equivalent(alpha: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Among the Euler triples equal to ``alpha`` as attitudes, the one closest to ``ref``.

    Both branches and all ``2 pi`` shifts are considered. Filters use this to
    keep sigma points and ensemble members continuous across the ``+-pi``
    wrap and across ``theta = +-pi/2``.
    """
    alpha = np.asarray(alpha, dtype=float)
    ref = np.asarray(ref, dtype=float)
    candidates = np.stack([alpha, other_branch(alpha)])
    shifted = ref + wrap_angle(candidates - ref)
    distance = np.sum((shifted - ref) ** 2, axis=-1)
    return np.where((distance[0] <= distance[1])[..., None], shifted[0], shifted[1])


def canonical_euler(alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Map Euler triples to the canonical ranges of ``INTERFACE.md``.

    Returns the canonical triple (phi, psi in ``(-pi, pi]``, theta in
    ``[-pi/2, pi/2]``) and a boolean telling where the branch was switched
    (there the attitude-error coordinates change sign in theta, so a
    covariance transforms with ``diag(1, -1, 1)``).
    """
    alpha = np.asarray(alpha, dtype=float)
    theta = wrap_angle(alpha[..., 1])
    flipped = np.abs(theta) > np.pi / 2
    branch = np.stack(
        [alpha[..., 0] + np.pi, np.where(theta > 0, np.pi, -np.pi) - theta, alpha[..., 2] + np.pi],
        axis=-1,
    )
    same = np.stack([alpha[..., 0], theta, alpha[..., 2]], axis=-1)
    return wrap_angle(np.where(flipped[..., None], branch, same)), flipped
