"""mtbsim: steering magnetotactic bacteria with a permanent magnet on a robot arm.

Quick use::

    import mtbsim
    result = mtbsim.simulate(mtbsim.load_scenario("msr1-wall", **{"simulation.duration": 1}))
    result.dataset.swimmer_position

Importing the package points numba's cache at a folder keyed by a hash of the
compiled sources (:func:`mtbsim._kernel_cache.use_kernel_cache`) before any kernel is
defined, so the cache can never serve code older than the sources.
"""

__version__ = "0.1.0"

from mtbsim._kernel_cache import use_kernel_cache

use_kernel_cache(__version__)

from mtbsim.app.api import simulate, simulate_many  # noqa: E402
from mtbsim.app.config import ConfigError, load_scenario, preset_names  # noqa: E402
from mtbsim.app.plant import Plant  # noqa: E402
from mtbsim.app.result import Result  # noqa: E402
from mtbsim.simulate.runs import SimulationError  # noqa: E402

__all__ = [
    "ConfigError", "Plant", "Result", "SimulationError", "__version__", "load_scenario",
    "preset_names", "simulate", "simulate_many",
]
