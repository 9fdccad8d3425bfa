"""One step of the phase-averaged swimmer (``population.model = "phase-averaged"``).

The state is the resolved swimmer's, ``y = [r (3), q (4)]``; the velocity is
:func:`~mtbsim.model.swimmer_averaged.averaged_velocity`, which does not depend on
the tail's phase. The step is the resolved one's splitting: classical RK4 of the
deterministic part, then one Euler-Maruyama increment of the Brownian part with the
averaged mobility at the step's start, its divergence sampled by a random finite
difference (:mod:`mtbsim.simulate.thermal`), and reflection at the wall. The deviates
are those of the resolved step (the same seed, streams and counter).
"""

import numpy as np

from mtbsim.model.field import FieldSpec, field_at
from mtbsim.model.swimmer import SwimmerConsts
from mtbsim.model.swimmer_averaged import (
    MeanHydro,
    MeanWork,
    averaged_velocity,
    lab_mobility_times,
    mean_clearance,
    mean_mobility,
    mobility_factor,
)
from mtbsim.physics.brownian import normal_deviates, rotate_quaternion
from mtbsim.physics.hydro.averaged import turn_pitched
from mtbsim.physics.jit import njit
from mtbsim.physics.linalg import quat_rate
from mtbsim.physics.typing import FloatArray
from mtbsim.simulate.thermal import STREAM_RFD, STREAM_THERMAL, NoiseConsts

MAX_ALIGNMENT_STEP = 0.1
"""The longest step, in units of the cell's alignment time ``1 / (|m| |B| mu)``
(:func:`~mtbsim.model.swimmer_averaged.alignment_rate`), that the population's
phase-averaged cell takes (``simulate.population.advance_cell_averaged``). RK4 is
stable to 2.8 of it, but the splitting's thermal increment after the deterministic
step makes the variance of the axis's fluctuation about the field
``2 z / (1 - exp(-2 z))`` times the exact one at ``z`` = step / alignment time:
+10 % at 0.1 (at 1 mT the 1 ms default is ~1e-3 of MSR-1's alignment time; the
limit binds above ~50-100 mT)."""


@njit(cache=True, error_model="numpy", inline="always")
def averaged_rhs(t: float, y: FloatArray, spec: FieldSpec, P: SwimmerConsts, H: MeanHydro,
                 W: MeanWork, B: FloatArray, G: FloatArray, h_implicit: float, v: FloatArray,
                 dy: FloatArray) -> int:
    """``dy/dt`` of the phase-averaged swimmer at ``t``; also leaves ``v``, ``B``, ``G``
    set. Returns the number of contact points."""
    field_at(t, y[0:3], spec, B, G)
    n = averaged_velocity(y[0:3], y[3:7], B, G, P, H, W, h_implicit, v)
    for i in range(3):
        dy[i] = v[i]
    quat_rate(y[3:7], v[3:6], dy[3:7])
    return n


@njit(cache=True, error_model="numpy")
def averaged_rk4(t: float, y: FloatArray, dt: float, spec: FieldSpec, spec_mid: FieldSpec,
                 spec_end: FieldSpec, P: SwimmerConsts, H: MeanHydro, W: MeanWork,
                 B: FloatArray, G: FloatArray, v: FloatArray, k: FloatArray,
                 ytmp: FloatArray) -> None:
    """Advance ``y`` in place by one RK4 step of ``dt`` (s); the field source is
    ``spec`` at the start, ``spec_mid`` at the middle and ``spec_end`` at the end (the
    magnet moves). ``k`` (4, 7), ``ytmp`` (7,) scratch; the quaternion is
    renormalised. Leaves the mobility at the start in ``W.M0``, ``W.Q0``
    (:func:`averaged_kick`)."""
    n = y.shape[0]
    averaged_rhs(t, y, spec, P, H, W, B, G, dt, v, k[0])
    for i in range(6):  # the start's mobility, for the thermal increment
        for j in range(6):
            W.M0[i, j] = W.M[i, j]
    for i in range(3):
        for j in range(3):
            W.Q0[i, j] = W.Q[i, j]
    for stage in range(1, 4):
        c = 0.5 if stage < 3 else 1.0
        for i in range(n):
            ytmp[i] = y[i] + c * dt * k[stage - 1, i]
        source = spec_mid if stage < 3 else spec_end
        averaged_rhs(t + c * dt, ytmp, source, P, H, W, B, G, dt, v, k[stage])
    for i in range(n):
        y[i] += dt / 6.0 * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])
    s = np.sqrt(y[3] ** 2 + y[4] ** 2 + y[5] ** 2 + y[6] ** 2)
    for i in range(3, 7):
        y[i] /= s


