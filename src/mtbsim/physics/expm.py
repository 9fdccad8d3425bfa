"""Exponential of a small augmented ("affine") matrix, compiled and allocation-free.

For ``B`` (n, n) and ``g`` (n,) the augmented matrix ``[[B, g], [0, 0]]`` has the
exponential ``[[e^B, phi_1(B) g], [0, 1]]``, ``phi_1(z) = (e^z - 1)/z`` (C. Van Loan,
IEEE Trans. Autom. Control 23:395, 1978): one call gives the propagator of
``dx/dt = B x / dt + g / dt`` over ``dt`` and the response to its constant forcing. Both
are stored without the structural last row, as an (n, n + 1) array ``[B | g]``;
``g = 0`` gives the plain matrix exponential. Input, output and scratch share one
(EXPM_SLOTS, n, n + 1) array indexed by slot, so the kernel creates no array views
(each view costs a reference-count update in numba). The size is the compile-time
constant ``EXPM_N = 3`` (the joint state ``[q, qdot, I]``), so that the compiler unrolls
the small loops: about 40 % faster than with a run-time size.

Algorithm: scaling and squaring with diagonal Padé approximants of degree 3, 5, 7, 9 or
13, N. J. Higham, "The scaling and squaring method for the matrix exponential
revisited", SIAM J. Matrix Anal. Appl. 26(4):1179-1193 (2005), Algorithm 2.3 (degrees,
thresholds ``theta_m``, coefficients and the evaluation scheme of the degree-13
approximant). Every product keeps the block-triangular form, so the last row is never
formed. No balancing is done here: callers with badly scaled matrices should apply a
diagonal similarity first (see ``motor.joint_propagate``).
"""

import numpy as np

from mtbsim.physics.jit import njit
from mtbsim.physics.typing import FloatArray

EXPM_N = 3
"""Size n of ``B``; the work array is (EXPM_SLOTS, EXPM_N, EXPM_N + 1)."""
EXPM_SLOTS = 8
"""Slots of the ``expm_affine`` work array: 0 input (destroyed), 1 output, 2-7 scratch."""

# Padé coefficients b_0..b_m of r_m(x) = p_m(x)/p_m(-x) (Higham 2005, §2); arrays (one
# type for every degree, so that ``_pade_low`` is compiled once)
_B3 = np.array((120.0, 60.0, 12.0, 1.0))
_B5 = np.array((30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0))
_B7 = np.array((17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0))
_B9 = np.array((
    17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0,
    2162160.0, 110880.0, 3960.0, 90.0, 1.0,
))
_B13 = (
    64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
    1187353796428800.0, 129060195264000.0, 10559470521600.0, 670442572800.0,
    33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0,
)
# Largest 1-norm for which r_m meets double precision backward error (Higham 2005, Table 2.3).
_THETA3 = 1.495585217958292e-2
_THETA5 = 2.539398330063230e-1
_THETA7 = 9.504178996162932e-1
_THETA9 = 2.097847961257068e0
_THETA13 = 5.371920351148152e0


def expm_work() -> FloatArray:
    """Work array of ``expm_affine``: shape (EXPM_SLOTS, EXPM_N, EXPM_N + 1)."""
    return np.empty((EXPM_SLOTS, EXPM_N, EXPM_N + 1))


@njit(cache=True)
def _norm1(W, a):
    """1-norm ``max_j sum_i |W[a]_ij|`` of the augmented matrix in slot ``a``."""
    best = 0.0
    for j in range(EXPM_N + 1):
        s = 0.0
        for i in range(EXPM_N):
            s += abs(W[a, i, j])
        best = max(best, s)
    return best


@njit(cache=True)
def _mul(W, x, y, cy, o):
    """``W[o] = W[x] W[y]`` for augmented matrices, ``W[x]`` with last row 0 and
    ``W[y]`` with last row ``[0, cy]``: ``[X_B Y_B | X_B y + cy x]``; ``o`` distinct."""
    n = EXPM_N
    for i in range(n):
        for j in range(n + 1):
            s = 0.0
            for k in range(n):
                s += W[x, i, k] * W[y, k, j]
            W[o, i, j] = s
        W[o, i, n] += cy * W[x, i, n]


