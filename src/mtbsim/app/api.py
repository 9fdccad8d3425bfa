"""The public entry points: ``simulate`` one scenario, ``simulate_many`` in parallel."""

import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from mtbsim import __version__
from mtbsim.app.config import scenario_to_toml
from mtbsim.app.netcdf import dataset_from_chunks, stream_to_netcdf
from mtbsim.app.result import Result
from mtbsim.app.step_response import heading_step_metrics
from mtbsim.model.scenario import Scenario
from mtbsim.simulate.runs import Run


def provenance(scenario: Scenario) -> dict:
    """Attributes that make a result self-describing."""
    return {"mtbsim_version": __version__, "scenario_name": scenario.name,
            "scenario_toml": scenario_to_toml(scenario), "seed": scenario.simulation.seed,
            "mode": scenario.mode}


PROGRESS_ROWS = 256
"""Output rows per chunk when a progress callback is given (one update per chunk)."""


def _reporting(chunks, progress):
    for chunk in chunks:
        if len(chunk["time"]):
            progress(float(chunk["time"][-1]))
        yield chunk


def simulate(scenario: Scenario, stream_to: str | Path | None = None,
             progress=None) -> Result:
    """Run a scenario and return its :class:`~mtbsim.app.result.Result`.

    Parameters
    ----------
    scenario : Scenario
        From :func:`mtbsim.load_scenario`.
    stream_to : path, optional
        Write the time series to this NetCDF file as they are produced (for long runs);
        the result's dataset is then opened lazily from it. Default: in memory.
    progress : callable, optional
        Called with the simulated time reached, s, after each chunk of
        :data:`PROGRESS_ROWS` output rows (e.g. ``mtbsim.app.progress.RunProgress``).
    """
    start = time.perf_counter()
    run = Run(scenario) if progress is None else Run(scenario, chunk_rows=PROGRESS_ROWS)
    chunks = run.chunks() if progress is None else _reporting(run.chunks(), progress)
    attrs = provenance(scenario)
    if stream_to is None:
        dataset = dataset_from_chunks(run.series, chunks, attrs)
    else:
        try:
            stream_to_netcdf(Path(stream_to), run.series, chunks, attrs)
        except BaseException:
            Path(stream_to).unlink(missing_ok=True)  # no half-written result
            raise
        dataset = None  # opened lazily from the file
    metrics = run.metrics()
    result = Result(dataset, metrics, scenario, path=stream_to)
    step = heading_step_metrics(result.series(), scenario) if _is_step(scenario) else None
    if step is not None:
        metrics["step_response"] = step
    metrics["wall_time_s"] = time.perf_counter() - start
    return result


_STEP_SERIES = ("time", "heading_reference", "swimmer_yaw")
"""What the step-response metrics read."""


def _is_step(scenario: Scenario) -> bool:
    return scenario.control is not None and scenario.control.reference.kind == "step"


def _metrics_only(scenario: Scenario) -> dict:
    run = Run(scenario)
    kept = {k: [] for k in _STEP_SERIES} if _is_step(scenario) else {}
    for chunk in run.chunks():  # a step reference keeps its three series for the metrics
        for name, parts in kept.items():
            parts.append(chunk[name])
    metrics = run.metrics()
    if kept:
        series = {name: np.concatenate(parts) for name, parts in kept.items()}
        step = heading_step_metrics(series, scenario)
        if step is not None:
            metrics["step_response"] = step
    return metrics


def _one_step(scenario: Scenario) -> Scenario:
    """The same scenario shortened to one swimmer step (to load its kernels)."""
    dt = scenario.simulation.dt
    sim = scenario.simulation.model_copy(update={"duration": dt, "output_interval": dt})
    return scenario.model_copy(update={"simulation": sim})


def simulate_many(scenarios, workers: int | None = None, keep_series: bool = True,
                  progress=None) -> list:
    """Run several scenarios on every core (one process per core).

    Parameters
    ----------
    scenarios : iterable of Scenario
    workers : int, optional
        Processes; default: the number of cores available to this process.
    keep_series : bool
        True returns :class:`Result` objects (time series in memory); False returns
        only the metrics dicts, which is what sweeps and tuning need.
    progress : callable, optional
        Called with 1 each time a run finishes (e.g.
        ``mtbsim.app.progress.BatchProgress.update``).

    Returns
    -------
    list
        One entry per scenario, in order.
    """
    scenarios = list(scenarios)
    workers = workers or len(os.sched_getaffinity(0))
    fn = simulate if keep_series else _metrics_only
    if workers == 1 or len(scenarios) == 1:
        results = []
        for s in scenarios:
            results.append(fn(s))
            if progress is not None:
                progress(1)
        return results
    # load the compiled kernels once here: the forked workers inherit them
    for mode in {s.mode: s for s in scenarios}.values():
        _metrics_only(_one_step(mode))
    with ProcessPoolExecutor(max_workers=min(workers, len(scenarios))) as pool:
        futures = [pool.submit(fn, s) for s in scenarios]
        for future in as_completed(futures):
            future.result()  # a failed run raises here, as soon as it fails
            if progress is not None:
                progress(1)
        return [f.result() for f in futures]
