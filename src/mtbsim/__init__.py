"""mtbsim: steering magnetotactic bacteria with a permanent magnet on a robot arm.

Quick use::

    import mtbsim
    result = mtbsim.simulate(mtbsim.load_scenario("msr1-wall", **{"simulation.duration": 1}))
    result.dataset.swimmer_position

Importing the package points numba's cache at a folder keyed by a hash of the
compiled sources (:func:`mtbsim._kernel_cache.use_kernel_cache`) before any kernel is
defined, so the cache can never serve code older than the sources.

The names below are imported on first use, so that ``import mtbsim`` (and
``mtbsim --help``) loads neither numba nor the compiled kernels.
"""

import importlib

__version__ = "0.1.0"

from mtbsim._kernel_cache import use_kernel_cache

use_kernel_cache(__version__)  # before any kernel is defined

# load the (light) subpackage mtbsim.simulate first: importing it later would rebind
# the name ``mtbsim.simulate`` from the function below to the subpackage
importlib.import_module("mtbsim.simulate")

_EXPORTS = {
    "ConfigError": "mtbsim.app.config", "load_scenario": "mtbsim.app.config",
    "preset_names": "mtbsim.app.config", "Result": "mtbsim.app.result",
    "OutputError": "mtbsim.app.result",
    "Plant": "mtbsim.app.plant",
    "run_study": "mtbsim.app.studies",  # brings in dask: only on first use
    "simulate_many": "mtbsim.app.api",
    "simulate_population": "mtbsim.app.population",
    "SimulationError": "mtbsim.simulate.runs",
}

__all__ = [
    "ConfigError", "OutputError", "Plant", "Result", "SimulationError", "__version__",
    "load_scenario", "preset_names", "run_study", "simulate", "simulate_many",
    "simulate_population",
]


def simulate(scenario, stream_to=None, progress=None, controller=None):
    """Run a scenario and return its result: :func:`mtbsim.app.api.simulate`."""
    from mtbsim.app.api import simulate as run

    return run(scenario, stream_to=stream_to, progress=progress, controller=controller)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'mtbsim' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
