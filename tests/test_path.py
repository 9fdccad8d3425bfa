"""Path and target references: guidance kernels, presets, metrics, figure, bad input."""

import numpy as np
import pytest

import mtbsim
from mtbsim.app.config.loading import ConfigError
from mtbsim.control.guidance import los_heading, path_point, path_project
from mtbsim.model.guidance_params import PathReference, path_polyline


def _line(*pts):
    p = np.array(pts, float)
    return p, np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])


def test_los_on_a_straight_line_points_at_the_look_ahead_point():
    pts, arc = _line((0, 0), (100, 0))
    state, tmp = np.zeros(6), np.zeros(2)
    # 3 off the line at x = 20, look-ahead 4: heading atan2(-3, 4)
    psi = los_heading(pts, arc, 20.0, 3.0, 0.0, 4.0, 1.0, state, tmp)
    assert psi == pytest.approx(np.arctan2(-3.0, 4.0))
    assert state[3] == pytest.approx(3.0) and state[1] == pytest.approx(20.0)
    # unwrapped near the current heading
    psi = los_heading(pts, arc, 20.0, 3.0, 4 * np.pi, 4.0, 1.0, state, tmp)
    assert psi == pytest.approx(4 * np.pi + np.arctan2(-3.0, 4.0))
    # at the end: complete, pointing at the end point
    psi = los_heading(pts, arc, 99.5, 0.2, 0.0, 4.0, 1.0, state, tmp)
    assert state[2] == 1.0
    assert psi == pytest.approx(np.arctan2(-0.2, 0.5))


def test_projection_moves_forward_on_a_self_crossing_path():
    """On a figure eight the crossing is not taken as progress: the projection searches
    forward from the current segment within a window."""
    ref = PathReference(shape="figure-eight", size=50.0, look_ahead=5.0, arrival_radius=1.0)
    pts, arc = path_polyline(ref)
    state = np.zeros(6)
    s = path_project(pts, arc, 0.0, 0.0, state, 11.0)
    assert s == pytest.approx(0.0, abs=1e-9)
    # walk along the path; the progress follows the walker, also through the crossing
    out = np.zeros(2)
    for target in np.linspace(1.0, arc[-1] - 1.0, 200):
        path_point(pts, arc, target, out)
        path_project(pts, arc, out[0], out[1], state, 11.0)
        assert state[1] == pytest.approx(target, abs=1e-6)


def test_parametric_shapes():
    circle = PathReference(shape="circle", size=2.0, laps=2)
    pts, arc = path_polyline(circle)
    assert arc[-1] == pytest.approx(2 * 2 * np.pi * 2.0, rel=1e-4)
    assert np.allclose(pts[0], [0, -2.0]) and np.allclose(pts[-1], pts[0])


def test_a_straight_path_is_completed_with_small_cross_track_error():
    sc = mtbsim.load_scenario("path-square", **{
        "control.reference.waypoints": [["0 um", "0 um"], ["40 um", "0 um"]],
        "noise.thermal": False, "sensing.estimator": "truth", "simulation.duration": 2.5})
    m = mtbsim.simulate(sc).metrics
    assert m["path_complete"] and m["path_progress"] == pytest.approx(1.0)
    assert 1.2 < m["time_to_complete_s"] < 2.5
    assert m["cross_track_error_max_m"] < 2e-6
    assert m["status"] == "ok"


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["path-square", "path-figure8"])
def test_path_presets_complete_their_path(preset, tmp_path):
    result = mtbsim.simulate(mtbsim.load_scenario(preset))
    m = result.metrics
    assert m["status"] == "ok" and m["path_complete"]
    assert m["cross_track_error_rms_m"] < 5e-6
    assert m["cross_track_error_max_m"] < 15e-6
    result.save(tmp_path / preset)
    assert (tmp_path / preset / "rig_topview.png").stat().st_size > 10_000


@pytest.mark.slow
def test_target_hold_reaches_and_holds():
    m = mtbsim.simulate(mtbsim.load_scenario("target-hold")).metrics
    assert m["target_reached"] and m["time_to_target_s"] < 5.0
    assert m["target_hold_diameter_m"] < 30e-6
    assert m["final_distance_to_target_m"] < 15e-6


def test_target_run_writes_the_top_view(tmp_path):
    result = mtbsim.simulate(mtbsim.load_scenario("target-hold", **{
        "simulation.duration": 0.5}))
    assert result.metrics["target_reached"] is False
    result.save(tmp_path / "t")
    assert (tmp_path / "t" / "rig_topview.png").exists()


def test_reference_errors_name_the_key_without_the_union_tag():
    with pytest.raises(ConfigError, match=r"^control\.reference\.amplitude: "):
        mtbsim.load_scenario("paper-i", **{"control.reference.amplitude": "abc"})
    with pytest.raises(ConfigError, match=r"^control\.reference\.time: "):
        mtbsim.load_scenario("paper-i", **{"control.reference.time": "abc"})
    with pytest.raises(ConfigError, match=r"^control\.reference\.target"):
        mtbsim.load_scenario("target-hold", **{"control.reference.target": [1]})


@pytest.mark.parametrize("override,key", [
    ({"control.reference.waypoints": [["0 um", "0 um"]]}, "waypoints"),
    ({"control.reference.waypoints": []}, "waypoints"),
    ({"control.reference.laps": 0}, "laps"),
    ({"control.reference.look_ahead": 0}, "control.reference"),
])
def test_bad_path_names_the_key(override, key):
    with pytest.raises(ConfigError, match=key):
        mtbsim.load_scenario("path-square", **override)
