"""The public entry points: ``simulate`` one scenario, ``simulate_many`` in parallel."""

import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from mtbsim import __version__
from mtbsim.app.config import scenario_to_toml
from mtbsim.app.controllers import load_controller
from mtbsim.app.netcdf import dataset_from_chunks, stream_to_netcdf
from mtbsim.app.result import Result
from mtbsim.model.scenario import Scenario
from mtbsim.simulate.runs import Run


def provenance(scenario: Scenario) -> dict:
    """Attributes that make a result self-describing."""
    return {"mtbsim_version": __version__, "scenario_name": scenario.name,
            "scenario_toml": scenario_to_toml(scenario), "seed": scenario.simulation.seed,
            "mode": scenario.mode}


def simulate(scenario: Scenario, stream_to: str | Path | None = None,
             controller=None) -> Result:
    """Run a scenario and return its :class:`~mtbsim.app.result.Result`.

    Parameters
    ----------
    scenario : Scenario
        From :func:`mtbsim.load_scenario`.
    stream_to : path, optional
        Write the time series to this NetCDF file as they are produced (for long runs);
        the result's dataset is then opened lazily from it. Default: in memory.
    controller : object, optional
        For ``control.kind = "python"``: the controller object (``reset()``,
        ``__call__(obs) -> command``); default: the one named by
        ``control.controller``.
    """
    start = time.perf_counter()
    if scenario.mode == "closed-loop" and scenario.control.kind == "python":
        controller = controller or load_controller(scenario)
    run = Run(scenario, controller=controller)
    attrs = provenance(scenario)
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
    metrics["wall_time_s"] = time.perf_counter() - start
    return Result(dataset, metrics, scenario, path=stream_to)


def _metrics_only(scenario: Scenario) -> dict:
    controller = None
    if scenario.mode == "closed-loop" and scenario.control.kind == "python":
        controller = load_controller(scenario)
    run = Run(scenario, controller=controller)
    for _ in run.chunks():
        pass
    return run.metrics()


def _one_step(scenario: Scenario) -> Scenario:
    """The same scenario shortened to one swimmer step (to load its kernels)."""
    dt = scenario.simulation.dt
    sim = scenario.simulation.model_copy(update={"duration": dt, "output_interval": dt})
    return scenario.model_copy(update={"simulation": sim})


def simulate_many(scenarios, workers: int | None = None, keep_series: bool = True) -> list:
    """Run several scenarios on every core (one process per core).

    Parameters
    ----------
    scenarios : iterable of Scenario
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
    scenarios = list(scenarios)
    workers = workers or len(os.sched_getaffinity(0))
    if workers == 1 or len(scenarios) == 1:
        fn = simulate if keep_series else _metrics_only
        return [fn(s) for s in scenarios]
    # load the compiled kernels once here: the forked workers inherit them
    for mode in {s.mode: s for s in scenarios}.values():
        _metrics_only(_one_step(mode))
    with ProcessPoolExecutor(max_workers=min(workers, len(scenarios))) as pool:
        return list(pool.map(simulate if keep_series else _metrics_only, scenarios))
