"""The compile step: a scenario packed once into the :class:`System` every run reads.

:func:`compile_system` is the one place below ``app`` that reads a
:class:`~mtbsim.model.scenario.Scenario`: it packs the swimmer (with its hydrodynamic
table), the field or the arm and its magnet, the rig (camera, estimator, guidance), the
thermal noise, the validated envelope and the timing into a frozen record, one per mode:
a :class:`SwimmerSystem` (the field) or a :class:`ClosedLoopSystem` (the arm, the rig,
the control), both a :class:`System` (what they share, with the phase-averaged cell,
:class:`AveragedCell`, where there is one). No field of a record is optional for its
mode; a consumer tells the modes by the record's type
(:func:`mtbsim.simulate.loops.loop_for` builds the loop of either). The run loop
(:class:`mtbsim.simulate.runs.Run`), the :class:`~mtbsim.simulate.plant.Plant` and the
population's tracked loop take that record; what a run writes (its state, the magnet's
pose in the two magnet field specs, the rig's state, the scratch) each run makes afresh
(:func:`magnet_specs`, :func:`rig_state`). A population's record, which holds its cells
and the tracked cell's or the centroid's :class:`ClosedLoopSystem`, is
:class:`mtbsim.simulate.population_system.PopulationSystem`.

The closed loop's start is measured on the compiled plant (the operating point, the
alignment rate of the Kalman filter's heading model) by :func:`measure_start`, a step
of its own before the packing, whose :class:`StartMeasure` :func:`compile_system`
takes (or runs first). The run's one seed is ``System.seed``
(:func:`mtbsim.simulate.loops.seeded`).
"""

import dataclasses
import hashlib
from dataclasses import dataclass
from typing import ClassVar, NamedTuple, TypeVar

import numpy as np

from mtbsim.model.arm import ArmConsts, make_arm_consts
from mtbsim.model.arm_params import TIME_REFERENCES
from mtbsim.model.field import MAGNET, FieldSpec, make_field_spec
from mtbsim.model.operating_point import auto_lead
from mtbsim.model.scenario import Initial, Scenario
from mtbsim.model.swimmer import SwimmerConsts, make_consts, make_workspace
from mtbsim.model.swimmer_averaged import MeanHydro, mean_hydro
from mtbsim.physics.dh import ppr_inverse_kinematics
from mtbsim.simulate.closed_loop import _magnet_pose
from mtbsim.simulate.envelope import Envelope, make_envelope
from mtbsim.simulate.errors import SimulationError
from mtbsim.simulate.hydro_cache import HydroTableError, hydro_table_for
from mtbsim.simulate.operating_point import OperatingPoint, measure
from mtbsim.simulate.orientation import quaternion_from_ypr
from mtbsim.simulate.rig import Rig, RigState, alignment_rate, make_rig
from mtbsim.simulate.series import step_counts
from mtbsim.simulate.thermal import NoiseConsts, make_noise

UNKEYED = 0
"""The key a compiled system's noise and camera hold: the run's seed is ``System.seed``
alone, put into them when a loop is built (``simulate.loops.seeded``)."""


@dataclass(frozen=True)
class AveragedCell:
    """The phase-averaged cell of a compiled system (``swimmer.model =
    "phase-averaged"``); a system of the resolved cell holds None."""

    hydro: MeanHydro
    """The cell's phase-averaged table (:func:`~mtbsim.model.swimmer_averaged.mean_hydro`)."""
    steps: int
    """The phase-averaged swimmer's step, in swimmer steps (it divides ``every``)."""


@dataclass(frozen=True, kw_only=True)
class System:
    """A scenario compiled for the run loop (SI): what both modes hold. Its arrays are
    read, never written. A compiled scenario is one of its two records,
    :class:`SwimmerSystem` (a given field) or :class:`ClosedLoopSystem` (the magnet on
    the arm), each with the fields of its mode only (none of them optional);
    :func:`mtbsim.simulate.loops.loop_for` builds the loop of either.

    Attributes
    ----------
    mode : str
        "swimmer" or "closed-loop" (a class-level value of each record, read-only).
    name : str
        The scenario's name.
    dt : float
        Swimmer step, s.
    n_steps, every : int
        Swimmer steps of the run and the output decimation.
    y0 : ndarray (7,)
        Initial swimmer state ``[r, q]`` (m, unit quaternion).
    tail_phase0 : float
        Initial tail phase, rad.
    seed : int
        The run's seed, the one seed of its random components: the thermal noise and
        the camera draw from it when a loop is built (``simulate.loops.seeded``).
        ``noise`` and a closed loop's ``rig`` hold no seed of their own (their key is 0).
    swimmer : SwimmerConsts
        The compiled swimmer, with its hydrodynamic table.
    noise : NoiseConsts
        Thermal noise (unkeyed: ``simulate.loops.seeded`` keys it by ``seed``).
    envelope : Envelope
        The hydrodynamic model's validated range.
    thermal : bool
        Thermal noise on.
    averaged : AveragedCell or None
        ``swimmer.model = "phase-averaged"``: the cell's phase-averaged table and step;
        None: resolved.
    """

    mode: ClassVar[str]
    name: str
    dt: float
    n_steps: int
    every: int
    y0: np.ndarray
    tail_phase0: float
    seed: int
    swimmer: SwimmerConsts
    noise: NoiseConsts
    envelope: Envelope
    thermal: bool = False
    averaged: AveragedCell | None = None


