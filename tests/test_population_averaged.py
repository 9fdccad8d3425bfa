"""The phase-averaged swimmer (``population.model = "phase-averaged"``).

Its reference is the resolved calibrated swimmer averaged over the flagellum's turn:
``swimmer_velocity`` at many tail phases, meaned. In free space the two are the same
(the average of the inverse is taken exactly); near the wall the averaged model
interpolates the average of the inverse where the resolved one interpolates the
resistance, so they differ by interpolation error only.
"""

import numpy as np
import pytest

from mtbsim.app.config.loading import ConfigError, build_scenario
from mtbsim.app.run.population import simulate_population
from mtbsim.model.species import SPECIES
from mtbsim.model.swimmer import make_consts, make_workspace, swimmer_velocity
from mtbsim.model.swimmer_averaged import (
    averaged_velocity,
    envelope_lowest_point,
    make_mean_work,
    mean_clearance,
    mean_hydro,
    mean_mobility,
)
from mtbsim.physics.brownian import BOLTZMANN
from mtbsim.physics.hydro.averaged import N_PHASE, averaged_table
from mtbsim.physics.linalg import quat_to_matrix
from mtbsim.simulate.hydro_cache import hydro_table_for
from mtbsim.simulate.orientation import quaternion_from_ypr

WALL = {"swimmer": {"species": "msr1"}, "wall": {"enabled": True}}
BULK = {"swimmer": {"species": "msr1"}, "wall": {"enabled": False},
        "initial": {"position": [0.0, 0.0, 50e-6]}}
PHASES = 96


@pytest.fixture(scope="module")
def wall():
    s = build_scenario(WALL)
    P = make_consts(s.swimmer, s.fluid, s.wall, hydro_table_for(s.hydro, s.swimmer))
    return P, mean_hydro(P)


def _turn_mean(r, q, B, G, P):
    """The resolved velocity meaned over the tail's turn (the reference)."""
    W, v, acc = make_workspace(P), np.zeros(6), np.zeros(6)
    for j in range(PHASES):
        swimmer_velocity(r, q, 2.0 * np.pi * j / PHASES, B, G, P, W, 0.0, v)
        acc += v
    return acc / PHASES


def _random_pose(rng, P, W, low=0.05e-6, high=20e-6):
    """A pose with any yaw, roll and pitch up to +-80 deg, the body's lowest point
    log-uniform in [low, high] above the wall."""
    q = quaternion_from_ypr(rng.uniform(-np.pi, np.pi), rng.uniform(-1.4, 1.4),
                            rng.uniform(-np.pi, np.pi))
    r = np.array([rng.uniform(-1e-4, 1e-4), rng.uniform(-1e-4, 1e-4), 0.0])
    r[2] = np.exp(rng.uniform(np.log(low), np.log(high))) - mean_clearance(r, q, P, W)
    return r, q


def _random_field(rng):
    return rng.normal(0.0, 1e-3, 3), rng.normal(0.0, 0.05, (3, 3))


def _relative(v, ref):
    return max(np.abs(v[:3] - ref[:3]).max() / np.linalg.norm(ref[:3]),
               np.abs(v[3:] - ref[3:]).max() / np.linalg.norm(ref[3:]))


def test_free_space_is_the_turn_mean_exactly():
    s = build_scenario(BULK)
    P = make_consts(s.swimmer, s.fluid, s.wall, hydro_table_for(s.hydro, s.swimmer))
    H, W, v = mean_hydro(P), make_mean_work(), np.zeros(6)
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = quaternion_from_ypr(*rng.uniform(-np.pi, np.pi, 3))
        r = rng.normal(0.0, 1e-4, 3)
        B, G = _random_field(rng)
        averaged_velocity(r, q, B, G, P, H, W, 0.0, v)
        assert _relative(v, _turn_mean(r, q, B, G, P)) < 1e-9


def test_random_poses_near_the_wall_agree_with_the_turn_mean(wall):
    """Pitched, tilted and near-contact poses across the table's whole range (the
    interpolation of the average against the average of the interpolation)."""
    P, H = wall
    W, v = make_mean_work(), np.zeros(6)
    rng = np.random.default_rng(5)
    errors = []
    for _ in range(40):
        r, q = _random_pose(rng, P, W)
        B, G = _random_field(rng)
        assert averaged_velocity(r, q, B, G, P, H, W, 0.0, v) == 0
        errors.append(_relative(v, _turn_mean(r, q, B, G, P)))
    # measured: worst 1.7e-3 (a pose 0.07 um from the wall), median 1e-4
    assert max(errors) < 5e-3
    assert np.median(errors) < 5e-4


