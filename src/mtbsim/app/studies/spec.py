"""Study files: parsing and validation of the TOML that describes a study.

A study names a base scenario (preset or file) with overrides, the varied inputs
(dotted scenario keys) and a design. Every problem is a :class:`ConfigError` naming
the key, raised before any run starts. The smallest study::

    scenario = "paper-i"
    metrics = ["heading_error_rms_rad", "electrical_energy_J"]
    [overrides]
    "simulation.duration" = 0.05
    [design]
    kind = "grid"
    [inputs]
    "control.gains.K_p31" = [5.0, 10.0, 20.0]

The full layout is documented in ``docs/studies.md``.
"""

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from pydantic import BaseModel

from mtbsim.app.config.loading import ConfigError, load_scenario
from mtbsim.model.scenario import Scenario
from mtbsim.model.units import DIMENSIONS, to_si, to_unit, udunits

DESIGNS = ("grid", "random", "lhs", "sobol", "morris")
"""Design kinds: full factorial, Monte Carlo, Latin hypercube, Saltelli (Sobol), Morris."""

DISTRIBUTIONS = ("uniform", "loguniform", "normal", "lognormal", "truncnormal")
"""Distributions of a varied input."""

SI_UNITS = {name: udunits(dimension.unit) for name, dimension in DIMENSIONS.items()}
"""The SI unit written for each dimension of :mod:`mtbsim.model.units`, in UDUNITS
spelling (``A m2``, ``rad s-1``) as in ``result.nc``."""

_TOP_KEYS = {"name", "description", "scenario", "metrics", "overrides", "design", "inputs",
             "output", "run", "uncertainty", "tune"}
_DESIGN_KEYS = {"kind", "samples", "seed", "levels", "second_order"}
_INPUT_KEYS = {"distribution", "low", "high", "mean", "std", "median", "sigma", "relative"}
_DIST_PARAMS = {
    "uniform": {"low", "high"}, "loguniform": {"low", "high"}, "normal": {"mean", "std"},
    "lognormal": {"median", "sigma"}, "truncnormal": {"mean", "std", "low", "high"},
}
_OUTPUT_KEYS = {"series"}
_RUN_KEYS = {"batch"}
_TUNE_KEYS = {"objectives", "trials", "population", "seed", "references", "sampler"}
_INDEX = re.compile(r"^(.*)\[(\d+)\]$")


@dataclass(frozen=True)
class Distribution:
    """The distribution of one varied input, in SI (or as a factor if ``relative``).

    ``ppf`` maps a unit-interval sample to a value (inverse CDF), so that every design
    samples the unit hypercube and transforms it.
    """

    kind: str
    params: dict
    relative: bool = False

    @property
    def bounded(self) -> bool:
        """True if the support is a finite interval (required by Morris)."""
        return self.kind in ("uniform", "loguniform", "truncnormal")

    @property
    def bounds(self) -> tuple[float, float]:
        """Support (uniform, log-uniform, truncated normal) or the 0.1 % / 99.9 %
        quantiles (normal, log-normal)."""
        if self.bounded:
            return self.params["low"], self.params["high"]
        return float(self.ppf(1e-3)), float(self.ppf(1 - 1e-3))

    def ppf(self, u):
        """Inverse cumulative distribution at ``u`` in [0, 1] (array or float)."""
        from scipy import stats

        p = self.params
        if self.kind == "uniform":
            return p["low"] + u * (p["high"] - p["low"])
        if self.kind == "loguniform":
            return p["low"] * (p["high"] / p["low"]) ** u
        if self.kind == "normal":
            return stats.norm.ppf(u, loc=p["mean"], scale=p["std"])
        if self.kind == "lognormal":
            return p["median"] * math.e ** (p["sigma"] * stats.norm.ppf(u))
        a = (p["low"] - p["mean"]) / p["std"]
        b = (p["high"] - p["mean"]) / p["std"]
        return stats.truncnorm.ppf(u, a, b, loc=p["mean"], scale=p["std"])


@dataclass(frozen=True)
class Input:
    """One varied input: the dotted key (``[i]`` picks a vector component), its SI unit,
    its base value in the scenario and its grid values or distribution."""

    key: str
    unit: str
    base: object
    values: tuple | None = None
    distribution: Distribution | None = None

    def value(self, u: float) -> float:
        """The SI value of this input at unit-interval sample ``u``."""
        x = float(self.distribution.ppf(u))
        return x * self.base if self.distribution.relative else x


@dataclass(frozen=True)
class Tune:
    """The ``[tune]`` table: objectives to minimise and the optimiser's settings."""

    objectives: tuple[str, ...] = ("heading_error_rms_rad", "electrical_energy_J")
    trials: int = 100
    population: int = 50
    seed: int = 0
    references: tuple[str, ...] = ()
    sampler: str = "nsga2"


