"""Many plants commanded at the magnet level, each advanced one period in one compiled call.

A :class:`PlantBatch` holds plants (:class:`~mtbsim.simulate.plant.Plant`, the
"magnet" command level) of one scenario's structure. :meth:`PlantBatch.step` gives
each plant of a list the command "stay over the observed cell, the yaw offset
``delta`` away from the observed yaw" (``[x̂, ŷ, ψ̂ + δ]``, the environments' action),
advances it by one controller period and reads what an agent observes, all in one
compiled call that releases the GIL (:func:`step_averaged` or :func:`step_resolved`
for the phase-averaged or the resolved cell): the kernel's ~140 argument arrays are
unboxed once per plant and reset (:meth:`PlantBatch.refresh`), not at every period
(17 µs each time, with the GIL held), and threads can step parts of the batch at
once. Each plant's result is that of :meth:`Plant.advance_period` with the same
command, bit for bit: the same kernel on the same arrays.

What is read (:meth:`PlantBatch.read`, after each step) is a row of :data:`N_READ`
numbers per plant, SI, named by the ``R_*`` indices: the time, the heading
reference (evaluated once per read, as :meth:`Plant.reference`, whose guidance
advances its progress), the observed pose, the magnet's centre, the yaw joint's
angle, rate and current, the guidance's and the monitor's cross-track distances,
lost and path-complete flags, the energy drawn over the period, the true pose and
yaw, and whether the run is done.
"""

import numpy as np
from numba.typed import List

from mtbsim.control.commands import CTRL_MAGNET, CommandError
from mtbsim.control.guidance import G_CROSS
from mtbsim.control.reference import reference_eval
from mtbsim.physics.jit import njit, without_refcounts
from mtbsim.physics.typing import FloatArray
from mtbsim.simulate import closed_loop, closed_loop_averaged
from mtbsim.simulate.accumulators import RIG_COMPLETE_TIME, RIG_LOST, drawn_energy
from mtbsim.simulate.plant import Plant
from mtbsim.simulate.rig import rig_heading

R_TIME, R_REFERENCE, R_POSE_X, R_POSE_Y, R_POSE_YAW = 0, 1, 2, 3, 4
R_MAGNET_X, R_MAGNET_Y, R_YAW_JOINT, R_YAW_RATE, R_YAW_CURRENT = 5, 6, 7, 8, 9
R_GUIDE_CROSS, R_MONITOR_CROSS, R_LOST, R_COMPLETE_TIME, R_ENERGY = 10, 11, 12, 13, 14
R_POSITION, R_ORIENTATION, R_YAW, R_DONE = 15, 18, 22, 23
N_READ = 24
"""Columns of a read row: time (s), heading reference (rad), observed pose x, y (m),
yaw (rad), the magnet's centre x, y (m), the yaw joint's angle (rad), rate (rad/s)
and current (A), the guidance's (on the estimate) and the monitor's (on the truth)
cross-track distances (m), lost (1/0), the path's completion time (s; negative until
complete), the energy the drives drew over the last period (J), the true position
(3, m), orientation quaternion (4) and unwrapped yaw (rad), done (1/0)."""

C_STEPS_PER_PERIOD, C_N_STEPS, C_DT, C_TIME_REFERENCE = 0, 1, 2, 3
N_CONSTS = 4
"""Columns of a plant's constants row: swimmer steps per period, steps of the run,
the swimmer step (s), 1 when the reference is a function of time."""

@njit(cache=True, error_model="numpy")
def _done(S, RS, n_steps: int) -> bool:
    """Whether a plant's run is complete (``n_steps`` reached) or its cell lost."""
    return S.step[0] >= n_steps or RS.acc[RIG_LOST] != 0.0


