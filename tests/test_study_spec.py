"""Study files: validation before any run (one-line errors, exit 2) and the designs."""

import math

import numpy as np
import pytest

from mtbsim.app.cli.main import main
from mtbsim.app.config.loading import ConfigError
from mtbsim.app.studies.designs import points, unit_samples
from mtbsim.app.studies.spec import parse_study

SMALL = {
    "scenario": "paper-i",
    "metrics": ["heading_error_rms_rad", "electrical_energy_J"],
    "overrides": {"simulation.duration": 0.005},
    "design": {"kind": "grid"},
    "inputs": {"control.gains.K_p31": [5.0, 10.0, 20.0]},
}


def _with(**changes):
    tree = {k: (dict(v) if isinstance(v, dict) else v) for k, v in SMALL.items()}
    for key, value in changes.items():
        table, _, name = key.rpartition("__")
        if table:
            tree[table][name] = value
        else:
            tree[name] = value
    return tree


def test_the_smallest_study_parses():
    study = parse_study(SMALL)
    assert study.design == "grid"
    assert [p["control.gains.K_p31"] for p in points(study)] == [5.0, 10.0, 20.0]


@pytest.mark.parametrize(("tree", "named"), [
    (_with(colour="red"), "colour: unknown key"),
    (_with(design__kind="factorial"), "design.kind"),
    (_with(design__sample=3), "design.sample: unknown key"),
    (_with(inputs={"swimmer.tail_speed": [1.0]}), "inputs.swimmer.tail_speed: not a key"),
    (_with(inputs={"swimmer": [1.0]}), "inputs.swimmer: is a table"),
    (_with(inputs={"initial.position[3]": [1.0]}), "inputs.initial.position[3]"),
    (_with(design__kind="random",
           inputs={"fluid.viscosity": {"distribution": "normal", "mean": 1e-3,
                                       "std": -1e-4}}), "inputs.fluid.viscosity.std"),
    (_with(design__kind="random",
           inputs={"fluid.viscosity": {"distribution": "gamma", "low": 1.0}}),
     "inputs.fluid.viscosity.distribution: unknown distribution"),
    (_with(design__kind="lhs",
           inputs={"fluid.viscosity": {"distribution": "normal", "mean": 1e-3}}),
     "inputs.fluid.viscosity: normal distribution: missing std"),
    (_with(design__kind="lhs",
           inputs={"fluid.viscosity": {"low": 2e-3, "high": 1e-3}}),
     "inputs.fluid.viscosity: bounds cross"),
    (_with(design__kind="lhs",
           inputs={"fluid.viscosity": {"distribution": "loguniform", "low": 0.0,
                                       "high": 1e-3}}), "inputs.fluid.viscosity.low"),
    (_with(design__kind="sobol", design__samples=100,
           inputs={"fluid.viscosity": {"low": 1e-3, "high": 2e-3}}), "design.samples"),
    (_with(design__kind="morris",
           inputs={"fluid.viscosity": {"distribution": "normal", "mean": 1e-3,
                                       "std": 1e-4}}), "Morris needs a bounded"),
    (_with(inputs={"fluid.viscosity": ["1 m"]}), "inputs.fluid.viscosity"),
    (_with(overrides={"simulation.duraton": 1.0}), "simulation.duraton: unknown key"),
    (_with(uncertainty={"heading_error_max_rad": {"under": 0.02}}),
     "uncertainty.heading_error_max_rad.under: unknown key"),
    (_with(tune={"objectives": ["heading_error_rms_rad"]}), "tune.objectives"),
])
def test_a_bad_study_is_one_error_naming_the_key(tree, named):
    with pytest.raises(ConfigError, match=None) as info:
        parse_study(tree)
    assert named in str(info.value)
    assert "\n" not in str(info.value)


