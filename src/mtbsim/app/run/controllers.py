"""User controllers in the loop: ``control.controller = "package.module:ClassName"``."""

import importlib
import inspect
import sys
from pathlib import Path

from mtbsim.app.config.loading import ConfigError
from mtbsim.model.scenario import Scenario


def load_controller(scenario: Scenario):
    """Import and instantiate the controller named by ``control.controller``.

    The class is looked up as ``module:attribute`` (the module importable from the
    current folder or the Python path) and called with the scenario when its
    constructor takes an argument, else with none. The object must have ``reset()``
    and ``__call__(obs) -> command``.

    Raises
    ------
    ConfigError
        Naming ``control.controller`` when it is missing, does not import, or is not
        a controller.
    """
    spec = scenario.control.controller
    key = "control.controller"
    if not spec:
        raise ConfigError(f"{key}: control.kind = 'python' needs a controller "
                          "('package.module:ClassName')")
    module_name, sep, attr = spec.partition(":")
    if not sep or not module_name or not attr:
        raise ConfigError(f"{key}: {spec!r} is not of the form 'package.module:ClassName'")
    if str(Path.cwd()) not in sys.path and "" not in sys.path:
        sys.path.insert(0, str(Path.cwd()))
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # any import failure of the user's module
        raise ConfigError(f"{key}: cannot import {module_name!r}: "
                          f"{type(exc).__name__}: {exc}") from None
    try:
        cls = getattr(module, attr)
    except AttributeError:
        raise ConfigError(f"{key}: module {module_name!r} has no {attr!r}") from None
    try:
        takes_scenario = bool(inspect.signature(cls).parameters)
    except (TypeError, ValueError):
        takes_scenario = False
    try:
        controller = cls(scenario) if takes_scenario else cls()
    except Exception as exc:  # the user's constructor
        raise ConfigError(f"{key}: {spec!r} failed to start: "
                          f"{type(exc).__name__}: {exc}") from None
    for method in ("reset", "__call__"):
        if not callable(getattr(controller, method, None)):
            raise ConfigError(f"{key}: {spec!r} has no {method}() method")
    return controller
