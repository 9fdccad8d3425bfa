"""A new cell shape's calibrated table in seconds (the transfer from the shipped
tables, mtbsim.physics.hydro.shape_transfer): its error against the reference at
stored random shapes and poses (benchmarks/shape_random.py), Stokes similarity,
continuity in every shape parameter, positive definite resistance at random shapes,
the envelope, and that the shipped shapes keep their own tables."""

import sys
from pathlib import Path

import numpy as np
import pytest

from mtbsim.model import shape_envelope as envelope
from mtbsim.model.swimmer import make_consts, make_workspace, swimmer_velocity
from mtbsim.physics.hydro.calibrated import calibrated_resistance, scales
from mtbsim.physics.hydro.shape_transfer import transferred_table
from mtbsim.simulate import hydro_cache as cache

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from shape_random import load, observables, scenario_of, within

DATA = load()


def table_of(geometry, free):
    """The transferred table of ``geometry`` with the free-space record ``free``."""
    pitches = cache.table_pitches(geometry)
    sources = [(w, tuple(cache._shipped(g, 6)), g) for w, g in cache.source_weights(geometry)]
    table = transferred_table(sources, geometry, pitches, free, cache.TRANSFER_MODE)
    return cache.HydroTable(table, free, sources[0][1][2], pitches)


def sample(i):
    sc = scenario_of(DATA["shape"][i], bool(DATA["wall"][i]))
    return sc, cache.geometry_of(sc.swimmer)


def calibrated(sc, table, i):
    P = make_consts(sc.swimmer, sc.fluid, sc.wall, tuple(table))
    W = make_workspace(P)
    v = np.zeros(6)
    swimmer_velocity(DATA["position"][i], DATA["quaternion"][i], float(DATA["phase"][i]),
                     np.zeros(3), np.zeros((3, 3)), P, W, 0.0, v)
    return observables(v, DATA["quaternion"][i])


def test_the_stored_free_records_are_the_reference():
    """The stored free-space records are the reference's (one re-solved: the shortest
    cell, a couple of seconds), so the file cannot drift from what it names."""
    i = int(np.argmin(DATA["shape"][:, 4] / DATA["shape"][:, 3]))
    _, g = sample(i)
    assert np.allclose(cache.free_record(g, 6), DATA["free"][i], rtol=1e-9, atol=0.0)


def test_free_space_at_random_shapes_matches_the_reference():
    """Free space is the reference's own (exact at every orientation): speed within
    2 %, turning within 10 % or 0.1 rad/s, at the stored free-space samples."""
    idx = np.nonzero(~DATA["wall"])[0][:8]
    ref = np.array([observables(DATA["velocity"][i], DATA["quaternion"][i]) for i in idx])
    cal = []
    for i in idx:
        sc, g = sample(i)
        cal.append(calibrated(sc, table_of(g, DATA["free"][i]), i))
    cal = np.array(cal)
    assert within(ref, cal).all()
    assert np.allclose(cal[:, 0], ref[:, 0], rtol=1e-3)


def test_near_wall_random_shapes_stay_within_the_documented_error():
    """Near the wall: the documented medians and worst cases (docs/validation.md) at
    a stored subset, so a change that makes the transfer worse fails here."""
    idx = np.nonzero(DATA["wall"])[0][:16]
    ref = np.array([observables(DATA["velocity"][i], DATA["quaternion"][i]) for i in idx])
    cal = []
    for i in idx:
        sc, g = sample(i)
        cal.append(calibrated(sc, table_of(g, DATA["free"][i]), i))
    cal = np.array(cal)
    rel = np.abs(cal - ref) / np.abs(ref)
    ok = within(ref, cal)
    assert np.median(rel[:, 0]) < MEDIAN_SPEED
    assert ok.all(axis=1).mean() >= SHARE_WITHIN


def _resistance(table, g, height, R, phase):
    K = np.empty((6, 6))
    p = np.empty(6)
    calibrated_resistance(table.table, table.free, table.log_gaps, table.pitches, g["a"],
                          g["b"], g["helix_radius"] + g["filament_radius"],
                          g["a"] + g["length"], R, height, phase, np.zeros((12, 27)), K, p)
    return K, p


def _rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def test_stokes_similarity_of_a_transferred_shape():
    """Every length times s: the same table, and the resistance scales as s, s^2, s^3
    (the propulsion as s^2, s^3) at random poses."""
    rng = np.random.default_rng(3)
    _, g = sample(0)
    s = 1.8
    gs = {k: (v if k == "chirality" else s * v) for k, v in g.items()}
    assert cache.table_key(gs, 6) == cache.table_key(g, 6)
    t1, t2 = table_of(g, DATA["free"][0]), table_of(gs, DATA["free"][0])
    # the same table (the same cache file; rebuilt here, equal to rounding)
    assert np.allclose(t1.table, t2.table, rtol=1e-9, atol=1e-12 * np.abs(t1.table).max())
    S, S_p = scales(s)
    for _ in range(20):
        R = _rotation(rng)
        h = g["b"] * rng.uniform(0.8, 30.0) + g["a"] + g["length"]
        K1, p1 = _resistance(t1, g, h, R, 0.3)
        K2, p2 = _resistance(t2, gs, s * h, R, 0.3)
        # s, s^2, s^3 by block; the propulsion s^2, s^3
        assert np.allclose(K2, K1 * np.outer(S, S), rtol=1e-10, atol=1e-12 * np.abs(K2).max())
        assert np.allclose(p2, p1 * S_p, rtol=1e-10, atol=1e-12 * np.abs(p2).max())


