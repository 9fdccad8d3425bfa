"""Many independent cells under one field: the population stepper.

The cells do not interact (docs/model.md, "Populations"), so each is advanced on its
own by the same compiled step as a single cell (``swimmer_step.rk4_step`` /
``rk4_finish``, ``thermal.thermal_kick``), with its own constants
(:func:`~mtbsim.model.swimmer.cell_consts`) and its own noise seed. The field is
shared: a fixed source (``FieldSpec``), or the magnet on the arm moving along a
recorded joint trajectory (closed loop: the controllers follow one cell, see
:func:`closed_loop_joints`; the others swim under the magnet it steers). The kernel
releases the GIL, and :func:`run_population` steps chunks of cells on threads of
one process: a cell's track depends on its own inputs only, so the result is the same
bit for bit for any number of threads.

State of one cell: ``y = [r, q]`` (7,) and its unwrapped yaw; outputs per row: head
centre (m), body axis in the lab (unit vector) and unwrapped yaw (rad).
"""

import os
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np
from numba import njit

from mtbsim.model.swimmer import cell_consts, make_workspace
from mtbsim.physics.linalg import wrap_angle
from mtbsim.simulate.closed_loop import _magnet_pose
from mtbsim.simulate.swimmer_step import (
    N_STATE,
    body_yaw,
    rk4_finish,
    swimmer_rhs,
)
from mtbsim.simulate.thermal import NoiseConsts, NoiseWork, thermal_kick


class Cells(NamedTuple):
    """Per-cell inputs (SI): start states ``y0`` (n, 7), tail phases at t = 0 (n,),
    magnetic moments (n,), signed tail rates (n,), size factors (n,), noise seeds (n,)
    (uint64)."""

    y0: np.ndarray
    phase0: np.ndarray
    moment: np.ndarray
    tail_rate: np.ndarray
    size: np.ndarray
    seed: np.ndarray


class Tracks(NamedTuple):
    """Per-cell output rows: ``position`` (n, rows, 3) m, ``axis`` (n, rows, 3) body
    axis in the lab, ``yaw`` (n, rows) rad (unwrapped), and the number of ``rows``
    written (the same for every cell)."""

    position: np.ndarray
    axis: np.ndarray
    yaw: np.ndarray
    rows: int


@njit(cache=True, error_model="numpy", inline="always")
def _record(row, y, yaw, pos, axis, yaws):
    w, x, yy, z = y[3], y[4], y[5], y[6]
    for i in range(3):
        pos[row, i] = y[i]
    axis[row, 0] = 1.0 - 2.0 * (yy * yy + z * z)
    axis[row, 1] = 2.0 * (x * yy + w * z)
    axis[row, 2] = 2.0 * (x * z - w * yy)
    yaws[row] = yaw


@njit(cache=True, error_model="numpy", nogil=True)
def advance_cell(y, n_steps, every, dt, phase0, spec, spec_end, A, joints, P, W, N, NW,
                 pos, axis, yaws):
    """Advance one cell over ``n_steps`` RK4 steps of ``dt`` (s) in place, storing a row
    every ``every`` steps into ``pos``, ``axis``, ``yaws``.

    With arm constants ``A`` the field is the arm's magnet at the joint values
    ``joints`` (n_steps + 1, 3) recorded at each step's start, at the middle (their
    mean) and the end, as in the closed loop; with ``A = None`` it is ``spec``
    throughout.
    With ``N.enabled`` each step ends with the cell's thermal increment.
    """
    B, G, v = np.zeros(3), np.zeros((3, 3)), np.zeros(6)
    k4, ytmp, T = np.zeros((4, N_STATE)), np.zeros(N_STATE), np.zeros((4, 4))
    q_mid = np.zeros(3)
    yaw = body_yaw(y[3:7])
    row = 0
    for step in range(n_steps + 1):
        if step % every == 0:
            _record(row, y, yaw, pos, axis, yaws)
            row += 1
        if step == n_steps:
            break
        t0 = step * dt
        previous = body_yaw(y[3:7])
        if N.enabled:
            for i in range(N_STATE):
                NW.yt[i] = y[i]
        if A is not None:
            _magnet_pose(A, joints[step], T, spec.centre, spec.R_mag)
        n_contact = swimmer_rhs(t0, y, phase0, spec, P, W, B, G, dt, v, k4[0])
        # without contact the first stage's factor is the thermal increment's (as in
        # the closed loop); with contact its dampers differ, and it is recomputed
        have_chol = N.enabled and n_contact == 0
        if have_chol:
            for i in range(6):
                for j in range(i + 1):
                    NW.L0[i, j] = W.chol[i, j]
        if A is not None:
            for i in range(3):
                q_mid[i] = 0.5 * (joints[step, i] + joints[step + 1, i])
            _magnet_pose(A, q_mid, T, spec.centre, spec.R_mag)
            _magnet_pose(A, joints[step + 1], T, spec_end.centre, spec_end.R_mag)
            rk4_finish(t0, y, dt, phase0, spec, spec_end, P, W, B, G, v, k4, ytmp)
        else:
            rk4_finish(t0, y, dt, phase0, spec, spec, P, W, B, G, v, k4, ytmp)
        if N.enabled:
            thermal_kick(y, dt, step, phase0 + P.tail_rate * t0, P, N, NW, have_chol)
        yaw += wrap_angle(body_yaw(y[3:7]) - previous)
    return row


