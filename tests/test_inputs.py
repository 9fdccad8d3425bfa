"""Input trust: non-physical values, inapplicable keys, the time grid and one source of
defaults (issue 7). Every refusal is one ConfigError line that names the key."""

import copy
import math
import re

import pytest

from mtbsim.app.cli.main import main
from mtbsim.app.config.loading import ConfigError, load_scenario, scenario_to_toml

KEY_FIRST = re.compile(r"^[A-Za-z_]\w*(\.\w+)*: ")

# scenarios that together hold every record (and every reference and field kind)
BASES = {
    "closed-loop sine": ("paper-i", {}),
    "closed-loop step": ("paper-i", {"control.reference": {"kind": "step", "time": 0.1,
                                                           "value": 0.1}}),
    "closed-loop ramp": ("paper-i", {"control.reference": {"kind": "ramp", "time": 0.1,
                                                           "rate": 0.1, "final": 0.2}}),
    "closed-loop table": ("paper-i", {"control.reference": {
        "kind": "table", "times": [0.0, 1.0], "angles": [0.0, 0.1]}}),
    "uniform field": ("msr1-uturn", {}),
    "rotating field": ("msr1-bulk", {"field": {"kind": "rotating", "magnitude": 1e-3,
                                               "rate": 1.0}}),
    "fixed magnet": ("msr1-wall", {"field": {"kind": "magnet", "centre": [0.0, 0.0, 0.03]}}),
}


def _refusal(name, **overrides) -> str:
    with pytest.raises(ConfigError) as info:
        load_scenario(name, **overrides)
    message = str(info.value)
    assert "\n" not in message and KEY_FIRST.match(message), message
    return message


def _float_leaves(tree, prefix=""):
    """Dotted keys of every float (or float in a list) of a resolved tree."""
    for key, value in tree.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from _float_leaves(value, path + ".")
        elif isinstance(value, float):
            yield path, None
        elif isinstance(value, list) and value:
            first = value[0][0] if isinstance(value[0], list) else value[0]
            if isinstance(first, float):
                yield path, value


def _with_nan(value, bad):
    if value is None:
        return bad
    value = [list(v) if isinstance(v, list) else v for v in value]
    if isinstance(value[0], list):
        value[0][0] = bad
    else:
        value[0] = bad
    return value


@pytest.mark.parametrize("base", BASES)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_every_float_of_every_record_must_be_finite(base, bad):
    """NaN or an infinity in any float key (gear_ratio, damping_ratio, tau_max, a
    direction component, ...) is refused naming that key, not blamed on simulation.dt."""
    name, overrides = BASES[base]
    tree = load_scenario(name, **copy.deepcopy(overrides)).model_dump(mode="json")
    leaves = list(_float_leaves(tree))
    assert len(leaves) > 20
    for key, value in leaves:
        message = _refusal(name, **copy.deepcopy(overrides), **{key: _with_nan(value, bad)})
        assert message.startswith(key), (key, message)


@pytest.mark.parametrize(
    ("name", "overrides", "key", "words"),
    [
        # the magnet cuts through the wall (8617 A on the old code)
        ("paper-i", {"arm.magnet_height": "5 mm"}, "arm.magnet_height", "lowest point"),
        ("paper-i", {"arm.magnet_height": "1 cm"}, "arm.magnet_height", "lowest point"),
        ("paper-i", {"arm.magnet.dimension": [0.02, 0.02, 0.0]}, "arm.magnet.dimension",
         "greater than 0"),
        ("paper-i", {"arm.magnet.dimension": [-0.02, 0.02, 0.02]}, "arm.magnet.dimension",
         "greater than 0"),
        ("paper-i", {"arm.magnet.direction": [0.0, 0.0, 0.0]}, "arm.magnet.direction",
         "zero vector"),
        ("paper-i", {"arm.motor.gear_ratio": 0.0}, "arm.motor.gear_ratio", "greater than 0"),
        ("paper-i", {"arm.motor.gear_ratio": -66.0}, "arm.motor.gear_ratio", "greater than"),
        ("paper-i", {"arm.motor.gear_ratio": True}, "arm.motor.gear_ratio", "number"),
        ("paper-i", {"arm.limits.damping_ratio": 0.0}, "arm.limits.damping_ratio",
         "greater than 0"),
        ("paper-i", {"arm.limits.poisson_ratio": 0.5}, "arm.limits.poisson_ratio", "less"),
        ("paper-i", {"control.tau_max": math.inf}, "control.tau_max", "finite"),
        ("paper-i", {"control.tau_max": 0.0}, "control.tau_max", "greater than 0"),
        ("paper-i", {"simulation.seed": -1}, "simulation.seed", "greater than"),
        # the cell inside the wall, a wall above the cell, a head pitched into it
        ("msr1-wall", {"initial.position": [0.0, 0.0, 0.1e-6]}, "initial.position", "wall"),
        ("paper-i", {"wall.height": 1e-6}, "initial.position", "below the wall"),
        ("paper-i", {"initial.pitch": "-30 deg"}, "initial.position", "lowest point"),
        # a fixed magnet through the wall, or around the cell
        ("msr1-wall", {"field": {"kind": "magnet", "centre": [0.05, 0.0, 0.005]}},
         "field.centre", "cuts through the wall"),
        ("msr1-bulk", {"field": {"kind": "magnet", "centre": [0.0, 0.0, 0.005]}},
         "field.centre", "outside the magnet"),
        ("msr1-wall", {"field": {"kind": "magnet", "centre": [0.0, 0.0, 0.03],
                                 "magnet": {"dimension": [0.02, 0.02, -0.02]}}},
         "field.magnet.dimension", "greater than 0"),
    ],
)
def test_non_physical_input_is_refused_naming_the_key(name, overrides, key, words):
    message = _refusal(name, **overrides)
    assert message.startswith(key), message
    assert words in message, message