@pytest.mark.parametrize("key", ["a", "b", "helix_radius", "pitch", "length",
                                 "filament_radius"])
def test_the_wall_excess_is_continuous_in_each_shape_parameter(key):
    """A 1e-4 relative change of one length changes the wall's excess by ~1e-4 of its
    size, also half-way between the two shipped shapes (where the nearest source would
    switch): the weights of the shipped tables are smooth."""
    msr1, amb1 = cache.shipped_geometries()["msr1"], cache.shipped_geometries()["amb1"]
    mid = {**msr1, "b": np.sqrt(msr1["b"] * amb1["b"])}
    free = DATA["free"][0]
    rng = np.random.default_rng(7)
    for g in (mid, sample(1)[1]):
        lo = table_of({**g, key: g[key] * (1 - 1e-4)}, free)
        hi = table_of({**g, key: g[key] * (1 + 1e-4)}, free)
        for _ in range(10):
            R = _rotation(rng)
            h = g["b"] * rng.uniform(0.2, 10.0) + g["a"] + g["length"]
            K1, _ = _resistance(lo, {**g, key: g[key] * (1 - 1e-4)}, h, R, 0.0)
            K2, _ = _resistance(hi, {**g, key: g[key] * (1 + 1e-4)}, h, R, 0.0)
            d = np.sqrt(np.outer(np.diag(K1), np.diag(K1)))
            assert np.abs((K2 - K1) / d).max() < 2e-2


def test_resistance_is_positive_definite_at_random_shapes_and_poses():
    rng = np.random.default_rng(11)
    for i in range(0, 40, 2):
        _, g = sample(i)
        table = table_of(g, DATA["free"][i])
        for _ in range(25):
            R = _rotation(rng)
            st = R[2, 0]
            low = max(np.sqrt(g["a"]**2 * st**2 + g["b"]**2 * (1 - st**2)),
                      (g["helix_radius"] + g["filament_radius"]) * np.sqrt(1 - st**2)
                      + max(g["a"] * st, (g["a"] + g["length"]) * st))
            h = low + g["b"] * np.exp(rng.uniform(np.log(0.05), np.log(30.0)))
            K, _ = _resistance(table, g, h, R, rng.uniform(0, 2 * np.pi))
            assert np.linalg.eigvalsh(K).min() > 0.0


def test_the_envelope_and_the_shipped_shapes():
    msr1 = cache.shipped_geometries()["msr1"]
    # one length against the others: at most 1.5 / 0.5 = 3 times, after a scaling
    assert envelope.in_envelope({**msr1, "length": 2.9 * msr1["length"]}, msr1)
    assert not envelope.in_envelope({**msr1, "length": 3.1 * msr1["length"]}, msr1)
    assert not envelope.in_envelope({**msr1, "length": 2.0 * msr1["length"],
                                  "pitch": 0.6 * msr1["pitch"]}, msr1)
    # a uniform scaling does not leave the envelope
    assert envelope.in_envelope({k: (v if k == "chirality" else 9 * v) for k, v in msr1.items()},
                             msr1)
    assert not envelope.in_envelope({**msr1, "chirality": -1.0}, msr1)
    assert envelope.transfer_source({**msr1, "length": 5e-6}, 8) is None  # not shipped at 8
    # a shipped shape is its own table, weight 1
    assert cache.source_weights(msr1) == [(1.0, msr1)]


def test_a_new_shape_needs_one_free_space_solve_and_no_build(tmp_path, monkeypatch):
    """Within the envelope: one free-space reference solve (seconds), none of the
    table's, stored in the cache; outside it the shape is listed to be built."""
    from mtbsim import load_scenario

    monkeypatch.setenv("MTBSIM_CACHE_DIR", str(tmp_path))
    calls = []

    def fake_free(geometry, resolution):
        calls.append(geometry)
        return np.r_[1e-7 * np.eye(6).ravel(), np.zeros(6)][None, :]

    monkeypatch.setattr(cache, "free_samples", fake_free)
    monkeypatch.setattr(cache, "node_samples", lambda job: pytest.fail("a table build"))
    inside = load_scenario("msr1-wall", **{"swimmer.tail_length": 5.5e-6,
                                           "hydro.new_shape": "carry"})
    assert cache.missing_tables([inside]) == []
    t1 = cache.hydro_table_for(inside.hydro, inside.swimmer)
    t2 = cache.hydro_table_for(inside.hydro, inside.swimmer)
    assert len(calls) == 1 and np.array_equal(t1.table, t2.table)  # read from the cache
    assert len(list(tmp_path.iterdir())) == 1
    outside = inside.with_overrides(**{"swimmer.tail_length": 20e-6})
    build = inside.with_overrides(**{"hydro.new_shape": "build"})
    assert [g for g, _ in cache.missing_tables([outside, build])] == [
        cache.geometry_of(outside.swimmer), cache.geometry_of(build.swimmer)]


