"""The public plant: :class:`mtbsim.simulate.plant.Plant` from a preset, a file or a
scenario, compiled here (:func:`mtbsim.simulate.system.compile_system`)."""

from pathlib import Path

from mtbsim.app.config.loading import load_scenario
from mtbsim.model.scenario import Scenario
from mtbsim.model.swimmer import cell_consts
from mtbsim.simulate.plant import Plant as _Plant
from mtbsim.simulate.system import compile_system, swimmer_consts


class Plant(_Plant):
    """The closed loop stepped by an external controller (``mtbsim.simulate.plant``).

    Parameters
    ----------
    scenario : Scenario, str or Path
        A closed-loop scenario, or a preset name or TOML file to load; its
        ``control.kind`` is taken as "python".
    record : bool
        Keep each period's output rows (:meth:`chunk`).
    size_factor : float
        Every length of the scenario's cell times this (a population's cell,
        :func:`~mtbsim.model.swimmer.cell_consts`); 1: the scenario's cell.
    **overrides
        Dotted scenario keys applied when ``scenario`` is a name or a path.

    Attributes
    ----------
    scenario : Scenario
        The plant's scenario; setting it compiles the new one (the next
        :meth:`reset` starts from it).
    """

    def __init__(self, scenario: Scenario | str | Path, record: bool = False,
                 size_factor: float = 1.0, **overrides: object):
        if not isinstance(scenario, Scenario):
            scenario = load_scenario(scenario, **overrides)
        elif overrides:
            raise TypeError("overrides apply to a preset name or a path, not a Scenario")
        self.size_factor = float(size_factor)
        self.scenario = scenario
        super().__init__(self.system, record=record)

    @property
    def scenario(self) -> Scenario:
        return self._scenario

    @scenario.setter
    def scenario(self, scenario: Scenario) -> None:
        if scenario.mode != "closed-loop":
            raise ValueError("mode: a plant needs a closed-loop scenario")
        if scenario.control.kind != "python":  # validated again: control.period
            scenario = scenario.with_overrides(**{"control.kind": "python"})
        self._scenario = scenario
        # the compiled cell of the last scenario, kept when only what it does not
        # depend on changed (an environment's reset: the initial pose, the magnet)
        key = (scenario.swimmer, scenario.fluid, scenario.wall, scenario.hydro,
               self.size_factor)
        cached = getattr(self, "_cell", None)
        if cached is not None and cached[0] == key:
            swimmer, hydro = cached[1], cached[2]
        else:
            swimmer = P = swimmer_consts(scenario)
            if self.size_factor != 1.0:  # a population's cell: every length scaled
                swimmer = cell_consts(P, P.moment, P.tail_rate, self.size_factor)
            hydro = None
        self.system = compile_system(scenario, swimmer=swimmer, mean_hydro=hydro)
        averaged = self.system.averaged
        self._cell = (key, swimmer, None if averaged is None else averaged.hydro)