def _cell_noise(N: NoiseConsts, P, seed) -> tuple:
    """Noise constants and scratch of one cell (its seed, its length scale)."""
    Ni = N._replace(seed=np.uint64(seed), length=P.b)
    work = NoiseWork(L0=np.zeros((6, 6)), L1=np.zeros((6, 6)), vec=np.zeros((6, 6)),
                     yt=np.zeros(N_STATE), W=make_workspace(P))
    return Ni, work


def run_population(cells: Cells, n_steps: int, every: int, dt: float, P, N, field,
                   threads: int = 0, progress=None) -> Tracks:
    """Advance every cell of ``cells`` and return their :class:`Tracks`.

    Parameters
    ----------
    cells : Cells
    n_steps, every : int
        RK4 steps and output decimation.
    dt : float
        Step, s.
    P : SwimmerConsts
        The scenario's cell; each cell's are :func:`cell_consts` of it.
    N : NoiseConsts
        The scenario's noise (each cell gets its own seed).
    field : tuple
        ``(spec, spec_end, A, joints)``: a fixed source (``A = None``) or the
        magnet on the arm (constants ``A``) along ``joints`` (n_steps + 1, 3).
    threads : int
        Threads (0: every core available); the result does not depend on it.
    progress : callable, optional
        Called with 1 after each finished cell.
    """
    n = cells.y0.shape[0]
    rows = n_steps // every + 1
    pos = np.zeros((n, rows, 3))
    axis = np.zeros((n, rows, 3))
    yaws = np.zeros((n, rows))
    spec, spec_end, A, joints = field
    threads = threads or len(os.sched_getaffinity(0))

    def one(i):
        Pi = cell_consts(P, cells.moment[i], cells.tail_rate[i], cells.size[i])
        Ni, NWi = _cell_noise(N, Pi, cells.seed[i])
        # each thread its own copies of the field specs (the magnet's are written)
        s0 = spec._replace(centre=spec.centre.copy(), R_mag=spec.R_mag.copy())
        s1 = spec_end._replace(centre=spec_end.centre.copy(), R_mag=spec_end.R_mag.copy())
        y = cells.y0[i].copy()
        advance_cell(y, n_steps, every, dt, float(cells.phase0[i]), s0, s1, A, joints, Pi,
                     make_workspace(Pi), Ni, NWi, pos[i], axis[i], yaws[i])
        if progress is not None:
            progress(1)

    if threads == 1 or n == 1:
        for i in range(n):
            one(i)
    else:
        with ThreadPoolExecutor(max_workers=min(threads, n)) as pool:
            for _ in pool.map(one, range(n)):
                pass
    return Tracks(pos, axis, yaws, rows)


def closed_loop_joints(system, N, y0, phase0: float):
    """The closed loop of the tracked cell: its joint trajectory and metrics.

    ``system`` is the population's scenario compiled with ``initial`` set to the
    tracked cell's start (the magnet starts above it) and that cell's swimmer constants
    (:func:`mtbsim.simulate.system.compile_system`); ``N`` the cell's noise. The
    loop (``simulate.closed_loop.advance``, with its camera, estimator and guidance)
    runs on that cell alone; the joint values at every swimmer step then drive the
    magnet for all cells (:func:`advance_cell`), so the tracked cell's track is the
    closed loop's own.

    Returns
    -------
    field : tuple
        ``(spec, spec_end, A, joints)`` for :func:`run_population`; ``joints``
        (steps + 1, 3) ends where the run ended (the cell may leave the field of view).
    metrics : dict
        The closed loop's metrics (``simulate.closed_loop_sim``, ``simulate.rig``).
    n_steps : int
        Swimmer steps run.
    """
    from mtbsim.simulate import closed_loop, closed_loop_sim
    from mtbsim.simulate.rig import rig_metrics
    from mtbsim.simulate.series import CLOSED_LOOP_SERIES, RIG_SERIES, make_buffers
    from mtbsim.simulate.system import magnet_specs, rig_state

    n_steps, P, A = system.n_steps, system.swimmer, system.arm
    specs = magnet_specs(system)
    W = make_workspace(P)
    Ni, NWi = _cell_noise(N, P, N.seed)
    S = closed_loop.init_state(y0, system.joints0)
    R, RS = system.rig, rig_state(system)
    out = make_buffers(CLOSED_LOOP_SERIES + RIG_SERIES, n_steps + 1)
    n_cl = len(CLOSED_LOOP_SERIES)
    rows, _ = closed_loop.advance(S, n_steps, 1, system.dt, system.control_substeps, phase0,
                                  *specs, P, W, A, Ni, NWi, R, RS, out[:n_cl], out[n_cl:])
    joints = out[[s.name for s in CLOSED_LOOP_SERIES].index("joint_position")][:rows].copy()
    metrics = {**closed_loop_sim.metrics(S.acc),
               **rig_metrics(R, RS, system.thermal, system.seed, system.estimator)}
    return (*specs, A, joints), metrics, rows - 1
