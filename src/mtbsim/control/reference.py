"""Heading reference profiles θ_ref(t) for the yaw cascade (eq. 15).

A profile is a kind code and a float64 parameter array, evaluated in compiled code by
:func:`reference_eval`. Parameter layouts:

- ``REF_SINE``  ``[amplitude (rad), frequency (Hz), phase (rad), offset (rad)]``:
  ``θ = offset + amplitude sin(2π frequency t + phase)``. The paper's reference
  ``(π/36) sin(0.5 π t)`` is amplitude π/36, frequency 0.25 Hz (:func:`paper_reference`).
- ``REF_STEP``  ``[t_step (s), value (rad), initial (rad)]``: ``initial`` for
  ``t < t_step``, ``value`` from ``t_step`` on.
- ``REF_RAMP``  ``[t_start (s), rate (rad/s), initial (rad), final (rad)]``:
  ``initial`` until ``t_start``, then ``initial + rate (t − t_start)`` until it reaches
  ``final`` (±inf: no saturation), then ``final``.
- ``REF_TABLE`` ``[n, t_0 … t_{n−1}, θ_0 … θ_{n−1}]``: linear interpolation between the
  points (strictly increasing times), held at the end values outside the table.

The plain-Python constructors validate their arguments and return a frozen
:class:`Reference`.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from mtbsim.physics.jit import njit
from mtbsim.physics.linalg import bracket
from mtbsim.physics.typing import FloatArray

REF_SINE = 0
REF_STEP = 1
REF_RAMP = 2
REF_TABLE = 3


@njit(cache=True)
def _table_eval(params, t):
    """Linear interpolation in a ``REF_TABLE`` parameter array, held outside."""
    n = int(params[0])
    times = params[1:1 + n]
    angles = params[1 + n:1 + 2 * n]
    if t <= times[0]:
        return angles[0]
    if t >= times[n - 1]:
        return angles[n - 1]
    lo = bracket(times, t)
    hi = lo + 1
    w = (t - times[lo]) / (times[hi] - times[lo])
    return angles[lo] + w * (angles[hi] - angles[lo])


@njit(entry=True, cache=True)
def reference_eval(kind: int, params: FloatArray, t: float) -> float:
    """Heading reference θ_ref(t), rad.

    Parameters
    ----------
    kind : int
        ``REF_SINE``, ``REF_STEP``, ``REF_RAMP`` or ``REF_TABLE``.
    params : ndarray, shape (m,)
        Parameters in the layout of ``kind`` (module docstring).
    t : float
        Time, s.
    """
    if kind == REF_SINE:
        return params[3] + params[0] * np.sin(2.0 * np.pi * params[1] * t + params[2])
    if kind == REF_STEP:
        return params[1] if t >= params[0] else params[2]
    if kind == REF_RAMP:
        x = params[2] + params[1] * max(t - params[0], 0.0)
        return min(x, params[3]) if params[1] >= 0.0 else max(x, params[3])
    if kind == REF_TABLE:
        return _table_eval(params, t)
    raise ValueError("unknown reference kind")


@njit(entry=True, cache=True)
def reference_eval_array(kind: int, params: FloatArray, t: FloatArray, out: FloatArray) -> None:
    """θ_ref at each time of ``t`` (s) into ``out`` (rad), same shape (1-D)."""
    for i in range(t.shape[0]):
        out[i] = reference_eval(kind, params, t[i])


@dataclass(frozen=True, eq=False)
class Reference:
    """A heading reference profile: kind code and (read-only) parameter array.

    Call it with a time (s) or an array of times to get θ_ref in rad.
    """

    kind: int
    params: np.ndarray

    def __post_init__(self):
        params = np.array(self.params, dtype=np.float64)
        params.setflags(write=False)
        object.__setattr__(self, "params", params)

    def __call__(self, t):
        if np.ndim(t) == 0:
            return float(reference_eval(self.kind, self.params, float(t)))
        times = np.ascontiguousarray(t, dtype=np.float64).ravel()
        out = np.empty_like(times)
        reference_eval_array(self.kind, self.params, times, out)
        return out.reshape(np.shape(t))


def _require_finite(**values):
    for name, value in values.items():
        if not np.isfinite(value):
            raise ValueError(f"reference parameter {name} must be finite, got {value!r}")


def sine_reference(amplitude: float, frequency: float, phase: float = 0.0,
                   offset: float = 0.0) -> Reference:
    """``θ_ref = offset + amplitude sin(2π frequency t + phase)`` (rad, Hz, rad, rad)."""
    _require_finite(amplitude=amplitude, frequency=frequency, phase=phase, offset=offset)
    return Reference(REF_SINE, np.array([amplitude, frequency, phase, offset], dtype=float))


def paper_reference() -> Reference:
    """The paper's heading reference ``(π/36) sin(0.5 π t)`` (Section III)."""
    return sine_reference(np.pi / 36.0, 0.25)


def step_reference(t_step: float, value: float, initial: float = 0.0) -> Reference:
    """``initial`` before ``t_step`` (s), ``value`` from then on (rad)."""
    _require_finite(t_step=t_step, value=value, initial=initial)
    return Reference(REF_STEP, np.array([t_step, value, initial], dtype=float))


def ramp_reference(t_start: float, rate: float, initial: float = 0.0,
                   final: float | None = None) -> Reference:
    """Ramp of ``rate`` (rad/s) from ``initial`` (rad) at ``t_start`` (s).

    ``final`` (rad) is the angle at which the ramp stops and holds; ``None`` for an
    unbounded ramp. It must lie in the ramp's direction from ``initial``.
    """
    _require_finite(t_start=t_start, rate=rate, initial=initial)
    if final is None:
        final = np.inf if rate >= 0.0 else -np.inf
    elif np.isnan(final):
        raise ValueError("reference parameter final must not be NaN")
    elif (final - initial) * rate < 0.0 or (rate == 0.0 and final != initial):
        raise ValueError(
            f"ramp final angle {final!r} is not reached from {initial!r} at rate {rate!r}"
        )
    return Reference(REF_RAMP, np.array([t_start, rate, initial, final], dtype=float))


def table_reference(times: ArrayLike, angles: ArrayLike) -> Reference:
    """Piecewise-linear reference through ``(times[i], angles[i])`` (s, rad).

    Raises
    ------
    ValueError
        If the arrays are not 1-D, differ in length, are empty, hold a non-finite
        value, or the times are not strictly increasing.
    """
    times = np.asarray(times, dtype=float)
    angles = np.asarray(angles, dtype=float)
    if times.ndim != 1 or angles.ndim != 1:
        raise ValueError("table times and angles must be 1-D sequences")
    if times.shape != angles.shape:
        raise ValueError(
            f"table times and angles differ in length ({times.size} and {angles.size})"
        )
    if times.size == 0:
        raise ValueError("table needs at least one (time, angle) point")
    for name, values in (("times", times), ("angles", angles)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise ValueError(f"table {name}[{bad[0]}] is not finite ({values[bad[0]]!r})")
    steps = np.flatnonzero(np.diff(times) <= 0.0)
    if steps.size:
        i = steps[0] + 1
        raise ValueError(
            f"table times must be strictly increasing: times[{i}] = {times[i]!r} "
            f"<= times[{i - 1}] = {times[i - 1]!r}"
        )
    return Reference(REF_TABLE, np.concatenate(([float(times.size)], times, angles)))
