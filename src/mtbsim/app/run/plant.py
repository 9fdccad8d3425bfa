"""The public plant: :class:`mtbsim.simulate.plant.Plant` from a preset, a file or a
scenario, compiled here (:func:`mtbsim.simulate.system.compile_system`)."""

from pathlib import Path

from mtbsim.app.config.loading import load_scenario
from mtbsim.model.scenario import Scenario
from mtbsim.simulate.plant import Plant as _Plant
from mtbsim.simulate.system import compile_system


class Plant(_Plant):
    """The closed loop stepped by an external controller (``mtbsim.simulate.plant``).

    Parameters
    ----------
    scenario : Scenario, str or Path
        A closed-loop scenario, or a preset name or TOML file to load; its
        ``control.kind`` is taken as "python".
    record : bool
        Keep each period's output rows (:meth:`chunk`).
    **overrides
        Dotted scenario keys applied when ``scenario`` is a name or a path.

    Attributes
    ----------
    scenario : Scenario
        The plant's scenario; setting it compiles the new one (the next
        :meth:`reset` starts from it).
    """

    def __init__(self, scenario: Scenario | str | Path, record: bool = False,
                 **overrides: object):
        if not isinstance(scenario, Scenario):
            scenario = load_scenario(scenario, **overrides)
        elif overrides:
            raise TypeError("overrides apply to a preset name or a path, not a Scenario")
        self.scenario = scenario
        super().__init__(self.system, record=record)

    @property
    def scenario(self) -> Scenario:
        return self._scenario

    @scenario.setter
    def scenario(self, scenario: Scenario) -> None:
        if scenario.mode != "closed-loop":
            raise ValueError("mode: a plant needs a closed-loop scenario")
        if scenario.control.kind != "python":
            control = scenario.control.model_copy(update={"kind": "python"})
            scenario = scenario.model_copy(update={"control": control})
        self._scenario = scenario
        self.system = compile_system(scenario)
