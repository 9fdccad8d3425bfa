"""The public entry points: ``simulate`` one scenario, ``simulate_many`` in parallel."""

import functools
import json
import math
import os
import platform
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path

import h5netcdf
import numpy as np

from mtbsim import __version__
from mtbsim.app.config import load_scenario, scenario_to_toml
from mtbsim.app.netcdf import dataset_from_chunks, stream_to_netcdf
from mtbsim.app.result import Result
from mtbsim.model.scenario import Scenario
from mtbsim.simulate.runs import (
    CLOSED_LOOP_SERIES,
    COORDS,
    SWIMMER_SERIES,
    Run,
    step_counts,
)

DEPENDENCIES = ("numpy", "numba", "llvmlite", "xarray", "h5netcdf", "h5py", "pydantic",
                "matplotlib", "tomli-w")
"""Packages whose versions the provenance records."""


def _git_commit() -> str | None:
    """Commit of the source tree when mtbsim runs from a git checkout (``-dirty`` when
    tracked files differ from it); None otherwise."""
    package = Path(__file__).resolve().parents[1]

    def git(*args) -> str:
        return subprocess.run(["git", "-C", str(package), *args], capture_output=True,
                              text=True, timeout=10, check=True).stdout.strip()

    try:
        top, commit = git("rev-parse", "--show-toplevel", "HEAD").split()
        if Path(top).resolve() / "src" / "mtbsim" != package:
            return None  # an installed copy inside some other repository
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, ValueError, subprocess.SubprocessError):
        return None
    return commit + ("-dirty" if dirty else "")


@functools.cache
def _installation() -> tuple:
    """The facts of this process that do not change while it runs (its code was
    imported once): host, platform, versions, git commit; looked up once (~30 ms)."""
    versions = {}
    for name in DEPENDENCIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return (("host", platform.node()), ("platform", platform.platform()),
            ("python", platform.python_version()), ("mtbsim_version", __version__),
            ("git_commit", _git_commit()), ("dependencies", tuple(versions.items())))


def run_information() -> dict:
    """Provenance of a run about to start: date (UTC), command line, host, platform,
    the versions of Python, mtbsim and its dependencies, and the git commit of the
    sources when there is one. :func:`simulate` adds ``wall_time_s``."""
    information = {"date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
                   "command": list(sys.argv), **dict(_installation())}
    information["dependencies"] = dict(information["dependencies"])
    return information


def dataset_attributes(scenario: Scenario, information: dict) -> dict:
    """Global attributes that make a result self-describing: version, scenario, seed,
    mode and the provenance as JSON text (``provenance``)."""
    return {"mtbsim_version": __version__, "scenario_name": scenario.name,
            "scenario_toml": scenario_to_toml(scenario), "seed": scenario.simulation.seed,
            "mode": scenario.mode, "provenance": json.dumps(information)}


def output_bytes(scenario: Scenario) -> int:
    """Size of a run's time series on disk, bytes: rows x bytes per row of its series
    (uncompressed, as written; the file adds chunk rounding and a few kB of metadata)."""
    sim = scenario.simulation
    n_steps, every = step_counts(sim.duration, sim.dt, sim.output_interval)
    rows = n_steps // every + 1  # as in Run
    series = CLOSED_LOOP_SERIES if scenario.mode == "closed-loop" else SWIMMER_SERIES
    per_row = sum(np.dtype(s.dtype).itemsize * math.prod(len(COORDS[d]) for d in s.dims)
                  for s in series)
    return rows * per_row


def simulate(scenario: Scenario | str | Path, stream_to: str | Path | None = None) -> Result:
    """Run a scenario and return its :class:`~mtbsim.app.result.Result`.

    Parameters
    ----------
    scenario : Scenario, str or Path
        From :func:`mtbsim.load_scenario`, or a preset name or TOML file to load.
    stream_to : path, optional
        Write the time series to this NetCDF file as they are produced (for long runs);
        the result's dataset is then opened lazily from it. Default: in memory.

    Notes
    -----
    The wall time goes into ``Result.provenance`` and into the ``wall_time_s``
    attribute of the dataset, never into the metrics (identical runs give identical
    metrics).
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    information = run_information()
    start = time.perf_counter()
    run = Run(scenario)
    attrs = dataset_attributes(scenario, information)
    if stream_to is None:
        dataset = dataset_from_chunks(run.series, run.chunks(), attrs)
    else:
        try:
            stream_to_netcdf(Path(stream_to), run.series, run.chunks(), attrs)
        except BaseException:
            Path(stream_to).unlink(missing_ok=True)  # no half-written result
            raise
        dataset = None  # opened lazily from the file
    metrics = run.metrics()
    information["wall_time_s"] = time.perf_counter() - start
    if dataset is None:
        with h5netcdf.File(stream_to, "a") as f:
            f.attrs["wall_time_s"] = information["wall_time_s"]
    else:
        dataset.attrs["wall_time_s"] = information["wall_time_s"]
    return Result(dataset, metrics, scenario, path=stream_to, provenance=information)


def _metrics_only(scenario: Scenario) -> dict:
    run = Run(scenario)
    for _ in run.chunks():
        pass
    return run.metrics()


def _first_steps(scenario: Scenario, steps: int = 1) -> Scenario:
    """The same scenario shortened to its first swimmer steps (one: to load its
    kernels)."""
    sim = scenario.simulation
    duration = steps * sim.dt
    sim = sim.model_copy(update={"duration": duration,
                                 "output_interval": min(sim.output_interval, duration)})
    return scenario.model_copy(update={"simulation": sim})


def expected_wall_time(scenario: Scenario, steps: int = 2000) -> float:
    """Wall time of a whole run on this machine, s, extrapolated from a run of its
    first ``steps`` swimmer steps (timed after one step that loads the kernels)."""
    sim = scenario.simulation
    n_steps = step_counts(sim.duration, sim.dt, sim.output_interval)[0]
    steps = min(steps, n_steps)
    _metrics_only(_first_steps(scenario))
    start = time.perf_counter()
    _metrics_only(_first_steps(scenario, steps))
    return (time.perf_counter() - start) * n_steps / steps


def simulate_many(scenarios, workers: int | None = None, keep_series: bool = True) -> list:
    """Run several scenarios on every core (one process per core).

    Parameters
    ----------
    scenarios : iterable of Scenario, str or Path
        Scenarios, or preset names or TOML files to load.
    workers : int, optional
        Processes; default: the number of cores available to this process.
    keep_series : bool
        True returns :class:`Result` objects (time series in memory); False returns
        only the metrics dicts, which is what sweeps and tuning need.

    Returns
    -------
    list
        One entry per scenario, in order.
    """
    scenarios = [s if isinstance(s, Scenario) else load_scenario(s) for s in scenarios]
    workers = workers or len(os.sched_getaffinity(0))
    if workers == 1 or len(scenarios) == 1:
        fn = simulate if keep_series else _metrics_only
        return [fn(s) for s in scenarios]
    # load the compiled kernels once here: the forked workers inherit them
    for mode in {s.mode: s for s in scenarios}.values():
        _metrics_only(_first_steps(mode))
    with ProcessPoolExecutor(max_workers=min(workers, len(scenarios))) as pool:
        return list(pool.map(simulate if keep_series else _metrics_only, scenarios))
