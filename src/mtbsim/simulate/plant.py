"""The closed loop opened where a rig is open: a plant stepped by an external controller.

``Plant(scenario)`` holds the compiled closed loop (swimmer, magnet on the arm, motors,
PWM) with the drives commanded from outside (``control.kind = "python"``): each
:meth:`Plant.step` writes one command, held for one controller period
(``control.period``, a whole number of swimmer steps), and advances the compiled
dynamics over it. The command level (``control.command``) is "drive" (a signed PWM
duty per joint) or "magnet" (a desired magnet pose tracked by the paper's inner
loops); see :mod:`mtbsim.control.commands`.

The observation is what the rig measures at the period's end: the time, the heading
reference, the swimmer's pose (the truth; with a camera model, its measurement), the
joint values that would put the magnet over it (the arm's inverse kinematics), the
magnet's pose and the joints' encoders and current sensors, and the last applied
command. ``info`` holds the true state. Everything is in SI.
"""

from typing import NamedTuple

import numpy as np

from mtbsim.control.commands import CTRL_DRIVE, CommandError, command_shape_error
from mtbsim.control.reference import reference_eval
from mtbsim.model.arm_params import TIME_REFERENCES
from mtbsim.model.scenario import Scenario
from mtbsim.model.swimmer import cell_consts, make_workspace
from mtbsim.physics.dh import ppr_ik_apply
from mtbsim.simulate import closed_loop, closed_loop_sim
from mtbsim.simulate.orientation import quaternion_from_ypr
from mtbsim.simulate.rig import rig_heading, rig_metrics
from mtbsim.simulate.runs import CLOSED_LOOP_SERIES, RIG_SERIES, make_buffers
from mtbsim.simulate.thermal import make_noise

SERIES = CLOSED_LOOP_SERIES + RIG_SERIES
"""The output series of a plant (those of a closed-loop run)."""


class PlantState(NamedTuple):
    """A snapshot of a plant (see :meth:`Plant.state`): the loop's and the rig's arrays
    (the thermal noise needs none: its deviates are keyed by the step), the magnet pose
    and the plant's own counters, all copied."""

    loop: closed_loop.LoopState
    rig: tuple
    centre: np.ndarray
    R_mag: np.ndarray
    clipped: int
    periods: int