@njit(cache=True)
def _square_unit(W, x, o):
    """``W[o]`` = square of ``[[X_B, x], [0, 1]]`` in slot ``x``: ``[X_B^2 | X_B x + x]``."""
    n = EXPM_N
    for i in range(n):
        for j in range(n + 1):
            s = 0.0
            for k in range(n):
                s += W[x, i, k] * W[x, k, j]
            W[o, i, j] = s
        W[o, i, n] += W[x, i, n]


@njit(cache=True)
def _solve_quotient(W, p, q):
    """Padé quotient ``(V - U)^{-1} (V + U)`` of augmented matrices, in place.

    ``W[p] = V - U`` and ``W[q] = V + U`` have the same last row ``[0, b0]``, so the
    quotient is ``[P_B^{-1} Q_B | P_B^{-1} (q - p)]`` with last row ``[0, 1]``. Gaussian
    elimination with partial pivoting; the denominator is well conditioned within the
    ``theta_m`` bounds (Higham 2005, §2). ``W[p]`` is destroyed, ``W[q]`` receives it.
    """
    n = EXPM_N
    for i in range(n):
        W[q, i, n] -= W[p, i, n]
    for c in range(n):
        piv = c
        for i in range(c + 1, n):
            if abs(W[p, i, c]) > abs(W[p, piv, c]):
                piv = i
        if piv != c:
            for j in range(n):
                W[p, c, j], W[p, piv, j] = W[p, piv, j], W[p, c, j]
            for j in range(n + 1):
                W[q, c, j], W[q, piv, j] = W[q, piv, j], W[q, c, j]
        inv = 1.0 / W[p, c, c]
        for i in range(c + 1, n):
            f = W[p, i, c] * inv
            for j in range(c + 1, n):
                W[p, i, j] -= f * W[p, c, j]
            for j in range(n + 1):
                W[q, i, j] -= f * W[q, c, j]
    for c in range(n - 1, -1, -1):
        inv = 1.0 / W[p, c, c]
        for j in range(n + 1):
            s = W[q, c, j]
            for k in range(c + 1, n):
                s -= W[p, c, k] * W[q, k, j]
            W[q, c, j] = s * inv


@njit(cache=True)
def _pade_low(W, b, m):
    """``W[1] = V + U``, ``W[7] = V - U`` of r_m(W[0]) for m in {3, 5, 7, 9}.

    ``U = A (b_1 I + sum_j b_{2j+1} A^{2j})``, ``V = b_0 I + sum_j b_{2j} A^{2j}``; the
    even powers ``A^2 .. A^8`` are kept in slots 2-5. Identity terms sit in the
    implicit last row (``b_1`` enters ``U`` through ``_mul``, ``b_0`` cancels in the
    quotient), so only the upper block of ``b_0 I`` is written.
    """
    n = EXPM_N
    npow = (m - 1) // 2
    _mul(W, 0, 0, 0.0, 2)
    for p in range(1, npow):
        _mul(W, p + 1, 2, 0.0, p + 2)
    for i in range(n):
        for j in range(n + 1):
            eye = 1.0 if i == j else 0.0
            u = b[1] * eye
            v = b[0] * eye
            for p in range(npow):
                u += b[2 * p + 3] * W[p + 2, i, j]
                v += b[2 * p + 2] * W[p + 2, i, j]
            W[6, i, j] = u
            W[7, i, j] = v
    _mul(W, 0, 6, b[1], 2)
    for i in range(n):
        for j in range(n + 1):
            W[1, i, j] = W[7, i, j] + W[2, i, j]
            W[7, i, j] -= W[2, i, j]


