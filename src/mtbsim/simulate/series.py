"""The output series of a run: names, dimensions, dtypes, units and descriptions, in the
order the compiled kernels fill them, and the buffers they are filled into."""

from typing import NamedTuple

import numpy as np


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