@njit(cache=True, error_model="numpy")
def _read(S, spec, A, R, RS, consts: FloatArray, energy: float, row: FloatArray) -> None:
    """Fill ``row`` (:data:`N_READ`) from one plant's arrays (see the module)."""
    pose = RS.pose
    t = S.step[0] * consts[C_DT]
    row[R_TIME] = t
    if consts[C_TIME_REFERENCE] != 0.0:
        row[R_REFERENCE] = reference_eval(A.ref_kind, A.ref_params, t)
    else:
        row[R_REFERENCE] = rig_heading(R, RS, pose[0], pose[1], pose[2])
    row[R_POSE_X], row[R_POSE_Y], row[R_POSE_YAW] = pose[0], pose[1], pose[2]
    row[R_MAGNET_X], row[R_MAGNET_Y] = spec.centre[0], spec.centre[1]
    row[R_YAW_JOINT] = S.joints[2, 0]
    row[R_YAW_RATE] = S.joints[2, 1]
    row[R_YAW_CURRENT] = S.joints[2, 2]
    row[R_GUIDE_CROSS] = RS.guide[G_CROSS]
    row[R_MONITOR_CROSS] = RS.monitor[G_CROSS]
    row[R_LOST] = RS.acc[RIG_LOST]
    row[R_COMPLETE_TIME] = RS.acc[RIG_COMPLETE_TIME]
    row[R_ENERGY] = energy
    for i in range(3):
        row[R_POSITION + i] = S.y[i]
    for i in range(4):
        row[R_ORIENTATION + i] = S.y[3 + i]
    row[R_YAW] = S.yaw[0]
    row[R_DONE] = 1.0 if _done(S, RS, int(consts[C_N_STEPS])) else 0.0


@njit(cache=True, error_model="numpy")
def _command(S, RS, delta: float) -> bool:
    """Write the command ``[x̂, ŷ, ψ̂ + delta]``; False (nothing written) when it is not
    finite."""
    pose = RS.pose
    x, y, yaw = pose[0], pose[1], pose[2] + delta
    if not (np.isfinite(x) and np.isfinite(y) and np.isfinite(yaw)):
        return False
    S.command[0], S.command[1], S.command[2] = x, y, yaw
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _begin(S, RS, consts: FloatArray, delta: float) -> int:
    """Before a plant's period: its status (1 done, 2 the command not finite: not
    stepped), or 0 with the command written."""
    if _done(S, RS, int(consts[C_N_STEPS])):
        return 1
    return 0 if _command(S, RS, delta) else 2


@njit(cache=True, error_model="numpy", inline="always")
def _target(S, consts: FloatArray) -> int:
    """The swimmer step a plant's period ends at (the run's end at the latest)."""
    return min(S.step[0] + int(consts[C_STEPS_PER_PERIOD]), int(consts[C_N_STEPS]))


@njit(cache=True, error_model="numpy", inline="always")
def _end(S, spec, A, R, RS, consts: FloatArray, e0: float, reached: bool, row: FloatArray,
         status: np.ndarray, i: int) -> None:
    """After a plant's period: its status (3 where the output buffer filled) and its
    read, with the energy drawn since ``e0``."""
    status[i] = 0 if reached else 3
    _read(S, spec, A, R, RS, consts, drawn_energy(S.acc) - e0, row)


@njit(cache=True, error_model="numpy")
def _averaged_period(item: tuple, consts: FloatArray, delta: float, row: FloatArray,
                     status: np.ndarray, i: int) -> None:
    """One period of plant ``i`` (a phase-averaged cell's ``item``, see
    :func:`step_averaged`): its status, its period, its read into ``row``."""
    args, (S, spec, A, R, RS) = item
    status[i] = _begin(S, RS, consts, delta)
    if status[i]:
        return
    e0 = drawn_energy(S.acc)
    _, reached = closed_loop_averaged.advance(args[0], _target(S, consts), *args[1:])
    _end(S, spec, A, R, RS, consts, e0, reached, row, status, i)


@njit(cache=True, error_model="numpy")
def _resolved_period(item: tuple, consts: FloatArray, delta: float, row: FloatArray,
                     status: np.ndarray, i: int) -> None:
    """:func:`_averaged_period` for a resolved cell (``closed_loop.advance``'s item)."""
    args, (S, spec, A, R, RS) = item
    status[i] = _begin(S, RS, consts, delta)
    if status[i]:
        return
    e0 = drawn_energy(S.acc)
    _, reached = closed_loop.advance(args[0], _target(S, consts), *args[1:])
    _end(S, spec, A, R, RS, consts, e0, reached, row, status, i)


averaged_period = without_refcounts(_averaged_period)
resolved_period = without_refcounts(_resolved_period)
"""The periods compiled without numba's reference counting (``physics.jit.
without_refcounts``; the same results, bit for bit): a plant's ~200 arrays, each read
through its named tuples, were counted at every period (~2 µs of the ~75 µs of the
fast plant's period). The loops themselves are already without it."""


