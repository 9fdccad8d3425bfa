"""Stokes resistance of a prolate spheroid in unbounded fluid (the head, paper eq. 3).

Chwang & Wu, J. Fluid Mech. 67:787 (1975) (closed forms of the drag and the
couple on a prolate spheroid, semi-axes ``a >= b``, eccentricity
``e = sqrt(1 - b^2/a^2)``, ``L_e = ln((1 + e)/(1 - e))``):

* axial translation       ``X_A = 6 pi mu a (8/3) e^3 / (-2e + (1 + e^2) L_e)``
* transverse translation  ``Y_A = 6 pi mu a (16/3) e^3 / (2e + (3e^2 - 1) L_e)``
* rotation about the axis ``X_C = 8 pi mu a b^2 (4/3) e^3 / (2e - (1 - e^2) L_e)``
* transverse rotation     ``Y_C = 8 pi mu a b^2 (4/3) e^3 (2 - e^2)``
  ``/ ((1 - e^2)(-2e + (1 + e^2) L_e))``

Each denominator cancels to ``O(e^3)`` as ``e -> 0``. Writing them as
``(c e^3) S(e^2)`` with the exact power series (from ``L_e = 2 sum e^(2n+1)/(2n+1)``)

* ``-2e + (1 + e^2) L_e = (8/3) e^3 sum_{n>=1} 3n/(4n^2 - 1) e^(2n-2)``
* ``2e + (3e^2 - 1) L_e = (16/3) e^3 sum_{n>=1} 3(n+1)/(2(4n^2 - 1)) e^(2n-2)``
* ``2e - (1 - e^2) L_e = (4/3) e^3 sum_{n>=1} 3/(4n^2 - 1) e^(2n-2)``

gives ``X_A = 6 pi mu a / S_1``, ``Y_A = 6 pi mu a / S_2``, ``X_C = 8 pi mu a b^2 / S_3``,
``Y_C = 8 pi mu a^3 (2 - e^2) / (2 S_1)`` (using ``a b^2 / (1 - e^2) = a^3``), with
``S_k(0) = 1``: the sphere values ``6 pi mu a`` and ``8 pi mu a^3`` come out exactly.
Below ``e = SERIES_ECCENTRICITY`` the series (``SERIES_TERMS`` terms, truncation
``< e^20``) is used, above it the closed form (rounding ``~1e-16 / e^2``).
"""

import numpy as np

from mtbsim.physics.jit import njit
from mtbsim.physics.typing import FloatArray

SERIES_ECCENTRICITY = 0.1
SERIES_TERMS = 10


@njit(cache=True, inline="always")
def _normalised_denominators(e2, one_minus_e2):
    """``(S_1, S_2, S_3)`` of the module docstring for ``e^2 = e2`` (dimensionless).

    ``one_minus_e2 = (b/a)^2`` is passed separately: ``1 - e2`` cancels for slender bodies.
    """
    if e2 < SERIES_ECCENTRICITY * SERIES_ECCENTRICITY:
        s1 = 0.0
        s2 = 0.0
        s3 = 0.0
        for n in range(SERIES_TERMS, 0, -1):
            q = 4.0 * n * n - 1.0
            s1 = s1 * e2 + 3.0 * n / q
            s2 = s2 * e2 + 1.5 * (n + 1.0) / q
            s3 = s3 * e2 + 3.0 / q
        return s1, s2, s3
    e = np.sqrt(e2)
    # L_e = ln((1 + e)/(1 - e)) = 2 ln((1 + e) / sqrt(1 - e^2)), accurate as e -> 1.
    le = 2.0 * np.log((1.0 + e) / np.sqrt(one_minus_e2))
    e3 = e2 * e
    s1 = (-2.0 * e + (1.0 + e2) * le) / (8.0 / 3.0 * e3)
    s2 = (2.0 * e + (3.0 * e2 - 1.0) * le) / (16.0 / 3.0 * e3)
    s3 = (2.0 * e - one_minus_e2 * le) / (4.0 / 3.0 * e3)
    return s1, s2, s3


@njit(cache=True, inline="always")
def chwang_wu_coefficients(a: float, b: float,
                           viscosity: float) -> tuple[float, float, float, float]:
    """Principal resistances of a prolate spheroid about its centre (Chwang & Wu 1975).

    Parameters
    ----------
    a, b : float
        Semi-axes, m, ``a >= b > 0`` (``a`` along the symmetry axis).
    viscosity : float
        Dynamic viscosity ``mu``, Pa s.

    Returns
    -------
    x_a, y_a : float
        Translational resistance along / across the axis, N s/m.
    x_c, y_c : float
        Rotational resistance about / across the axis, N m s.
    """
    e2 = (a - b) * (a + b) / (a * a)
    s1, s2, s3 = _normalised_denominators(e2, (b / a) * (b / a))
    x_a = 6.0 * np.pi * viscosity * a / s1
    y_a = 6.0 * np.pi * viscosity * a / s2
    x_c = 8.0 * np.pi * viscosity * a * b * b / s3
    y_c = 8.0 * np.pi * viscosity * a * a * a * (2.0 - e2) / (2.0 * s1)
    return x_a, y_a, x_c, y_c


@njit(cache=True)
def spheroid_resistance_into(a: float, b: float, viscosity: float, out: FloatArray) -> None:
    """Body-frame 6x6 resistance of a prolate spheroid about its centre, no allocation.

    ``[F; T] = K [U; Omega]`` with ``F, T`` the force and torque the body exerts on the
    fluid (minus the drag), body x the symmetry axis. ``K`` is diagonal:
    ``diag(X_A, Y_A, Y_A, X_C, Y_C, Y_C)`` (see :func:`chwang_wu_coefficients`).

    Parameters
    ----------
    a, b : float
        Semi-axes, m, ``a >= b > 0``.
    viscosity : float
        Pa s.
    out : ndarray, shape (6, 6)
        Overwritten with ``K`` (SI: N s/m, N s, N m s blocks).
    """
    x_a, y_a, x_c, y_c = chwang_wu_coefficients(a, b, viscosity)
    for i in range(6):
        for j in range(6):
            out[i, j] = 0.0
    out[0, 0] = x_a
    out[1, 1] = y_a
    out[2, 2] = y_a
    out[3, 3] = x_c
    out[4, 4] = y_c
    out[5, 5] = y_c


@njit(cache=True)
def spheroid_resistance(a: float, b: float, viscosity: float) -> FloatArray:
    """Allocating wrapper of :func:`spheroid_resistance_into`; returns the (6, 6) ``K``."""
    out = np.empty((6, 6))
    spheroid_resistance_into(a, b, viscosity, out)
    return out
