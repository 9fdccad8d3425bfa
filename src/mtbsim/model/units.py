"""Unit conversion at the configuration boundary.

A configuration value is either a plain number (already SI) or a string
``"<number> <unit>"`` such as ``"2 cm"`` or ``"1.73 mH"``. Each parameter declares
its dimension; a unit of another dimension is an error naming the unit.
"""

import math
import re

_PREFIX = {"": 1.0, "k": 1e3, "c": 1e-2, "m": 1e-3, "u": 1e-6, "µ": 1e-6, "n": 1e-9}

# unit symbol -> (dimension, factor to SI) for base units without prefix
_BASE = {
    "m": ("length", 1.0),
    "s": ("time", 1.0),
    "Hz": ("frequency", 1.0),
    "rpm": ("frequency", 1.0 / 60.0),
    "T": ("magnetic_flux_density", 1.0),
    "A": ("current", 1.0),
    "V": ("voltage", 1.0),
    "Ohm": ("resistance", 1.0),
    "H": ("inductance", 1.0),
    "g": ("mass", 1e-3),
    "Pa s": ("viscosity", 1.0),
    "rad": ("angle", 1.0),
    "deg": ("angle", math.pi / 180.0),
    "rad/s": ("angular_rate", 1.0),
    "deg/s": ("angular_rate", math.pi / 180.0),
    "A m2": ("magnetic_moment", 1.0),
    "kg/m3": ("density", 1.0),
    "g/cm3": ("density", 1e3),
    "N/m": ("stiffness", 1.0),
    "N s/m": ("damping", 1.0),
    "N m/A": ("torque_constant", 1.0),
    "g cm2": ("moment_of_inertia", 1e-7),
    "kg m2": ("moment_of_inertia", 1.0),
    "Pa": ("pressure", 1.0),
    "K": ("temperature", 1.0),
}

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_QUANTITY = re.compile(rf"^\s*({_NUMBER})\s*(.*?)\s*$")


def _lookup(unit: str) -> tuple[str, float] | None:
    if unit in _BASE:
        return _BASE[unit]
    for prefix, factor in _PREFIX.items():
        if prefix and unit.startswith(prefix) and unit[len(prefix):] in _BASE:
            dim, base = _BASE[unit[len(prefix):]]
            if dim in ("length", "mass", "time", "current", "voltage", "inductance",
                       "magnetic_flux_density", "frequency", "resistance"):
                return dim, factor * base
    return None


def to_si(value, dimension: str) -> float:
    """Convert a number (SI) or a ``"<number> <unit>"`` string to an SI float.

    Raises
    ------
    ValueError
        When the string cannot be parsed or its unit has another dimension.
    """
    if isinstance(value, bool):
        raise ValueError(f"expected a number, got {value!r}")
    if isinstance(value, int | float):
        return float(value)
    if not isinstance(value, str):
        raise ValueError(f"expected a number or a quantity string, got {value!r}")
    match = _QUANTITY.match(value)
    if match is None:
        raise ValueError(f"cannot read {value!r} as '<number> <unit>'")
    number, unit = float(match.group(1)), match.group(2)
    if unit == "":
        return number
    found = _lookup(unit)
    if found is None:
        raise ValueError(f"unknown unit {unit!r} in {value!r}")
    dim, factor = found
    if dim != dimension:
        raise ValueError(f"unit {unit!r} is a {dim.replace('_', ' ')}, expected a "
                         f"{dimension.replace('_', ' ')}")
    return number * factor