@dataclass(frozen=True, kw_only=True)
class SwimmerSystem(System):
    """A scenario in swimmer mode, compiled: the swimmer in a given field.

    Attributes
    ----------
    field : FieldSpec
        The field's source.
    """

    mode: ClassVar[str] = "swimmer"
    field: FieldSpec


@dataclass(frozen=True, kw_only=True)
class ClosedLoopSystem(System):
    """A closed-loop scenario, compiled: the magnet on the arm, the rig, the control.

    Attributes
    ----------
    arm : ArmConsts
        The arm, its drives and controllers.
    joints0 : ndarray (3, 3)
        Initial joint positions, velocities and currents (the magnet above the cell
        with its heading).
    background : ndarray (3,)
        The uniform background field added to the magnet's, T.
    rig : Rig
        Camera, estimator, field of view and guidance constants (the camera unkeyed,
        as ``noise``).
    rig_state : RigState
        The rig's initial state (each run takes a copy, :func:`rig_state`).
    control_substeps : int
        Controller steps per swimmer step.
    control_kind : str
        ``control.kind``.
    command : str
        ``control.command`` (a plant's command level).
    period : float
        An external controller's period, s (``control.period``).
    time_reference : bool
        The heading reference is a function of time (else the guidance's).
    estimator : str
        ``sensing.estimator``.
    controller : str or None
        ``control.controller``, the external controller's name (for its errors).
    operating_point : OperatingPoint
        The heading loop's operating point at the start (field at the cell, alignment
        rate, the reference's turn rate, the lead it needs, feasibility).
    """

    mode: ClassVar[str] = "closed-loop"
    arm: ArmConsts
    joints0: np.ndarray
    background: np.ndarray
    rig: Rig
    rig_state: RigState
    control_substeps: int
    control_kind: str
    command: str
    period: float
    time_reference: bool
    estimator: str
    controller: str | None
    operating_point: OperatingPoint


_S = TypeVar("_S", bound=System)


def swimmer_consts(scenario: Scenario) -> SwimmerConsts:
    """The compiled constants of the scenario's cell, with its hydrodynamic table.

    Raises
    ------
    SimulationError
        When the table cannot be had (see
        :func:`~mtbsim.simulate.hydro_cache.hydro_table_for`).
    """
    try:
        table = hydro_table_for(scenario.hydro, scenario.swimmer)
    except HydroTableError as exc:
        raise SimulationError(str(exc)) from None
    return make_consts(scenario.swimmer, scenario.fluid, scenario.wall, table,
                       model=scenario.hydro.model)


class StartMeasure(NamedTuple):
    """What a closed loop's compilation takes measured on the compiled plant at the
    start (the cell at its initial pose, the magnet above it): :func:`measure_start`."""

    operating_point: OperatingPoint
    """The heading loop's operating point (``arm.limits.lead_angle = "auto"`` sets the
    lead from it)."""
    alignment_rate: float
    """The rate (1/s) at which the cell's yaw relaxes to the magnet's, the Kalman
    filter's heading model (``sensing.estimator = "kalman"``; else 0)."""


def measure_start(scenario: Scenario, *, swimmer: SwimmerConsts | None = None,
                  initial: Initial | None = None) -> StartMeasure | None:
    """The measurement step before :func:`compile_system`: the closed loop's operating
    point and alignment rate at the start, evaluated with the compiled swimmer (None for
    a scenario in swimmer mode). ``swimmer`` and ``initial`` as for
    :func:`compile_system`; pass the result to it as ``start`` (a caller that compiles
    the same start again measures it once).

    Raises
    ------
    SimulationError
        When the hydrodynamic table cannot be had.
    """
    if scenario.mode != "closed-loop":
        return None
    init = scenario.initial if initial is None else initial
    y0 = _start_state(init)
    P = swimmer_consts(scenario) if swimmer is None else swimmer
    A, joints = _arm_at_start(scenario, y0, init)
    return _measure(scenario, P, A, joints, y0, init)


def _start_state(init: Initial) -> np.ndarray:
    return np.concatenate([np.array(init.position, float),
                           quaternion_from_ypr(init.yaw, init.pitch, init.roll)])