def test_the_geometric_limits_themselves_are_allowed():
    """The checks refuse only what is impossible: a head touching the wall, a magnet
    whose face is a centimetre above the cell, a fixed magnet under the wall."""
    load_scenario("msr1-wall", **{"initial.position": [0.0, 0.0, 0.31e-6]})
    load_scenario("paper-i", **{"arm.magnet_height": "2.1 cm"})
    load_scenario("msr1-wall", **{"field": {"kind": "magnet", "centre": [0.0, 0.0, -0.02]}})
    load_scenario("msr1-bulk", **{"initial.pitch": "-80 deg"})  # no wall


@pytest.mark.parametrize("command", ["validate", "run"])
def test_validate_and_run_refuse_a_magnet_through_the_wall(command, tmp_path, capsys):
    args = [command, "paper-i", "--set", 'arm.magnet_height="5 mm"']
    args += ["--out", str(tmp_path / "out"), "--no-figures"] if command == "run" else []
    assert main(args) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mtbsim: error: arm.magnet_height:")
    assert captured.out == ""
    assert not (tmp_path / "out").exists()


# -- keys that do not apply ---------------------------------------------------------

def test_a_key_of_another_reference_kind_is_an_error_listing_the_valid_ones():
    message = _refusal("paper-i", **{"control.reference": {"kind": "step", "value": 0.5,
                                                           "amplitude": 0.1}})
    assert message.startswith("control.reference.amplitude: unknown key for kind 'step'")
    assert "(valid: kind, time, value)" in message
    message = _refusal("paper-i", **{"control.reference.kind": "spline"})
    assert message.startswith("control.reference.kind: unknown kind 'spline'")


def test_switching_the_preset_reference_kind_by_override_works():
    """The paper presets take the default (the paper's sine), so an override can switch
    the kind without the sine's keys getting in the way."""
    sc = load_scenario("paper-i", **{"control.reference.kind": "step",
                                     "control.reference.value": "45 deg"})
    assert sc.control.reference.kind == "step"
    assert sc.control.reference.value == pytest.approx(math.pi / 4)


def test_validate_prints_only_the_keys_of_the_reference_kind(capsys):
    assert main(["validate", "paper-i", "--set", 'control.reference.kind="step"',
                 "--set", "control.reference.value=0.5"]) == 0
    out = capsys.readouterr().out
    table = out[out.index("[control.reference]"):]
    table = table[:table.find("\n[", 1)] if "\n[" in table[1:] else table
    assert "value = 0.5" in table
    for other in ("amplitude", "frequency", "rate", "times", "angles"):
        assert other not in table


def test_arm_and_control_apply_only_in_closed_loop(capsys):
    """The swimmer alone has no arm: its keys are errors, and validate leaves it out."""
    message = _refusal("msr1-wall", **{"arm.magnet_height": "3 cm"})
    assert message.startswith('arm: applies only with mode = "closed-loop"')
    message = _refusal("paper-i", mode="swimmer")
    assert message.startswith("control: applies only")
    assert main(["validate", "msr1-wall"]) == 0
    assert "[arm" not in capsys.readouterr().out
    assert load_scenario("paper-i").arm.rotor_inertia is True


def test_a_ramp_that_never_reaches_its_final_angle_is_refused():
    message = _refusal("paper-i", **{"control.reference": {"kind": "ramp", "rate": -0.1,
                                                           "final": 0.2}})
    assert message.startswith("control.reference.final:")