def test_a_shape_whose_free_space_fails_exits_2(tmp_path, monkeypatch, capsys):
    from mtbsim.app.cli.main import main

    def failing(geometry, resolution):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setenv("MTBSIM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(cache, "free_samples", failing)
    code = main(["run", "msr1-wall", "--duration", "0.01", "--out", str(tmp_path / "out"),
                 "--set", "swimmer.tail_length=5e-6", "--set", "hydro.new_shape=transfer"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err[-1].startswith("mtbsim: error: ") and ": hydro.model: cannot build" in err[-1]


MEDIAN_SPEED = 0.035
SHARE_WITHIN = 0.3


def test_compiled_node_loop_equals_the_call_per_node():
    """``table_entries`` (one compiled loop) gives the values of a Python call of
    ``wall_correction`` per node, bit for bit, at the pitch nodes of random shapes."""
    from mtbsim.physics.hydro.calibrated import N_ENTRIES, N_PSI, wall_correction
    from mtbsim.physics.hydro.shape_transfer import table_entries

    rng = np.random.default_rng(7)
    for g in envelope.shipped_geometries().values():
        src = cache._shipped(g, 6)
        shape = dict(g, a=g["a"] * rng.uniform(0.8, 1.2),
                     length=g["length"] * rng.uniform(0.8, 1.2))
        new_pitches = cache.table_pitches(shape)
        scratch = np.zeros((3, N_ENTRIES))
        ref = np.empty((len(src.log_gaps), len(new_pitches), N_PSI, N_ENTRIES))
        for i, lg in enumerate(src.log_gaps):
            for k, pitch in enumerate(new_pitches):
                for j in range(N_PSI):
                    psi = 2.0 * np.pi * j / N_PSI
                    wall_correction(src.table, src.log_gaps, src.pitches, float(np.exp(lg)),
                                    1e30, float(pitch), np.cos(psi), np.sin(psi), scratch)
                    ref[i, k, j] = scratch[0]
        assert np.array_equal(table_entries(src.table, src.log_gaps, src.pitches, new_pitches),
                              ref)


def test_refined_free_space_solve_equals_the_double_precision_one():
    """The carried shape's free-space reference solved by mixed-precision refinement
    (``refined``) gives the double-precision LU's ``K`` and ``p`` to 1e-12 (normalised by
    the diagonal; measured 5e-14) at random shapes about both shipped ones."""
    from mtbsim.physics.hydro.stokeslet_swimmer import extrapolated_problem

    rng = np.random.default_rng(5)
    shipped = list(envelope.shipped_geometries().values())
    for i in range(4):
        g0 = shipped[i % len(shipped)]
        g = dict(g0, a=g0["a"] * rng.uniform(0.8, 1.2), b=g0["b"] * rng.uniform(0.9, 1.1),
                 length=g0["length"] * rng.uniform(0.8, 1.2))
        (K0, p0), (K1, p1) = (
            extrapolated_problem(**g, R=np.eye(3), centre=np.zeros(3), phase=0.0, z_wall=0.0,
                                 wall=False, viscosity=1.0, resolution=6, refined=refined)
            for refined in (False, True))
        S = np.sqrt(np.diag(K0))
        assert np.abs((K1 - K0) / np.outer(S, S)).max() < 1e-12
        assert np.abs(p1 - p0).max() < 1e-12 * np.abs(p0).max()


def test_refined_solve_falls_back_where_single_precision_fails():
    """A matrix too ill-conditioned for the single-precision LU (condition 1e12) is
    solved by the double-precision one: the same answer as ``numpy.linalg.solve``."""
    from mtbsim.physics.hydro.stokeslet_swimmer import refined_solve

    rng = np.random.default_rng(2)
    U, _ = np.linalg.qr(rng.normal(size=(60, 60)))
    V, _ = np.linalg.qr(rng.normal(size=(60, 60)))
    A = U @ np.diag(np.logspace(0, -12, 60)) @ V.T
    rhs = rng.normal(size=(60, 3))
    assert np.array_equal(refined_solve(A, rhs), np.linalg.solve(A, rhs))
    well = rng.normal(size=(60, 60)) + 20.0 * np.eye(60)
    x = refined_solve(well, rhs)
    assert np.abs(well @ x - rhs).max() < 1e-12 * np.abs(rhs).max()
