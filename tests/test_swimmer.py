"""The free swimmer: force- and torque-free swimming, wall, field, U-turn, convergence."""

import numpy as np
import pytest

import mtbsim
from mtbsim.model.field import make_field_spec
from mtbsim.model.field_params import UniformField
from mtbsim.model.swimmer import make_consts, make_workspace, swimmer_velocity
from mtbsim.simulate.orientation import quaternion_from_ypr


def _run(name, **overrides):
    return mtbsim.simulate(mtbsim.load_scenario(name, **overrides))


def _axis(quat):
    w, x, y, z = quat.T
    return np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)], -1)


@pytest.fixture(scope="module")
def bulk():
    return _run("msr1-bulk", **{"simulation.duration": 1.0})


def test_swims_head_first_at_a_measured_speed(bulk):
    m = bulk.metrics
    # magnetotactic spirilla swim at tens of um/s (e.g. 32 um/s, Khalil et al. 2013)
    assert 10e-6 < m["mean_axial_speed_m_s"] < 60e-6
    axis = _axis(bulk.dataset.swimmer_orientation.values)
    vel = bulk.dataset.swimmer_velocity.values
    assert np.mean(np.sum(vel * axis, 1)) > 0.9 * np.mean(np.linalg.norm(vel, axis=1))


def test_body_counter_rotates_and_wobbles(bulk):
    ds = bulk.dataset
    axis = _axis(ds.swimmer_orientation.values)
    spin = np.sum(ds.swimmer_angular_velocity.values * axis, 1)
    sc = bulk.scenario.swimmer
    tail = sc.rotation_sense * sc.tail_rate
    assert np.mean(spin) * tail < 0  # the body turns against the tail
    assert 0.05 * abs(tail) < abs(np.mean(spin)) < abs(tail)
    # wobble: the tail's lateral force turns with the tail in the lab, at the rate
    # |Omega_tail| - |Omega_body|, and the body axis oscillates at that frequency
    lateral = axis[:, 1] - np.mean(axis[:, 1])
    assert np.std(lateral) > 1e-3
    crossings = np.sum(np.diff(np.sign(lateral)) != 0) / 2
    lab_rate = (abs(tail) - abs(np.mean(spin))) / (2 * np.pi)
    assert crossings == pytest.approx(lab_rate * 1.0, rel=0.1)


def test_near_the_wall_it_stays_out_and_circles_clockwise():
    res = _run("msr1-wall", **{"simulation.duration": 3.0})
    m = res.metrics
    assert m["min_wall_gap_m"] > -5e-9  # penetration at most a few nm
    # pushers near a wall swim in circles, clockwise seen from the fluid side
    # (Lauga et al., Biophys. J. 90:400, 2006)
    assert m["mean_yaw_rate_rad_s"] < -0.02
    free = _run("msr1-bulk", **{"simulation.duration": 3.0}).metrics
    assert abs(free["mean_yaw_rate_rad_s"]) < 0.1 * abs(m["mean_yaw_rate_rad_s"])


def test_aligns_its_moment_with_a_uniform_field():
    field = {"field.kind": "uniform", "field.times": [0.0],
             "field.vectors": [[0.0, 2e-3, 0.0]], "simulation.duration": 3.0}
    res = _run("msr1-bulk", **field)
    axis = _axis(res.dataset.swimmer_orientation.values)
    # average the wobble over the last 0.2 s
    final = axis[-200:].mean(0)
    angle = np.degrees(np.arccos(final[1] / np.linalg.norm(final)))
    assert angle < 3.0  # aligned to within the wobble (time constant ~0.7 s at 2 mT)


def test_u_turn_reverses_the_heading():
    res = _run("msr1-uturn")
    axis = _axis(res.dataset.swimmer_orientation.values)
    t = res.dataset.time.values
    before = axis[(t > 2.5) & (t < 3.0)].mean(0)
    after = axis[t > 7.5].mean(0)
    assert before[0] > 0.95 and after[0] < -0.95
    vel = res.dataset.swimmer_velocity.values
    assert np.mean(vel[t > 7.0, 0]) < -10e-6  # it swims back along -x


@pytest.mark.parametrize("model", ["rft", "calibrated"])
def test_converges_at_fourth_order_under_step_refinement(model):
    """RK4's order on the smooth rft model; the calibrated model's table is
    interpolated C1 only, which makes the observed order irregular while the step
    error stays below 1e-7 of the motion."""
    ends = []
    for dt in (4e-4, 2e-4, 1e-4, 5e-5):
        res = _run("msr1-wall", **{"simulation.duration": 0.2, "simulation.dt": dt,
                                   "simulation.output_interval": 0.2, "hydro.model": model})
        ends.append(res.dataset.swimmer_position.values[-1])
    err = [np.linalg.norm(e - ends[-1]) for e in ends[:-1]]
    moved = np.linalg.norm(ends[-1] - res.dataset.swimmer_position.values[0])
    if model == "rft":
        assert np.log2(err[0] / err[1]) > 3.0
    assert err[2] < err[0]
    assert err[1] < 1e-7 * moved


def test_velocity_is_frame_invariant_in_bulk():
    """Rotating the swimmer rotates its velocity (no wall, no field)."""
    sc = mtbsim.load_scenario("msr1-bulk")
    P = make_consts(sc.swimmer, sc.fluid, sc.wall)
    W = make_workspace(P)
    B, G, v1, v2 = np.zeros(3), np.zeros((3, 3)), np.zeros(6), np.zeros(6)
    r = np.array([0.0, 0.0, 5e-5])
    swimmer_velocity(r, quaternion_from_ypr(0, 0, 0), 0.3, B, G, P, W, 0.0, v1)
    yaw = 0.7
    swimmer_velocity(r, quaternion_from_ypr(yaw, 0, 0), 0.3, B, G, P, W, 0.0, v2)
    c, s = np.cos(yaw), np.sin(yaw)
    Q = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    np.testing.assert_allclose(v2[:3], Q @ v1[:3], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(v2[3:], Q @ v1[3:], rtol=1e-9, atol=1e-12)


def test_uniform_field_spec_switches_in_time():
    from mtbsim.model.field import field_at

    spec = make_field_spec(UniformField(times=(0.0, 1.0), vectors=((1, 0, 0), (0, 2, 0))))
    B, G = np.zeros(3), np.zeros((3, 3))
    field_at(0.5, np.zeros(3), spec, B, G)
    np.testing.assert_allclose(B, [1, 0, 0])
    field_at(1.0, np.zeros(3), spec, B, G)
    np.testing.assert_allclose(B, [0, 2, 0])
