"""The swimmer with its flagellum's turn averaged out (``population.model =
"phase-averaged"``).

The same forces as :func:`~mtbsim.model.swimmer.swimmer_velocity` (magnetic, weight,
wall contact), with the phase-averaged mobility ``<M>`` and velocity ``<M p>`` of
:mod:`mtbsim.physics.hydro.averaged` in place of the calibrated resistance at the
tail's phase: ``U = <M> F + <M p> Omega``. Contact acts at the head's lowest point and
at the lowest point of the flagellum's envelope (the cylinder of
:func:`~mtbsim.physics.hydro.calibrated.lowest_offset`), the points whose clearance
the table is indexed by.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mtbsim.model.swimmer import HYDRO_CALIBRATED, SwimmerConsts
from mtbsim.physics.contact import (
    add_normal_force,
    ellipsoid_lowest_point,
    normal_velocity,
    penetration,
)
from mtbsim.physics.gravity import net_weight
from mtbsim.physics.hydro.averaged import averaged_mobility, averaged_table, turn_pitched
from mtbsim.physics.hydro.calibrated import (
    N_ENTRIES,
    _project_positive_semidefinite,
    body_clearance,
)
from mtbsim.physics.jit import njit
from mtbsim.physics.linalg import cholesky_lower, quat_to_matrix
from mtbsim.physics.magnet import magnetic_wrench
from mtbsim.physics.typing import FloatArray


class MeanHydro(NamedTuple):
    """The phase-averaged table of a cell shape (:func:`averaged_table`): Hermite data
    ``table`` (n_gap, n_pitch, 1, 4 N_ENTRIES) and the free-space record ``free``."""

    table: np.ndarray
    free: np.ndarray


class MeanWork(NamedTuple):
    """Scratch of one phase-averaged evaluation (allocated once per cell); ``M0``,
    ``Q0`` keep the mobility at a step's start for its thermal increment."""

    R: np.ndarray
    Q: np.ndarray
    M: np.ndarray
    Q0: np.ndarray
    M0: np.ndarray
    chol: np.ndarray
    tmp: np.ndarray
    F: np.ndarray
    u: np.ndarray
    Fp: np.ndarray
    rhs: np.ndarray
    v0: np.ndarray
    J: np.ndarray
    w: np.ndarray
    c: np.ndarray
    Fm: np.ndarray
    Tm: np.ndarray
    m: np.ndarray
    low: np.ndarray
    tip: np.ndarray
    scratch: np.ndarray


def mean_hydro(P: SwimmerConsts) -> MeanHydro:
    """The phase-averaged table of the calibrated constants ``P`` (any size: the table
    is normalised by the head's semi-minor axis).

    Raises
    ------
    ValueError
        If ``P`` uses resistive-force theory (``hydro.model = "rft"``): the average is
        taken over the calibrated table.
    """
    if P.hydro_model != HYDRO_CALIBRATED:
        raise ValueError('the phase-averaged swimmer needs hydro.model = "calibrated"')
    return MeanHydro(*averaged_table(P.table, P.free, P.log_gaps, P.pitches))


def make_mean_work() -> MeanWork:
    """Allocate the scratch of :func:`averaged_velocity`."""
    return MeanWork(R=np.zeros((3, 3)), Q=np.zeros((3, 3)), M=np.zeros((6, 6)),
                    Q0=np.zeros((3, 3)), M0=np.zeros((6, 6)), chol=np.zeros((6, 6)),
                    tmp=np.zeros((2, 6)), F=np.zeros(6), u=np.zeros(6), Fp=np.zeros(6),
                    rhs=np.zeros(6), v0=np.zeros(6), J=np.zeros((2, 6)), w=np.zeros((2, 6)),
                    c=np.zeros(2), Fm=np.zeros(3),
                    Tm=np.zeros(3), m=np.zeros(3), low=np.zeros(3), tip=np.zeros(3),
                    scratch=np.zeros((3, N_ENTRIES)))


@njit(cache=True, error_model="numpy", inline="always")
def mean_mobility(r: FloatArray, q: FloatArray, P: SwimmerConsts, H: MeanHydro,
                  W: MeanWork) -> None:
    """The phase-averaged mobility of the cell at ``(r, q)`` in its pitched frame.

    Sets ``W.M`` = ``<M>`` (SI, about the head centre) and ``W.u`` = ``<M p> Omega``
    (m/s, rad/s), both in the pitched frame ``W.Q``
    (:func:`~mtbsim.physics.hydro.averaged.averaged_mobility`), and ``W.R`` (body ->
    lab).
    """
    quat_to_matrix(q, W.R)
    height = r[2] - P.z_wall if P.wall else np.inf
    averaged_mobility(H.table, H.free, P.log_gaps, P.pitches, P.a, P.b, P.r_env, P.tail_end,
                      P.mu, P.tail_rate, W.R, height, W.scratch, W.Q, W.M, W.u)


