"""Fuzzing the scenario overrides of every section (issue 7).

Each generated scenario is either refused with one ConfigError line naming a key, or
runs (a few milliseconds) to a result with no NaN and no motor current above
``2 V_supply / R`` (the supply plus the back-EMF at the no-load speed), with the energy
balance holding where the result reports it.
"""

import math
import re

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import mtbsim
from mtbsim.app.config.loading import ConfigError, load_scenario
from mtbsim.model.scenario import Scenario

KEY_FIRST = re.compile(r"^([A-Za-z_]\w*(?:\.\w+)*): \S")

WILD = st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -1.0])
"""Values no float key may take unchecked (non-finite; non-positive where that matters)."""


def _around(value: float, spread: float = 3.0):
    """A value within a factor ``spread`` of ``value``, or a wild one."""
    return st.one_of(st.floats(value / spread, value * spread), WILD)


def _signed(scale: float):
    return st.one_of(st.floats(-scale, scale), WILD)


def _vector(scale: float):
    return st.lists(st.one_of(st.floats(-scale, scale), WILD), min_size=3, max_size=3)


MODE = {"mode": st.sampled_from(["swimmer", "closed-loop", "open-loop"])}
SWIMMER = {
    "swimmer.tail_rate": _around(817.0),
    "swimmer.head_semi_minor": _around(0.31e-6, 1.5),
    "swimmer.magnetic_moment": _around(2e-16),
    "swimmer.density": _around(1100.0, 1.2),
    "swimmer.filament_radius": _around(12e-9),
    "swimmer.tail_segments": st.one_of(st.integers(2, 60), st.just(math.nan)),
}
FLUID = {"fluid.viscosity": _around(1e-3), "fluid.density": _around(998.0, 1.2)}
WALL = {
    "wall.enabled": st.booleans(),
    "wall.height": st.one_of(st.floats(-1e-6, 1e-6), WILD),
    "wall.contact_stiffness": _around(1e-4),
}
INITIAL = {
    "initial.position": st.lists(st.one_of(st.floats(-1e-5, 1e-5), st.floats(0.3e-6, 2e-6),
                                           WILD), min_size=3, max_size=3),
    "initial.yaw": _signed(4.0),
    "initial.pitch": _signed(0.5),
}
SIMULATION = {
    "simulation.dt": st.one_of(st.sampled_from([1e-4, 2.5e-4, 5e-4, 3e-4]), WILD),
    "simulation.duration": st.one_of(st.sampled_from([0.003, 0.0035]), WILD),
}
FIELD = {
    "field": st.one_of(
        st.fixed_dictionaries({"kind": st.just("uniform"),
                               "vectors": st.lists(_vector(5e-3), min_size=1, max_size=1)}),
        st.fixed_dictionaries({"kind": st.just("rotating"), "magnitude": _around(2e-3),
                               "rate": _signed(10.0)}),
        st.fixed_dictionaries({"kind": st.just("magnet"), "centre": _vector(0.05)}),
    ),
}
ARM = {
    "arm.magnet_height": st.one_of(st.floats(0.005, 0.05), WILD),
    "arm.magnet.dimension": st.lists(st.one_of(st.floats(0.005, 0.03), WILD), min_size=3,
                                     max_size=3),
    "arm.magnet.direction": _vector(1.0),
    "arm.motor.gear_ratio": _around(66.0),
    "arm.motor.resistance": _around(3.61),
    "arm.rotor_inertia": st.booleans(),
    "arm.limits.damping_ratio": _around(2.0),
    "arm.limits.poisson_ratio": st.one_of(st.floats(0.0, 0.6), WILD),
    "arm.limits.lead_angle": st.one_of(st.floats(0.0, 0.3), WILD),
}
CONTROL = {
    "control.tau_max": _around(100.0),
    "control.supply_voltage": _around(48.0, 2.0),
    "control.gains.K_p31": _around(20.0),
    "control.gains.K_px": _around(1.0),
    "control.pwm_mode": st.sampled_from(["continuous", "latched", "sampled"]),
    "control.reference": st.one_of(
        st.fixed_dictionaries({"kind": st.just("step"), "time": st.floats(0.0, 0.002),
                               "value": _signed(0.5)}),
        st.fixed_dictionaries({"kind": st.just("step"), "amplitude": _signed(0.5)}),
        st.fixed_dictionaries({"kind": st.just("ramp"), "rate": _signed(20.0),
                               "final": _signed(0.3)}),
        st.fixed_dictionaries({"kind": st.just("sine"), "amplitude": _signed(0.5),
                               "frequency": _around(0.25)}),
    ),
}


