"""A simulation advanced chunk by chunk: named, unit-tagged series and metrics.

``Run(scenario)`` sets up the compiled constants and the explicit state;
``Run.chunks()`` yields the output rows as they are produced (so a long run need not
be held in memory); ``Run.metrics()`` gives the scalar summaries at the end.
"""

from collections.abc import Iterator
from typing import NamedTuple

import numpy as np

from mtbsim.model.field import make_field_spec
from mtbsim.model.scenario import Scenario
from mtbsim.model.swimmer import make_consts, make_workspace
from mtbsim.simulate import closed_loop, closed_loop_sim, swimmer_run
from mtbsim.simulate.envelope import EnvelopeTracker
from mtbsim.simulate.hydro_cache import HydroTableError, hydro_table_for
from mtbsim.simulate.orientation import quaternion_from_ypr
from mtbsim.simulate.rig import rig_metrics
from mtbsim.simulate.thermal import make_noise


class SimulationError(RuntimeError):
    """A run whose state stopped being finite (a step too large for the parameters),
    whose energy balance does not close, or whose Python controller raised."""


ENERGY_BALANCE_TOLERANCE = 1e-6
"""Largest relative energy-balance error a closed-loop run may end with."""


class Series(NamedTuple):
    """One output time series: name, extra dimensions, dtype, units, description.

    ``units`` is a UDUNITS string, or a tuple of them, one per label of the last
    dimension, for a series whose columns differ in units (stored as one variable per
    column, see :mod:`mtbsim.app.results.netcdf`).
    """

    name: str
    dims: tuple[str, ...]
    dtype: type
    units: str | tuple[str, ...]
    long_name: str


COORDS = {"xyz": ["x", "y", "z"], "wxyz": ["w", "x", "y", "z"],
          "joint": ["d1", "d2", "theta3"], "xy": ["x", "y"]}
"""Labels of the non-time dimensions."""

_SIZES = {"xyz": 3, "wxyz": 4, "joint": 3, "xy": 2}

TIME = Series("time", (), float, "s", "simulated time")
_POS = Series("swimmer_position", ("xyz",), float, "m", "head centre, lab frame")
_QUAT = Series("swimmer_orientation", ("wxyz",), float, "1",
               "body-to-lab unit quaternion [w, x, y, z]")
_YAW = Series("swimmer_yaw", (), float, "rad", "yaw of the body axis, unwrapped")
_FIELD = Series("field_at_swimmer", ("xyz",), float, "T",
                "magnetic flux density at the head centre")
_GAP = Series("wall_gap", (), float, "m", "smallest body-wall distance (inf: no wall)")

SWIMMER_SERIES = (
    TIME, _POS, _QUAT, _YAW, _FIELD,
    Series("swimmer_velocity", ("xyz",), float, "m s-1", "head-centre velocity, lab frame"),
    Series("swimmer_angular_velocity", ("xyz",), float, "rad s-1",
           "body angular velocity, lab frame"),
    _GAP,
    Series("contact_points", (), np.int64, "1", "number of penetrating samples"),
)
"""Series of a swimmer-alone run, in the order the kernel fills them."""

CLOSED_LOOP_SERIES = (
    TIME, _POS, _QUAT, _YAW,
    Series("heading_reference", (), float, "rad", "heading reference theta_ref(t)"),
    _FIELD,
    Series("joint_position", ("joint",), float, ("m", "m", "rad"),
           "joint coordinate"),
    Series("joint_velocity", ("joint",), float,
           ("m s-1", "m s-1", "rad s-1"), "joint velocity"),
    Series("motor_current", ("joint",), float, "A", "motor winding currents"),
    Series("motor_voltage", ("joint",), float, "V",
           "terminal voltage (switched) averaged over the output interval ending at the "
           "sample (0 at t = 0)"),
    Series("pwm_duty", ("joint",), float, "1",
           "signed PWM duty command sgn(tau) chi of the last control step (eq. 17), "
           "sampled"),
    Series("magnet_position", ("xyz",), float, "m", "magnet centre, lab frame"),
    Series("magnet_yaw", (), float, "rad", "magnet heading theta3"),
    Series("control_output", ("joint",), float, "1",
           "controller output tau (eqs. 13-16) of the last control step, sampled"),
    _GAP,
)
"""Series of a closed-loop run, in the order the kernel fills them."""

