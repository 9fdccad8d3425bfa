"""Top view of a rig run: the path or target, the true and the estimated trajectory
and the magnet's footprint (its centre's track). Consumes named series only."""

from pathlib import Path

import numpy as np

from mtbsim.app.plots import MAX_POINTS, UM, _save, _subplots
from mtbsim.model.guidance_params import PathReference, TargetReference, path_polyline


def rig_figure(series: dict, scenario, out: Path, fmt: str = "png",
               dpi: float = 100) -> list[Path]:
    """Write ``rig_topview.<fmt>`` for a closed-loop run: the path or target, the true
    and the estimated trajectory, the magnet's centre, the field of view; returns the
    files written."""
    if "estimated_position" not in series:
        return []
    ref = scenario.control.reference
    pos = series["swimmer_position"] * UM
    est = series["estimated_position"] * UM
    mag = series["magnet_position"] * UM
    step = max(1, len(pos) // MAX_POINTS)
    fig, ax = _subplots(figsize=(8.0, 6), name=scenario.name)
    if isinstance(ref, PathReference):
        pts, _ = path_polyline(ref)
        ax.plot(pts[:, 0] * UM, pts[:, 1] * UM, "k-", lw=2.5, alpha=0.25, label="path")
    elif isinstance(ref, TargetReference):
        tx, ty = np.array(ref.target) * UM
        ax.plot(tx, ty, "kx", ms=10, mew=2, label="target")
        ax.add_patch(_circle((tx, ty), ref.arrival_radius * UM))
    ax.plot(mag[::step, 0], mag[::step, 1], color="0.6", lw=0.6, ls=":",
            label="magnet centre")
    ax.plot(pos[::step, 0], pos[::step, 1], lw=0.9, label="true")
    if scenario.sensing.camera:
        ax.plot(est[::step, 0], est[::step, 1], lw=0.6, alpha=0.8, label="estimated")
    ax.plot(pos[0, 0], pos[0, 1], "go", label="start")
    fov = scenario.sensing.field_of_view
    if fov is not None:
        x0, x1, y0, y1 = np.array(fov) * UM
        ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], "r--", lw=0.6,
                label="field of view")
    ax.set(xlabel="x (µm)", ylabel="y (µm)", title=f"top view: {scenario.name}",
           aspect="equal")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))  # off the data
    margins = {"left": 0.1, "right": 0.76, "bottom": 0.09, "top": 0.9}
    return [_save(fig, Path(out) / f"rig_topview.{fmt}", dpi, margins)]


def _circle(centre, radius):
    from matplotlib.patches import Circle

    return Circle(centre, radius, fill=False, ls="--", lw=0.6, color="k")