def test_the_mobility_is_symmetric_positive_definite_at_random_poses(wall):
    P, H = wall
    W = make_mean_work()
    rng = np.random.default_rng(7)
    for _ in range(300):
        r, q = _random_pose(rng, P, W, low=1e-9, high=1e-4)
        mean_mobility(r, q, P, H, W)
        np.testing.assert_array_equal(W.M, W.M.T)
        assert np.linalg.eigvalsh(W.M).min() > 0.0


def test_yaw_roll_and_a_shift_along_the_wall_turn_the_answer_with_the_cell(wall):
    """The wall is invariant under a turn about z and a shift along it; with no field
    the body-frame velocity must not change, and the roll is averaged out."""
    P, H = wall
    W, v1, v2 = make_mean_work(), np.zeros(6), np.zeros(6)
    B, G = np.zeros(3), np.zeros((3, 3))
    R1, R2 = np.zeros((3, 3)), np.zeros((3, 3))
    for pitch in (-1.2, -0.3, 0.0, 0.4, 1.3):
        q1 = quaternion_from_ypr(0.2, pitch, 0.1)
        q2 = quaternion_from_ypr(2.9, pitch, -1.7)
        r1 = np.array([0.0, 0.0, 1.2e-6])
        r2 = np.array([3e-5, -7e-5, 1.2e-6])
        averaged_velocity(r1, q1, B, G, P, H, W, 0.0, v1)
        averaged_velocity(r2, q2, B, G, P, H, W, 0.0, v2)
        quat_to_matrix(q1, R1)
        quat_to_matrix(q2, R2)
        # the heading frame (body axis, horizontal normal, ...) has no roll
        np.testing.assert_allclose(_heading_frame(R1).T @ v1[:3],
                                   _heading_frame(R2).T @ v2[:3], rtol=1e-10, atol=1e-18)
        np.testing.assert_allclose(_heading_frame(R1).T @ v1[3:],
                                   _heading_frame(R2).T @ v2[3:], rtol=1e-10, atol=1e-14)


def _heading_frame(R):
    e = R[:, 0]
    side = np.cross([0.0, 0.0, 1.0], e)
    side /= np.linalg.norm(side)
    return np.column_stack((e, side, np.cross(e, side)))


def test_the_velocity_is_continuous_across_the_table_nodes(wall):
    """No jump between nodes: along fine sweeps of the clearance and the pitch the
    velocity moves by no more than its slope allows."""
    P, H = wall
    W, v = make_mean_work(), np.zeros(6)
    B, G = np.array([1e-3, 0.0, 0.0]), np.zeros((3, 3))
    q = quaternion_from_ypr(0.3, 0.25, 0.0)
    r = np.zeros(3)
    offset = -mean_clearance(r, q, P, W)
    rows = []
    for d in np.exp(np.linspace(np.log(0.02e-6), np.log(30e-6), 3000)):
        r[2] = offset + d
        averaged_velocity(r, q, B, G, P, H, W, 0.0, v)
        rows.append(v.copy())
    _assert_smooth(np.array(rows))
    rows = []
    r[2] = offset + 0.4e-6
    for pitch in np.linspace(-1.5, 1.5, 3000):
        q = quaternion_from_ypr(0.3, pitch, 0.0)
        r[2] = 0.0
        r[2] = 0.4e-6 - mean_clearance(r, q, P, W)
        averaged_velocity(r, q, B, G, P, H, W, 0.0, v)
        rows.append(v.copy())
    _assert_smooth(np.array(rows))


def _assert_smooth(rows):
    """Steps between neighbours of a fine sweep stay within a few times the typical
    step (a discontinuity would stand out as a step far above the rest)."""
    for block in (rows[:, :3], rows[:, 3:]):
        steps = np.linalg.norm(np.diff(block, axis=0), axis=1)
        assert steps.max() < 20.0 * np.median(steps) + 1e-6 * np.abs(block).max()


