"""Guidance: a path or a target turned into the heading reference of the cascade.

Line of sight with a look-ahead distance (Fossen, *Handbook of Marine Craft
Hydrodynamics and Motion Control*, 2011, Sec. 10.3.2, the look-ahead-based LOS): the
estimated position is projected onto the polyline (searching forward from the
current segment, so a path that crosses itself is followed in order), and the
reference heading points from the position to the point ``look_ahead`` further
along the path. Once the projection reaches the path's end (or the cell comes within
the arrival radius of it) the path is complete and the reference points at the end
point, as for a target: a swimmer cannot stop, it circles about the point.

``state`` (6,): ``[segment, progress (m), complete (0/1), cross-track (m), arrived
(0/1), spare]``.
"""

import numpy as np

from mtbsim.physics.jit import njit
from mtbsim.physics.linalg import bracket, wrap_angle
from mtbsim.physics.typing import FloatArray

G_SEGMENT = 0
G_PROGRESS = 1
G_COMPLETE = 2
G_CROSS = 3


@njit(cache=True, error_model="numpy")
def path_point(points: FloatArray, arc: FloatArray, s: float, out: FloatArray) -> None:
    """Point of the polyline at arc length ``s`` (clamped to the ends), into ``out``."""
    n = points.shape[0]
    if s <= 0.0:
        out[0], out[1] = points[0, 0], points[0, 1]
        return
    if s >= arc[n - 1]:
        out[0], out[1] = points[n - 1, 0], points[n - 1, 1]
        return
    lo = bracket(arc, s)
    hi = lo + 1
    w = (s - arc[lo]) / (arc[hi] - arc[lo])
    out[0] = points[lo, 0] + w * (points[hi, 0] - points[lo, 0])
    out[1] = points[lo, 1] + w * (points[hi, 1] - points[lo, 1])


@njit(entry=True, cache=True, error_model="numpy")
def path_project(points: FloatArray, arc: FloatArray, x: float, y: float, state: FloatArray,
                 window: float) -> float:
    """Project ``(x, y)`` on the polyline from the current segment forward.

    Segments whose start lies within ``window`` (m of arc) past the current
    projection are searched; the nearest wins. Updates the segment, the progress
    (non-decreasing) and the cross-track distance in ``state``; returns the arc
    length of the projection.
    """
    n = points.shape[0]
    i0 = int(state[G_SEGMENT])
    s_now = state[G_PROGRESS]
    best, best_d2, best_i = arc[i0], np.inf, i0
    for i in range(i0, n - 1):
        if arc[i] > s_now + window and i > i0:
            break
        ax, ay = points[i, 0], points[i, 1]
        dx, dy = points[i + 1, 0] - ax, points[i + 1, 1] - ay
        ln2 = dx * dx + dy * dy
        u = 0.0 if ln2 == 0.0 else ((x - ax) * dx + (y - ay) * dy) / ln2
        u = min(max(u, 0.0), 1.0)
        px, py = ax + u * dx, ay + u * dy
        d2 = (x - px) ** 2 + (y - py) ** 2
        if d2 < best_d2:
            best_d2 = d2
            best_i = i
            best = arc[i] + u * (arc[i + 1] - arc[i])
    state[G_SEGMENT] = best_i
    state[G_PROGRESS] = max(s_now, best)
    state[G_CROSS] = np.sqrt(best_d2)
    return best


@njit(cache=True, error_model="numpy")
def los_heading(points: FloatArray, arc: FloatArray, x: float, y: float, yaw: float,
                look_ahead: float, arrival: float, state: FloatArray, tmp: FloatArray) -> float:
    """Heading reference (rad, unwrapped near ``yaw``) of line-of-sight guidance.

    Parameters
    ----------
    points : ndarray (n, 2)
        Polyline in the lab, m (n >= 2).
    arc : ndarray (n,)
        Cumulative arc length at the points, m.
    x, y, yaw : float
        Estimated position (m) and unwrapped heading (rad) of the cell.
    look_ahead, arrival : float
        Look-ahead distance and arrival radius, m.
    state : ndarray (6,)
        Guidance state (module docstring), advanced in place.
    tmp : ndarray (2,)
        Scratch.
    """
    n = points.shape[0]
    length = arc[n - 1]
    s = path_project(points, arc, x, y, state, 2.0 * look_ahead + arrival)
    ex, ey = points[n - 1, 0], points[n - 1, 1]
    if state[G_COMPLETE] == 0.0:
        near_end = (x - ex) ** 2 + (y - ey) ** 2 <= arrival * arrival
        if (near_end and state[G_PROGRESS] > length - 2.0 * look_ahead - arrival) \
                or s >= length * (1.0 - 1e-12):
            state[G_COMPLETE] = 1.0
    if state[G_COMPLETE] != 0.0:
        tmp[0], tmp[1] = ex, ey
    else:
        path_point(points, arc, s + look_ahead, tmp)
    psi = np.arctan2(tmp[1] - y, tmp[0] - x)
    return yaw + wrap_angle(psi - yaw)


@njit(cache=True, error_model="numpy")
def target_heading(tx: float, ty: float, x: float, y: float, yaw: float) -> float:
    """Heading reference (rad, unwrapped near ``yaw``) pointing at the target."""
    return yaw + wrap_angle(np.arctan2(ty - y, tx - x) - yaw)