@njit(entry=True, cache=True, error_model="numpy", nogil=True)
def step_averaged(items: List, which: np.ndarray, delta: FloatArray, consts: FloatArray,
                  rows: FloatArray, status: np.ndarray) -> None:
    """Step the plants ``items[which[k]]`` (phase-averaged cells) by one period with
    the yaw offsets ``delta[which[k]]`` and read them into ``rows[which[k]]``.

    ``items``: each plant's pair of its loop's kernel arguments less the target
    (``ClosedLoop.arguments``, forwarded as they are) and, by name, what the command
    and the read need (``(state, spec, arm, rig, rig_state)``); ``consts`` (n,
    :data:`N_CONSTS`); ``status[i]``: 0 stepped, 1 the plant
    was done (not stepped), 2 the command was not finite (not stepped), 3 the output
    buffer filled before the period's end. Releases the GIL.
    """
    for k in range(which.shape[0]):
        i = which[k]
        averaged_period(items[i], consts[i], delta[i], rows[i], status, i)


@njit(entry=True, cache=True, error_model="numpy", nogil=True)
def step_resolved(items: List, which: np.ndarray, delta: FloatArray, consts: FloatArray,
                  rows: FloatArray, status: np.ndarray) -> None:
    """:func:`step_averaged` for resolved cells (``closed_loop.advance``'s items)."""
    for k in range(which.shape[0]):
        i = which[k]
        resolved_period(items[i], consts[i], delta[i], rows[i], status, i)


@njit(entry=True, cache=True, error_model="numpy", nogil=True)
def read_plant(items: List, i: int, consts: FloatArray, row: FloatArray) -> None:
    """Read plant ``items[i]`` (either kernel's item) into ``row`` (energy 0: no
    period)."""
    _, (S, spec, A, R, RS) = items[i]
    _read(S, spec, A, R, RS, consts, 0.0, row)


@njit(cache=True, error_model="numpy")
def _wrap(angle: float) -> float:
    """``angle`` wrapped to [-pi, pi), rad."""
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


@njit(entry=True, cache=True, error_model="numpy")
def agent_outcomes(rows: FloatArray, path: bool, low: np.ndarray, high: np.ndarray,
                   weights: FloatArray, period: float, obs: np.ndarray, terms: FloatArray,
                   reward: FloatArray, ended: np.ndarray) -> None:
    """What the Gymnasium environments (:mod:`mtbsim.gym`) return for read rows
    ``rows`` (n, :data:`N_READ`) after a period, written into ``obs`` (n, 6) float32,
    ``terms`` (3, n), ``reward`` (n,) and ``ended`` (2, n) bool.

    The observation ``[e, ψ̂, θ_3 − ψ̂, θ̇_3, I_3, last]`` (angles wrapped to [-π, π),
    float32, clipped to ``[low, high]``), with ``e = ψ_ref − ψ̂`` and ``last`` the wrapped
    reference (Steer-v0) or the guidance's cross-track distance (``path``:
    PathFollow-v0); the cost terms ``w_θ e² T``, ``w_p d² T``, ``w_E max(E, 0)``
    (``weights`` ``[w_θ, w_p, w_E]``, ``T`` the period, ``d`` the distance of the
    magnet to the observed cell, or with ``path`` the true cross-track distance; ``E`` the
    period's energy) and the reward, minus their sum; ``ended``: terminated (the cell
    lost, or with ``path`` the path complete) and truncated (the run done otherwise).
    """
    for k in range(rows.shape[0]):
        r = rows[k]
        ref, yaw = r[R_REFERENCE], r[R_POSE_YAW]
        last = r[R_GUIDE_CROSS] if path else _wrap(ref)
        values = (_wrap(ref - yaw), _wrap(yaw), _wrap(r[R_YAW_JOINT] - yaw), r[R_YAW_RATE],
                  r[R_YAW_CURRENT], last)
        for j in range(6):
            obs[k, j] = min(max(np.float32(values[j]), low[j]), high[j])
        if path:
            distance2 = r[R_MONITOR_CROSS] * r[R_MONITOR_CROSS]
        else:
            ex, ey = r[R_POSE_X] - r[R_MAGNET_X], r[R_POSE_Y] - r[R_MAGNET_Y]
            distance2 = ex * ex + ey * ey
        e = ref - yaw
        terms[0, k] = weights[0] * e * e * period
        terms[1, k] = weights[1] * distance2 * period
        terms[2, k] = weights[2] * max(r[R_ENERGY], 0.0)
        reward[k] = -(terms[0, k] + terms[1, k] + terms[2, k])
        terminated = r[R_LOST] != 0.0 or (path and r[R_COMPLETE_TIME] >= 0.0)
        ended[0, k] = terminated
        ended[1, k] = r[R_DONE] != 0.0 and not terminated