@njit(cache=True, error_model="numpy", inline="always")
def alignment_rate(M: FloatArray, moment: float, B: FloatArray) -> float:
    """The fastest rate, 1/s, at which the cell turns to the field: ``|m| |B| mu``.

    ``mu`` is the larger eigenvalue of the rotational block of the pitched-frame
    mobility ``M`` (:func:`mean_mobility`) across the cell's axis (rows and columns
    4 and 5: the axis is the frame's x). The magnetic torque ``m x B`` turns the
    axis at ``|m| |B| mu sin(angle)``: about the aligned (and the reversed) pose it
    is a linear relaxation (growth) at this rate, whatever the pose of the field.
    """
    a, c = M[4, 4], M[5, 5]
    b = 0.5 * (M[4, 5] + M[5, 4])
    mu = 0.5 * (a + c) + np.sqrt(0.25 * (a - c) * (a - c) + b * b)
    return abs(moment) * np.sqrt(B[0] * B[0] + B[1] * B[1] + B[2] * B[2]) * mu


@njit(cache=True, error_model="numpy")
def mobility_factor(M: FloatArray, L: FloatArray) -> None:
    """Cholesky factor ``L`` of the mobility ``M`` (overwritten); where the
    interpolated ``M`` strays below positive definite it is first projected back in
    place (its negative eigenvalues set to zero; not met at the random poses of the
    tests)."""
    if not cholesky_lower(M, L):
        _project_positive_semidefinite(M)
        cholesky_lower(M, L)


@njit(cache=True, error_model="numpy", inline="always")
def envelope_lowest_point(r: FloatArray, R: FloatArray, P: SwimmerConsts,
                          out: FloatArray) -> None:
    """Lowest point (m, lab) of the flagellum's envelope, the cylinder of radius
    ``P.r_env`` about the body axis from body ``x = -a`` to ``-tail_end``: at the far
    end when the nose points up, at the near end otherwise."""
    st = R[2, 0]
    ct = np.sqrt(max(0.0, 1.0 - st * st))
    x = -P.tail_end if st > 0.0 else -P.a
    for i in range(3):
        out[i] = r[i] + x * R[i, 0]
    if ct > 0.0:
        # straight down across the axis: -(z - st e) / ct
        for i in range(3):
            down = -((1.0 if i == 2 else 0.0) - st * R[i, 0]) / ct
            out[i] += P.r_env * down


@njit(cache=True, error_model="numpy")
def mean_clearance(r: FloatArray, q: FloatArray, P: SwimmerConsts, W: MeanWork) -> float:
    """Clearance (m) of the body's lowest point above the wall (negative: inside), as
    the averaged table reads it (:func:`~mtbsim.physics.hydro.calibrated.body_clearance`)."""
    quat_to_matrix(q, W.R)
    st = min(1.0, max(-1.0, W.R[2, 0]))
    return body_clearance(r[2] - P.z_wall, st, np.sqrt(1.0 - st * st), P.a, P.b, P.r_env,
                          P.tail_end)