@dataclass(frozen=True)
class Study:
    """A validated study file. ``base`` is the resolved base scenario (None when the
    study evaluates a function in place of a simulation)."""

    name: str
    scenario: str | None
    overrides: dict
    design: str
    inputs: tuple[Input, ...]
    metrics: tuple[str, ...] = ()
    samples: int = 0
    seed: int = 0
    levels: int = 4
    second_order: bool = False
    series: bool = False
    batch: int = 1
    thresholds: dict = field(default_factory=dict)
    tune: Tune | None = None
    base: Scenario | None = None
    source: str = ""

    def scenario_for(self, point: dict) -> Scenario:
        """The scenario of one design point ``{key: SI value}`` (validated)."""
        return load_scenario(self.scenario, **self.overrides_for(point))

    def overrides_for(self, point: dict) -> dict:
        """The study's overrides plus the point's values (vector components merged)."""
        out = dict(self.overrides)
        vectors: dict = {}
        for key, value in point.items():
            match = _INDEX.match(key)
            if match:
                name, index = match.group(1), int(match.group(2))
                vec = vectors.setdefault(name, list(lookup(self.base, name)))
                vec[index] = value
            else:
                out[key] = value
        out.update({k: v for k, v in vectors.items()})
        return out


def _fail(key: str, message: str):
    raise ConfigError(f"{key}: {message}")


def _check_keys(table: dict, allowed: set, where: str) -> None:
    if not isinstance(table, dict):
        _fail(where, "expected a table")
    for key in table:
        if key not in allowed:
            _fail(f"{where}.{key}" if where else key,
                  f"unknown key (known: {', '.join(sorted(allowed))})")


def lookup(scenario: Scenario, key: str):
    """The value at a dotted key of a resolved scenario; KeyError if it has none."""
    node = scenario
    for part in key.split("."):
        if not hasattr(type(node), "model_fields") or part not in type(node).model_fields:
            raise KeyError(key)
        node = getattr(node, part)
    return node


def _dimension(scenario: Scenario, key: str) -> str | None:
    parent_key, _, name = key.rpartition(".")
    parent = lookup(scenario, parent_key) if parent_key else scenario
    extra = type(parent).model_fields[name].json_schema_extra
    if extra is None:
        for meta in type(parent).model_fields[name].metadata:
            extra = getattr(meta, "json_schema_extra", None) or extra
    return (extra or {}).get("dimension")


def resolve_key(base: Scenario, key: str, scenario_name: str) -> tuple[object, str]:
    """Base value and SI unit of a varied key; ConfigError if the scenario lacks it."""
    match = _INDEX.match(key)
    name, index = (match.group(1), int(match.group(2))) if match else (key, None)
    try:
        value = lookup(base, name)
        dim = _dimension(base, name)
    except KeyError:
        _fail(f"inputs.{key}", f"not a key of scenario {scenario_name!r}")
    if index is not None:
        if not isinstance(value, tuple) or index >= len(value):
            _fail(f"inputs.{key}", f"{name} has no component {index}")
        value = value[index]
    elif isinstance(value, tuple | dict | BaseModel):
        _fail(f"inputs.{key}", "is a table or a vector; vary one of its values "
              "(a vector component as key[i])")
    return value, SI_UNITS.get(dim, "1") if dim else "1"


def key_unit(scenario: Scenario, key: str) -> str:
    """The SI unit of a dotted scenario key (``"1"`` for a plain number)."""
    try:
        return resolve_key(scenario, key, scenario.name)[1]
    except ConfigError:
        return "1"


def _si(value, unit_dim: str | None, where: str):
    if unit_dim is None or not isinstance(value, str):
        return value
    try:
        return to_si(value, unit_dim)
    except ValueError as exc:
        _fail(where, str(exc))


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
            value):
        _fail(where, f"expected a finite number, got {value!r}")
    return float(value)


