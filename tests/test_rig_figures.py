"""The figures of a path-following run with a camera, as a reviewer reads them (issue
21): cross-track error and estimated against true heading against time, one unit for
angles, axes that fit their data, a top view with one title, start and end, the
magnet's track visible and no blank bands."""

import numpy as np
import pytest

import mtbsim
from mtbsim.app.figures import plots, rig_plots
from mtbsim.app.figures.rig_plots import cross_track


@pytest.fixture(scope="module")
def run():
    scenario = mtbsim.load_scenario("path-square", **{"simulation.duration": 1.0})
    return scenario, mtbsim.simulate(scenario)


@pytest.fixture(scope="module")
def figures(run, tmp_path_factory):
    """{file stem: figure} of the run, as save_figures draws them."""
    scenario, result = run
    drawn = {}
    original = plots._save

    def keep(fig, path, dpi, margins):
        drawn[path.stem] = fig
        return original(fig, path, dpi, margins)

    mp = pytest.MonkeyPatch()
    mp.setattr(plots, "_save", keep)
    mp.setattr(rig_plots, "_save", keep)
    try:
        plots.save_figures(result.series(), tmp_path_factory.mktemp("fig"),
                           scenario=scenario)
    finally:
        mp.undo()
    return drawn


def _lines(ax):
    return {line.get_label(): line for line in ax.get_lines()}


def test_the_errors_figure_shows_cross_track_error_and_both_headings(run, figures):
    _, result = run
    a, b, c = figures["rig_errors"].axes
    s = result.series()
    heading = _lines(a)
    np.testing.assert_allclose(heading["true"].get_ydata(), np.degrees(s["swimmer_yaw"]))
    np.testing.assert_allclose(heading["estimated"].get_ydata(),
                               np.degrees(s["estimated_yaw"]))
    assert "deg" in a.get_ylabel() and "cross-track" in c.get_title(loc="left")
    error = c.get_lines()[0].get_ydata() / 1e6
    # the rig's own projection: the sampled series stays within the metric's maximum
    # (taken every step) and comes close to it
    worst = result.metrics["cross_track_error_max_m"]
    assert np.all(error >= 0) and error.max() <= worst * (1 + 1e-9)
    assert error.max() > 0.8 * worst
    miss = np.linalg.norm(s["estimated_position"] - s["swimmer_position"][:, :2], axis=1)
    np.testing.assert_allclose(b.get_lines()[0].get_ydata(), miss * 1e6)


def test_cross_track_is_the_distance_to_a_straight_path():
    ref = mtbsim.load_scenario("path-square").control.reference
    xy = np.array([[10e-6, 3e-6], [50e-6, -4e-6], [90e-6, 0.5e-6]])  # along the first leg
    np.testing.assert_allclose(cross_track(ref, xy), [3e-6, 4e-6, 0.5e-6], rtol=1e-9)


def test_angles_are_in_degrees_in_every_figure(figures):
    for name, fig in figures.items():
        for ax in fig.axes:
            assert "rad)" not in ax.get_ylabel(), (name, ax.get_ylabel())
    assert "deg" in figures["heading"].axes[0].get_ylabel()
    assert "deg" in figures["errors"].axes[0].get_ylabel()


def test_every_axes_fits_its_data(figures):
    """No axes runs to twice its data's range (head room made for an inset did)."""
    for name, fig in figures.items():
        for ax in fig.axes:
            if ax.get_label() == "inset" or ax in {c for a in fig.axes for c in a.child_axes}:
                continue
            ys = [line.get_ydata() for line in ax.get_lines()]  # limit lines too
            if not ys or name in ("rig_topview", "trajectory"):
                continue
            data = np.concatenate([np.asarray(y, float) for y in ys])
            lo, hi = ax.get_ylim()
            span = max(np.ptp(data), 1e-12)
            assert (hi - lo) <= 1.25 * span + 1e-12 or (lo == 0.0 and hi <= 1.3 * data.max()), \
                (name, ax.get_title(), (lo, hi), (data.min(), data.max()))


def test_the_top_view_has_one_title_an_end_and_the_magnet_on_top(run, figures):
    scenario, _ = run
    fig = figures["rig_topview"]
    (ax,) = fig.axes
    texts = [t.get_text() for t in fig.texts] + [ax.get_title(loc=k)
                                                  for k in ("left", "center", "right")]
    assert sum(scenario.name in t for t in texts) == 1  # the name once
    lines = _lines(ax)
    assert {"start", "end", "magnet centre", "cell (true)", "cell (estimated)", "path"} \
        <= set(lines)
    pos = run[1].series()["swimmer_position"]
    np.testing.assert_allclose(lines["end"].get_xydata()[0], pos[-1, :2] * 1e6)
    assert lines["magnet centre"].get_zorder() > lines["cell (true)"].get_zorder()
    # equal axes that fill their box: the data limits widen, the axes do not shrink
    assert ax.get_aspect() == 1.0 and ax.get_adjustable() == "datalim"
    fig.canvas.draw()
    box = ax.get_position()
    pars = fig.subplotpars
    assert box.x0 == pytest.approx(pars.left) and box.x1 == pytest.approx(pars.right)
    assert box.y0 == pytest.approx(pars.bottom) and box.y1 == pytest.approx(pars.top)


def test_the_report_names_metrics_in_words_and_shows_the_rig(run, tmp_path):
    from mtbsim.app.figures.axes import metric_label
    from mtbsim.app.results.derived import write_report

    _, result = run
    folder = result.save(tmp_path / "r")
    page = write_report(folder).read_text()
    for text in ("look-ahead distance (µm)", "camera frame rate (Hz)", "camera latency (s)",
                 "estimator", "kalman", "thermal noise", "alt='rig_topview'",
                 "alt='rig_errors'", "heading error rms (rad)",
                 "cross track error max (m)", "position error max, x (m)"):
        assert text in page, text
    assert "heading_error_rms_rad" not in page.split("<h2>Provenance</h2>")[0]
    assert metric_label("swimmer_speed_mean_m_s") == "swimmer speed mean (m s-1)"
    assert metric_label("clipped_commands") == "clipped commands"