RIG_SERIES = (
    Series("estimated_position", ("xy",), float, "m",
           "horizontal head position the controllers read (the estimate)"),
    Series("estimated_yaw", (), float, "rad",
           "heading the controllers read (the estimate), unwrapped"),
)
"""Series of the rig (camera and estimator) appended to a closed-loop run's."""


def step_counts(duration: float, dt: float, interval: float) -> tuple[int, int]:
    """Number of steps and output decimation for a run (whole steps)."""
    return max(1, round(duration / dt)), max(1, round(interval / dt))


def make_buffers(series, rows):
    """Zeroed output arrays for ``rows`` rows of each series."""
    return tuple(np.zeros((rows, *(_SIZES[d] for d in s.dims)), s.dtype) for s in series)


class _SwimmerMetrics:
    """Running summaries of a swimmer-alone run."""

    def __init__(self):
        self.n = 0
        self.speed = 0.0
        self.axial = 0.0
        self.first = None
        self.last = None
        self.min_gap = np.inf
        self.max_gap = -np.inf

    def update(self, chunk):
        vel, quat = chunk["swimmer_velocity"], chunk["swimmer_orientation"]
        w, x, y, z = quat.T
        axis = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z),
                         2 * (x * z - w * y)], 1)
        self.n += len(vel)
        self.speed += float(np.sum(np.linalg.norm(vel, axis=1)))
        self.axial += float(np.sum(vel * axis))
        row = {k: chunk[k][-1] for k in ("time", "swimmer_position", "swimmer_yaw",
                                         "wall_gap")}
        if self.first is None:
            self.first = {k: chunk[k][0] for k in row}
        self.last = row
        self.min_gap = min(self.min_gap, float(np.min(chunk["wall_gap"])))
        self.max_gap = max(self.max_gap, float(np.max(chunk["wall_gap"])))

    def result(self) -> dict:
        duration = float(self.last["time"] - self.first["time"])
        gap = float(self.last["wall_gap"])
        wall = np.isfinite(gap)
        return {
            "simulated_time_s": duration,
            "mean_speed_m_s": self.speed / self.n,
            "mean_axial_speed_m_s": self.axial / self.n,
            "mean_yaw_rate_rad_s": float(self.last["swimmer_yaw"]
                                         - self.first["swimmer_yaw"]) / duration,
            "final_height_m": float(self.last["swimmer_position"][2]),
            "final_wall_gap_m": gap if wall else None,
            "min_wall_gap_m": self.min_gap if wall else None,
            "max_wall_gap_m": self.max_gap if wall else None,
            "displacement_m": float(np.linalg.norm(self.last["swimmer_position"]
                                                   - self.first["swimmer_position"])),
        }