def _distribution(spec: dict, where: str) -> Distribution:
    _check_keys(spec, _INPUT_KEYS, where)
    kind = spec.get("distribution", "uniform")
    if kind not in DISTRIBUTIONS:
        _fail(f"{where}.distribution",
              f"unknown distribution {kind!r} (known: {', '.join(DISTRIBUTIONS)})")
    needed = _DIST_PARAMS[kind]
    given = set(spec) - {"distribution", "relative"}
    if given != needed:
        missing, extra = needed - given, given - needed
        what = (f"missing {', '.join(sorted(missing))}" if missing
                else f"{', '.join(sorted(extra))} not a parameter")
        _fail(where, f"{kind} distribution: {what} (needs {', '.join(sorted(needed))})")
    p = {k: _number(spec[k], f"{where}.{k}") for k in needed}
    if "low" in p and not p["low"] < p["high"]:
        _fail(where, f"bounds cross: low {p['low']:g} must be below high {p['high']:g}")
    if kind == "loguniform" and p["low"] <= 0:
        _fail(f"{where}.low", "a log-uniform distribution needs low > 0")
    if "std" in p and p["std"] <= 0:
        _fail(f"{where}.std", "must be > 0")
    if kind == "lognormal" and (p["sigma"] <= 0 or p["median"] <= 0):
        _fail(where, "a log-normal distribution needs median > 0 and sigma > 0")
    relative = spec.get("relative", False)
    if not isinstance(relative, bool):
        _fail(f"{where}.relative", "expected true or false")
    return Distribution(kind, p, relative)


def _inputs(table: dict, design: str, base: Scenario | None, scenario: str | None) -> tuple:
    if not isinstance(table, dict) or not table:
        _fail("inputs", "a study needs at least one varied input")
    inputs = []
    for key, spec in table.items():
        where = f"inputs.{key}"
        if base is not None:
            base_value, unit = resolve_key(base, key, scenario)
            dim = next((d for d, u in SI_UNITS.items() if u == unit), None)
        else:
            base_value, unit, dim = None, "1", None
        if design == "grid":
            if not isinstance(spec, list) or not spec:
                _fail(where, "a grid design takes a non-empty list of values")
            values = tuple(_si(v, dim, where) for v in spec)
            inputs.append(Input(key, unit, base_value, values=values))
            continue
        if isinstance(spec, list):
            _fail(where, f"a {design} design takes a distribution table, e.g. "
                  "{low = 1.0, high = 2.0}")
        inp = _random_input(key, spec, where, base_value, unit, dim)
        if design == "morris" and not inp.distribution.bounded:
            _fail(f"{where}.distribution", "Morris needs a bounded distribution "
                  "(uniform, loguniform, truncnormal)")
        inputs.append(inp)
    return tuple(inputs)


def _random_input(key, spec, where, base_value, unit, dim) -> Input:
    spec = {k: _si(v, dim, f"{where}.{k}") if k != "distribution" else v
            for k, v in spec.items()} if isinstance(spec, dict) else spec
    dist = _distribution(spec, where)
    if dist.relative and not isinstance(base_value, int | float):
        _fail(f"{where}.relative", "needs a numeric base value in the scenario")
    return Input(key, unit, base_value, distribution=dist)


def distribution_input(base: Scenario, key: str, spec, where: str,
                       value: tuple | None = None) -> Input:
    """One input drawn from a distribution table (as a study's ``[inputs]`` entry), for
    other tables that take the same syntax (``[population.vary]``).

    ``value``: ``(base value, SI unit)`` of a key that is not a scenario key (else
    looked up in ``base``). ConfigError names ``where``.
    """
    if value is None:
        base_value, unit = resolve_key(base, key, base.name)
    else:
        base_value, unit = value
    dim = next((d for d, u in SI_UNITS.items() if u == unit), None)
    return _random_input(key, spec, where, base_value, unit, dim)


def _int(table: dict, key: str, default: int, where: str, minimum: int = 1) -> int:
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        _fail(f"{where}.{key}", f"expected an integer >= {minimum}, got {value!r}")
    return value


