"""Thermal noise: counter-based deviates, fluctuation-dissipation and equilibrium.

The references are closed forms: D = kT M (Stokes-Einstein), the Langevin function
of a dipole in a field, and Boltzmann's barometric law.
"""

import numpy as np
import pytest

import mtbsim
from mtbsim.model.swimmer import make_consts, make_workspace, swimmer_resistance
from mtbsim.physics.brownian import (
    BOLTZMANN,
    brownian_displacement,
    normal_deviates,
    rotate_quaternion,
)
from mtbsim.physics.linalg import cholesky_lower, cholesky_solve
from mtbsim.simulate.orientation import quaternion_from_ypr

# a small, nearly spherical cell with a short tail: fast rotational diffusion
SMALL = {
    "swimmer.species": "custom", "swimmer.head_semi_major": "0.5 um",
    "swimmer.head_semi_minor": "0.5 um", "swimmer.density": 998.2,
    "swimmer.magnetic_moment": 1e-16, "swimmer.helix_radius": "0.1 um",
    "swimmer.helix_pitch": "0.5 um", "swimmer.tail_length": "0.5 um",
    "swimmer.filament_radius": "12 nm", "swimmer.tail_rate": 0.0,
    "swimmer.tail_segments": 6, "noise.thermal": True,
    # a geometry of its own: the calibrated model would build its table (minutes); the
    # statistics test the noise against whichever resistance the model has
    "hydro.model": "rft",
}


def _scenario(preset="msr1-bulk", **kw):
    return mtbsim.load_scenario(preset, **kw)


def _mobility(scenario, y, phase=0.0):
    P = make_consts(scenario.swimmer, scenario.fluid, scenario.wall)
    W = make_workspace(P)
    swimmer_resistance(y[0:3], y[3:7], phase, P, W)
    return np.linalg.inv(W.K.copy())


def test_deviates_are_a_pure_function_of_seed_stream_counter():
    a, b, c, d = (np.zeros(7) for _ in range(4))
    normal_deviates(np.uint64(5), 0, 12, a)
    normal_deviates(np.uint64(5), 0, 12, b)
    normal_deviates(np.uint64(5), 1, 12, c)
    normal_deviates(np.uint64(6), 0, 12, d)
    assert np.array_equal(a, b)
    assert not np.any(a == c) and not np.any(a == d)
    big = np.concatenate([_draw(k) for k in range(4000)])
    assert abs(big.mean()) < 4 / np.sqrt(big.size)
    assert abs(big.var() - 1) < 6 * np.sqrt(2 / big.size)
    assert abs(np.mean(big ** 4) - 3) < 0.1


def _draw(k):
    out = np.zeros(6)
    normal_deviates(np.uint64(1), 0, k, out)
    return out


def test_displacement_covariance_is_2kT_dt_mobility():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(6, 6))
    K = A @ A.T + 6 * np.eye(6)
    L = np.zeros((6, 6))
    assert cholesky_lower(K, L)
    assert np.allclose(L @ L.T, K)
    x = np.zeros(6)
    cholesky_solve(L, np.arange(6.0), x)
    assert np.allclose(K @ x, np.arange(6.0))
    n = 20000
    samples = np.zeros((n, 6))
    out = np.zeros(6)
    for i in range(n):
        brownian_displacement(L, 2.0, 0.25, _draw(i), out)
        samples[i] = out
    cov = samples.T @ samples / n
    ref = 2 * 2.0 * 0.25 * np.linalg.inv(K)
    scale = np.sqrt(np.outer(np.diag(ref), np.diag(ref)))
    assert np.max(np.abs(cov - ref) / scale) < 6 * np.sqrt(2 / n)


def test_rotate_quaternion_is_the_lab_frame_rotation():
    q = quaternion_from_ypr(0.3, 0.2, 0.1)
    q2 = q.copy()
    rotate_quaternion(q2, np.array([0.0, 0.0, 0.5]))
    assert np.allclose(q2, quaternion_from_ypr(0.8, 0.2, 0.1))


def _axis(quat):
    w, x, y, z = quat.T
    return np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)], 1)


def test_free_diffusion_matches_kT_times_mobility():
    """Motor off, no wall, no field, neutrally buoyant: MSD and orientation
    decorrelation over a short lag equal 2 kT tr(M_tt) tau and kT (M_yy + M_zz) tau
    (body frame) within the statistical error."""
    sc = _scenario(**{**SMALL, "wall.enabled": False, "simulation.duration": 60.0,
                      "simulation.dt": 2e-3, "simulation.output_interval": 2e-3,
                      "initial.position": [0, 0, "50 um"]})
    s = mtbsim.simulate(sc).series()
    pos, axis = s["swimmer_position"], _axis(s["swimmer_orientation"])
    y0 = np.concatenate([pos[0], s["swimmer_orientation"][0]])
    M = _mobility(sc, y0)
    R0 = np.array(_rot(s["swimmer_orientation"][0]))
    M_rr_body = R0.T @ M[3:, 3:] @ R0
    kT = BOLTZMANN * sc.fluid.temperature
    lag, tau = 5, 5 * 2e-3
    dr = pos[lag::lag] - pos[:-lag:lag]
    msd = np.mean(np.sum(dr ** 2, 1))
    n = len(dr)
    ref_t = 2 * kT * np.trace(M[:3, :3]) * tau
    assert abs(msd / ref_t - 1) < 5 * np.sqrt(2 / (3 * n)) + 0.01
    decor = 1 - np.mean(np.sum(axis[lag::lag] * axis[:-lag:lag], 1))
    rate = kT * (M_rr_body[1, 1] + M_rr_body[2, 2])
    ref_r = 1 - np.exp(-rate * tau)
    assert abs(decor / ref_r - 1) < 5 * np.sqrt(1 / n) + 0.02
    # and a long lag: the axis decorrelates as exp(-rate t) for this near-sphere
    long = 100  # 0.2 s
    c = np.mean(np.sum(axis[long:] * axis[:-long], 1))
    assert abs(c - np.exp(-rate * long * 2e-3)) < 0.05


