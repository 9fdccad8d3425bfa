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

# load the (light) subpackage mtbsim.simulate first, then unbind its name here, so that
# ``mtbsim.simulate`` is the function mtbsim.app.run.api.simulate itself (``__getattr__``);
# importing the subpackage later would bind the name to it
importlib.import_module("mtbsim.simulate")
globals().pop("simulate")

_EXPORTS = {
    "ConfigError": "mtbsim.app.config.loading", "load_scenario": "mtbsim.app.config.loading",
    "preset_names": "mtbsim.app.config.loading", "Result": "mtbsim.app.results.result",
    "OutputError": "mtbsim.app.results.result",
    "Plant": "mtbsim.app.run.plant",
    "run_study": "mtbsim.app.studies",  # brings in dask: only on first use
    "simulate": "mtbsim.app.run.api", "simulate_many": "mtbsim.app.run.api",
    "simulate_population": "mtbsim.app.run.population",
    "SimulationError": "mtbsim.simulate.runs",
}

__all__ = [
    "ConfigError", "OutputError", "Plant", "Result", "SimulationError", "__version__",
    "load_scenario", "preset_names", "run_study", "simulate", "simulate_many",
    "simulate_population",
]


def __getattr__(name: str) -> object:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value  # once: later lookups find it here
        return value
    raise AttributeError(f"module 'mtbsim' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
