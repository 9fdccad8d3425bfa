"""Scenario loading: presets, units at the boundary, and one-line errors naming the key."""

import pytest

from mtbsim.app.config.loading import ConfigError, load_scenario, preset_names, scenario_to_toml
from mtbsim.model.units import to_si


def test_presets_are_listed_and_load():
    names = preset_names()
    for name in ("msr1-bulk", "msr1-wall", "msr1-uturn"):
        assert name in names
        assert load_scenario(name).name == name


def test_units_are_converted_once_to_si():
    assert to_si("2 cm", "length") == pytest.approx(0.02)
    assert to_si("1.73 mH", "inductance") == pytest.approx(1.73e-3)
    assert to_si("135 g cm2", "moment_of_inertia") == pytest.approx(135e-7)
    assert to_si("90 deg", "angle") == pytest.approx(1.5707963267948966)
    assert to_si(3, "length") == 3.0
    sc = load_scenario("msr1-wall", **{"swimmer.head_semi_minor": "0.3 um"})
    assert sc.swimmer.head_semi_minor == pytest.approx(0.3e-6)


def test_species_defaults_fill_the_swimmer():
    sc = load_scenario("msr1-bulk")
    assert sc.swimmer.magnetic_moment == pytest.approx(2.0e-16)  # Reufer et al. 2014
    assert sc.swimmer.head_semi_minor == pytest.approx(0.31e-6)  # paper: 0.62 um


def test_resolved_scenario_round_trips(tmp_path):
    sc = load_scenario("msr1-uturn")
    path = tmp_path / "s.toml"
    path.write_text(scenario_to_toml(sc))
    assert load_scenario(path) == sc


@pytest.mark.parametrize(
    ("overrides", "key", "words"),
    [
        ({"swimmer.colour": "red"}, "swimmer.colour", "unknown key"),
        ({"simulation.duration": "long"}, "simulation.duration", "cannot read"),
        ({"simulation.duration": -1.0}, "simulation.duration", "greater than 0"),
        ({"swimmer.magnetic_moment": 0.0}, "swimmer.magnetic_moment", "greater than 0"),
        ({"fluid.viscosity": "1 cm"}, "fluid.viscosity", "length"),
        ({"swimmer.tail_segments": "many"}, "swimmer.tail_segments", "integer"),
        ({"swimmer.species": "ecoli"}, "swimmer.species", "unknown species"),
        ({"wall.enabled": "maybe"}, "wall.enabled", "boolean"),
    ],
)
def test_bad_input_names_the_key(overrides, key, words):
    with pytest.raises(ConfigError) as info:
        load_scenario("msr1-wall", **overrides)
    message = str(info.value)
    assert message.startswith(key)
    assert words in message
    assert "\n" not in message


def test_missing_file_and_unknown_preset(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_scenario(tmp_path / "nope.toml")
    with pytest.raises(ConfigError, match="unknown scenario"):
        load_scenario("no-such-preset")


def test_invalid_toml_is_one_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[swimmer\n")
    with pytest.raises(ConfigError, match="invalid TOML"):
        load_scenario(path)


def test_one_gain_of_a_named_set_can_be_overridden():
    sc = load_scenario("paper-i", **{"control.gains.K_p31": 10.0})
    assert sc.control.gains.K_p31 == 10.0
    assert sc.control.gains.K_p32 == pytest.approx(14.8509)  # the rest of set (i)


def test_every_species_default_names_its_source():
    from mtbsim.model.species import SOURCES, SPECIES
    from mtbsim.model.swimmer_params import Swimmer

    for species, values in SPECIES.items():
        assert set(values) == set(SOURCES[species])
        assert all(len(SOURCES[species][k]) > 10 for k in values)
        Swimmer(species=species, **values)  # a complete, valid parameter set
