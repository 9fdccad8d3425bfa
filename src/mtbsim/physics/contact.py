"""Penalty contact with the plane wall z = z_wall (paper eq. 7, physical signs).

The wall pushes a penetrating sample point out along ``n_c = +z`` with a force
``k * delta`` (``delta`` >= 0 the penetration depth). Damping acts only while the
penetration grows; in Stokes flow it is a velocity-proportional term, so it enters the
6x6 resistance matrix rather than the right-hand side (see ``docs/model.md``).
All torques are about a reference point ``ref`` (the head centre).
"""

import numpy as np

from mtbsim.physics.jit import njit
from mtbsim.physics.typing import FloatArray


@njit(cache=True, error_model="numpy")
def ellipsoid_lowest_point(centre: FloatArray, R: FloatArray, a: float, b: float,
                           out: FloatArray) -> None:
    """Lowest point of a prolate spheroid (semi-axes a, b, b along body x, y, z).

    Parameters
    ----------
    centre : ndarray (3,)
        Centre in the lab, m.
    R : ndarray (3, 3)
        Body -> lab rotation.
    a, b : float
        Semi-axes, m.
    out : ndarray (3,)
        Overwritten with the lab position of the point with the smallest z.

    Notes
    -----
    Support point of the ellipsoid ``x^T A^{-1} x <= 1``, ``A = R diag(a^2, b^2, b^2) R^T``
    in the direction ``-e_z``: ``x = c - A e_z / sqrt(e_z^T A e_z)``.
    """
    a2 = a * a
    b2 = b * b
    # A e_z = R diag(a2, b2, b2) R^T e_z; R^T e_z is the third row of R.
    ax = a2 * R[2, 0]
    ay = b2 * R[2, 1]
    az = b2 * R[2, 2]
    s = np.sqrt(a2 * R[2, 0] ** 2 + b2 * (R[2, 1] ** 2 + R[2, 2] ** 2))
    for i in range(3):
        out[i] = centre[i] - (R[i, 0] * ax + R[i, 1] * ay + R[i, 2] * az) / s


@njit(cache=True, error_model="numpy")
def penetration(z: float, radius: float, z_wall: float) -> float:
    """Penetration depth, m, of a body surface point into the wall (<= 0: no contact).

    ``z`` is the height of the sample point (m), ``radius`` the distance from it to the
    surface facing the wall (0 for a surface point, the filament radius for a tail
    centreline point).
    """
    return z_wall - (z - radius)


@njit(cache=True, error_model="numpy")
def add_normal_force(point: FloatArray, ref: FloatArray, fz: float, F: FloatArray) -> None:
    """Add a wall-normal force ``fz`` (N, along +z) acting at ``point`` to ``F``.

    ``F = [force; torque about ref]``; the torque is ``(point - ref) x (0, 0, fz)``.
    """
    F[2] += fz
    F[3] += (point[1] - ref[1]) * fz
    F[4] -= (point[0] - ref[0]) * fz


@njit(cache=True, error_model="numpy")
def add_normal_damper(point: FloatArray, ref: FloatArray, c: float, K: FloatArray) -> None:
    """Add a wall-normal damper ``c`` (N s/m) at ``point`` to the resistance ``K``.

    The damper resists the point's normal velocity
    ``v_z = J [U; Omega]`` with ``J = (0, 0, 1, ry, -rx, 0)``, ``r = point - ref``,
    so it adds ``c J^T J`` (symmetric positive semi-definite).
    """
    rx = point[0] - ref[0]
    ry = point[1] - ref[1]
    J = (1.0, ry, -rx)
    for i in range(3):
        for j in range(3):
            K[2 + i, 2 + j] += c * J[i] * J[j]


@njit(cache=True, error_model="numpy")
def normal_velocity(point: FloatArray, ref: FloatArray, v: FloatArray) -> float:
    """Wall-normal velocity (m/s) of a body point for the rigid-body velocity ``v``.

    ``v = [U; Omega]`` in the lab, about ``ref``: ``v_z = U_z + (Omega x r)_z``.
    """
    rx = point[0] - ref[0]
    ry = point[1] - ref[1]
    return v[2] + v[3] * ry - v[4] * rx