@njit(entry=True, cache=True)
def _new_items(item):
    items = List()
    items.append(item)
    return items


@njit(entry=True, cache=True)
def _append_item(items, item) -> None:
    items.append(item)


@njit(entry=True, cache=True)
def _set_item(items, i: int, item) -> None:
    items[i] = item


STATUS_MESSAGES = {1: "the run is complete: call reset()",
                   2: "command must be finite",
                   3: "plant output buffer full"}
"""What a nonzero ``status`` of :func:`step_averaged` means."""


class PlantBatch:
    """Plants stepped and read by one compiled call (see the module).

    Parameters
    ----------
    plants : list of Plant
        Reset plants of one scenario structure (the same cell model), commanded at
        the "magnet" level, without ``record``.

    Attributes
    ----------
    rows : numpy.ndarray
        (n, :data:`N_READ`): each plant's last read.
    """

    def __init__(self, plants: list[Plant]):
        self.plants = list(plants)
        n = len(self.plants)
        self.rows = np.zeros((n, N_READ))
        self.consts = np.zeros((n, N_CONSTS))
        self.status = np.zeros(n, np.int64)
        self._items = None
        self._averaged = None
        for i in range(n):
            self.refresh(i)

    def refresh(self, i: int) -> None:
        """Take plant ``i``'s arrays again (after its :meth:`Plant.reset`)."""
        plant = self.plants[i]
        if plant.arm.ctrl_kind != CTRL_MAGNET or plant.record:
            raise ValueError("a plant batch steps plants at the 'magnet' command level, "
                             "without record")
        averaged = plant._closed_loop.averaged
        if self._averaged is None:
            self._averaged = averaged
        elif averaged != self._averaged:
            raise ValueError("a plant batch holds plants of one cell model")
        loop = plant._closed_loop
        item = ((plant.loop, *plant._fixed_args),
                (loop.state, loop.spec, plant.arm, loop.rig, loop.rig_state))
        if self._items is None:
            self._items = _new_items(item)
        elif i < len(self._items):
            _set_item(self._items, i, item)
        else:
            _append_item(self._items, item)
        system = plant.system
        self.consts[i] = (plant.steps_per_period, plant.n_steps, plant.dt,
                          1.0 if system.time_reference else 0.0)

    def read(self, i: int) -> np.ndarray:
        """Read plant ``i`` now (its row of :attr:`rows`, energy 0; the reference is
        evaluated, as :meth:`Plant.reference` does)."""
        read_plant(self._items, i, self.consts[i], self.rows[i])
        return self.rows[i]

    def step(self, which: np.ndarray, delta: np.ndarray) -> None:
        """Step plants ``which`` (int64 indices) with yaw offsets ``delta`` (n,) rad,
        one period each, and read them into :attr:`rows`; releases the GIL, so threads
        may step disjoint ``which`` at once.

        Raises
        ------
        RuntimeError
            A plant that was done, or whose output buffer filled.
        CommandError
            A command that is not finite.
        """
        kernel = step_averaged if self._averaged else step_resolved
        kernel(self._items, which, delta, self.consts, self.rows, self.status)
        self._delta = delta

    def count_period(self, which: np.ndarray) -> None:
        """After :meth:`step`: count the period on each plant of ``which`` (their
        ``periods``), or raise for the first plant with a nonzero status."""
        if not self.status[which].any():
            for i in which:
                self.plants[i].periods += 1
            return
        for i in which:
            code = self.status[i]
            if code == 2:
                raise CommandError(f"{STATUS_MESSAGES[2]}, got a yaw offset "
                                   f"{self._delta[i]!r} rad")
            if code:
                raise RuntimeError(f"plant {i}: {STATUS_MESSAGES[code]}")
            self.plants[i].periods += 1