def _arm_at_start(scenario: Scenario, y0: np.ndarray, init: Initial) -> tuple:
    """The arm's constants and its initial joints (the magnet above the cell with its
    heading; positions, velocities, currents (3, 3))."""
    A = make_arm_consts(scenario.arm, scenario.control, [0.0, 0.0, y0[2]])
    q0 = np.zeros(3)
    ppr_inverse_kinematics(A.base, A.table, y0[0], y0[1], init.yaw, q0, np.zeros((4, 4)))
    joints = np.zeros((3, 3))
    joints[:, 0] = q0
    return A, joints


def _measure(scenario: Scenario, P: SwimmerConsts, A: ArmConsts, joints: np.ndarray,
             y0: np.ndarray, init: Initial) -> StartMeasure:
    """:func:`measure_start` on the packed swimmer ``P`` and arm ``A`` at ``joints``."""
    background = np.array(scenario.field.background, float)
    spec = _magnet_spec(A, background)
    _magnet_pose(A, joints[:, 0].copy(), np.zeros((4, 4)), spec.centre, spec.R_mag)
    point = measure(P, spec, y0, init, scenario.control.reference,
                    scenario.control.gains.K_p31, scenario.fluid.temperature, A)
    k_align = 0.0
    if scenario.sensing.estimator == "kalman":
        # measured on the compiled swimmer, the magnet at its initial pose
        spec = _magnet_spec(A, background)
        _magnet_pose(A, joints[:, 0].copy(), np.zeros((4, 4)), spec.centre, spec.R_mag)
        k_align = alignment_rate(init, P, make_workspace(P), A, spec, y0, init.tail_phase)
    return StartMeasure(operating_point=point, alignment_rate=k_align)


def compile_system(scenario: Scenario, *, seed: int | None = None,
                   swimmer: SwimmerConsts | None = None,
                   initial: Initial | None = None,
                   start: StartMeasure | None = None,
                   mean_hydro: MeanHydro | None = None) -> SwimmerSystem | ClosedLoopSystem:
    """Pack ``scenario`` into the record of its mode, a :class:`SwimmerSystem` or a
    :class:`ClosedLoopSystem`; the packing evaluates nothing.

    Parameters
    ----------
    scenario : Scenario
    seed : int, optional
        Seed of the noise and the camera instead of ``simulation.seed``.
    swimmer : SwimmerConsts, optional
        Compiled swimmer constants to use instead of the scenario's (a population's
        cell, :func:`mtbsim.model.swimmer.cell_consts`).
    initial : Initial, optional
        The start pose instead of ``scenario.initial`` (a population's cell, whose
        pose belongs to its scaled constants ``swimmer``).
    start : StartMeasure, optional
        Closed loop: the start measured by :func:`measure_start` (for the same
        ``swimmer`` and ``initial``); without it that step runs first, on the swimmer
        and arm packed here.
    mean_hydro : MeanHydro, optional
        ``swimmer.model = "phase-averaged"``: the phase-averaged table of this
        ``swimmer`` (the ``averaged.hydro`` of a system compiled before for it, as a
        plant's reset has), instead of finding or making it again.

    Raises
    ------
    SimulationError
        When the hydrodynamic table cannot be had (see
        :func:`~mtbsim.simulate.hydro_cache.hydro_table_for`).
    """
    sim = scenario.simulation
    init = scenario.initial if initial is None else initial
    seed = sim.seed if seed is None else int(seed)
    n_steps, every = step_counts(sim.duration, sim.dt, sim.output_interval)
    y0 = _start_state(init)
    P = swimmer_consts(scenario) if swimmer is None else swimmer
    common = dict(
        name=scenario.name, dt=sim.dt, n_steps=n_steps, every=every, y0=y0,
        tail_phase0=init.tail_phase, seed=seed, swimmer=P,
        noise=make_noise(scenario.noise.thermal, scenario.fluid.temperature, UNKEYED, P),
        envelope=make_envelope(scenario.swimmer, scenario.wall, scenario.hydro.model),
        thermal=bool(scenario.noise.thermal),
        averaged=(averaged_swimmer(scenario, P, every, mean_hydro)
                  if scenario.swimmer.model == "phase-averaged" else None))
    if scenario.mode != "closed-loop":
        return SwimmerSystem(**common, field=make_field_spec(scenario.field))
    control = scenario.control
    A, joints = _arm_at_start(scenario, y0, init)
    if start is None:  # the measurement step, before the packing below
        start = _measure(scenario, P, A, joints, y0, init)
    point = start.operating_point
    if scenario.arm.limits.lead_angle == "auto":
        lead = A.lead.copy()
        lead[2] = auto_lead(point.turn_rate, point.alignment_rate)
        A = A._replace(lead=lead)
    R, RS = make_rig(scenario.sensing, control.reference, init, UNKEYED, sim.dt,
                     start.alignment_rate,
                     scenario.microscope, scenario.swimmer)
    return ClosedLoopSystem(
        **common, arm=A, joints0=joints, background=np.array(scenario.field.background, float),
        rig=R, rig_state=RS,
        control_substeps=round(sim.dt / control.sample_time), control_kind=control.kind,
        command=control.command, period=control.period,
        time_reference=isinstance(control.reference, TIME_REFERENCES),
        estimator=scenario.sensing.estimator, controller=control.controller,
        operating_point=point)


