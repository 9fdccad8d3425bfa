"""Wall-proximity factors of a sphere near a plane no-slip wall.

A sphere of radius ``r`` with its centre at height ``h`` above the wall (gap
``delta = h - r``, dimensionless gap ``d = delta / r``, ``xi = r / h = 1 / (1 + d)``).
Each factor multiplies the free-space resistance (``6 pi mu r`` for translation,
``8 pi mu r^3`` for rotation) and is a function of ``d`` only:

``translation_normal_factor``
    Brenner (1961), Chem. Eng. Sci. 16:242, eq. (2.19), the exact series
    ``(4/3) sinh(alpha) sum_n n(n+1)/((2n-1)(2n+3)) [(2 sinh((2n+1)alpha)
    + (2n+1) sinh(2 alpha)) / (4 sinh^2((n+1/2)alpha) - (2n+1)^2 sinh^2(alpha)) - 1]``,
    ``cosh(alpha) = h/r``, summed until a term is below ``1e-16`` of the sum. Near contact
    the lubrication asymptote of Cox & Brenner (1967), Chem. Eng. Sci. 22:1753,
    ``1/d + (1/5) ln(1/d) + 0.971``, which agrees with the series to ``7e-4`` at
    ``d = 0.05`` and ``1.4e-4`` at ``d = 0.02``. Blend in ``NORMAL_BLEND``.
``translation_parallel_factor``
    Far: Faxén's series (Faxén 1923, as given by Happel & Brenner 1965)
    ``1 / (1 - 9/16 xi + 1/8 xi^3 - 45/256 xi^4 - 1/16 xi^5)``. Near contact: Goldman,
    Cox & Brenner (1967), Chem. Eng. Sci. 22:637, eq. (2.65), ``-(8/15) ln d + 0.9588``.
    Blend in ``PARALLEL_TRANSLATION_BLEND``; against O'Neill's (1964) exact solution
    the composite is within 1.1 % for every ``d`` (the tests recompute it).
``rotation_parallel_factor``
    Far: the inverse of the reflection mobility
    ``1 - (5/16) xi^3 - (15/256) xi^6`` (leading term: Goldman, Cox & Brenner 1967; the
    ``xi^6`` coefficient read off Dean & O'Neill's (1963) exact solution, whose residual
    tends to ``-0.05859 xi^6``). Near contact: Goldman, Cox & Brenner (1967), eq. (3.13),
    ``-(2/5) ln d + 0.3817``. Blend in ``PARALLEL_ROTATION_BLEND``; within 8.4 % of the
    exact solution for every ``d`` (worst near ``d = 0.07``, where both asymptotes are
    low), within 0.5 % for ``d >= 0.5`` and ``d <= 0.005``.
``rotation_normal_factor``
    Jeffery (1915), Proc. Lond. Math. Soc. 14:327, the exact series
    ``sum_{n>=1} (sinh(alpha)/sinh(n alpha))^3`` (1 + xi^3/8 + ... far away, ``zeta(3)``
    at contact). After ``JEFFERY_TERMS`` terms the rest is added as the midpoint
    Euler-Maclaurin integral of the summand (relative error < 1e-9), so it costs the
    same near contact as far away.

Blends: quintic smoothstep ``w = t^3 (10 - 15 t + 6 t^2)`` in ``t = ln(d/d_lo) /
ln(d_hi/d_lo)`` (C2), ``factor = (1 - w) near + w far``; the blended factors are
monotone in ``d`` (checked by the tests). Every factor is evaluated at
``max(d, MIN_GAP_RATIO)``, so it is finite (and constant) when a penalty contact lets
the body touch or penetrate the wall; at the clamp ``f_perp = 1002``, ``f_par = 4.64``,
``g_par = 3.14``, ``g_perp = 1.20``. All factors are >= 1 and tend to 1 as ``d -> inf``.
The translation-rotation coupling of a sphere near a wall is not included.

The scalar functions are inlined into their compiled callers (``inline="always"``), so
a kernel using them (:func:`~mtbsim.physics.hydro.head.head_resistance_lab`) has no call
status checks and numba can drop its reference counting.
"""

