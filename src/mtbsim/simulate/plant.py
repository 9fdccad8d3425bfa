"""The closed loop opened where a rig is open: a plant stepped by an external controller.

``Plant(system)`` holds the compiled closed loop (swimmer, magnet on the arm, motors,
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
from numpy.typing import ArrayLike

from mtbsim.control.commands import CTRL_DRIVE, CommandError, command_shape_error
from mtbsim.control.reference import reference_eval
from mtbsim.physics.dh import ppr_ik_apply
from mtbsim.simulate import closed_loop
from mtbsim.simulate.accumulators import M_TIME, RIG_LOST, drawn_energy
from mtbsim.simulate.loops import ClosedLoop
from mtbsim.simulate.rig import rig_heading
from mtbsim.simulate.series import CLOSED_LOOP_SERIES, RIG_SERIES, make_buffers
from mtbsim.simulate.system import ClosedLoopSystem, copy_state, reseeded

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
    system : ClosedLoopSystem
        A closed-loop scenario with ``control.kind = "python"``, compiled
        (:func:`~mtbsim.simulate.system.compile_system`; :class:`mtbsim.Plant` takes a
        scenario or a preset). The paper's gains still set the inner loops of the
        "magnet" command level.
    record : bool
        Keep the output rows of every period (:meth:`chunk`), as ``mtbsim run`` does.

    Attributes
    ----------
    system : ClosedLoopSystem
        The compiled scenario (reseeded by :meth:`reset` with a seed).
    loop : LoopState
        The loop's state arrays (``closed_loop.LoopState``: swimmer state, joints,
        command, step, accumulators), advanced in place; set by :meth:`reset`.
    swimmer, workspace : SwimmerConsts, Workspace
        The cell's compiled constants and the scratch arrays of its evaluation.
    arm : ArmConsts
        The arm, its motors, drives and controllers (``model.arm``).
    noise, noise_work : NoiseConsts, NoiseWork
        The thermal noise's constants and scratch arrays.
    rig, rig_state : Rig, RigState
        The camera and estimator's constants and their state (``pose`` the observed
        pose the controller sees).
    spec, spec_end : FieldSpec
        The magnet's field at the current step's start and end.

    Examples
    --------
    >>> plant = mtbsim.Plant("paper-i", **{"control.command": "magnet"})
    >>> obs = plant.reset()
    >>> while not plant.done:
    ...     obs, info = plant.step([obs["swimmer_position"][0],
    ...                             obs["swimmer_position"][1], obs["heading_reference"]])
    """

    def __init__(self, system: ClosedLoopSystem, record: bool = False):
        if not isinstance(system, ClosedLoopSystem):
            raise ValueError("mode: a plant needs a closed-loop scenario")
        if system.control_kind != "python":
            raise ValueError("control.kind: a plant's drives are commanded from outside "
                             "(compile the scenario with control.kind = 'python')")
        self.system = system
        self.dt = system.dt
        self.period = system.period
        self.steps_per_period = round(system.period / system.dt)
        self.n_steps = system.n_steps
        self.every = system.every
        self.level = system.command
        self.record = record
        self._rows = self.steps_per_period // self.every + 2
        self.loop = None
        self._closed_loop = None
        self._entry = None

    # -- life cycle ---------------------------------------------------------------
    def reset(self, seed: int | None = None) -> dict:
        """Start the run again from the scenario's initial state; returns the first
        observation. ``seed`` replaces the seed of the thermal noise and the camera
        (and is recorded); the dynamics without noise do not use it."""
        if seed is not None and int(seed) != self.system.seed:
            self.system = reseeded(self.system, seed)
        system = self.system
        self.seed = system.seed
        self.swimmer, self.arm = system.swimmer, system.arm
        loop = self._closed_loop = ClosedLoop(system)
        self.workspace, self.spec, self.spec_end = loop.workspace, loop.spec, loop.spec_end
        self.noise, self.noise_work = loop.noise, loop.noise_work
        self.rig, self.rig_state = loop.rig, loop.rig_state
        self.loop = loop.state
        self.clipped = 0
        self.periods = 0
        self._out = make_buffers(SERIES, self._rows)
        self._chunk_rows = 0
        self._fixed_args = self.kernel_args(0, self._out)[2:]
        self._advance_to(0)  # the magnet pose and the first output row at t = 0
        return self.observation()

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return int(self.loop.step[0]) * self.dt

    @property
    def lost(self) -> bool:
        """True when the cell has left the camera's field of view (the run ends)."""
        return bool(self.rig_state.acc[RIG_LOST])

    @property
    def done(self) -> bool:
        """True when the scenario's duration is reached or the cell is lost."""
        return int(self.loop.step[0]) >= self.n_steps or self.lost

    def step(self, command: ArrayLike) -> tuple[dict, dict]:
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
        self._check_running()
        problem = command_shape_error(command)
        if problem is not None:
            raise CommandError(problem)
        info = {"energy_J": self.advance_period(np.asarray(command, dtype=float))}
        return self.observation(), {**self.truth(), **info}

    def advance_period(self, command: np.ndarray) -> float:
        """:meth:`step` without its check of ``command`` and without the observation:
        apply ``command`` (a finite float array (3,), the caller's to check) for one
        period and advance; returns the energy the drives drew over it, J.

        For a caller that reads the plant's arrays itself; many plants commanded at
        the "magnet" level are stepped in one compiled call by
        :class:`~mtbsim.simulate.plant_batch.PlantBatch` (``mtbsim.gym``).

        Raises
        ------
        RuntimeError
            Stepping a plant that is done or was never reset.
        """
        self._check_running()
        S = self.loop
        if self.arm.ctrl_kind == CTRL_DRIVE:
            clipped = np.clip(command, -1.0, 1.0)
            self.clipped += int(np.count_nonzero(clipped != command))
            command = clipped
        S.command[:] = command
        energy0 = drawn_energy(S.acc)
        self._advance_to(min(int(S.step[0]) + self.steps_per_period, self.n_steps))
        self.periods += 1
        return drawn_energy(S.acc) - energy0

    def _check_running(self) -> None:
        if self.loop is None:
            raise RuntimeError("call reset() before step()")
        if self.done:
            raise RuntimeError(f"the run is complete (t = {self.time:g} s): call reset()")

    def _advance_to(self, target: int) -> None:
        if self.record:
            args = self.kernel_args(target, tuple(a[self._chunk_rows:] for a in self._out))
        else:  # the same arrays at every call: only the target changes
            self._chunk_rows = 0
            args = (self.loop, target, *self._fixed_args)
        if self._entry is None:
            kernel = self._closed_loop.kernel
            rows, reached = kernel(*args)
            self._entry = _entry_point(kernel, args)
        else:
            rows, reached = self._entry(*args)
        self._chunk_rows += rows
        if not reached:  # the buffer holds a period's rows: call chunk() every period
            raise RuntimeError("plant output buffer full: call chunk() after each step")

    def kernel_args(self, target: int, out: tuple) -> tuple:
        """The arguments of ``closed_loop.advance`` (``closed_loop_averaged.advance``
        with the phase-averaged cell) that run the loop to swimmer step ``target``,
        writing output rows into ``out`` (arrays of :data:`SERIES`): those of its
        :class:`~mtbsim.simulate.loops.ClosedLoop`."""
        return self._closed_loop.arguments(target, out)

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
        S, pose = self.loop, self.rig_state.pose
        return {
            "time": self.time,
            "heading_reference": self.reference(),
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
        pose = self.rig_state.pose
        ppr_ik_apply(self.arm.ik, pose[0], pose[1], pose[2], q)
        return q

    def reference(self) -> float:
        """The heading reference now, rad: of time, or the guidance's on the estimate
        (the observation's ``heading_reference``)."""
        if self.system.time_reference:
            A = self.arm
            return float(reference_eval(A.ref_kind, A.ref_params, self.time))
        pose = self.rig_state.pose
        return float(rig_heading(self.rig, self.rig_state, pose[0], pose[1], pose[2]))

    def truth(self) -> dict:
        """The true state (SI): swimmer position, orientation quaternion and yaw."""
        S = self.loop
        return {"time": self.time, "swimmer_position": S.y[0:3].copy(),
                "swimmer_orientation": S.y[3:7].copy(), "swimmer_yaw": float(S.yaw[0]),
                "clipped_commands": self.clipped}

    def metrics(self) -> dict:
        """The closed loop's metrics so far, with the count of clipped commands."""
        S = self.loop
        S.acc[M_TIME] = S.step[0] * self.dt
        m = self._closed_loop.metrics()
        m["clipped_commands"] = self.clipped
        m["controller_periods"] = self.periods
        return m

    # -- save and restore ---------------------------------------------------------
    def state(self) -> PlantState:
        """A copy of the whole plant state (for model-predictive control, tree search)."""
        return PlantState(loop=copy_state(self.loop), rig=copy_state(self.rig_state),
                          centre=self.spec.centre.copy(), R_mag=self.spec.R_mag.copy(),
                          clipped=self.clipped, periods=self.periods)

    def restore(self, state: PlantState) -> None:
        """Continue from a state of :meth:`state` (the state itself stays unchanged)."""
        if self.loop is None:
            self.reset()
        _assign(self.loop, state.loop)
        _assign(self.rig_state, state.rig)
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


def _assign(target, saved) -> None:
    """Write the arrays of ``saved`` into those of ``target`` (same structure)."""
    if isinstance(target, np.ndarray):
        target[...] = saved
    elif isinstance(target, tuple):
        for a, b in zip(target, saved, strict=True):
            _assign(a, b)