class Plant:
    """The closed loop advanced one controller period per :meth:`step`.

    Parameters
    ----------
    scenario : Scenario
        A closed-loop scenario; its ``control.kind`` is taken as "python" (the paper's
        gains still set the inner loops of the "magnet" command level).
    record : bool
        Keep the output rows of every period (:meth:`chunk`), as ``mtbsim run`` does.
    size_factor : float
        Every length of the scenario's cell times this (a population's cell,
        :func:`~mtbsim.model.swimmer.cell_consts`); 1: the scenario's cell.

    Examples
    --------
    >>> plant = Plant(load_scenario("paper-i", **{"control.command": "magnet"}))
    >>> obs = plant.reset()
    >>> while not plant.done:
    ...     obs, info = plant.step([obs["swimmer_position"][0],
    ...                             obs["swimmer_position"][1], obs["heading_reference"]])
    """

    def __init__(self, scenario: Scenario, record: bool = False, size_factor: float = 1.0):
        if scenario.mode != "closed-loop":
            raise ValueError("mode: a plant needs a closed-loop scenario")
        control = scenario.control
        if control.kind != "python":
            control = control.model_copy(update={"kind": "python"})
            scenario = scenario.model_copy(update={"control": control})
        self.scenario = scenario
        sim = scenario.simulation
        self.dt = sim.dt
        self.period = control.period
        self.steps_per_period = round(control.period / sim.dt)
        self.n_steps = max(1, round(sim.duration / sim.dt))
        self.every = max(1, round(sim.output_interval / sim.dt))
        self.level = control.command
        self.record = record
        self.size_factor = float(size_factor)
        self._m = round(sim.dt / control.sample_time)
        self._phase0 = scenario.initial.tail_phase
        self._rows = self.steps_per_period // self.every + 2
        self.S = None
        self._entry = None

    # -- life cycle ---------------------------------------------------------------
    def reset(self, seed: int | None = None) -> dict:
        """Start the run again from the scenario's initial state; returns the first
        observation. ``seed`` is accepted for the API of stochastic plants and
        recorded; the dynamics without noise do not use it."""
        self.seed = self.scenario.simulation.seed if seed is None else int(seed)
        init = self.scenario.initial
        y0 = np.concatenate([np.array(init.position, float),
                             quaternion_from_ypr(init.yaw, init.pitch, init.roll)])
        self.P, self.W, self.A, joints0, (self.spec, self.spec_end) = \
            closed_loop_sim.setup(self.scenario)
        if self.size_factor != 1.0:
            self.P = cell_consts(self.P, self.P.moment, self.P.tail_rate, self.size_factor)
            self.W = make_workspace(self.P)
        if seed is not None and seed != self.scenario.simulation.seed:
            sim = self.scenario.simulation.model_copy(update={"seed": self.seed})
            self.scenario = self.scenario.model_copy(update={"simulation": sim})
        self.N, self.NW = make_noise(self.scenario, self.P)
        self.R, self.RS = closed_loop_sim.setup_rig(self.scenario, self.P, self.W, self.A,
                                                    joints0, y0)
        self.S = closed_loop.init_state(y0, joints0)
        self.clipped = 0
        self.periods = 0
        self._out = make_buffers(SERIES, self._rows)
        self._chunk_rows = 0
        self._advance_to(0)  # the magnet pose and the first output row at t = 0
        return self.observation()

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return float(self.S.step[0] * self.dt)

    @property
    def lost(self) -> bool:
        """True when the cell has left the camera's field of view (the run ends)."""
        return bool(self.RS.acc[4])

    @property
    def done(self) -> bool:
        """True when the scenario's duration is reached or the cell is lost."""
        return int(self.S.step[0]) >= self.n_steps or self.lost

    def step(self, command) -> tuple[dict, dict]:
        """Apply ``command`` for one period and advance; returns ``(obs, info)``.

        Parameters
        ----------
        command : array_like, shape (3,)
            "drive": signed duties ``[d1, d2, theta3]`` (1), clipped to [-1, 1] (the
            number of clipped values is counted in ``info`` and the metrics);
            "magnet": desired magnet pose ``[x, y, yaw]`` (m, m, rad).

        Raises
        ------
        CommandError
            A command of the wrong shape or with a non-finite value.
        RuntimeError
            Stepping a plant that is done or was never reset.
        """
        if self.S is None:
            raise RuntimeError("call reset() before step()")
        if self.done:
            raise RuntimeError(f"the run is complete (t = {self.time:g} s): call reset()")
        problem = command_shape_error(command)
        if problem is not None:
            raise CommandError(problem)
        command = np.asarray(command, dtype=float)
        if self.A.ctrl_kind == CTRL_DRIVE:
            clipped = np.clip(command, -1.0, 1.0)
            self.clipped += int(np.count_nonzero(clipped != command))
            command = clipped
        self.S.command[:] = command
        energy0 = float(np.sum(self.S.acc[13:16]))
        self._advance_to(min(int(self.S.step[0]) + self.steps_per_period, self.n_steps))
        self.periods += 1
        info = self.truth()
        info["energy_J"] = float(np.sum(self.S.acc[13:16])) - energy0
        return self.observation(), info

    def _advance_to(self, target: int) -> None:
        if not self.record:
            self._chunk_rows = 0
        args = self.kernel_args(target, tuple(a[self._chunk_rows:] for a in self._out))
        if self._entry is None:
            rows, reached = closed_loop.advance(*args)
            self._entry = _entry_point(closed_loop.advance, args)
        else:
            rows, reached = self._entry(*args)
        self._chunk_rows += rows
        if not reached:  # the buffer holds a period's rows: call chunk() every period
            raise RuntimeError("plant output buffer full: call chunk() after each step")

    def kernel_args(self, target: int, out: tuple) -> tuple:
        """The arguments of ``closed_loop.advance`` that run the loop to swimmer step
        ``target``, writing output rows into ``out`` (arrays of :data:`SERIES`)."""
        n = len(CLOSED_LOOP_SERIES)
        return (self.S, target, self.every, self.dt, self._m, self._phase0, self.spec,
                self.spec_end, self.P, self.W, self.A, self.N, self.NW, self.R, self.RS,
                out[:n], out[n:])

    def chunk(self) -> dict:
        """The output rows recorded since the last call (``record=True``), as
        ``{series name: array}`` of :data:`SERIES`."""
        n = self._chunk_rows
        self._chunk_rows = 0
        return {s.name: a[:n].copy() for s, a in zip(SERIES, self._out, strict=True)}

    # -- what the controller sees and the truth -----------------------------------
    def observation(self) -> dict:
        """What the rig measures now (SI): see the module docstring. With a camera
        (``sensing.estimator`` other than "truth") the swimmer's position and yaw are
        the estimator's (the height is not observed: the truth's is given)."""
        S, pose = self.S, self.RS.pose
        return {
            "time": self.time,
            "heading_reference": self._reference(),
            "swimmer_position": np.array([pose[0], pose[1], S.y[2]]),
            "swimmer_yaw": float(pose[2]),
            "magnet_pose": np.array([self.spec.centre[0], self.spec.centre[1],
                                     S.joints[2, 0]]),
            "joint_position": S.joints[:, 0].copy(),
            "joint_velocity": S.joints[:, 1].copy(),
            "motor_current": S.joints[:, 2].copy(),
            "swimmer_joint_target": self._joint_target(),
            "command": S.command.copy(),
        }

    def _joint_target(self) -> np.ndarray:
        """Joint values that put the magnet over the observed swimmer with its heading
        (the arm's inverse kinematics)."""
        q = np.zeros(3)
        pose = self.RS.pose
        ppr_ik_apply(self.A.ik, pose[0], pose[1], pose[2], q)
        return q

    def _reference(self) -> float:
        """The heading reference now: of time, or the guidance's on the estimate."""
        if isinstance(self.scenario.control.reference, TIME_REFERENCES):
            A = self.A
            return float(reference_eval(A.ref_kind, A.ref_params, self.time))
        pose = self.RS.pose
        return float(rig_heading(self.R, self.RS, pose[0], pose[1], pose[2]))

    def truth(self) -> dict:
        """The true state (SI): swimmer position, orientation quaternion and yaw."""
        S = self.S
        return {"time": self.time, "swimmer_position": S.y[0:3].copy(),
                "swimmer_orientation": S.y[3:7].copy(), "swimmer_yaw": float(S.yaw[0]),
                "clipped_commands": self.clipped}

    def metrics(self) -> dict:
        """The closed loop's metrics so far, with the count of clipped commands."""
        S = self.S
        S.acc[19] = S.step[0] * self.dt
        m = {**closed_loop_sim.metrics(S.acc), **rig_metrics(self.scenario, self.R, self.RS)}
        m["clipped_commands"] = self.clipped
        m["controller_periods"] = self.periods
        return m

    # -- save and restore ---------------------------------------------------------
    def state(self) -> PlantState:
        """A copy of the whole plant state (for model-predictive control, tree search)."""
        return PlantState(loop=_copy(self.S), rig=_copy(self.RS),
                          centre=self.spec.centre.copy(), R_mag=self.spec.R_mag.copy(),
                          clipped=self.clipped, periods=self.periods)

    def restore(self, state: PlantState) -> None:
        """Continue from a state of :meth:`state` (the state itself stays unchanged)."""
        if self.S is None:
            self.reset()
        _assign(self.S, state.loop)
        _assign(self.RS, state.rig)
        self.spec.centre[:] = state.centre
        self.spec.R_mag[:] = state.R_mag
        self.clipped, self.periods = state.clipped, state.periods
        self._chunk_rows = 0


def _entry_point(dispatcher, args):
    """The compiled overload of ``dispatcher`` for ``args``, called without numba's
    type dispatch (40 us saved per call: the arguments hold ~50 arrays). The argument
    types of a plant's calls never change. Without numba (``NUMBA_DISABLE_JIT=1``)
    the function itself."""
    overloads = getattr(dispatcher, "overloads", None)
    if overloads is None:
        return dispatcher
    signature = tuple(dispatcher.typeof_pyval(a) for a in args)
    return overloads[signature].entry_point


def _copy(state):
    """A deep copy of a state made of arrays and (named) tuples of them."""
    if isinstance(state, np.ndarray):
        return state.copy()
    if isinstance(state, tuple):
        items = [_copy(x) for x in state]
        return type(state)(*items) if hasattr(state, "_fields") else tuple(items)
    return state


def _assign(target, saved) -> None:
    """Write the arrays of ``saved`` into those of ``target`` (same structure)."""
    if isinstance(target, np.ndarray):
        target[...] = saved
    elif isinstance(target, tuple):
        for a, b in zip(target, saved, strict=True):
            _assign(a, b)
