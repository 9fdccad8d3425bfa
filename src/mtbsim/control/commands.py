"""Who commands the drives: the paper's compiled controllers or an external source.

An external source (a Python controller, an agent, a user stepping a plant) writes a
command of three numbers per controller period; the compiled loop holds it until the
next one. Two command levels, as a rig is open at two places:

- ``CTRL_DRIVE``: a signed PWM duty per joint ``[d1, d2, theta3]`` in ``[-1, 1]``
  (the duty of eq. 17 with its sign; the source is the whole controller);
- ``CTRL_MAGNET``: a desired magnet pose ``[x, y, yaw]`` in the lab (m, m, rad),
  tracked by the paper's x/y PID (eq. 13) and the heading cascade's inner PI stages
  (eqs. 14-16) with the outer P stage acting on ``yaw - theta3``: the source writes
  only the outer loop.
"""

import numpy as np

CTRL_PAPER = 0
"""The paper's compiled controllers (x/y PID on the swimmer, heading cascade)."""
CTRL_DRIVE = 1
"""External signed duties per joint."""
CTRL_MAGNET = 2
"""External desired magnet pose ``[x, y, yaw]``."""

COMMAND_LEVELS = {"drive": CTRL_DRIVE, "magnet": CTRL_MAGNET}
"""Scenario name of each external command level."""


class CommandError(ValueError):
    """A command of the wrong shape or with a non-finite value."""


def command_shape_error(command: object) -> str | None:
    """Why ``command`` is not a finite 3-vector, or None when it is."""
    arr = np.asarray(command, dtype=float) if _numeric(command) else None
    if arr is None or arr.shape != (3,):
        return f"command must be 3 numbers, got {command!r}"
    if not np.all(np.isfinite(arr)):
        return f"command must be finite, got {arr.tolist()}"
    return None


def _numeric(command) -> bool:
    try:
        np.asarray(command, dtype=float)
    except (TypeError, ValueError):
        return False
    return True