def test_more_angles_of_the_average_change_nothing(wall):
    P, _ = wall
    m48, f48 = averaged_table(P.table, P.free, P.log_gaps, P.pitches, N_PHASE)
    m96, f96 = averaged_table(P.table, P.free, P.log_gaps, P.pitches, 2 * N_PHASE)
    scale = np.abs(f96).max()
    assert np.abs(f48 - f96).max() < 1e-12 * scale
    assert np.abs(m48 - m96).max() < 1e-9 * scale


def test_contact_solves_the_damped_resistance(wall):
    """Penetrating poses: the Woodbury update equals the dense solve of
    ``(M^-1 + sum c J^T J) v = F + F_contact + M^-1 u`` (lab)."""
    P, H = wall
    W, v = make_mean_work(), np.zeros(6)
    rng = np.random.default_rng(11)
    h = 2.5e-4
    n_seen = set()
    R, low, tip = np.zeros((3, 3)), np.zeros(3), np.zeros(3)
    for k in range(40):
        r, q = _random_pose(rng, P, W, low=1e-9, high=1e-8)
        r[2] -= rng.uniform(0.01e-6, 0.05e-6)  # into the wall
        if k % 2:
            # both the head and the flagellum's envelope in: the higher of the two
            # lowest points 10-50 nm deep
            quat_to_matrix(q, R)
            low = _ellipsoid_lowest(r, R, P)
            envelope_lowest_point(r, R, P, tip)
            r[2] -= max(low[2], tip[2]) - P.z_wall + rng.uniform(0.01e-6, 0.05e-6)
        B, G = _random_field(rng)
        n = averaged_velocity(r, q, B, G, P, H, W, h, v)
        n_seen.add(n)
        assert n >= 1
        np.testing.assert_allclose(v, _dense_contact(r, q, B, G, P, H, h), rtol=1e-7,
                                   atol=1e-12 * np.abs(v).max())
    assert n_seen == {1, 2}


def _dense_contact(r, q, B, G, P, H, h):
    """The contact velocity by a dense solve (reference for the Woodbury update)."""
    W = make_mean_work()
    mean_mobility(r, q, P, H, W)
    T = np.zeros((6, 6))
    T[:3, :3] = T[3:, 3:] = W.Q
    M = T @ W.M @ T.T
    u = T @ W.u
    R = np.zeros((3, 3))
    quat_to_matrix(q, R)
    m = P.moment * R[:, 0]
    F = np.concatenate((G.T @ m, np.cross(m, B)))
    F[2] += (P.rho_body - P.rho_fluid) * P.volume * -P.g
    low = _ellipsoid_lowest(r, R, P)
    tip = np.zeros(3)
    envelope_lowest_point(r, R, P, tip)
    K = np.linalg.inv(M)
    rhs = F + K @ u
    rows = []
    for pt in (low, tip):
        d = P.z_wall - pt[2]
        if d > 0.0:
            J = np.array([0.0, 0.0, 1.0, pt[1] - r[1], -(pt[0] - r[0]), 0.0])
            rhs += P.k_contact * d * J
            rows.append(J)
    K_imp = K + sum(P.k_contact * h * np.outer(J, J) for J in rows)
    v = np.linalg.solve(K_imp, rhs)
    grows = [J for J in rows if J @ v < 0.0]
    if grows and P.c_contact > 0.0:
        K_imp = K_imp + sum(P.c_contact * np.outer(J, J) for J in grows)
        v = np.linalg.solve(K_imp, rhs)
    return v


def _ellipsoid_lowest(r, R, P):
    """Lowest point of the head (semi-axes a along body x, b across), by its support
    function: ``r - A A^T z / |A^T z|``, ``A = R diag(a, b, b)``."""
    A = R @ np.diag([P.a, P.b, P.b])
    w = A.T @ np.array([0.0, 0.0, 1.0])
    return r - A @ w / np.linalg.norm(w)


# --- the population ------------------------------------------------------------------

def _population(size, vary=None, model="phase-averaged", **extra):
    tree = {**BULK, "population": {"size": size, "seed": 3, "vary": vary or {},
                                   "model": model}}
    for key, value in extra.items():
        tree[key] = {**tree.get(key, {}), **value}
    return build_scenario(tree)