def averaged_swimmer(scenario: Scenario, P: SwimmerConsts, every: int,
                     hydro: MeanHydro | None = None) -> AveragedCell:
    """The phase-averaged cell of a :class:`System` (``swimmer.model =
    "phase-averaged"``): its table (``hydro``, the table of ``P`` made before, or
    found or made here) and its step, the largest number of swimmer steps within
    ``swimmer.averaged_dt`` that divides the output decimation ``every``."""
    steps = averaged_step_count(scenario.swimmer.averaged_dt, scenario.simulation.dt, every)
    return AveragedCell(hydro=_mean_hydro(P) if hydro is None else hydro, steps=steps)


def averaged_step_count(averaged_dt: float, dt: float, every: int) -> int:
    """The phase-averaged swimmer's step in swimmer steps of ``dt``: the largest number
    of them within ``averaged_dt`` (s) that divides the output decimation ``every``."""
    steps = max(1, int(averaged_dt / dt + 1e-9))
    while every % steps:
        steps -= 1
    return steps


_MEAN_HYDRO: dict = {}
"""Phase-averaged tables already made, by the digest of their calibrated table (an
environment recompiles its scenario at every reset; the average takes ~0.1-0.3 s)."""
_LAST_MEAN_HYDRO: list = []
"""The arrays of the last cell :func:`_mean_hydro` was asked for and their key (held,
so that their identity stays theirs)."""


def _mean_hydro(P: SwimmerConsts) -> MeanHydro:
    """:func:`~mtbsim.model.swimmer_averaged.mean_hydro` of ``P``, kept for the next
    cell of the same calibrated table (at most 8 tables are kept). The table of the
    last call's arrays themselves (an environment's reset: the same compiled cell) is
    found without hashing them again (~1.5 ms)."""
    arrays = (P.table, P.free, P.log_gaps, P.pitches)
    last = _LAST_MEAN_HYDRO
    if last and all(a is b for a, b in zip(last[0], arrays, strict=True)) and \
            last[1] in _MEAN_HYDRO:
        return _MEAN_HYDRO[last[1]]
    digest = hashlib.blake2b(digest_size=16)
    for array in (P.table, P.free, P.log_gaps, P.pitches):
        digest.update(np.ascontiguousarray(array).tobytes())
    key = digest.hexdigest()
    if key not in _MEAN_HYDRO:
        if len(_MEAN_HYDRO) >= 8:
            _MEAN_HYDRO.pop(next(iter(_MEAN_HYDRO)))
        _MEAN_HYDRO[key] = mean_hydro(P)
    _LAST_MEAN_HYDRO[:] = [arrays, key]
    return _MEAN_HYDRO[key]


def reseeded(system: _S, seed: int) -> _S:
    """``system`` with another seed (its thermal noise and its camera draw from it;
    nothing else depends on the seed)."""
    return dataclasses.replace(system, seed=int(seed))


def magnet_specs(system: ClosedLoopSystem) -> tuple[FieldSpec, FieldSpec]:
    """Fresh field specs of the magnet at a step's start and end (the loop writes their
    pose)."""
    return tuple(_magnet_spec(system.arm, system.background) for _ in range(2))


def _magnet_spec(A: ArmConsts, background: np.ndarray) -> FieldSpec:
    """A fresh field spec of the arm's magnet (its pose unset) over ``background``."""
    return FieldSpec(kind=MAGNET, times=np.zeros(1), vectors=np.zeros((1, 3)),
                     rotation=np.zeros(3), centre=np.zeros(3), R_mag=np.eye(3),
                     dimension=A.dimension, magnetization=A.magnetization,
                     background=np.array(background, float))


def rig_state(system: ClosedLoopSystem) -> RigState:
    """A fresh copy of the rig's initial state (the loop advances it in place)."""
    return copy_state(system.rig_state)


def copy_state(state: object) -> object:
    """A deep copy of a state made of arrays and (named) tuples of them."""
    if isinstance(state, np.ndarray):
        return state.copy()
    if isinstance(state, tuple):
        items = [copy_state(x) for x in state]
        return type(state)(*items) if hasattr(state, "_fields") else tuple(items)
    return state