import numpy as np

from mtbsim.physics.jit import njit
from mtbsim.physics.typing import FloatArray

MIN_GAP_RATIO = 1e-3
NORMAL_BLEND = (0.02, 0.05)
PARALLEL_TRANSLATION_BLEND = (0.01, 1.5)
PARALLEL_ROTATION_BLEND = (0.05, 0.1)
BRENNER_MAX_TERMS = 1000
JEFFERY_TERMS = 32
SERIES_TOLERANCE = 1e-16


@njit(cache=True, inline="always")
def _blend_weight(log_gap_ratio, lo, hi):
    """Quintic smoothstep in ``ln(gap_ratio)`` (given): 0 at ``lo``, 1 at ``hi``."""
    t = (log_gap_ratio - np.log(lo)) / np.log(hi / lo)
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


@njit(cache=True, inline="always")
def _bispherical(gap_ratio):
    """``(sinh(alpha), q = exp(-alpha))`` for ``cosh(alpha) = 1 + gap_ratio``, no cancellation."""
    sinh_alpha = np.sqrt(gap_ratio * (gap_ratio + 2.0))
    return sinh_alpha, 1.0 / (1.0 + gap_ratio + sinh_alpha)


@njit(cache=True, inline="always")
def brenner_series(gap_ratio: float) -> float:
    """Brenner's (1961) exact normal-translation factor, eq. (2.19), for ``d = gap_ratio``.

    The summand is rewritten with ``E = q^(2n+1)``, ``q = exp(-alpha)``, dividing
    numerator and denominator by ``exp((2n+1) alpha)``, so no ``sinh`` overflows:
    ``E (2 - 2E + P (m (1 - q^4)/2 + m^2 (1 - q^2)^2 / 4)) / E ...`` (see source),
    ``m = 2n + 1``, with one division per term. Costs about ``20 / alpha`` terms (17 at
    ``d = 1``, 45 at ``d = 0.1``, 94 at ``d = 0.02``).
    """
    sinh_alpha, q = _bispherical(gap_ratio)
    q2 = q * q
    c2 = 0.5 * (1.0 - q2 * q2)
    c1 = 0.25 * (1.0 - q2) * (1.0 - q2)
    p = q  # q^(2n-1)
    m = 3.0  # 2n + 1
    total = 0.0
    for _ in range(BRENNER_MAX_TERMS):
        e = p * q2
        one_minus_e = 1.0 - e
        m2 = m * m
        num = 2.0 * e * one_minus_e + p * m * (c2 + m * c1)
        den = one_minus_e * one_minus_e - m2 * c1 * p
        # n (n + 1) / ((2n - 1)(2n + 3)) = (m^2 - 1) / (4 (m^2 - 4)): one division per term
        term = (m2 - 1.0) * num / (4.0 * (m2 - 4.0) * den)
        total += term
        if term < SERIES_TOLERANCE * total:
            break
        p *= q2
        m += 2.0
    return 4.0 / 3.0 * sinh_alpha * total


@njit(cache=True, inline="always")
def translation_normal_factor(gap_ratio: float) -> float:
    """Resistance factor for translation normal to the wall, ``F = 6 pi mu r U f_perp``.

    Brenner (1961) series blended into the Cox & Brenner (1967) lubrication asymptote
    (module docstring). ``gap_ratio`` = gap / radius, clamped at ``MIN_GAP_RATIO``.
    """
    d = max(gap_ratio, MIN_GAP_RATIO)
    lo, hi = NORMAL_BLEND
    if d >= hi:
        return brenner_series(d)
    log_d = np.log(d)
    near = 1.0 / d - 0.2 * log_d + 0.971
    if d <= lo:
        return near
    w = _blend_weight(log_d, lo, hi)
    return (1.0 - w) * near + w * brenner_series(d)