def test_the_phase_averaged_model_needs_the_calibrated_table():
    s = _population(2, hydro={"model": "rft"})
    with pytest.raises(ConfigError, match=r'^population.model = "phase-averaged" needs '
                                          r'hydro.model = "calibrated" \(now "rft"\)'):
        simulate_population(s)


NEAR_WALL = {"wall": {"enabled": True}, "initial": {"position": [0.0, 0.0, 0.8e-6]},
             "noise": {"thermal": True},
             "field": {"kind": "uniform", "vectors": [[1e-3, 0.0, 0.0]],
                       "background": [0.0, 50e-6, 0.0]}}
VARY = {"swimmer.magnetic_moment": {"distribution": "lognormal", "median": 2e-16,
                                    "sigma": 0.3},
        "initial.yaw": {"low": -3.0, "high": 3.0}}


def test_the_same_seed_gives_the_same_averaged_population_on_any_threads():
    extra = {**NEAR_WALL, "simulation": {"duration": 0.05, "output_interval": 0.01}}
    one = simulate_population(_population(3, VARY, **extra), threads=1)
    two = simulate_population(_population(3, VARY, **extra), threads=2)
    np.testing.assert_array_equal(one.position, two.position)
    np.testing.assert_array_equal(one.axis, two.axis)
    assert not np.array_equal(one.position[0], one.position[1])
    assert (one.position[:, :, 2] > 0.0).all()


def test_the_step_converges_at_fourth_order_without_noise():
    """Near the wall, no noise: the end positions of steps h, h/2 against h/4."""
    ends = []
    for dt in (2e-3, 1e-3, 5e-4):
        extra = {**NEAR_WALL, "noise": {"thermal": False},
                 "simulation": {"duration": 1.0, "output_interval": 0.02},
                 "population": {"averaged_dt": dt}}
        s = _population(2, VARY, **extra)
        ends.append(simulate_population(s, threads=1).position[:, -1])
    coarse = np.abs(ends[0] - ends[2]).max()
    fine = np.abs(ends[1] - ends[2]).max()
    assert coarse < 0.05e-6  # 2 ms: 50 nm after 25 um of swimming
    assert coarse / fine > 8.0  # (2^4 - 1) / (1 - 2^-4) ~ 16 at fourth order


def test_the_averaged_step_follows_the_output_interval():
    """The step divides the output interval, and is the largest multiple of
    ``simulation.dt`` not above ``population.averaged_dt``."""
    from mtbsim.app.run.population import _averaged

    for interval, adt, steps in ((0.02, 1e-3, 4), (0.001, 1e-3, 4), (0.00075, 1e-3, 3),
                                 (0.02, 1.1e-3, 4), (0.02, 3e-3, 10), (0.02, 1e-4, 1)):
        s = _population(2, simulation={"output_interval": interval, "duration": 1.5},
                        population={"averaged_dt": adt})
        P = make_consts(s.swimmer, s.fluid, s.wall, hydro_table_for(s.hydro, s.swimmer))
        every = round(interval / s.simulation.dt)
        assert _averaged(s, P, every).steps == steps


SMALL = {"size_factor": {"low": 0.299, "high": 0.301}}
"""Cells a third of MSR-1's size turn 27 times as fast (f_r ~ L^3): short runs."""


@pytest.mark.parametrize("step", [2.5e-4, 1e-3, 4e-3])
def test_averaged_population_alignment_follows_langevin_at_any_step(step):
    """As ``test_population``'s resolved check, <cos> = coth x - 1/x, at steps up to
    16 times the resolved one: the control variate of the random finite difference
    takes out the fast roll's variance (without it, 0.49 at 1 ms and 0.22 at 4 ms;
    measured with it: 0.747, 0.753, 0.745)."""
    kT = BOLTZMANN * 293.15
    m = SPECIES["msr1"]["magnetic_moment"]
    x = 4.0
    s = _population(24, SMALL, swimmer={"tail_rate": 0.0}, noise={"thermal": True},
                    field={"kind": "uniform", "vectors": [[x * kT / m, 0.0, 0.0]]},
                    simulation={"duration": 3.0, "output_interval": 0.01},
                    population={"averaged_dt": step})
    a = simulate_population(s).metrics["alignment"]
    assert a["mean_cos_second_half"] == pytest.approx(a["langevin_prediction"], abs=0.04)