@njit(cache=True)
def _pade13(W):
    """``W[1] = V + U``, ``W[7] = V - U`` of r_13(X), ``X = W[0]`` (Higham 2005, eq. 2.13).

    With ``X2, X4, X6`` the even powers (slots 2, 3, 4),
    ``U = X [X6 (b13 X6 + b11 X4 + b9 X2) + b7 X6 + b5 X4 + b3 X2 + b1 I]``,
    ``V = X6 (b12 X6 + b10 X4 + b8 X2) + b6 X6 + b4 X4 + b2 X2 + b0 I``.
    """
    n = EXPM_N
    b = _B13
    _mul(W, 0, 0, 0.0, 2)
    _mul(W, 2, 2, 0.0, 3)
    _mul(W, 3, 2, 0.0, 4)
    for i in range(n):
        for j in range(n + 1):
            W[5, i, j] = b[13] * W[4, i, j] + b[11] * W[3, i, j] + b[9] * W[2, i, j]
    _mul(W, 4, 5, 0.0, 6)
    for i in range(n):
        for j in range(n + 1):
            eye = 1.0 if i == j else 0.0
            W[6, i, j] += (
                b[7] * W[4, i, j] + b[5] * W[3, i, j] + b[3] * W[2, i, j] + b[1] * eye
            )
    _mul(W, 0, 6, b[1], 5)  # slot 5 = U
    for i in range(n):
        for j in range(n + 1):
            W[6, i, j] = b[12] * W[4, i, j] + b[10] * W[3, i, j] + b[8] * W[2, i, j]
    _mul(W, 4, 6, 0.0, 7)
    for i in range(n):
        for j in range(n + 1):
            eye = 1.0 if i == j else 0.0
            v = (
                W[7, i, j] + b[6] * W[4, i, j] + b[4] * W[3, i, j] + b[2] * W[2, i, j]
                + b[0] * eye
            )
            W[1, i, j] = v + W[5, i, j]
            W[7, i, j] = v - W[5, i, j]


@njit(cache=True)
def expm_affine(W: FloatArray) -> None:
    """Exponential of the augmented matrix ``[[B, g], [0, 0]]`` (Higham 2005, Alg. 2.3).

    Parameters
    ----------
    W : ndarray, shape (EXPM_SLOTS, EXPM_N, EXPM_N + 1)
        Work array (``expm_work``). On entry ``W[0] = [B | g]``; on return
        ``W[1] = [e^B | phi_1(B) g]``. ``W[0]`` and the scratch slots 2-7 are
        overwritten.

    Notes
    -----
    With ``||A||_1 <= theta_m`` the degree-m Padé approximant is used directly
    (m = 3, 5, 7, 9); otherwise ``A`` is scaled by ``2^-s`` so that
    ``||A||_1 / 2^s <= theta_13``, the degree-13 approximant is formed and squared
    ``s`` times. The backward error is below the unit roundoff in exact arithmetic
    (Higham 2005, Theorem 2.1 and Table 2.3).
    """
    n = EXPM_N
    nrm = _norm1(W, 0)
    if nrm <= _THETA9:
        if nrm <= _THETA3:
            _pade_low(W, _B3, 3)
        elif nrm <= _THETA5:
            _pade_low(W, _B5, 5)
        elif nrm <= _THETA7:
            _pade_low(W, _B7, 7)
        else:
            _pade_low(W, _B9, 9)
        _solve_quotient(W, 7, 1)
        return
    s = max(0, int(np.ceil(np.log2(nrm / _THETA13))))
    scale = 2.0 ** (-s)
    for i in range(n):
        for j in range(n + 1):
            W[0, i, j] *= scale
    _pade13(W)
    _solve_quotient(W, 7, 1)
    for k in range(s):
        if k % 2 == 0:
            _square_unit(W, 1, 2)
        else:
            _square_unit(W, 2, 1)
    if s % 2 == 1:
        for i in range(n):
            for j in range(n + 1):
                W[1, i, j] = W[2, i, j]
