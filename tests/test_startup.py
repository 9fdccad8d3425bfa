"""What keeps `mtbsim run`'s start-up short (issue 17), checked as properties, not times:
a preset's units are read without pint once their factors are cached (and come out
the same), a run's worker imports no matplotlib when the figure helper draws, and the
helper draws the same files as :func:`save_figures` in process."""

import os
import subprocess
import sys

import numpy as np

from mtbsim.app.figures import helper as figure_helper
from mtbsim.app.figures import plots
from mtbsim.model import units

LOAD = ("import sys\n"
        "from mtbsim.app.config.loading import load_scenario\n"
        "s = load_scenario('paper-i')\n"
        "print('PINT', 'pint' in sys.modules)\n"
        "print('DUMP', repr(s.model_dump()))\n")


def _load_in_subprocess(cache) -> tuple[bool, str]:
    from mtbsim import __version__
    from mtbsim._kernel_cache import kernel_cache_dir

    env = {**os.environ, "XDG_CACHE_HOME": str(cache)}  # the kernels' folder stays
    env.setdefault("NUMBA_CACHE_DIR", str(kernel_cache_dir(__version__)))
    out = subprocess.run([sys.executable, "-c", LOAD], capture_output=True, text=True,
                         check=True, env=env).stdout.splitlines()
    pint = next(line for line in out if line.startswith("PINT")).split()[1] == "True"
    dump = next(line for line in out if line.startswith("DUMP"))
    return pint, dump


def test_a_preset_reads_its_units_without_pint_the_second_time(tmp_path):
    first_pint, first = _load_in_subprocess(tmp_path)
    second_pint, second = _load_in_subprocess(tmp_path)
    assert first_pint and not second_pint
    assert second == first  # the same floats, to the last bit (repr)


def test_a_cached_factor_gives_the_same_float_as_pint(monkeypatch):
    values = {"length": ["0.62 µm", "2 cm", "50 um"], "time": ["50 us", "3 ms"],
              "angular_rate": ["130 Hz", "121 rpm"], "mass": ["1.5 g"]}
    for dimension, texts in values.items():
        for text in texts:
            monkeypatch.setattr(units, "_factors", lambda: {})  # pint every time
            monkeypatch.setattr(units, "_remember", lambda key, factor: None)
            fresh = units.to_si(text, dimension)
            factors = {}

            def remember(key, factor, factors=factors):
                factors[key] = factor

            monkeypatch.setattr(units, "_remember", remember)
            units.to_si(text, dimension)  # found by pint, remembered
            monkeypatch.setattr(units, "_factors", lambda factors=factors: factors)
            assert units.to_si(text, dimension) == fresh  # from the cache


def test_a_damaged_factor_file_is_read_around(tmp_path, monkeypatch):
    """Entries that are not positive finite floats are dropped and found by pint again
    (regression: a string or a negative number came back as the unit's factor)."""
    path = tmp_path / "unit-factors.json"
    path.write_text('{"cm\\tlength": "0.01", "um\\tlength": -1e-6, "ms\\ttime": 1e308}',
                    encoding="utf-8")
    monkeypatch.setattr(units, "_factors_path", lambda: path)
    units._factors.cache_clear()
    try:
        assert units.to_si("2 cm", "length") == 0.02
        assert units.to_si("50 um", "length") == 5e-5
        assert "ms\ttime" in units._factors()  # a float entry is kept (not checked)
    finally:
        units._factors.cache_clear()
    json_now = path.read_text(encoding="utf-8")
    assert '"cm\\tlength": 0.01' in json_now  # rewritten with pint's factor


def _series(n: int = 400) -> dict:
    t = np.linspace(0.0, 1.0, n)
    rng = np.random.default_rng(1)
    pos = np.cumsum(rng.normal(size=(n, 3)), axis=0) * 1e-6
    return {"time": t, "swimmer_position": pos, "magnet_position": pos + 1e-5,
            "swimmer_yaw": np.sin(t), "heading_reference": np.sin(t) + 0.01,
            "magnet_yaw": np.sin(t) + 0.02, "motor_current": rng.normal(size=(n, 3)),
            "pwm_duty": rng.normal(size=(n, 3)) * 0.1, "wall_gap": 1e-6 + 0 * t}


def test_the_helper_draws_the_files_save_figures_draws(tmp_path):
    series = _series()
    (tmp_path / "here").mkdir()
    here = plots.save_figures(series, tmp_path / "here")
    helper = figure_helper.FigureHelper()
    try:
        (tmp_path / "helper").mkdir()
        helper.submit(series, tmp_path / "helper")
        there = helper.wait()
    finally:
        helper.close()
    assert [p.name for p in there] == [p.name for p in here]
    assert len(here) == 5
    for a, b in zip(here, there, strict=True):
        assert a.read_bytes() == b.read_bytes()


def test_the_helper_raises_what_drawing_raised(tmp_path):
    helper = figure_helper.FigureHelper()
    try:
        helper.submit(_series(), tmp_path / "missing-folder")
        try:
            helper.wait()
        except FileNotFoundError:
            pass
        else:
            raise AssertionError("no error from a figure written into no folder")
    finally:
        helper.close()


def test_writing_a_result_without_figures_imports_no_matplotlib(tmp_path):
    """The worker of a run whose figures the helper draws writes the other files."""
    code = ("import sys\n"
            "from mtbsim.app.config.loading import load_scenario\n"
            "from mtbsim.app.run.api import simulate\n"
            "s = load_scenario('paper-i', **{'simulation.duration': 0.005})\n"
            f"simulate(s).write_files({str(tmp_path)!r}, figures=False)\n"
            "print('MPL', 'matplotlib' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert "MPL False" in out
    assert (tmp_path / "metrics.json").is_file()
