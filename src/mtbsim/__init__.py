"""mtbsim: steering magnetotactic bacteria with a permanent magnet on a robot arm.

Quick use::

    import mtbsim
    result = mtbsim.simulate(mtbsim.load_scenario("msr1-wall", **{"simulation.duration": 1}))
    result.dataset.swimmer_position
"""

__version__ = "0.1.0"

from mtbsim.app.api import simulate, simulate_many
from mtbsim.app.config import ConfigError, load_scenario, preset_names
from mtbsim.app.result import Result
from mtbsim.simulate.runs import SimulationError

__all__ = [
    "ConfigError", "Result", "SimulationError", "__version__", "load_scenario", "preset_names",
    "run_study", "simulate", "simulate_many",
]


def __getattr__(name):
    # run_study brings in dask: imported on first use, not with the package
    if name == "run_study":
        from mtbsim.app.studies import run_study

        return run_study
    raise AttributeError(f"module 'mtbsim' has no attribute {name!r}")
