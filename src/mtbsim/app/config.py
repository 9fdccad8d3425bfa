"""Scenario loading: presets and TOML files, species defaults, overrides, validation.

Every problem surfaces as a :class:`ConfigError` whose message names the offending
key, so the CLI can print one line and exit with status 2.
"""

import copy
import tomllib
from importlib import resources
from pathlib import Path

import tomli_w
from pydantic import ValidationError

from mtbsim.model.arm_params import GAIN_SETS, Gains
from mtbsim.model.scenario import Scenario
from mtbsim.model.species import SPECIES


class ConfigError(ValueError):
    """A scenario that cannot be loaded; the message names the key and the problem."""


def preset_names() -> list[str]:
    """Names of the scenario presets shipped with the package."""
    files = resources.files("mtbsim").joinpath("scenarios").iterdir()
    return sorted(f.name.removesuffix(".toml") for f in files if f.name.endswith(".toml"))


def _read_toml(name_or_path: str | Path) -> dict:
    path = Path(name_or_path)
    if str(name_or_path) in preset_names():
        text = resources.files("mtbsim").joinpath("scenarios", f"{name_or_path}.toml")
        text = text.read_text(encoding="utf-8")
    elif path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ConfigError(f"scenario file not found: {path}")
        text = path.read_text(encoding="utf-8")
    else:
        raise ConfigError(f"unknown scenario {str(name_or_path)!r}: not a preset "
                          f"({', '.join(preset_names())}) nor a .toml file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{name_or_path}: invalid TOML: {exc}") from None


def _set_dotted(tree: dict, key: str, value) -> None:
    parts = key.split(".")
    node = tree
    for part in parts[:-1]:
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(f"{key}: {part!r} is not a table")
        node = child
    node[parts[-1]] = value


def parse_assignment(text: str) -> tuple[str, object]:
    """Parse a ``key=value`` override; the value is read as TOML, else as a string."""
    if "=" not in text:
        raise ConfigError(f"override {text!r} is not of the form key=value")
    key, raw = (s.strip() for s in text.split("=", 1))
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def _apply_species(tree: dict) -> None:
    swimmer = tree.get("swimmer")
    if not isinstance(swimmer, dict):
        raise ConfigError("swimmer: missing table [swimmer]")
    species = swimmer.get("species", "custom")
    if species == "custom":
        return
    if species not in SPECIES:
        raise ConfigError(f"swimmer.species: unknown species {species!r} "
                          f"(known: {', '.join(SPECIES)}, custom)")
    tree["swimmer"] = {**SPECIES[species], **swimmer}


_REFERENCE_TAGS = ("time", "path", "target")
"""Tags of the ``control.reference`` union (``model.arm_params.AnyReference``), left out
of an error's key."""


def _key(loc) -> str:
    parts = [str(p) for p in loc if not str(p).startswith(("function-", "tagged"))]
    if parts[:2] == ["control", "reference"] and len(parts) > 2 \
            and parts[2] in _REFERENCE_TAGS:
        del parts[2]
    return ".".join(parts)


def _message(exc: ValidationError) -> str:
    err = exc.errors()[0]
    loc = _key(err["loc"])
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "extra_forbidden":
        msg = "unknown key"
    elif err["type"] == "missing":
        msg = "missing required key"
    return f"{loc}: {msg}" if loc else msg


def build_scenario(tree: dict) -> Scenario:
    """Validate a scenario tree (plain dicts) into a :class:`Scenario`."""
    tree = copy.deepcopy(tree)
    _apply_species(tree)
    try:
        return Scenario.model_validate(tree)
    except ValidationError as exc:
        raise ConfigError(_message(exc)) from None


def _expand_gain_set(tree: dict) -> None:
    """A named gain set becomes the table of its eleven values, so that an override
    such as ``control.gains.K_p31`` can change one of them."""
    control = tree.get("control")
    if isinstance(control, dict) and isinstance(control.get("gains"), str):
        name = control["gains"]
        if name in GAIN_SETS:
            control["gains"] = dict(zip(Gains.model_fields, GAIN_SETS[name], strict=True))


def load_scenario(name_or_path: str | Path, **overrides) -> Scenario:
    """Load a preset or TOML scenario, apply overrides and validate it.

    Parameters
    ----------
    name_or_path : str or Path
        A preset name (see :func:`preset_names`) or a path to a TOML file.
    **overrides
        Dotted keys with values, e.g. ``**{"simulation.duration": 2.0}``; a plain
        keyword such as ``name="x"`` sets a top-level key.

    Raises
    ------
    ConfigError
        With a message naming the offending key.
    """
    tree = _read_toml(name_or_path)
    _expand_gain_set(tree)
    for key, value in overrides.items():
        _set_dotted(tree, key, value)
    return build_scenario(tree)


def scenario_to_toml(scenario: Scenario) -> str:
    """The resolved scenario (all values in SI) as TOML text, loadable again."""
    return tomli_w.dumps(scenario.model_dump(mode="json", exclude_none=True))
