"""Step-response metrics of the heading loop, computed from the saved series.

For a step reference (``control.reference.kind = "step"``) from ``r0`` to ``r1`` at
``t_s``, with the response ``y(t)`` (the swimmer's yaw) normalised as
``z = (y - r0) / (r1 - r0)`` (the usual control-textbook definitions, e.g. Ogata,
*Modern Control Engineering*, 5th ed., Sec. 5-3):

- rise time: from the first time ``z >= 0.1`` to the first time ``z >= 0.9``;
- overshoot: ``max(z) - 1`` (as a fraction of the step; 0 when it never exceeds 1);
- settling time: from ``t_s`` to the last time ``|z - 1|`` exceeds the band (2 %),
  None when the response is still outside the band at the end of the run;
- steady-state error: ``r1`` minus the mean of ``y`` over the last tenth of the time
  after the step, rad.
"""

import numpy as np

BAND = 0.02
"""Settling band, as a fraction of the step."""


def _first(t, mask):
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if idx.size else None


def step_response(t, reference, response, t_step: float, band: float = BAND) -> dict | None:
    """Step metrics of ``response(t)`` to a step of ``reference`` at ``t_step``.

    Parameters
    ----------
    t, reference, response : ndarray
        Time, s; reference and response, rad.
    t_step : float
        Time of the step, s.
    band : float
        Settling band as a fraction of the step.

    Returns
    -------
    dict or None
        None when the run holds no step (the reference does not change, or the run
        ends before the step).
    """
    after = t >= t_step
    if after.sum() < 2:
        return None
    before = ~after
    r0 = float(reference[before][-1]) if before.any() else float(response[0])
    r1 = float(reference[after][-1])
    size = r1 - r0
    if abs(size) < 1e-12:
        return None
    tt, z = t[after], (response[after] - r0) / size
    t10, t90 = _first(tt, z >= 0.1), _first(tt, z >= 0.9)
    outside = np.flatnonzero(np.abs(z - 1.0) > band)
    if outside.size and outside[-1] == z.size - 1:
        settling = None
    else:
        settling = float(tt[outside[-1] + 1] - t_step) if outside.size else 0.0
    tail = tt >= tt[-1] - 0.1 * (tt[-1] - t_step)
    return {
        "step_rad": size,
        "rise_time_s": None if t10 is None or t90 is None else t90 - t10,
        "overshoot_fraction": max(float(np.max(z)) - 1.0, 0.0),
        "settling_time_s": settling,
        "settling_band_fraction": band,
        "steady_state_error_rad": r1 - float(np.mean(response[after][tail])),
    }


def heading_step_metrics(series: dict, scenario) -> dict | None:
    """Step metrics of the swimmer's yaw for a closed-loop scenario with a step
    reference (None for any other scenario)."""
    control = scenario.control
    if scenario.mode != "closed-loop" or control is None or control.reference.kind != "step":
        return None
    return step_response(series["time"], series["heading_reference"],
                         series["swimmer_yaw"], control.reference.time)
