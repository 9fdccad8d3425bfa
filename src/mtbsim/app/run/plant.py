"""The public plant: :class:`mtbsim.simulate.plant.Plant` from a preset, a file or a
scenario."""

from pathlib import Path

from mtbsim.app.config.loading import load_scenario
from mtbsim.model.scenario import Scenario
from mtbsim.simulate.plant import Plant as _Plant


class Plant(_Plant):
    """The closed loop stepped by an external controller (``mtbsim.simulate.plant``).

    Parameters
    ----------
    scenario : Scenario, str or Path
        A closed-loop scenario, or a preset name or TOML file to load.
    record : bool
        Keep each period's output rows (:meth:`chunk`).
    **overrides
        Dotted scenario keys applied when ``scenario`` is a name or a path.
    """

    def __init__(self, scenario: Scenario | str | Path, record: bool = False, **overrides):
        if not isinstance(scenario, Scenario):
            scenario = load_scenario(scenario, **overrides)
        elif overrides:
            raise TypeError("overrides apply to a preset name or a path, not a Scenario")
        super().__init__(scenario, record=record)
