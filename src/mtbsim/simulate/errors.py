"""The error of a run (the scenario loaded, the simulation failed)."""


class SimulationError(RuntimeError):
    """A run whose state stopped being finite (a step too large for the parameters),
    whose energy balance does not close, or whose Python controller raised."""