def test_averaged_uturn_times_match_the_resolved_population():
    """Swimming cells in a reversed field: the U-turn times of the two models, cell by
    cell (the same draws and noise seeds), and against tau."""
    vary = {**SMALL, "swimmer.magnetic_moment": {
        "distribution": "loguniform", "low": 0.7e-16, "high": 4.0e-16}}
    extra = {"noise": {"thermal": True},
             "field": {"kind": "uniform", "times": [0.0, 0.3],
                       "vectors": [[2e-3, 0.0, 0.0], [-2e-3, 0.0, 0.0]]},
             "simulation": {"duration": 0.8, "output_interval": 0.002}}
    times = {}
    for model in ("resolved", "phase-averaged"):
        r = simulate_population(_population(24, vary, model, **extra))
        assert r.metrics["uturn"]["fraction_turned"] == 1.0
        times[model] = r.cell_metrics["uturn_time_s"]
        predicted = r.cell_metrics["uturn_time_predicted_s"]
    ratio = np.median(times["phase-averaged"]) / np.median(times["resolved"])
    assert 0.85 < ratio < 1.15
    assert 0.7 < np.median(times["phase-averaged"]) / np.median(predicted) < 1.1


def test_the_tracked_cell_stays_the_closed_loops_own():
    """In closed loop the tracked cell keeps the resolved model (its track is the
    loop's); the others swim phase-averaged under the magnet it steers."""
    from mtbsim.app.config.loading import load_scenario
    from mtbsim.model.population_params import Population

    base = load_scenario("paper-i", **{"simulation.duration": 0.02})
    runs = {model: simulate_population(base.model_copy(update={
        "population": Population(size=2, model=model)}), threads=1)
        for model in ("resolved", "phase-averaged")}
    np.testing.assert_array_equal(runs["phase-averaged"].position[0],
                                  runs["resolved"].position[0])
    other = np.abs(runs["phase-averaged"].position[1] - runs["resolved"].position[1])
    assert 0.0 < other.max() < 0.05e-6  # the wobble, averaged out


def test_the_alignment_rate_is_the_torques_stiffness_at_random_poses(wall):
    """``|m| |B|`` times the largest lab rotational mobility across the axis, from the
    lab mobility by an eigen-solve (the reference) at random near-wall poses."""
    from mtbsim.model.swimmer_averaged import alignment_rate

    P, H = wall
    W, rng = make_mean_work(), np.random.default_rng(11)
    for _ in range(100):
        r, q = _random_pose(rng, P, W)
        B = rng.normal(0.0, 1e-3, 3)
        mean_mobility(r, q, P, H, W)
        T = np.kron(np.eye(2), W.Q)
        rot = (T @ W.M @ T.T)[3:, 3:]
        R = np.zeros((3, 3))
        quat_to_matrix(q, R)
        across = np.eye(3) - np.outer(R[:, 0], R[:, 0])
        mu = np.linalg.eigvalsh(across @ (0.5 * (rot + rot.T)) @ across).max()
        expected = P.moment * np.linalg.norm(B) * mu
        assert alignment_rate(W.M, P.moment, B) == pytest.approx(expected, rel=1e-9)


def test_a_strong_field_shortens_the_step_to_its_alignment_time():
    """Regression: at 200 mT a 10 ms step spanned ~2-4 alignment times and RK4 threw
    the axis about (mean speed 69 against 29 um/s, exit status 0); the step is now
    held to MAX_ALIGNMENT_STEP of it and the run follows the short-step one."""
    extra = {"noise": {"thermal": False},
             "field": {"kind": "uniform", "times": [0.0, 0.5],
                       "vectors": [[0.2, 0.0, 0.0], [-0.2, 0.0, 0.0]]},
             "simulation": {"duration": 1.0, "output_interval": 0.01}}
    ends = [simulate_population(_population(4, VARY, population={"averaged_dt": adt},
                                            **extra), threads=1)
            for adt in (2.5e-4, 1e-2)]
    np.testing.assert_allclose(ends[1].position, ends[0].position, rtol=0, atol=0.3e-6)
    assert ends[1].metrics["mean_speed_m_s"] == pytest.approx(
        ends[0].metrics["mean_speed_m_s"], rel=0.01)
