"""The scenario record: everything one simulation needs, validated and in SI."""

from typing import Literal

from pydantic import model_validator

from mtbsim.model.arm_params import Arm, Control
from mtbsim.model.field_params import FieldSource, NoField
from mtbsim.model.hydro_params import Hydro
from mtbsim.model.records import Quantity, Record, Vector3
from mtbsim.model.swimmer_params import Fluid, Swimmer, Wall


class Initial(Record):
    """Initial pose of the swimmer."""

    position: Vector3("length") = (0.0, 0.0, 0.62e-6)
    """Head centre in the lab, m. Default: 0.62 um above the wall (paper: the cell
    'hovering 0.62 um above the solid boundary'; read as the centre height)."""
    yaw: Quantity("angle") = 0.0
    """Rotation of the body axis about lab +z, rad."""
    pitch: Quantity("angle") = 0.0
    """Elevation of the body axis above the horizontal, rad (positive: nose up)."""
    roll: Quantity("angle") = 0.0
    """Rotation about the body axis, rad."""
    tail_phase: Quantity("angle") = 0.0
    """Tail phase phi at t = 0, rad."""


class Simulation(Record):
    """Time stepping and output."""

    duration: Quantity("time", gt=0) = 10.0
    """Simulated time, s."""
    dt: Quantity("time", gt=0) = 2e-4
    """Swimmer step (classical Runge-Kutta 4), s."""
    output_interval: Quantity("time", gt=0) = 1e-3
    """Sampling interval of the stored time series, s (rounded to whole steps)."""
    seed: int = 0
    """Seed recorded with the result (the model is deterministic)."""

    @model_validator(mode="after")
    def _check(self):
        if self.dt > self.duration:
            raise ValueError("dt must not exceed duration")
        if self.output_interval < self.dt:
            raise ValueError("output_interval must be >= dt")
        ratio = self.output_interval / self.dt
        if abs(ratio - round(ratio)) > 1e-6 * ratio:
            raise ValueError("output_interval must be a whole multiple of dt")
        return self


class Scenario(Record):
    """A complete, resolved simulation scenario."""

    name: str = "custom"
    description: str = ""
    mode: Literal["swimmer", "closed-loop"] = "swimmer"
    """swimmer: the swimmer alone in ``field``; closed-loop: the magnet on the arm,
    driven by the controllers (``arm``, ``control``)."""
    swimmer: Swimmer
    fluid: Fluid = Fluid()
    wall: Wall = Wall()
    hydro: Hydro = Hydro()
    initial: Initial = Initial()
    field: FieldSource = NoField()
    simulation: Simulation = Simulation()
    arm: Arm = Arm()
    control: Control | None = None

    @model_validator(mode="after")
    def _check(self):
        if self.mode == "closed-loop":
            if self.control is None:
                raise ValueError("control: a closed-loop scenario needs a [control] table")
            if not isinstance(self.field, NoField):
                raise ValueError("field: in closed loop the field comes from the arm's "
                                 "magnet; remove [field]")
            ratio = self.simulation.dt / self.control.sample_time
            if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
                raise ValueError("simulation.dt must be a whole multiple of "
                                 "control.sample_time")
        return self
