"""Reference kinds of the rig: follow a path, reach and hold a target (SI units).

These are the ``control.reference`` kinds ``"path"`` and ``"target"``; the heading
reference of the cascade then comes from line-of-sight guidance
(:mod:`mtbsim.control.guidance`) on the estimated position, not from a function of
time.
"""

from typing import Literal

import numpy as np
from pydantic import model_validator

from mtbsim.model.records import Quantity, Record
from mtbsim.physics.typing import FloatArray

Point2 = tuple[Quantity("length"), Quantity("length")]


class PathReference(Record):
    """Follow a path in the horizontal plane by line-of-sight guidance."""

    kind: Literal["path"] = "path"
    shape: Literal["polyline", "circle", "figure-eight"] = "polyline"
    """polyline: through ``waypoints``; circle: radius ``size`` through ``centre -
    (0, size)`` heading +x, counter-clockwise; figure-eight: the lemniscate of Gerono
    ``centre + size (sin u, sin u cos u)``, starting at ``centre`` heading 45 deg."""
    waypoints: tuple[Point2, ...] = ()
    """polyline: the points (x, y) in the lab, m, at least two."""
    centre: Point2 = (0.0, 0.0)
    """circle, figure-eight: centre in the lab, m."""
    size: Quantity("length", gt=0) = 50e-6
    """circle: radius; figure-eight: half-width, m."""
    laps: int = 1
    """circle, figure-eight: number of laps (>= 1)."""
    look_ahead: Quantity("length", gt=0) = 10e-6
    """Look-ahead distance of the line-of-sight guidance, m. Estimate: about the
    distance the cell swims while it turns through a right angle."""
    arrival_radius: Quantity("length", gt=0) = 5e-6
    """Distance to the end point at which the path counts as complete, m. Estimate."""

    @model_validator(mode="after")
    def _check(self):
        if self.shape == "polyline" and len(self.waypoints) < 2:
            raise ValueError("waypoints: a polyline path needs at least two points")
        if self.laps < 1:
            raise ValueError("laps: must be >= 1")
        if self.shape == "polyline":
            pts = np.array(self.waypoints, float)
            if not np.all(np.linalg.norm(np.diff(pts, axis=0), axis=1) > 0.0):
                raise ValueError("waypoints: consecutive points must differ")
        return self


class TargetReference(Record):
    """Reach a point and stay near it (a swimmer cannot stop: it circles about it)."""

    kind: Literal["target"] = "target"
    target: Point2
    """The point (x, y) in the lab, m."""
    arrival_radius: Quantity("length", gt=0) = 5e-6
    """Distance at which the target counts as reached, m (from then on the diameter
    of the region the cell stays in is reported). Estimate."""


def path_polyline(ref: PathReference, samples_per_lap: int = 400) -> tuple[FloatArray, FloatArray]:
    """The path as a polyline: points (n, 2) and cumulative arc length (n,), m."""
    c = np.array(ref.centre, float)
    if ref.shape == "polyline":
        pts = np.array(ref.waypoints, float)
    else:
        u = np.linspace(0.0, 2.0 * np.pi * ref.laps, samples_per_lap * ref.laps + 1)
        if ref.shape == "circle":
            pts = c + ref.size * np.stack([np.sin(u), -np.cos(u)], 1)
        else:
            pts = c + ref.size * np.stack([np.sin(u), np.sin(u) * np.cos(u)], 1)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    return np.ascontiguousarray(pts), arc