@njit(cache=True, inline="always")
def _log_blend(d, lo, hi, far, slope, const):
    """Far value above ``hi``, the near-contact asymptote ``slope ln d + const`` below
    ``lo``, the smoothstep blend of the two in between (the log only when needed)."""
    if d >= hi:
        return far
    log_d = np.log(d)
    near = slope * log_d + const
    if d <= lo:
        return near
    w = _blend_weight(log_d, lo, hi)
    return (1.0 - w) * near + w * far


@njit(cache=True, inline="always")
def translation_parallel_factor(gap_ratio: float) -> float:
    """Resistance factor for translation parallel to the wall (Faxén far, GCB near)."""
    d = max(gap_ratio, MIN_GAP_RATIO)
    lo, hi = PARALLEL_TRANSLATION_BLEND
    xi = 1.0 / (1.0 + d)
    xi3 = xi * xi * xi
    far = 1.0 / (1.0 - 9.0 / 16.0 * xi + xi3 * (0.125 - xi * (45.0 / 256.0 + xi / 16.0)))
    return _log_blend(d, lo, hi, far, -8.0 / 15.0, 0.9588)


@njit(cache=True, inline="always")
def rotation_parallel_factor(gap_ratio: float) -> float:
    """Resistance factor for rotation about an axis parallel to the wall (reflections / GCB)."""
    d = max(gap_ratio, MIN_GAP_RATIO)
    lo, hi = PARALLEL_ROTATION_BLEND
    xi = 1.0 / (1.0 + d)
    xi3 = xi * xi * xi
    far = 1.0 / (1.0 - xi3 * (5.0 / 16.0 + 15.0 / 256.0 * xi3))
    return _log_blend(d, lo, hi, far, -0.4, 0.3817)


@njit(cache=True, inline="always")
def rotation_normal_factor(gap_ratio: float) -> float:
    """Resistance factor for rotation about the wall normal (Jeffery 1915 exact series).

    ``sinh(alpha)/sinh(n alpha) = q^(n-1) (1 - q^2) / (1 - q^(2n))``; the tail after
    ``JEFFERY_TERMS`` terms is ``(s^3/alpha) [coth(U) csch(U)/2 + ln(tanh(U/2))/2]
    + f'(N + 1/2)/24`` with ``U = (N + 1/2) alpha``, ``f(x) = (s / sinh(alpha x))^3``.
    """
    d = max(gap_ratio, MIN_GAP_RATIO)
    sinh_alpha, q = _bispherical(d)
    q2 = q * q
    one_minus_q2 = 1.0 - q2
    qn1 = 1.0  # q^(n-1)
    q2n = q2  # q^(2n)
    total = 0.0
    for _ in range(JEFFERY_TERMS):
        ratio = qn1 * one_minus_q2 / (1.0 - q2n)
        term = ratio * ratio * ratio
        total += term
        if term < SERIES_TOLERANCE * total:
            return total
        qn1 *= q
        q2n *= q2
    alpha = np.log1p(d + sinh_alpha)
    u = (JEFFERY_TERMS + 0.5) * alpha
    s3 = sinh_alpha * sinh_alpha * sinh_alpha
    sinh_u = np.sinh(u)
    cosh_u = np.cosh(u)
    integral = s3 / alpha * 0.5 * (cosh_u / (sinh_u * sinh_u) + np.log(np.tanh(0.5 * u)))
    derivative = -3.0 * s3 * alpha * cosh_u / (sinh_u * sinh_u * sinh_u * sinh_u)
    return total + integral + derivative / 24.0


@njit(cache=True)
def sphere_wall_factors(radius: float, height: float, out: FloatArray) -> None:
    """All four wall factors of a sphere, no allocation.

    Parameters
    ----------
    radius : float
        Sphere radius ``r``, m.
    height : float
        Centre height above the wall ``h``, m (``h <= r`` is clamped, see module).
    out : ndarray, shape (4,)
        Overwritten with ``(f_par, f_perp, g_par, g_perp)``: translation parallel /
        normal to the wall, rotation about an axis parallel to / normal to the wall.
    """
    d = (height - radius) / radius
    out[0] = translation_parallel_factor(d)
    out[1] = translation_normal_factor(d)
    out[2] = rotation_parallel_factor(d)
    out[3] = rotation_normal_factor(d)