def _rot(q):
    w, x, y, z = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]


def _langevin(x):
    return 1 / np.tanh(x) - 1 / x


@pytest.mark.slow
def test_alignment_in_a_uniform_field_follows_langevin():
    """<cos> of the moment with a uniform field B is coth(mB/kT) - kT/(mB)."""
    kT = BOLTZMANN * 293.15
    m = 1e-16
    xi = 2.0
    sc = _scenario(**{**SMALL, "wall.enabled": False, "simulation.duration": 200.0,
                      "simulation.dt": 2e-3, "simulation.output_interval": 2e-2,
                      "initial.position": [0, 0, "50 um"],
                      "field": {"kind": "uniform", "vectors": [[xi * kT / m, 0, 0]]}})
    s = mtbsim.simulate(sc).series()
    cos = _axis(s["swimmer_orientation"])[500:, 0]
    assert abs(np.mean(cos) - _langevin(xi)) < 0.05


@pytest.mark.slow
def test_height_above_the_wall_is_boltzmann():
    """Motor off, gravity, wall: above the reach of the body the head height is
    exponential with the sedimentation length kT / (dm g) (mean excess = length)."""
    kT = BOLTZMANN * 293.15
    ell = 0.6e-6
    volume = 4 / 3 * np.pi * 0.5e-6 ** 3
    rho = 998.2 + kT / (ell * volume * 9.80665)
    sc = _scenario(**{**SMALL, "swimmer.density": rho, "wall.enabled": True,
                      "simulation.duration": 800.0, "simulation.dt": 2e-3,
                      "simulation.output_interval": 1e-2,
                      "initial.position": [0, 0, "1.5 um"]})
    z = mtbsim.simulate(sc).series()["swimmer_position"][1000:, 2]
    z0 = 1.0e-6  # head radius + tail: the body reaches 1.0 um from the head centre
    excess = z[z > z0] - z0
    assert excess.size > 10000
    assert abs(np.mean(excess) / ell - 1) < 0.12


def test_noise_is_reproducible_and_off_by_default():
    sc = _scenario(**{**SMALL, "simulation.duration": 0.2, "simulation.dt": 2e-3,
                      "simulation.output_interval": 2e-3})
    a = mtbsim.simulate(sc).series()["swimmer_position"]
    b = mtbsim.simulate(sc).series()["swimmer_position"]
    assert np.array_equal(a, b)
    c = mtbsim.simulate(sc.model_copy(update={"simulation": sc.simulation.model_copy(
        update={"seed": 1})})).series()["swimmer_position"]
    assert not np.array_equal(a, c)
    off = sc.model_copy(update={"noise": sc.noise.model_copy(update={"thermal": False})})
    assert np.all(mtbsim.simulate(off).series()["swimmer_position"] == a[0])


@pytest.mark.slow
def test_weak_first_order_convergence_of_the_axis_correlation():
    """<e(t) . e(0)> at t = 0.48 s against exp(-kT (M_yy + M_zz) t) for steps 0.16,
    0.08, 0.04 s: the error shrinks linearly with the step (weak order one)."""
    lag_t, errors = 0.48, []
    steps = (0.16, 0.08, 0.04)
    for dt in steps:
        sc = _scenario(**{**SMALL, "wall.enabled": False, "simulation.duration": 16000.0,
                          "simulation.dt": dt, "simulation.output_interval": dt,
                          "initial.position": [0, 0, "50 um"]})
        s = mtbsim.simulate(sc).series()
        axis = _axis(s["swimmer_orientation"])
        lag = round(lag_t / dt)
        c = np.mean(np.sum(axis[lag:] * axis[:-lag], 1))
        y0 = np.concatenate([s["swimmer_position"][0], s["swimmer_orientation"][0]])
        R0 = np.array(_rot(s["swimmer_orientation"][0]))
        Mb = R0.T @ _mobility(sc, y0)[3:, 3:] @ R0
        rate = BOLTZMANN * sc.fluid.temperature * (Mb[1, 1] + Mb[2, 2])
        errors.append(c - np.exp(-rate * lag_t))
    slope, intercept = np.polyfit(steps, errors, 1)
    assert errors[0] < errors[2] - 0.004  # statistical error ~0.002 each
    assert abs(intercept) < 0.003 and abs(errors[2]) < 0.006
    assert slope < 0.0
