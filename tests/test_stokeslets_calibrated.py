"""The calibrated fast model: its table lookup against the reference it was built from."""

import numpy as np
import pytest

from mtbsim.physics.hydro.calibrated import (
    GAP_NODES,
    N_PSI,
    PITCH_NODES,
    calibrated_resistance,
    fourier_coefficients,
    heading_rotation,
    table_node,
)
from mtbsim.physics.hydro.head import spheroid_half_height
from mtbsim.physics.hydro.stokeslets import swimmer_problem

GEOMETRY = dict(a=1.5e-6, b=0.31e-6, helix_radius=0.25e-6, pitch=1.5e-6, length=6e-6,
                filament_radius=12e-9, chirality=1.0)


def rz(beta):
    c, s = np.cos(beta), np.sin(beta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.fixture(scope="module")
def node():
    """The reference at one (gap, pitch) node, coarse."""
    gap, pitch = 1.0 * GEOMETRY["b"], PITCH_NODES[3]
    return gap, pitch, table_node(GEOMETRY, 1.0, 4, gap, pitch)


def constant_table(samples):
    """A table equal to ``samples`` at every gap and pitch (and in free space)."""
    coeffs = fourier_coefficients(samples)
    coeffs = np.concatenate((coeffs, np.zeros_like(coeffs)), axis=-1)  # zero slopes
    table = np.broadcast_to(coeffs, (len(GAP_NODES) + 1, len(PITCH_NODES), *coeffs.shape))
    return (np.ascontiguousarray(table), np.log(np.array(GAP_NODES) * GEOMETRY["b"]),
            np.array(PITCH_NODES))


def test_fourier_coefficients_interpolate_the_samples():
    rng = np.random.default_rng(0)
    samples = rng.normal(size=(N_PSI, 3))
    c = fourier_coefficients(samples)
    for j in range(N_PSI):
        psi = 2 * np.pi * j / N_PSI
        e = [1.0]
        for k in range(1, N_PSI // 2 + 1):
            e += [np.cos(k * psi)] + ([np.sin(k * psi)] if 2 * k < N_PSI else [])
        assert np.allclose(np.array(e) @ c, samples[j])


def test_monotone_slopes_do_not_overshoot_and_keep_lines():
    from mtbsim.physics.hydro.calibrated import monotone_slopes

    x = np.log(np.array(GAP_NODES))
    assert np.allclose(monotone_slopes(x, 3.0 * x - 1.0), 3.0)
    y = np.where(x < 0.0, 0.0, 1.0)  # a step: the interpolant stays within [0, 1]
    m = monotone_slopes(x, y)
    for i in range(len(x) - 1):
        t = np.linspace(0, 1, 50)
        dx = x[i + 1] - x[i]
        f = ((2 * t**3 - 3 * t**2 + 1) * y[i] + (t**3 - 2 * t**2 + t) * dx * m[i]
             + (-2 * t**3 + 3 * t**2) * y[i + 1] + (t**3 - t**2) * dx * m[i + 1])
        assert f.min() >= -1e-12 and f.max() <= 1 + 1e-12


@pytest.mark.parametrize(("yaw", "roll", "j"), [(0.0, 0.0, 0), (0.7, 0.4, 2), (-2.5, -1.1, 5)])
def test_lookup_reproduces_the_reference_in_any_yaw_and_roll(node, yaw, roll, j):
    """At a node, the lookup turned to a yaw and split between roll and phase is the
    reference solved in that pose (checks the frames and the angle psi = phase + roll)."""
    gap, pitch, samples = node
    table, log_gaps, pitches = constant_table(samples)
    R = rz(yaw) @ heading_rotation(pitch, roll)
    phase = 2 * np.pi * j / N_PSI - roll
    height = gap + spheroid_half_height(GEOMETRY["a"], GEOMETRY["b"], R)
    K = np.empty((6, 6))
    prop = np.empty(6)
    calibrated_resistance(table, log_gaps, pitches, GEOMETRY["a"], GEOMETRY["b"], R, height,
                          phase, np.zeros((5, 42)), K, prop)
    K_ref, p_ref, _, _ = swimmer_problem(**GEOMETRY, R=R, centre=np.array([0, 0, height]),
                                         phase=phase, z_wall=0.0, wall=True, viscosity=1.0,
                                         n_rings=4, segments_per_turn=8)
    scale = np.abs(K_ref).max(axis=1)
    assert np.allclose(K / scale[:, None], K_ref / scale[:, None], atol=2e-3)
    assert np.allclose(prop, p_ref, atol=2e-3 * np.abs(p_ref).max())


def test_far_above_the_wall_the_lookup_tends_to_free_space(node):
    _, pitch, samples = node
    table, log_gaps, pitches = constant_table(samples)
    table[-1] *= 2.0  # a distinguishable free-space layer (zero slopes stay zero)
    R = heading_rotation(pitch, 0.0)
    K = np.empty((6, 6))
    prop = np.empty(6)
    out = []
    for h in (GAP_NODES[-1] * GEOMETRY["b"], 1e-3, np.inf):
        calibrated_resistance(table, log_gaps, pitches, GEOMETRY["a"], GEOMETRY["b"], R, h,
                              0.0, np.zeros((5, 42)), K, prop)
        out.append(K[0, 0])
    ref = samples[0, 0]
    assert out[0] == pytest.approx(ref, rel=1e-3)
    assert ref < out[1] < 2 * ref
    assert out[2] == pytest.approx(2 * ref)


# ---- the calibrated model against the reference for the MSR-1 preset (needs the table:
# built once, ~2-3 min on 2 cores, then read from the cache)


@pytest.mark.slow
@pytest.mark.parametrize(("height", "pitch"), [(0.45e-6, 0.0), (0.62e-6, 0.0), (1.0e-6, 0.0),
                                               (None, 0.0), (0.5e-6, 0.012), (0.447e-6, 0.008)])
def test_calibrated_matches_the_reference_for_the_preset(height, pitch):
    """Between the table's nodes too (0.447 um, 0.5 um, pitches between nodes)."""
    from mtbsim.app.config import load_scenario
    from mtbsim.simulate.hydro_validation import phase_averaged

    sc = load_scenario("msr1-wall", **{"hydro.model": "calibrated"})
    cal = phase_averaged(sc, height, "calibrated", 6, pitch)
    ref = phase_averaged(sc, height, "reference", 6, pitch)
    assert cal[0] == pytest.approx(ref[0], rel=0.05)  # speed
    assert cal[1] == pytest.approx(ref[1], rel=0.05)  # spin
    if height is not None:  # in bulk the averaged yaw and pitch rates vanish
        assert cal[2] == pytest.approx(ref[2], rel=0.10)  # yaw
        assert cal[3] == pytest.approx(ref[3], rel=0.10)  # pitch
    # drift in height: 10 %, or 0.01 um/s (4e-4 of the speed) where it crosses zero
    assert cal[4] == pytest.approx(ref[4], rel=0.10, abs=1e-8)


@pytest.mark.parametrize("model", ["rft", pytest.param("calibrated", marks=pytest.mark.slow)])
def test_circling_near_the_wall_is_clockwise_seen_from_above(model):
    """The preset's left-handed pusher circles clockwise seen from above (yaw rate < 0)
    near the wall, under every model; in bulk it does not circle."""
    from mtbsim.app.config import load_scenario
    from mtbsim.simulate.hydro_validation import phase_averaged

    sc = load_scenario("msr1-wall", **{"hydro.model": model})
    yaw_near = phase_averaged(sc, 0.62e-6, model, 6)[2]
    yaw_bulk = phase_averaged(sc, None, model, 6)[2]
    assert yaw_near < 0.0
    assert abs(yaw_bulk) < 0.05 * abs(yaw_near)


def test_bad_hydro_input_is_a_one_line_error_naming_the_key():
    from mtbsim.app.config import ConfigError, load_scenario

    with pytest.raises(ConfigError, match=r"^hydro\.model: "):
        load_scenario("msr1-wall", **{"hydro.model": "stokesian"})
    with pytest.raises(ConfigError, match=r"^hydro\.resolution: .*coarser is not meaningful"):
        load_scenario("msr1-wall", **{"hydro.resolution": 2})
    with pytest.raises(ConfigError, match=r"^hydro\.resolution: "):
        load_scenario("msr1-wall", **{"hydro.resolution": 100})


def test_a_geometry_the_table_cannot_be_built_for_exits_2(tmp_path, monkeypatch, capsys):
    from mtbsim.app.cli import main
    from mtbsim.simulate import hydro_cache as cache

    def failing(job):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setenv("MTBSIM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(cache, "_node", failing)
    monkeypatch.setattr(cache.os, "cpu_count", lambda: 1)
    code = main(["run", "msr1-wall", "--duration", "0.01", "--out", str(tmp_path / "out"),
                 "--set", "hydro.model=calibrated", "--set", "swimmer.tail_length=5e-6"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    # the run's name, then the key (mtbsim run names each failed run)
    assert err[-1].startswith("mtbsim: error: ") and ": hydro.model: cannot build" in err[-1]
    assert not (tmp_path / "cache").exists() or not any((tmp_path / "cache").iterdir())


def test_reference_is_not_time_stepped(tmp_path, capsys):
    from mtbsim.app.cli import main

    code = main(["run", "msr1-wall", "--duration", "0.01", "--out", str(tmp_path),
                 "--set", "hydro.model=reference"])
    assert code == 2
    assert "hydro.model: 'reference' is evaluated pose by pose" in capsys.readouterr().err


def test_table_is_cached_by_geometry(tmp_path, monkeypatch):
    from mtbsim.simulate import hydro_cache as cache

    calls = []

    def fake(job):
        calls.append(job)
        out = np.zeros((N_PSI, 42))
        out[:, :36] = np.eye(6).ravel()
        return out

    monkeypatch.setenv("MTBSIM_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(cache, "_node", fake)
    first = cache.load_or_build(GEOMETRY, 4, workers=1, progress=False)
    n = len(calls)
    again = cache.load_or_build(GEOMETRY, 4, workers=1, progress=False)
    assert len(calls) == n  # read from disk
    assert np.array_equal(first.table, again.table)
    other = cache.load_or_build({**GEOMETRY, "length": 5e-6}, 4, workers=1, progress=False)
    assert len(calls) == 2 * n  # another geometry, another table
    assert other.table.shape == first.table.shape
    assert len(list(tmp_path.iterdir())) == 2
