"""Resumable run loop of the swimmer alone, with decimated output."""

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from mtbsim.model.field import FieldSpec
from mtbsim.model.swimmer import SwimmerConsts, Workspace, body_gap
from mtbsim.physics.jit import njit
from mtbsim.physics.linalg import wrap_angle
from mtbsim.simulate.swimmer_step import (
    N_STATE,
    body_yaw,
    rk4_stages,
    swimmer_rhs,
)
from mtbsim.simulate.thermal import NoiseConsts, NoiseWork, thermal_kick


class SwimmerState(NamedTuple):
    """Explicit state of a swimmer-alone run: ``y`` (7,), unwrapped ``yaw`` (1,),
    swimmer-step counter ``step`` (1,)."""

    y: np.ndarray
    yaw: np.ndarray
    step: np.ndarray


def init_state(y0: ArrayLike) -> SwimmerState:
    """Initial state of a swimmer-alone run from ``y0 = [r, q]``."""
    y = np.array(y0, float)
    return SwimmerState(y=y, yaw=np.array([body_yaw(y[3:7])]), step=np.zeros(1, np.int64))


@njit(cache=True)
def _record(row, t, S, phase0, spec, P, W, B, G, v, dy, out):
    n = swimmer_rhs(t, S.y, phase0, spec, P, W, B, G, 0.0, v, dy)
    time, pos, quat, yaws, field, vel, omega, gap, contacts = out
    time[row] = t
    for i in range(3):
        pos[row, i] = S.y[i]
        field[row, i] = B[i]
        vel[row, i] = v[i]
        omega[row, i] = v[3 + i]
    for i in range(4):
        quat[row, i] = S.y[3 + i]
    yaws[row] = S.yaw[0]
    gap[row] = body_gap(S.y[0:3], S.y[3:7], phase0 + P.tail_rate * t, P, W) if P.wall else np.inf
    contacts[row] = n


@njit(entry=True, cache=True)
def advance(S: SwimmerState, n_steps: int, every: int, dt: float, phase0: float,
            spec: FieldSpec, P: SwimmerConsts, W: Workspace, N: NoiseConsts, NW: NoiseWork,
            out: tuple[np.ndarray, ...]) -> tuple[int, bool]:
    """Advance a swimmer run until ``n_steps`` RK4 steps or ``out`` is full.

    ``out`` is a tuple of series (time, position, quaternion, yaw, field, velocity,
    angular velocity, gap, contacts); a row is stored every ``every`` steps. The yaw is
    unwrapped at every step. With ``N.enabled`` each step ends with the thermal
    increment (:func:`~mtbsim.simulate.thermal.thermal_kick`, scratch ``NW``).
    Returns ``(rows written, done)``; call again with fresh ``out`` to continue.
    """
    capacity = out[0].shape[0]
    y = S.y
    B, G, v = np.zeros(3), np.zeros((3, 3)), np.zeros(6)
    dy, k, ytmp = np.zeros(N_STATE), np.zeros((4, N_STATE)), np.zeros(N_STATE)
    rows = 0
    while True:
        step = S.step[0]
        if step % every == 0:
            if rows == capacity:
                return rows, False
            _record(rows, step * dt, S, phase0, spec, P, W, B, G, v, dy, out)
            rows += 1
        if step == n_steps:
            return rows, True
        previous = body_yaw(y[3:7])
        if N.enabled:
            for i in range(N_STATE):
                NW.yt[i] = y[i]
        rk4_stages(step * dt, y, dt, phase0, spec, spec, P, W, B, G, v, k, ytmp, 0, 3)
        if N.enabled:
            thermal_kick(y, dt, step, phase0 + P.tail_rate * (step * dt), P, N, NW, False)
        S.yaw[0] += wrap_angle(body_yaw(y[3:7]) - previous)
        S.step[0] = step + 1