def _some_of(sections):
    """A few keys of each section, each with a drawn value."""
    pool = {k: v for section in sections for k, v in section.items()}
    return st.lists(st.sampled_from(sorted(pool)), max_size=4, unique=True).flatmap(
        lambda keys: st.fixed_dictionaries({k: pool[k] for k in keys}))


SWIMMER_CASES = st.tuples(st.sampled_from(["msr1-wall", "msr1-bulk"]),
                          _some_of([MODE, SWIMMER, FLUID, WALL, INITIAL, SIMULATION,
                                    FIELD, {"arm.rotor_inertia": st.booleans()}]))
CLOSED_LOOP_CASES = st.tuples(st.just("paper-i"),
                              _some_of([MODE, SWIMMER, FLUID, WALL, INITIAL, SIMULATION,
                                        ARM, CONTROL, FIELD]))
BASE = {"simulation.duration": 0.003,
        # drawn geometries would each build a calibration table (minutes): the fuzz
        # checks validation and passivity, the calibrated model has its own tests
        "hydro.model": "rft"}


def _check(name, overrides, base=BASE):
    try:
        scenario = load_scenario(name, **{**base, **overrides})
    except ConfigError as exc:
        message = str(exc)
        assert "\n" not in message, message
        named = KEY_FIRST.match(message)
        assert named, message
        assert named.group(1).split(".")[0] in Scenario.model_fields, message
        return
    result = mtbsim.simulate(scenario)
    ds = result.dataset
    for var in ds.data_vars.values():
        if var.dtype.kind == "f":
            assert not np.isnan(var.values).any(), var.name
    assert math.isfinite(result.metrics["simulated_time_s"])
    if scenario.mode == "closed-loop":
        bound = 2.0 * scenario.control.supply_voltage / scenario.arm.motor.resistance
        assert np.abs(ds.motor_current.values).max() <= bound
        assert max(result.metrics["motor_current_peak_A"].values()) <= bound
        assert result.metrics["energy_balance_error_rel"] < 1e-6
        # passive limits: the stops absorb work and never supply it
        assert result.metrics["limit_work_J"] >= -1e-12 * max(
            result.metrics["electrical_energy_J"], 1e-300)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(SWIMMER_CASES)
def test_swimmer_scenarios_are_refused_or_run_clean(case):
    _check(*case)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(CLOSED_LOOP_CASES)
def test_closed_loop_scenarios_are_refused_or_run_clean(case):
    """Without the joint limits (their energy balance: the next test)."""
    _check(*case, base={**BASE, "arm.limits.enabled": False})


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(CLOSED_LOOP_CASES)
# was 72 A within 3 ms (the limit moved into the yaw joint and drove it)
@example(("paper-i", {"arm.magnet.direction": [0.0, 1.0, 0.0], "initial.yaw": 1.0}))
# a heading error of 5e-307 rad commanded a subnormal PWM on-time, whose exact step
# overflowed (ZeroDivisionError / a non-finite state; physics.motor.NEGLIGIBLE_STEP)
@example(("paper-i", {"arm.limits.damping_ratio": 1.0, "arm.limits.lead_angle": 0.0,
                      "simulation.dt": 0.0001, "initial.yaw": 5.251857044318139e-307}))
def test_closed_loop_scenarios_with_joint_limits_are_refused_or_run_clean(case):
    _check(*case)