def _strings(value, where: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        _fail(where, "expected a list of strings")
    return tuple(value)


def _tune(table: dict) -> Tune:
    _check_keys(table, _TUNE_KEYS, "tune")
    objectives = _strings(table.get("objectives", list(Tune.objectives)), "tune.objectives")
    if len(objectives) < 2:
        _fail("tune.objectives", "name two or more objectives")
    sampler = table.get("sampler", "nsga2")
    if sampler not in ("nsga2", "tpe"):
        _fail("tune.sampler", f"unknown sampler {sampler!r} (known: nsga2, tpe)")
    return Tune(objectives=objectives, trials=_int(table, "trials", 100, "tune"),
                population=_int(table, "population", 50, "tune", 2),
                seed=_int(table, "seed", 0, "tune", 0),
                references=_strings(table.get("references", []), "tune.references"),
                sampler=sampler)


def _thresholds(table: dict) -> dict:
    if not isinstance(table, dict):
        _fail("uncertainty", "expected a table")
    out = {}
    for metric, spec in table.items():
        where = f"uncertainty.{metric}"
        _check_keys(spec, {"below", "above"}, where)
        if len(spec) != 1:
            _fail(where, "give one of below, above")
        (side, value), = spec.items()
        if isinstance(value, str):  # a quantity: in the metric's SI unit
            from mtbsim.app.studies.store import metric_unit

            try:
                value = to_unit(value, metric_unit(metric))
            except ValueError as exc:
                _fail(f"{where}.{side}", str(exc))
        out[metric] = (side, _number(value, f"{where}.{side}"))
    return out


def parse_study(tree: dict, *, name: str = "study", base_dir: Path | None = None,
                with_scenario: bool = True, source: str = "") -> Study:
    """Validate a study tree (plain dicts, as read from TOML) into a :class:`Study`.

    Parameters
    ----------
    tree : dict
    name : str
        Default name (the file's stem).
    base_dir : Path, optional
        Folder that a relative scenario path is read from (the study file's folder).
    with_scenario : bool
        False for a study that evaluates a function in place of a simulation (then
        ``scenario`` and ``overrides`` are not used and the inputs are not checked
        against a scenario).

    Raises
    ------
    ConfigError
        Naming the offending key.
    """
    _check_keys(tree, _TOP_KEYS, "")
    design_table = tree.get("design", {})
    _check_keys(design_table, _DESIGN_KEYS, "design")
    design = design_table.get("kind", "random" if "tune" in tree else "grid")
    if design not in DESIGNS:
        _fail("design.kind", f"unknown design {design!r} (known: {', '.join(DESIGNS)})")
    scenario, base, overrides = None, None, tree.get("overrides", {})
    if not isinstance(overrides, dict):
        _fail("overrides", "expected a table of dotted keys")
    if with_scenario:
        if "scenario" not in tree:
            _fail("scenario", "missing required key (a preset name or a scenario file)")
        scenario = tree["scenario"]
        if not isinstance(scenario, str):
            _fail("scenario", "expected a preset name or a file path")
        if scenario.endswith(".toml") and base_dir is not None:
            scenario = str((base_dir / scenario).resolve()) if not Path(
                scenario).is_absolute() else scenario
        try:
            base = load_scenario(scenario, **overrides)
        except ConfigError as exc:
            raise ConfigError(f"overrides: {exc}" if overrides else str(exc)) from None
    inputs = _inputs(tree.get("inputs", {}), design, base, scenario)
    samples_default = {"grid": 0, "random": 100, "lhs": 100, "sobol": 64, "morris": 10}
    samples = _int(design_table, "samples", samples_default[design] or 1, "design")
    if design == "sobol" and samples & (samples - 1):
        _fail("design.samples", f"a Sobol design needs a power of two, got {samples}")
    levels = _int(design_table, "levels", 4, "design", 2)
    second = design_table.get("second_order", False)
    if not isinstance(second, bool):
        _fail("design.second_order", "expected true or false")
    output = tree.get("output", {})
    _check_keys(output, _OUTPUT_KEYS, "output")
    series = output.get("series", False)
    if not isinstance(series, bool):
        _fail("output.series", "expected true or false")
    run = tree.get("run", {})
    _check_keys(run, _RUN_KEYS, "run")
    metrics = _strings(tree.get("metrics", []), "metrics")
    study_name = tree.get("name", name)
    if not isinstance(study_name, str) or not study_name:
        _fail("name", "expected a non-empty string")
    return Study(
        name=study_name, scenario=scenario, overrides=dict(overrides), design=design,
        inputs=inputs, metrics=metrics, samples=samples,
        seed=_int(design_table, "seed", 0, "design", 0), levels=levels,
        second_order=second, series=series, batch=_int(run, "batch", 1, "run"),
        thresholds=_thresholds(tree.get("uncertainty", {})),
        tune=_tune(tree["tune"]) if "tune" in tree else None, base=base, source=source)


PACKAGED = Path(__file__).resolve().parents[2] / "studies"
"""The named studies that ship with mtbsim (``mtbsim study paper-i-sobol``)."""


def study_names() -> list[str]:
    """The names of the packaged studies (:data:`PACKAGED`)."""
    return sorted(p.stem for p in PACKAGED.glob("*.toml"))


def load_study(path: str | Path, *, with_scenario: bool = True) -> Study:
    """Read and validate a study file (TOML), or a packaged study given by its name
    (:func:`study_names`, when no such file exists); see :func:`parse_study`."""
    path = Path(path)
    if not path.is_file() and path.name == str(path) and path.stem in study_names():
        path = PACKAGED / f"{path.stem}.toml"
    if not path.is_file():
        raise ConfigError(f"study file not found: {path} (packaged studies: "
                          f"{', '.join(study_names())})")
    text = path.read_text(encoding="utf-8")
    try:
        tree = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML: {exc}") from None
    return parse_study(tree, name=path.stem, base_dir=path.parent,
                       with_scenario=with_scenario, source=text)
