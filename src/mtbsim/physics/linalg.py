"""Small compiled linear-algebra helpers shared by the physics kernels.

All functions write into caller-provided arrays where a result is an array, so the
hot loops allocate nothing.
"""

import numpy as np

from mtbsim.physics.jit import njit
from mtbsim.physics.typing import FloatArray


@njit(entry=True, cache=True, error_model="numpy")
def quat_to_matrix(q: FloatArray, out: FloatArray) -> None:
    """Rotation matrix of a unit quaternion ``q = [w, x, y, z]`` (body -> lab).

    The quaternion is normalised on the fly, so a slightly drifted state is harmless.
    """
    n = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    w = q[0] / n
    x = q[1] / n
    y = q[2] / n
    z = q[3] / n
    out[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    out[0, 1] = 2.0 * (x * y - w * z)
    out[0, 2] = 2.0 * (x * z + w * y)
    out[1, 0] = 2.0 * (x * y + w * z)
    out[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    out[1, 2] = 2.0 * (y * z - w * x)
    out[2, 0] = 2.0 * (x * z - w * y)
    out[2, 1] = 2.0 * (y * z + w * x)
    out[2, 2] = 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True, error_model="numpy")
def quat_rate(q: FloatArray, omega: FloatArray, out: FloatArray) -> None:
    """Time derivative of the body->lab quaternion for a lab-frame angular velocity.

    ``dq/dt = 0.5 * [0, omega] (x) q`` (Hamilton product, lab-frame ``omega``, rad/s).
    """
    w, x, y, z = q[0], q[1], q[2], q[3]
    ox, oy, oz = omega[0], omega[1], omega[2]
    out[0] = 0.5 * (-ox * x - oy * y - oz * z)
    out[1] = 0.5 * (ox * w + oy * z - oz * y)
    out[2] = 0.5 * (-ox * z + oy * w + oz * x)
    out[3] = 0.5 * (ox * y - oy * x + oz * w)


@njit(cache=True, error_model="numpy")
def cholesky_lower(A: FloatArray, L: FloatArray) -> bool:
    """Lower Cholesky factor ``L`` of the symmetric positive definite ``A`` (lower
    triangle read). Returns False when ``A`` is not positive definite."""
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if s <= 0.0:
            return False
        d = np.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
        for i in range(j):
            L[i, j] = 0.0
    return True


@njit(cache=True, error_model="numpy")
def bracket(xs: FloatArray, x: float) -> int:
    """Index ``i`` with ``xs[i] <= x < xs[i + 1]`` (bisection) in the strictly
    increasing ``xs``, for ``xs[0] <= x < xs[-1]``: the interval of a piecewise-linear
    interpolation."""
    lo, hi = 0, xs.shape[0] - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xs[mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True, error_model="numpy")
def apply_inverse_transpose(L: FloatArray, b: FloatArray, x: FloatArray) -> None:
    """``x = L^-T b`` for a lower triangular ``L`` (``x`` may be ``b``): ``x`` has
    covariance ``(L L^T)^-1`` when ``b ~ N(0, I)``; the back substitution of
    :func:`cholesky_solve`."""
    n = L.shape[0]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@njit(cache=True, error_model="numpy")
def cholesky_solve(L: FloatArray, b: FloatArray, x: FloatArray) -> None:
    """``x = (L L^T)^-1 b`` for a lower triangular ``L``."""
    n = L.shape[0]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    apply_inverse_transpose(L, x, x)


@njit(cache=True, error_model="numpy")
def solve_spd(A: FloatArray, b: FloatArray, work: FloatArray, x: FloatArray) -> bool:
    """Solve ``A x = b`` for a symmetric positive definite ``A`` by Cholesky.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Symmetric positive definite; only the lower triangle is read. Not modified.
    b : ndarray, shape (n,)
    work : ndarray, shape (n, n)
        Scratch, overwritten with the Cholesky factor.
    x : ndarray, shape (n,)
        Overwritten with the solution.

    Returns
    -------
    bool
        False when ``A`` is not positive definite to working precision
        (``x`` is then undefined).
    """
    if not cholesky_lower(A, work):
        return False
    cholesky_solve(work, b, x)
    return True


@njit(cache=True, error_model="numpy")
def wrap_angle(x: float) -> float:
    """Angle ``x`` (rad) wrapped into ``(-pi, pi]``; returned unchanged if already inside."""
    if -np.pi < x <= np.pi:
        return x
    t = np.pi - x
    return np.pi - (t - 2.0 * np.pi * np.floor(t / (2.0 * np.pi)))
