"""The transfer corrected at coarse nodes by the new shape's own reference
(``hydro.new_shape = "transfer"``, mtbsim.physics.hydro.shape_correction): it
reproduces the correction at the coarse nodes, is nothing at a shipped shape, the
shipped coarse samples are the reference's, and at the stored random shapes and poses
(benchmarks/shape_corrected.py, tests/data/shape_coarse.npz) it stays within the error
docs/validation.md states."""

import sys
from pathlib import Path

import numpy as np
import pytest

from mtbsim.physics.hydro.calibrated import GAP_NODES, N_ENTRIES, N_PSI
from mtbsim.physics.hydro.shape_correction import (
    COARSE_GAPS,
    COARSE_PITCHES,
    COARSE_PSI,
    corrected_excess,
    excess_at,
)
from mtbsim.simulate import hydro_cache as cache
from mtbsim.simulate.hydro_correction import _job, normalised_coarse, shipped_coarse

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from shape_corrected import OUT, needed_nodes, velocities
from shape_random import load, scenario_of, within

MSR1 = cache.shipped_geometries()["msr1"]


def _carried(rng):
    """A random carried excess at the table's nodes with positive diagonals."""
    pitches = cache.table_pitches(MSR1)
    c = rng.normal(size=(len(GAP_NODES), len(pitches), N_PSI, N_ENTRIES))
    diag = [i * (i + 1) // 2 + i for i in range(6)]
    c[..., diag] = np.abs(c[..., diag]) + 0.5
    return c, pitches


def test_the_correction_is_exact_at_a_coarse_node_and_nothing_without_one():
    rng = np.random.default_rng(1)
    carried, pitches = _carried(rng)
    cc = np.abs(rng.normal(size=(len(COARSE_GAPS), len(COARSE_PITCHES), len(COARSE_PSI),
                                 N_ENTRIES))) + 0.5
    # the coarse nodes' carried values as the carried table has them
    gi = [GAP_NODES.index(g) for g in COARSE_GAPS]
    pk = [int(np.argmin(np.abs(pitches - p))) for p in COARSE_PITCHES]
    cc = carried[np.ix_(gi, pk, list(COARSE_PSI))]
    zero = corrected_excess(carried, np.array(GAP_NODES), pitches, cc, np.zeros_like(cc))
    np.testing.assert_array_equal(zero, carried)
    for relative in (True, False):
        delta = rng.normal(size=cc.shape)
        out = corrected_excess(carried, np.array(GAP_NODES), pitches, cc, delta, relative)
        got = out[np.ix_(gi, pk, list(COARSE_PSI))] - cc
        np.testing.assert_allclose(got, delta, rtol=1e-9, atol=1e-12)


def test_the_shipped_coarse_samples_are_the_reference():
    """One node of each shipped shape re-solved (a second): the files cannot drift."""
    for g in cache.shipped_geometries().values():
        samples, _free = shipped_coarse(cache.table_key(g, 6), 6)
        assert samples.shape == (len(COARSE_GAPS), len(COARSE_PITCHES), len(COARSE_PSI), 42)
        a, k = 1, 4
        np.testing.assert_allclose(_job((g, 6, COARSE_GAPS[a], COARSE_PITCHES[k])),
                                   samples[a, k], rtol=1e-9, atol=0.0)
    np.testing.assert_allclose(_job((MSR1, 6, np.inf, 0.0))[0],
                               shipped_coarse(cache.table_key(MSR1, 6), 6)[1], rtol=1e-9)


def test_richardson_removes_an_error_of_the_convergence_order():
    """``X_n = X + c n^-p`` at two resolutions: the extrapolation is ``X`` exactly;
    a coarse sample is the extrapolation of the two solves (issue 30: at a thin
    filament the resolution-6 excess alone was 3 % off in speed, sample 117)."""
    from mtbsim.physics.hydro.stokeslet_swimmer import CONVERGENCE_ORDER, richardson
    from mtbsim.simulate.hydro_correction import coarse_resolutions

    rng = np.random.default_rng(3)
    x, c = rng.normal(size=(2, 42))
    n1, n2 = coarse_resolutions(6)
    assert (n1, n2) == (4, 6)
    got = richardson(x + c * n1**-CONVERGENCE_ORDER, x + c * n2**-CONVERGENCE_ORDER, n1, n2)
    np.testing.assert_allclose(got, x, rtol=1e-12, atol=1e-12)


def test_stale_shipped_coarse_samples_are_refused_not_silently_carried(tmp_path,
                                                                     monkeypatch):
    """A coarse file of other resolutions is not read, and ``transfer`` without the
    shipped coarse samples is a clear error (it used to write the uncorrected carry
    under the corrected table's name)."""
    from mtbsim import load_scenario
    from mtbsim.simulate import hydro_correction

    assert shipped_coarse(cache.table_key(MSR1, 6), 8) is None
    monkeypatch.setenv("MTBSIM_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(hydro_correction, "shipped_coarse", lambda key, resolution: None)
    monkeypatch.setattr(hydro_correction, "coarse_samples", lambda *a, **k: pytest.fail())
    sc = load_scenario("msr1-wall", **{"swimmer.tail_length": 5.5e-6,
                                       "hydro.new_shape": "transfer"})
    with pytest.raises(cache.HydroTableError, match=r"coarse\.npz .*\"carry\""):
        cache.hydro_table_for(sc.hydro, sc.swimmer)
    assert not list(tmp_path.glob("*corrected*"))


def test_a_shipped_shape_gets_no_correction():
    """At a shipped shape the new and the shipped coarse excess are the same: the
    correction vanishes, so the corrected table is the shipped one's carried self."""
    samples, free = shipped_coarse(cache.table_key(MSR1, 6), 6)
    x = normalised_coarse(MSR1, samples, free)
    src = cache._shipped(MSR1, 6)
    cc = excess_at(src.table, src.log_gaps, src.pitches)
    assert np.all(np.isfinite(cc))
    carried, pitches = _carried(np.random.default_rng(2))
    out = corrected_excess(carried, np.array(GAP_NODES), pitches, cc, x - x)
    np.testing.assert_array_equal(out, carried)


def test_a_corrected_new_shape_is_built_once_and_cached(tmp_path, monkeypatch):
    """``transfer``: one free-space solve and one coarse-node pass, read from the
    cache the second time; ``carry`` solves no coarse node."""
    from mtbsim import load_scenario
    from mtbsim.simulate import hydro_correction

    monkeypatch.setenv("MTBSIM_CACHE_DIR", str(tmp_path))
    passes = []

    def counted(geometry, resolution, workers=2):
        passes.append(geometry)
        samples, free = shipped_coarse(cache.table_key(MSR1, 6), 6)
        return samples, free

    monkeypatch.setattr(hydro_correction, "coarse_samples", counted)
    sc = load_scenario("msr1-wall", **{"swimmer.tail_length": 5.5e-6,
                                       "hydro.new_shape": "transfer"})
    t1 = cache.hydro_table_for(sc.hydro, sc.swimmer)
    t2 = cache.hydro_table_for(sc.hydro, sc.swimmer)
    assert len(passes) == 1 and np.array_equal(t1.table, t2.table)
    carry = sc.with_overrides(**{"hydro.new_shape": "carry"})
    t3 = cache.hydro_table_for(carry.hydro, carry.swimmer)
    assert len(passes) == 1 and not np.array_equal(t1.table, t3.table)
    assert np.array_equal(t1.free, t3.free)


def test_the_stored_coarse_nodes_are_what_each_pose_reads():
    data = load()
    with np.load(OUT) as f:
        sample, node = f["sample"], f["node"]
    for i in np.nonzero(data["wall"])[0][:10]:
        g = cache.geometry_of(scenario_of(data["shape"][i]).swimmer)
        want = needed_nodes(g, data["clearance"][i] / g["b"], data["pitch"][i])
        assert sorted(map(tuple, node[sample == i])) == sorted(want)


MEDIAN_SPEED = 0.002
WITHIN = 1.0


def test_corrected_random_shapes_stay_within_the_documented_error():
    """The corrected transfer at all 100 stored wall samples
    (``benchmarks/shape_corrected.py``, docs/validation.md): every one within all
    tolerances and the median speed error (the uncorrected carry: 19 of 100, 6 %;
    the resolution-6 correction before the extrapolated one: 98, 0.13 %), so a change
    that makes the correction worse fails here."""
    data = load()
    with np.load(OUT) as f:
        coarse = {k: f[k] for k in f.files}
    wall = np.nonzero(data["wall"])[0]
    ref, cal = velocities(data, coarse, wall)
    ok = within(ref, cal).all(axis=1)
    print("within", ok.sum(), "median speed", np.median(np.abs(cal[:, 0] / ref[:, 0] - 1)))
    assert ok.mean() >= WITHIN
    assert np.median(np.abs(cal[:, 0] / ref[:, 0] - 1.0)) < MEDIAN_SPEED


@pytest.mark.parametrize(("tail", "hinted"), [(5.5e-6, True), (20e-6, False)])
def test_a_build_within_the_envelope_names_the_faster_ways(tail, hinted, monkeypatch, caplog):
    """The 11-30 min build's announcement says, for a shape the transfer can take,
    that ``transfer`` and ``carry`` give it in minutes or seconds; not outside."""
    from mtbsim import load_scenario

    class Stop(Exception):
        pass

    def stop(job):
        raise Stop

    monkeypatch.setattr(cache, "node_samples", stop)
    sc = load_scenario("msr1-wall", **{"swimmer.tail_length": tail})
    with caplog.at_level("WARNING", logger="mtbsim"), pytest.raises(Stop):
        cache.build_table(cache.geometry_of(sc.swimmer), 6, workers=1)
    text = caplog.text
    assert "building its hydrodynamic table" in text
    assert ('hydro.new_shape = "transfer"' in text) is hinted
