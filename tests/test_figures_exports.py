"""What a researcher looks at: figures, `plot`, `export`, `animate`, `report`."""

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from mtbsim.app.cli.main import main
from mtbsim.app.figures import plots

FIGURES_CLOSED_LOOP = {"trajectory.png", "tracking_xy.png", "heading.png", "errors.png",
                       "wall_gap.png"}


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A short closed-loop run and a short swimmer run, saved by `mtbsim run`."""
    out = tmp_path_factory.mktemp("runs")
    assert main(["run", "paper-i", "--duration", "0.3 s", "--out", str(out), "--quiet"]) == 0
    assert main(["run", "msr1-uturn", "--duration", "0.2", "--out", str(out), "--quiet"]) == 0
    return out


def test_a_run_writes_the_figures_and_plot_redraws_them_identically(saved, tmp_path):
    folder = saved / "paper-i"
    own = {p.name: p.read_bytes() for p in folder.glob("*.png")}
    assert FIGURES_CLOSED_LOOP <= set(own)
    assert main(["plot", str(folder), "--out", str(tmp_path)]) == 0
    redrawn = {p.name: p.read_bytes() for p in tmp_path.glob("*.png")}
    assert redrawn.keys() == own.keys()
    for name, data in own.items():
        assert redrawn[name] == data, name


@pytest.mark.parametrize("fmt", ["pdf", "svg"])
def test_plot_writes_vector_formats(saved, tmp_path, fmt):
    assert main(["plot", str(saved / "msr1-uturn"), "--format", fmt, "--out",
                 str(tmp_path)]) == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert {f"trajectory.{fmt}", f"yaw.{fmt}", f"speed.{fmt}"} <= names


def test_figures_name_the_scenario_keep_text_inside_and_insets_off_the_data(
        saved, tmp_path, monkeypatch):
    """Every text inside the figure (no cut label), the scenario named, every legend
    outside its axes, every inset over no data of its parent axes, the top view with
    equal axes."""
    from mtbsim.app.results.saved import load_result

    checked = []
    original = plots._save

    def check(fig, path, dpi, margins):
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        result = original(fig, path, dpi, margins)
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        renderer = canvas.get_renderer()
        box = fig.bbox
        assert any("scenario: paper-i" in t.get_text() for t in fig.texts), path.name
        drawn = [t.get_window_extent(renderer) for t in fig.texts]
        drawn += [ax.get_tightbbox(renderer) for ax in fig.axes]  # labels, ticks, legend
        for ext in drawn:
            assert ext.x0 >= box.x0 - 1 and ext.x1 <= box.x1 + 1, (path.name, ext)
            assert ext.y0 >= box.y0 - 1 and ext.y1 <= box.y1 + 1, (path.name, ext)
        for ax in fig.axes:
            legend = ax.get_legend()
            if legend is not None:
                assert not legend.get_window_extent(renderer).overlaps(
                    ax.get_window_extent(renderer)), (path.name, "legend over data")
            for inset in ax.child_axes:
                area = inset.get_window_extent(renderer)
                for line in ax.get_lines():
                    xy = ax.transData.transform(line.get_xydata())
                    inside = ((xy[:, 0] > area.x0) & (xy[:, 0] < area.x1)
                              & (xy[:, 1] > area.y0) & (xy[:, 1] < area.y1))
                    assert not inside.any(), (path.name, "inset over data")
                for label in inset.get_xticklabels() + inset.get_yticklabels():
                    assert label.get_fontsize() >= 7, "unreadable inset font"
        if path.stem == "trajectory":
            top = fig.axes[0]
            assert top.get_aspect() == 1.0
            (x0, x1), (y0, y1) = top.get_xlim(), top.get_ylim()
            w, h = top.get_window_extent(renderer).width, top.get_window_extent(renderer).height
            assert (x1 - x0) / w == pytest.approx((y1 - y0) / h, rel=1e-3)
        checked.append(path.name)
        return result

    monkeypatch.setattr(plots, "_save", check)
    result = load_result(saved / "paper-i")
    plots.save_figures(result.series(), tmp_path, scenario=result.scenario)
    assert FIGURES_CLOSED_LOOP <= set(checked)


def test_error_figure_legend_gives_the_rms_and_max(saved, tmp_path, monkeypatch):
    from mtbsim.app.results.saved import load_result

    result = load_result(saved / "paper-i")
    s = result.series()
    ex = (s["swimmer_position"][1:, 0] - s["magnet_position"][1:, 0]) * 1e6
    eth = np.degrees(s["heading_reference"][1:] - s["swimmer_yaw"][1:])
    # the run's metrics sample every swimmer step, the figure the stored series
    assert np.max(np.abs(ex)) == pytest.approx(
        result.metrics["position_error_max_m"]["x"] * 1e6, rel=1e-3)
    legends = {}
    monkeypatch.setattr(plots, "_save", lambda fig, path, dpi, margins: legends.setdefault(
        path.stem, [t.get_text() for ax in fig.axes if ax.get_legend()
                    for t in ax.get_legend().get_texts()]))
    plots.save_figures(s, tmp_path, scenario=result.scenario)
    heading, x = legends["errors"][0], legends["errors"][1]
    assert f"rms {np.sqrt(np.mean(eth ** 2)):.3g}, max {np.max(np.abs(eth)):.3g}" in heading
    assert f"rms {np.sqrt(np.mean(ex ** 2)):.3g}, max {np.max(np.abs(ex)):.3g}" in x


def test_export_mat_loads_back_with_shapes_and_units(saved):
    import scipy.io

    folder = saved / "paper-i"
    assert main(["export", str(folder), "--to", "mat"]) == 0
    mat = scipy.io.loadmat(folder / "result.mat")
    n = len(mat["time"])
    assert n == 301
    assert mat["time"].shape == (n, 1) and mat["swimmer_position"].shape == (n, 3)
    assert mat["motor_current"].shape == (n, 3)
    units = mat["units"][0, 0]
    assert units["swimmer_position"][0] == "m" and units["time"][0] == "s"
    # the joints' series have one unit per joint, so one variable per joint (CF)
    assert units["joint_position_d2"][0] == "m" and units["joint_position_theta3"][0] == "rad"
    assert mat["joint_position_theta3"].shape == (n, 1)
    assert mat["components"][0, 0]["motor_current"][0] == "d1,d2,theta3"
    assert "paper-i" in mat["scenario_toml"][0]


def test_export_csv_and_parquet_carry_units(saved, tmp_path, capsys):
    import pyarrow.parquet as pq

    folder = saved / "msr1-uturn"
    csv = tmp_path / "u.csv"
    assert main(["export", str(folder), "--to", "csv", "--out", str(csv)]) == 0
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:3] == ["time [s]", "swimmer_position_x [m]", "swimmer_position_y [m]"]
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data.shape[1] == len(header)
    assert main(["export", str(folder), "--to", "parquet"]) == 0
    table = pq.read_table(folder / "result.parquet")
    # the same column names in both files (issue 21), the units also in the metadata
    assert table.column_names == header
    assert table.schema.field("swimmer_yaw [rad]").metadata[b"units"] == b"rad"
    assert table.schema.field("time [s]").metadata[b"units"] == b"s"
    for i, name in enumerate(header):
        np.testing.assert_array_equal(table.column(name).to_numpy(), data[:, i], err_msg=name)
    # an existing file is kept unless asked
    assert main(["export", str(folder), "--to", "csv", "--out", str(csv)]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["export", str(tmp_path / "nothing"), "--to", "csv"]) == 2
    assert "no such result folder" in capsys.readouterr().err


def test_animate_writes_playable_files_with_the_expected_frames(saved, tmp_path):
    import imageio_ffmpeg
    from PIL import Image

    from mtbsim.app.figures.animate import frame_times

    gif = tmp_path / "a.gif"
    assert main(["animate", str(saved / "msr1-uturn"), "--out", str(gif), "--fps", "10"]) == 0
    expected = len(frame_times(0.2, 1.0, 10))
    assert expected == 3
    with Image.open(gif) as image:
        assert image.n_frames == expected
    mp4 = tmp_path / "a.mp4"
    assert main(["animate", str(saved / "paper-i"), "--out", str(mp4), "--speed", "0.5",
                 "--fps", "20"]) == 0
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(mp4))
    assert frames == len(frame_times(0.3, 0.5, 20)) == 13


def test_report_is_self_contained_and_shows_its_figures_in_chromium(saved, tmp_path):
    folder = saved / "paper-i"
    assert main(["report", str(folder)]) == 0
    page = (folder / "report.html").read_text()
    assert "http://" not in page and "https://" not in page  # nothing fetched
    for section in ("Scenario", "Metrics", "Energy balance", "Figures", "Provenance"):
        assert f"<h2>{section}</h2>" in page
    assert page.count("data:image/png;base64,") == len(FIGURES_CLOSED_LOOP)
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        pytest.skip("chromium is not installed (apt-get install chromium; .ci/run does)")

    def shot(html: Path) -> np.ndarray:
        from PIL import Image

        png = tmp_path / f"{html.stem}.png"
        subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu",
                        "--hide-scrollbars", f"--screenshot={png}", "--window-size=1200,4000",
                        html.as_uri()], check=True, capture_output=True, timeout=120)
        with Image.open(png) as image:
            return np.asarray(image.convert("RGB")).astype(int)

    def line_blue(img) -> int:  # matplotlib's first colour, #1f77b4
        return int(np.sum(np.abs(img - [31, 119, 180]).sum(axis=2) < 40))

    bare = tmp_path / "bare.html"
    bare.write_text(page.replace("data:image/png;base64,", "data:,"))
    assert line_blue(shot(folder / "report.html")) > 10 * max(line_blue(shot(bare)), 100)