def test_changing_the_species_of_a_resolved_file_is_refused(tmp_path):
    resolved = scenario_to_toml(load_scenario("paper-i", **{"swimmer.tail_rate": 600.0}))
    path = tmp_path / "s.toml"
    path.write_text(resolved.replace('species = "msr1"', 'species = "amb1"'))
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert str(info.value).startswith("swimmer.species_values.head_semi_minor:")
    # made explicit: without the recorded values the new species' values are taken,
    # and the override stays an override
    text = path.read_text()
    start = text.index("[swimmer.species_values]")
    path.write_text(text[:start] + text[text.index("\n[", start + 1) + 1:])
    sc = load_scenario(path)
    assert sc.swimmer.head_semi_minor == pytest.approx(0.25e-6)  # AMB-1
    assert sc.swimmer.tail_rate == 600.0


# -- the time grid ------------------------------------------------------------------

@pytest.mark.parametrize(
    ("name", "overrides", "key"),
    [
        ("msr1-wall", {"simulation.duration": 0.0013}, "simulation.duration"),
        ("msr1-wall", {"simulation.duration": 1.0007}, "simulation.duration"),
        ("paper-i", {"simulation.duration": 1.0007}, "simulation.duration"),
        ("msr1-wall", {"simulation.output_interval": 2.0, "simulation.duration": 1.0},
         "simulation.output_interval"),
        ("msr1-wall", {"simulation.output_interval": 1.1e-3}, "simulation.output_interval"),
        ("msr1-wall", {"simulation.dt": 2e-3}, "simulation.dt"),
        # the step must resolve the flagellum's rotation (0.2 rad per step by default)
        ("msr1-wall", {"swimmer.tail_rate": 2500.0}, "simulation.dt"),
    ],
)
def test_a_duration_off_the_time_grid_is_refused(name, overrides, key):
    message = _refusal(name, **overrides)
    assert message.startswith(key + ":"), message


def test_an_output_interval_longer_than_the_run_exits_2(capsys, tmp_path):
    """The old code ended in a ZeroDivisionError traceback."""
    assert main(["run", "msr1-wall", "--set", "simulation.output_interval=2",
                 "--duration", "1", "--out", str(tmp_path), "--no-figures"]) == 2
    assert "simulation.output_interval" in capsys.readouterr().err


def test_the_run_ends_at_the_requested_time():
    import mtbsim

    result = mtbsim.simulate(load_scenario("msr1-wall", **{"simulation.duration": 0.013}))
    assert float(result.dataset.time[-1]) == pytest.approx(0.013, rel=1e-12)
    assert result.metrics["simulated_time_s"] == pytest.approx(0.013, rel=1e-12)


# -- one source of defaults ---------------------------------------------------------

@pytest.mark.parametrize(
    ("preset", "extra"),
    [
        ("paper-i", ""),
        ("paper-ii", ""),
        ("paper-i-literal", '[arm]\nrotor_inertia = false\n[control]\ngains = "paper-i"\n'
                            'sample_time = "1 us"\n[simulation]\ndt = "100 us"\n'),
    ],
)
def test_a_scenario_written_from_the_docs_is_the_paper_preset(tmp_path, preset, extra):
    """mode, species and gains as the README says give the same model as the preset (the
    old defaults gave the literal model without rotor inertia at a 200 us step, yaw PWM
    active 99.99 % of the time); the literal model only when asked for."""
    gains = "paper-ii" if preset == "paper-ii" else "paper-i"
    text = ('mode = "closed-loop"\n[swimmer]\nspecies = "msr1"\n'
            + (extra or f'[control]\ngains = "{gains}"\n'))
    path = tmp_path / "mine.toml"
    path.write_text(text)
    mine = load_scenario(path).model_dump()
    reference = load_scenario(preset).model_dump()
    for key in ("name", "description"):
        mine.pop(key), reference.pop(key)
    reference["simulation"]["duration"] = mine["simulation"]["duration"]
    assert mine == reference
    assert mine["arm"]["rotor_inertia"] is (preset != "paper-i-literal")
    assert mine["simulation"]["dt"] == (1e-4 if extra else 2.5e-4)


def test_the_literal_model_only_when_asked():
    literal = load_scenario("paper-i-literal")
    assert literal.arm.rotor_inertia is False
    assert literal.control.sample_time == pytest.approx(1e-6)
    assert load_scenario("paper-ii").arm.rotor_inertia is True


def test_a_quantity_with_a_unit_is_the_float_of_its_number():
    """"50 us" is 5e-5 exactly (the old 50 * 1e-6 was an ulp off the default 5e-5)."""
    from mtbsim.model.units import to_si

    assert to_si("50 us", "time") == 5e-5
    assert to_si("100 us", "time") == 1e-4
    assert to_si("0.62 um", "length") == 0.62e-6
    assert to_si("121 rpm", "frequency") == 121 / 60