class Run:
    """One simulation of a scenario, advanced chunk by chunk.

    Parameters
    ----------
    scenario : Scenario
    chunk_rows : int
        Output rows per chunk (the memory held by the run is about this many rows).

    Attributes
    ----------
    state : SwimmerState or LoopState
        The explicit state, advanced in place by ``chunks``.
    """

    def __init__(self, scenario: Scenario, chunk_rows: int = 8192, controller=None):
        try:
            self._setup(scenario, chunk_rows, controller)
        except HydroTableError as exc:
            raise SimulationError(str(exc)) from None

    def _setup(self, scenario: Scenario, chunk_rows: int, controller) -> None:
        self.scenario = scenario
        self.chunk_rows = chunk_rows
        sim = scenario.simulation
        self.n_steps, self.every = step_counts(sim.duration, sim.dt, sim.output_interval)
        self.n_rows = self.n_steps // self.every + 1
        init = scenario.initial
        y0 = np.concatenate([np.array(init.position, float),
                             quaternion_from_ypr(init.yaw, init.pitch, init.roll)])
        if scenario.mode == "closed-loop" and scenario.control.kind == "python":
            self.series = CLOSED_LOOP_SERIES + RIG_SERIES
            self._controlled_by(controller)
        elif scenario.mode == "closed-loop":
            self.series = CLOSED_LOOP_SERIES + RIG_SERIES
            P, W, A, joints0, specs = closed_loop_sim.setup(scenario)
            self.state = state = closed_loop.init_state(y0, joints0)
            m = round(sim.dt / scenario.control.sample_time)
            N, NW = make_noise(scenario, P)
            R, RS = closed_loop_sim.setup_rig(scenario, P, W, A, joints0, y0)
            self.rig_state = RS
            args = (self.n_steps, self.every, sim.dt, m, init.tail_phase, *specs, P, W, A,
                    N, NW, R, RS)
            n_cl = len(CLOSED_LOOP_SERIES)
            self._advance = lambda out: closed_loop.advance(state, *args, out[:n_cl],
                                                            out[n_cl:])
            self._metrics = lambda: {**closed_loop_sim.metrics(state.acc),
                                     **rig_metrics(scenario, R, RS)}
        else:
            self.series = SWIMMER_SERIES
            P = make_consts(scenario.swimmer, scenario.fluid, scenario.wall,
                            hydro_table_for(scenario))
            W = make_workspace(P)
            spec = make_field_spec(scenario.field)
            self.state = state = swimmer_run.init_state(y0)
            N, NW = make_noise(scenario, P)
            args = (self.n_steps, self.every, sim.dt, init.tail_phase, spec, P, W, N, NW)
            self._advance = lambda out: swimmer_run.advance(state, *args, out)
            summary = _SwimmerMetrics()
            self._summary = summary
            self._metrics = summary.result
        self._envelope = EnvelopeTracker(scenario)
        self._done = False

    def _controlled_by(self, controller) -> None:
        """Set up a run whose drives an external ``controller`` commands, one call
        ``controller(obs) -> command`` per ``control.period`` (see ``simulate.plant``)."""
        from mtbsim.simulate.plant import Plant

        if controller is None:
            raise ValueError("control.kind = 'python' needs a controller object")
        plant = Plant(self.scenario, record=True)
        obs = plant.reset()
        spec = self.scenario.control.controller or type(controller).__name__

        def call(name, method, *args):
            try:
                return method(*args)
            except Exception as exc:  # the user's code: one line, the run fails
                raise SimulationError(
                    f"the controller {spec} raised {type(exc).__name__}: {exc} (in "
                    f"{name}() at t = {plant.time:.6g} s)") from exc

        call("reset", controller.reset)
        self.state = plant.S
        pending = [plant.chunk()]  # the row at t = 0

        def advance(out):
            nonlocal obs
            rows = 0
            capacity = out[0].shape[0]
            while True:
                while pending:
                    chunk = pending[0]
                    n = min(capacity - rows, len(chunk["time"]))
                    for s, a in zip(self.series, out, strict=True):
                        a[rows:rows + n] = chunk[s.name][:n]
                    rows += n
                    if n < len(chunk["time"]):
                        pending[0] = {k: v[n:] for k, v in chunk.items()}
                        return rows, False
                    pending.pop(0)
                if plant.done:
                    return rows, True
                obs, _ = plant.step(call("__call__", controller, obs))
                pending.append(plant.chunk())

        self._advance = advance
        self._metrics = plant.metrics

    def chunks(self) -> Iterator[dict[str, np.ndarray]]:
        """Yield the output rows, chunk by chunk, as ``{series name: array}``."""
        while not self._done:
            out = make_buffers(self.series, self.chunk_rows)
            rows, self._done = self._advance(out)
            chunk = {s.name: a[:rows] for s, a in zip(self.series, out, strict=True)}
            finite = np.isfinite(chunk["swimmer_position"]).all(axis=1)
            if not finite.all():
                t_bad = chunk["time"][np.argmin(finite)]
                raise SimulationError(
                    f"the swimmer's state became non-finite at t = {t_bad:.6g} s: reduce "
                    f"simulation.dt (now {self.scenario.simulation.dt:g} s) or check the "
                    "parameters")
            self._envelope.update(chunk)
            if self.scenario.mode == "swimmer":
                self._summary.update(chunk)
            elif self._done:
                self._check_energy_balance()
            yield chunk

    def _check_energy_balance(self):
        error = self._metrics()["energy_balance_error_rel"]
        if not error <= ENERGY_BALANCE_TOLERANCE:
            raise SimulationError(
                f"the closed loop's energy balance does not close (relative error "
                f"{error:.3g} > {ENERGY_BALANCE_TOLERANCE:g}): the joint and limit model "
                "created or lost energy; please report the scenario")

    def metrics(self) -> dict:
        """Scalar summaries (SI units in the key names); after ``chunks`` is exhausted."""
        if not self._done:
            raise RuntimeError("metrics are available once the run is complete")
        return {**self._metrics(), **self._envelope.metrics()}