@njit(cache=True, error_model="numpy")
def averaged_kick(y: FloatArray, yt: FloatArray, dt: float, step: int, P: SwimmerConsts,
                  H: MeanHydro, N: NoiseConsts, W: MeanWork, vec: FloatArray) -> None:
    """Add the thermal increment of step ``step`` to ``y`` in place, after
    :func:`averaged_rk4` of the same step (its mobility at the start, ``W.M0``).

    ``yt`` (7,) holds the step's initial state (overwritten); ``vec`` (6, 6) scratch.
    ``dX = sqrt(2 kT dt) L xi + dt kT (<M>(X + delta D w) - <M>(X)) D^-1 w / delta``
    with ``<M> = L L^T`` (Cholesky), ``xi, w ~ N(0, I_6)``, ``D = diag(l, l, l, 1, 1,
    1)``; the rotation part turns the quaternion by the lab-frame rotation vector. A
    state left inside the wall is mirrored to the same depth above it (as
    :func:`~mtbsim.simulate.thermal.thermal_kick`).
    """
    xi, w, b, m0, m1, dx = vec[0], vec[1], vec[2], vec[3], vec[4], vec[5]
    mobility_factor(W.M0, W.chol)
    normal_deviates(N.seed, STREAM_THERMAL, step, xi)
    normal_deviates(N.seed, STREAM_RFD, step, w)
    # sqrt(2 kT dt) T L xi: the covariance 2 kT dt T <M> T^T
    c = np.sqrt(2.0 * N.kT * dt)
    for i in range(6):
        acc = 0.0
        for j in range(i + 1):
            acc += W.chol[i, j] * xi[j]
        m1[i] = c * acc
    turn_pitched(W.Q0, m1, dx, False)
    for i in range(3):
        b[i] = w[i] / N.length
        b[3 + i] = w[3 + i]
    lab_mobility_times(W.M0, W.Q0, b, W.tmp, m0)
    for i in range(3):
        yt[i] += N.delta * N.length * w[i]
        m1[i] = N.delta * w[3 + i]
    rotate_quaternion(yt[3:7], m1[0:3])
    mean_mobility(yt[0:3], yt[3:7], P, H, W)
    lab_mobility_times(W.M, W.Q, b, W.tmp, m1)
    c = dt * N.kT / N.delta
    for i in range(6):
        dx[i] += c * (m1[i] - m0[i])
    # the control variate: the turn of the start's mobility with the perturbation,
    # delta [L(w), M0] b (its mean Σ_j L_j M0[:, 3 + j] known), taken out
    _frame_variate(W, w, b, m0, m1)
    c = dt * N.kT
    for i in range(6):
        dx[i] += c * m1[i]
    for i in range(3):
        y[i] += dx[i]
    rotate_quaternion(y[3:7], dx[3:6])
    if P.wall:
        g = mean_clearance(y[0:3], y[3:7], P, W)
        if g < 0.0:
            y[2] -= 2.0 * g


@njit(cache=True, error_model="numpy")
def _frame_variate(W, w, b, m0, out):
    """``out = E[C] - C`` of the control variate ``C = [L(w_r), M0] b`` (lab, ``M0``
    the start's mobility in ``W.M0``, ``W.Q0``; ``L(w_r) x`` turns both halves of
    ``x`` by ``w_r x``, ``w_r = w[3:6]``; ``m0 = M0 b``), ``E[C] = sum_j L_j M0[:, 3+j]``.

    ``C`` is the first-order change of ``M0 b`` when the whole mobility turns with
    the perturbation of the random finite difference; taking it out leaves the
    estimate's mean and removes its largest variance, that of the fast roll
    (docs/model.md, "Phase-averaged cells"). Uses ``W.tmp``, ``W.w``, ``W.J``.
    """
    wr0, wr1, wr2 = w[3], w[4], w[5]
    cross = W.w[0]
    # L(w_r) b, then M0 L(w_r) b
    for k in (0, 3):
        cross[k] = wr1 * b[k + 2] - wr2 * b[k + 1]
        cross[k + 1] = wr2 * b[k] - wr0 * b[k + 2]
        cross[k + 2] = wr0 * b[k + 1] - wr1 * b[k]
    lab_mobility_times(W.M0, W.Q0, cross, W.tmp, W.w[1])
    for k in (0, 3):
        out[k] = W.w[1, k] - (wr1 * m0[k + 2] - wr2 * m0[k + 1])
        out[k + 1] = W.w[1, k + 1] - (wr2 * m0[k] - wr0 * m0[k + 2])
        out[k + 2] = W.w[1, k + 2] - (wr0 * m0[k + 1] - wr1 * m0[k])
    # E[C]: the columns 3 + j of M0 (lab) turned by e_j
    for j in range(3):
        for i in range(6):
            W.J[0, i] = 1.0 if i == 3 + j else 0.0
        lab_mobility_times(W.M0, W.Q0, W.J[0], W.tmp, W.J[1])
        for k in (0, 3):
            # e_j x col
            if j == 0:
                out[k + 1] += -W.J[1, k + 2]
                out[k + 2] += W.J[1, k + 1]
            elif j == 1:
                out[k] += W.J[1, k + 2]
                out[k + 2] += -W.J[1, k]
            else:
                out[k] += -W.J[1, k + 1]
                out[k + 1] += W.J[1, k]
