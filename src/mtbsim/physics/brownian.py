"""Thermal (Brownian) motion of a rigid body: counter-based noise and the increment.

The overdamped Langevin equation of a rigid body with the configuration-dependent
6x6 mobility ``M = K^-1`` (``K`` the resistance about the reference point) is, in Ito
form (Delong, Balboa Usabiaga & Donev, J. Chem. Phys. 143, 144107, 2015, eq. 7)::

    dX = M F dt + kT (div M) dt + sqrt(2 kT) M^(1/2) dW

with ``X`` the reference point and the orientation (the rotational part of ``dX`` a
lab-frame rotation vector, the divergence over it a Lie derivative). ``M^(1/2)`` is
any factor with ``M^(1/2) M^(T/2) = M``: with the Cholesky factor ``K = L L^T``,
``L^-T`` is one (``L^-T L^-1 = (L L^T)^-1``). ``div M`` is sampled by a random finite
difference (RFD; Delong et al. 2015, Sec. III B): for ``w ~ N(0, I)``,
``E[(M(X + delta D w) - M(X)) D^-1 w] / delta = div M + O(delta^2)`` (odd Gaussian
moments vanish), ``D = diag(l, l, l, 1, 1, 1)`` making the perturbation
dimensionally consistent.

The normal deviates are a pure function of ``(seed, stream, counter)`` (SplitMix64
finaliser, Steele, Lea & Flood, OOPSLA 2014; Box-Muller), so a run is bit-identical
whatever its chunking and no generator state is carried.
"""

import numpy as np

from mtbsim.physics.jit import njit
from mtbsim.physics.linalg import apply_inverse_transpose
from mtbsim.physics.typing import FloatArray

BOLTZMANN = 1.380649e-23
"""Boltzmann constant k_B, J/K (exact in the 2019 SI)."""

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


@njit(cache=True, inline="always")
def _mix(z):
    """SplitMix64 finaliser of a uint64."""
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


@njit(cache=True, inline="always")
def _uniform(key, i):
    """Uniform deviate in (0, 1) number ``i`` of the stream ``key`` (uint64 both)."""
    z = _mix(key + (i + np.uint64(1)) * _GOLDEN)
    return (np.float64(z >> np.uint64(11)) + 0.5) * (1.0 / 9007199254740992.0)


@njit(cache=True, inline="always")
def stream_key(seed: int | np.uint64, stream: int, counter: int) -> int:
    """uint64 key of the deviates of ``(seed, stream, counter)`` (all non-negative ints);
    an ``int`` when called from Python."""
    k = _mix(np.uint64(seed) + _GOLDEN)
    k = _mix(k ^ (np.uint64(stream) * _M1))
    return _mix(k ^ (np.uint64(counter) * _M2))


@njit(cache=True, inline="always")
def normal_deviates(seed: int | np.uint64, stream: int, counter: int,
                    out: FloatArray) -> None:
    """Fill ``out`` with standard normal deviates of ``(seed, stream, counter)``.

    Box-Muller on pairs of counter-based uniforms; a pure function of its arguments.
    """
    key = stream_key(seed, stream, counter)
    n = out.shape[0]
    for p in range((n + 1) // 2):
        u1 = _uniform(key, np.uint64(2 * p))
        u2 = _uniform(key, np.uint64(2 * p + 1))
        rad = np.sqrt(-2.0 * np.log(u1))
        out[2 * p] = rad * np.cos(2.0 * np.pi * u2)
        if 2 * p + 1 < n:
            out[2 * p + 1] = rad * np.sin(2.0 * np.pi * u2)


@njit(cache=True, error_model="numpy")
def rotate_quaternion(q: FloatArray, theta: FloatArray) -> None:
    """Turn the body -> lab quaternion ``q`` in place by the lab-frame rotation vector
    ``theta`` (rad): ``q <- exp(theta) q`` (Hamilton product), renormalised."""
    ang = np.sqrt(theta[0] ** 2 + theta[1] ** 2 + theta[2] ** 2)
    if ang == 0.0:
        return
    s = np.sin(0.5 * ang) / ang
    cw = np.cos(0.5 * ang)
    ax, ay, az = s * theta[0], s * theta[1], s * theta[2]
    w, x, y, z = q[0], q[1], q[2], q[3]
    q[0] = cw * w - ax * x - ay * y - az * z
    q[1] = cw * x + ax * w + ay * z - az * y
    q[2] = cw * y - ax * z + ay * w + az * x
    q[3] = cw * z + ax * y - ay * x + az * w
    n = np.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    for i in range(4):
        q[i] /= n


@njit(cache=True, error_model="numpy")
def brownian_displacement(L: FloatArray, kT: float, dt: float, xi: FloatArray,
                          out: FloatArray) -> None:
    """Thermal displacement ``sqrt(2 kT dt) L^-T xi`` (m, rad) of one Euler-Maruyama step.

    ``L`` is the lower Cholesky factor of the resistance ``K`` (SI), ``kT`` in J,
    ``dt`` in s, ``xi`` six standard normal deviates; ``out`` (6,) is overwritten.
    Its covariance is ``2 kT dt M`` (fluctuation-dissipation).
    """
    apply_inverse_transpose(L, xi, out)
    c = np.sqrt(2.0 * kT * dt)
    for i in range(6):
        out[i] *= c