def _write(tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(("body", "named"), [
    ('[inputs]\n"control.gains.K_p31" = [1.0]\n[design]\nkind = "grid"\nextra = 1\n',
     "design.extra"),
    ('[design]\nkind = "lhs"\n[inputs]\n"fluid.viscosity" = {low = 2e-3, high = 1e-3}\n',
     "bounds cross"),
    ('[design]\nkind = "grid"\n[inputs]\n"arm.nothing" = [1.0]\n', "arm.nothing"),
    ('[design]\nkind = "grid"\n[inputs]\n"fluid.viscosity" = [-1.0]\n',
     "fluid.viscosity"),
    ('metrics = ["heading_error_typo"]\n[design]\nkind = "grid"\n[inputs]\n'
     '"control.gains.K_p31" = [1.0]\n', "metrics: unknown metric 'heading_error_typo'"),
])
def test_cli_rejects_a_bad_study_before_any_run(tmp_path, capsys, body, named):
    path = _write(tmp_path, 'scenario = "paper-i"\n' + body
                  + '[overrides]\n"simulation.duration" = 0.005\n')
    out = tmp_path / "out"
    assert main(["study", str(path), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mtbsim: error: ") and named in err
    assert err.count("\n") == 1
    assert not (out / "runs.parquet").exists()


def test_grid_is_the_full_factorial_with_values_in_si():
    study = parse_study(_with(inputs={"control.gains.K_p31": [1.0, 2.0],
                                      "initial.position[2]": ["0.6 um", "0.7 um", "1 um"]}))
    pts = points(study)
    assert len(pts) == 6
    assert {p["initial.position[2]"] for p in pts} == {0.6e-6, 0.7e-6, 1e-6}
    assert study.inputs[1].unit == "m"
    scenario = study.scenario_for(pts[-1])
    assert scenario.initial.position == (0.0, 0.0, 1e-6)
    assert scenario.control.gains.K_p31 == 2.0


def test_lhs_puts_one_sample_in_each_stratum():
    study = parse_study(_with(design={"kind": "lhs", "samples": 20, "seed": 3},
                              inputs={"fluid.viscosity": {"low": 1e-3, "high": 2e-3},
                                      "arm.magnet_height": {"low": 0.01, "high": 0.03}}))
    u = unit_samples(study)
    for column in u.T:
        assert sorted(np.floor(column * 20).astype(int)) == list(range(20))


def test_distributions_sample_what_they_say():
    moment = {"distribution": "uniform", "low": 0.7, "high": 1.3, "relative": True}
    study = parse_study(_with(design={"kind": "random", "samples": 4000, "seed": 1},
                              inputs={"swimmer.magnetic_moment": moment,
                                      "fluid.viscosity": {"distribution": "normal",
                                                          "mean": 1e-3, "std": 1e-4},
                                      "arm.magnet_height": {"distribution": "loguniform",
                                                            "low": 0.01, "high": 0.04},
                                      "swimmer.tail_rate": {"distribution": "truncnormal",
                                                            "mean": 600.0, "std": 100.0,
                                                            "low": 500.0, "high": 900.0}}))
    pts = points(study)
    base = study.base.swimmer.magnetic_moment
    m = np.array([p["swimmer.magnetic_moment"] for p in pts]) / base
    assert 0.7 <= m.min() and m.max() <= 1.3 and abs(m.mean() - 1.0) < 0.02
    v = np.array([p["fluid.viscosity"] for p in pts])
    assert abs(v.mean() - 1e-3) < 1e-5 and abs(v.std() - 1e-4) < 5e-6
    h = np.log(np.array([p["arm.magnet_height"] for p in pts]))
    assert abs(h.mean() - math.log(0.02)) < 0.03  # log-uniform: midpoint of the logs
    t = np.array([p["swimmer.tail_rate"] for p in pts])
    assert 500.0 <= t.min() and t.max() <= 900.0


def test_the_same_seed_gives_the_same_design():
    tree = _with(design={"kind": "random", "samples": 5, "seed": 7},
                 inputs={"fluid.viscosity": {"low": 1e-3, "high": 2e-3}})
    assert points(parse_study(tree)) == points(parse_study(tree))
    tree["design"]["seed"] = 8
    assert points(parse_study(tree)) != points(parse_study(_with(
        design={"kind": "random", "samples": 5, "seed": 7},
        inputs={"fluid.viscosity": {"low": 1e-3, "high": 2e-3}})))


def test_every_si_unit_written_is_the_unit_of_its_dimension():
    from mtbsim.app.studies.spec import SI_UNITS
    from mtbsim.model.units import to_si

    for dimension, unit in SI_UNITS.items():
        assert to_si(f"2 {unit}", dimension) == 2.0, (dimension, unit)


def test_every_dimension_of_a_scenario_has_its_si_unit():
    from mtbsim.app.studies.spec import SI_UNITS
    from mtbsim.model.scenario import Scenario

    def dimensions(node):
        if isinstance(node, dict):
            if isinstance(node.get("dimension"), str):
                yield node["dimension"]
            for value in node.values():
                yield from dimensions(value)
        elif isinstance(node, list):
            for value in node:
                yield from dimensions(value)

    found = set(dimensions(Scenario.model_json_schema()))
    assert found and found <= set(SI_UNITS), found - set(SI_UNITS)


def test_the_runs_table_writes_units_in_udunits_spelling_as_result_nc():
    """``A m2`` and ``rad s-1`` as in result.nc, not pint's ``A m^2`` (issue 21)."""
    from mtbsim.app.config.inputs import key_unit
    from mtbsim.app.config.loading import load_scenario
    from mtbsim.app.studies.store import metric_unit

    scenario = load_scenario("paper-i")
    assert key_unit(scenario, "swimmer.magnetic_moment") == "A m2"
    assert key_unit(scenario, "swimmer.tail_rate") == "rad s-1"
    assert metric_unit("swimmer_speed_mean_m_s") == "m s-1"
