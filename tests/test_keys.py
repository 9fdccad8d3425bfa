"""The key reference (`mtbsim keys`, docs/scenario.md) and the key errors."""

import re
from pathlib import Path

import pytest

from mtbsim.app.cli.main import main
from mtbsim.app.config.keys import as_markdown
from mtbsim.app.config.loading import ConfigError, build_scenario, load_scenario
from mtbsim.model.scenario import Scenario

DOC = Path(__file__).parents[1] / "docs" / "scenario.md"


def _is_table(prop: dict) -> bool:
    options = prop.get("anyOf", prop.get("oneOf", [prop]))
    return any("$ref" in o for o in options)


def _schema_keys():
    """(key, is a table) of every record field, from pydantic's JSON schema."""
    schema = Scenario.model_json_schema()
    models = [schema, *schema["$defs"].values()]
    return [(k, _is_table(p)) for m in models for k, p in m.get("properties", {}).items()]


def test_docs_scenario_md_is_current():
    assert DOC.read_text(encoding="utf-8") == as_markdown(), (
        "docs/scenario.md is stale: python -m mtbsim.app.config.keys > docs/scenario.md")


def test_every_record_key_is_in_the_reference(capsys):
    assert main(["keys"]) == 0
    text = capsys.readouterr().out
    doc = DOC.read_text(encoding="utf-8")
    keys = _schema_keys()
    assert len(keys) > 80
    for key, table in keys:
        if table:
            assert re.search(rf"\[(\w+\.)*{key}\]", text), key
            assert re.search(rf"## \[(\w+\.)*{key}\]", doc), key
        else:
            assert f"  {key} = " in text, key
            assert f"| `{key}` |" in doc, key


def test_keys_of_one_section_show_unit_default_and_source(capsys):
    assert main(["keys", "arm.motor"]) == 0
    text = capsys.readouterr().out
    assert "[arm.motor]" in text and "[arm.limits]" not in text
    assert "resistance = 3.61    (quantity in Ohm, > 0)" in text and "maxon" in text
    assert main(["keys", "arm.mottor"]) == 2
    assert "did you mean 'arm.motor'" in capsys.readouterr().err


def test_an_unknown_key_lists_the_valid_keys_and_a_close_match():
    with pytest.raises(ConfigError) as info:
        load_scenario("msr1-wall", **{"swimmer.tail_rat": "130 Hz"})
    message = str(info.value)
    assert message.startswith("swimmer.tail_rat: unknown key")
    assert "did you mean 'tail_rate'" in message
    assert "head_semi_minor" in message and "\n" not in message


def test_an_unknown_key_in_a_tagged_table_names_it_as_written():
    with pytest.raises(ConfigError, match=r"^field\.vectorz: .*'vectors'.*kind, times, vectors"):
        load_scenario("msr1-uturn", **{"field.vectorz": []})


def test_every_missing_key_is_listed_at_once():
    with pytest.raises(ConfigError) as info:
        build_scenario({"swimmer": {"head_semi_major": 1e-6}})
    message = str(info.value)
    for key in ("head_semi_minor", "density", "magnetic_moment", "tail_rate"):
        assert f"swimmer.{key}" in message
    assert "swimmer.head_semi_major" not in message


def test_an_error_in_a_tagged_table_is_named_without_the_tag():
    with pytest.raises(ConfigError, match=r"^field\.times: must start at 0"):  # no .uniform
        load_scenario("msr1-uturn", **{"field.times": [1.0, 3.0]})


UNIT_WORDS = re.compile(r"\b1/\(|\bm\^2|\brad\^2|\b1/J\b|\bA s/rad\b|\b1/m\b|\bs/m\b")


def _rows():
    """(key, unit, description) of every row of docs/scenario.md's key tables."""
    rows = re.findall(r"^\| `([^`]+)` \| [^|]* \| ([^|]*) \| [^|]* \| (.*) \|$",
                      as_markdown(), re.M)
    assert len(rows) > 80
    return rows


def test_no_dimensional_key_is_listed_as_a_pure_number():
    """Issue 21: reward weights, Kalman noise densities and gains showed unit "1"
    although their values are dimensional (their descriptions named the units)."""
    offenders = [k for k, unit, text in _rows() if unit.strip() == "1" and UNIT_WORDS.search(text)]
    assert not offenders, offenders


@pytest.mark.parametrize(("key", "unit", "given", "si"), [
    ("control.reward.heading", "1/(rad^2 s)", "2 1/(rad^2 s)", 2.0),
    ("control.reward.position", "1/(m^2 s)", "1 1/(um^2 s)", 1e12),
    ("control.reward.energy", "1/J", "1 1/kJ", 1e-3),
    ("sensing.kalman_acceleration_psd", "m^2/s^3", "1 um^2/s^3", 1e-12),
    ("sensing.kalman_heading_psd", "rad^2/s", "2 rad^2/s", 2.0),
    ("control.gains.K_p31", "1/s", "3 1/s", 3.0),
    ("control.gains.K_p32", "A s/rad", "2 mA s/rad", 2e-3),
    ("control.gains.K_ia32", "s/rad", "1 s/rad", 1.0),
    ("control.gains.K_p33", "1/A", "1 1/mA", 1e3),
    ("control.gains.K_px", "1/m", "1 1/mm", 1e3),
    ("control.gains.K_dy", "s/m", "1 s/mm", 1e3)])
def test_dimensional_keys_carry_their_unit_and_accept_one(key, unit, given, si):
    units = {k: u.strip() for k, u, _ in _rows()}
    assert units[key.rsplit(".", 1)[1]] == unit
    scenario = load_scenario("paper-i", **{key: given})
    value = scenario
    for part in key.split("."):
        value = getattr(value, part)
    assert value == pytest.approx(si, rel=1e-12)