@njit(cache=True, error_model="numpy", inline="always")
def averaged_velocity(r: FloatArray, q: FloatArray, B: FloatArray, G: FloatArray,
                      P: SwimmerConsts, H: MeanHydro, W: MeanWork, h_implicit: float,
                      v: FloatArray) -> int:
    """Phase-averaged rigid-body velocity of the force- and torque-free swimmer.

    Parameters
    ----------
    r, q : ndarray
        Head centre (m) and body -> lab quaternion.
    B, G : ndarray
        Field (T) and its gradient (T/m) at the head centre.
    P : SwimmerConsts
    H : MeanHydro
    W : MeanWork
    h_implicit : float
        Step, s, of the linearly implicit contact springs (each penetrating point gets
        the extra damper ``k h``), as in :func:`~mtbsim.model.swimmer.swimmer_velocity`.
    v : ndarray (6,)
        Overwritten with ``[U; Omega]`` (lab, about the head centre).

    Returns
    -------
    int
        Contact points (0-2).

    Notes
    -----
    Without contact ``v = <M> F + <M p> Omega``, ``F = [G^T m + F_weight; m x B]``
    (lab: ``<M>`` turned from the pitched frame). In contact the springs' forces join
    ``F`` and their dampers ``c J^T J`` the resistance,
    ``(<M>^-1 + sum c J^T J) v = F + F_contact + <M>^-1 <M p> Omega``, solved by
    Woodbury's identity (:func:`_damped`).
    """
    mean_mobility(r, q, P, H, W)
    R = W.R
    for i in range(3):
        W.m[i] = P.moment * R[i, 0]
    magnetic_wrench(W.m, B, G, W.Fm, W.Tm)
    for i in range(3):
        W.F[i] = W.Fm[i]
        W.F[3 + i] = W.Tm[i]
    W.F[2] += net_weight(P.volume, P.rho_body, P.rho_fluid, P.g)
    d_head = d_tail = 0.0
    if P.wall:
        ellipsoid_lowest_point(r, R, P.a, P.b, W.low)
        envelope_lowest_point(r, R, P, W.tip)
        d_head = penetration(W.low[2], 0.0, P.z_wall)
        d_tail = penetration(W.tip[2], 0.0, P.z_wall)
    if d_head > 0.0:
        add_normal_force(W.low, r, P.k_contact * d_head, W.F)
    if d_tail > 0.0:
        add_normal_force(W.tip, r, P.k_contact * d_tail, W.F)
    # in the pitched frame: v = T (<M> T^T F + <M p> Omega), F with the springs' forces
    turn_pitched(W.Q, W.F, W.Fp, True)
    for i in range(6):
        acc = W.u[i]
        for j in range(6):
            acc += W.M[i, j] * W.Fp[j]
        W.rhs[i] = acc
    if d_head <= 0.0 and d_tail <= 0.0:
        turn_pitched(W.Q, W.rhs, v, False)
        return 0
    # in contact: the springs' dampers c_k J_k^T J_k (J_k the point's normal-velocity
    # row) by Woodbury's identity, an n x n solve (n <= 2)
    turn_pitched(W.Q, W.rhs, W.v0, False)
    c_imp = P.k_contact * h_implicit
    c0 = c_imp if d_head > 0.0 else 0.0
    c1 = c_imp if d_tail > 0.0 else 0.0
    _damped(r, W, c0, c1, v)
    if P.c_contact > 0.0:
        # the physical damper only where the penetration grows (eq. 7): one re-solve
        grows = False
        if d_head > 0.0 and normal_velocity(W.low, r, v) < 0.0:
            c0 += P.c_contact
            grows = True
        if d_tail > 0.0 and normal_velocity(W.tip, r, v) < 0.0:
            c1 += P.c_contact
            grows = True
        if grows:
            _damped(r, W, c0, c1, v)
    return int(d_head > 0.0) + int(d_tail > 0.0)


@njit(cache=True, error_model="numpy")
def _damped(r, W, c0, c1, v):
    """``v = (M^-1 + sum_k c_k J_k^T J_k)^-1 M^-1 v0`` for the dampers ``c0`` at the
    head's lowest point ``W.low`` and ``c1`` at the envelope's ``W.tip`` (0: none),
    ``M`` the lab mobility, ``v0 = W.v0``: by Woodbury's identity
    ``v = v0 - M J^T (C^-1 + J M J^T)^-1 J v0``."""
    for i in range(6):
        v[i] = W.v0[i]
    n = 0
    for pt, c in ((W.low, c0), (W.tip, c1)):
        if c > 0.0:
            row = W.J[n]
            for i in range(6):
                row[i] = 0.0
            row[2], row[3], row[4] = 1.0, pt[1] - r[1], -(pt[0] - r[0])
            lab_mobility_times(W.M, W.Q, row, W.tmp, W.w[n])
            W.c[n] = c
            n += 1
    if n == 0:
        return
    # S = C^-1 + J M J^T (n x n, symmetric positive definite), b = J v0
    s00 = 1.0 / W.c[0] + _dot6(W.J[0], W.w[0])
    b0 = _dot6(W.J[0], W.v0)
    if n == 1:
        x0, x1 = b0 / s00, 0.0
    else:
        s01 = _dot6(W.J[0], W.w[1])
        s11 = 1.0 / W.c[1] + _dot6(W.J[1], W.w[1])
        b1 = _dot6(W.J[1], W.v0)
        det = s00 * s11 - s01 * s01
        x0 = (s11 * b0 - s01 * b1) / det
        x1 = (s00 * b1 - s01 * b0) / det
    for i in range(6):
        v[i] -= W.w[0, i] * x0
        if n == 2:
            v[i] -= W.w[1, i] * x1


@njit(cache=True, error_model="numpy", inline="always")
def _dot6(x, y):
    acc = 0.0
    for i in range(6):
        acc += x[i] * y[i]
    return acc


@njit(cache=True, error_model="numpy", inline="always")
def lab_mobility_times(M: FloatArray, Q: FloatArray, b: FloatArray, tmp: FloatArray,
                       out: FloatArray) -> None:
    """``out = T M T^T b`` (lab), ``T = blkdiag(Q, Q)``, from the pitched-frame mobility
    ``M`` and the pitched frame ``Q``; ``tmp`` (2, 6) scratch."""
    turn_pitched(Q, b, tmp[0], True)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += M[i, j] * tmp[0, j]
        tmp[1, i] = acc
    turn_pitched(Q, tmp[1], out, False)
