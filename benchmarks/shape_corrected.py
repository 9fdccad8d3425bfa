"""The corrected transfer (``hydro.new_shape = "transfer"``) at the random shapes and
poses of ``benchmarks/shape_random.py`` against their stored reference.

A corrected table needs the new shape's reference at every coarse node
(:mod:`mtbsim.physics.hydro.shape_correction`, 541 samples, each extrapolated from the
resolutions 4 and 6); at one pose only the coarse nodes that the table's interpolation
there reads matter (those bracketing the fine nodes of its bicubic stencil in
``(ln d, theta)``), so ``--solve`` solves only those per wall sample (about 9 nodes of
6 angles; ~15 min on 2 cores) and
stores them with each shape's free-space solve in ``tests/data/shape_coarse.npz``;
the other coarse nodes, which cannot change the sample's value, keep the carried
excess. ``--report`` (default) builds each sample's corrected table from them (the
shipped shapes' coarse samples from ``mtbsim/hydro_tables``) and prints the table of
docs/validation.md; ``--none`` the uncorrected transfer (``carry``) beside it.
"""

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from mtbsim.model.swimmer import make_consts, make_workspace, swimmer_velocity
from mtbsim.physics.hydro.calibrated import GAP_NODES
from mtbsim.physics.hydro.calibrated_table import fourier_coefficients, hermite_table
from mtbsim.physics.hydro.shape_correction import (
    COARSE_GAPS,
    COARSE_PITCHES,
    corrected_excess,
    excess_at,
)
from mtbsim.physics.hydro.shape_transfer import project_excess, table_entries
from mtbsim.simulate import hydro_cache as cache
from mtbsim.simulate.hydro_correction import _job, normalised_coarse, shipped_coarse

sys.path.insert(0, str(Path(__file__).resolve().parent))
from shape_random import NAMES, load, observables, scenario_of, within

OUT = Path(__file__).resolve().parents[1] / "tests" / "data" / "shape_coarse.npz"


def _brackets(nodes, x):
    nodes = np.asarray(nodes)
    x = min(max(x, nodes[0]), nodes[-1])
    hit = np.nonzero(np.abs(nodes - x) < 1e-12)[0]
    if len(hit):
        return {int(hit[0])}
    i = int(np.searchsorted(nodes, x)) - 1
    return {i, i + 1}


def _stencil(fine, x):
    fine = np.asarray(fine)
    i = int(np.clip(np.searchsorted(fine, x) - 1, 0, len(fine) - 2))
    return fine[max(i - 1, 0):min(i + 3, len(fine))]


def needed_nodes(geometry, clearance, pitch):
    """Indices ``(gap, pitch)`` of the coarse nodes a pose's interpolation reads."""
    gi, pi = set(), set()
    for fg in _stencil(GAP_NODES, clearance):
        gi |= _brackets(COARSE_GAPS, fg)
    for fp in _stencil(cache.table_pitches(geometry), pitch):
        pi |= _brackets(COARSE_PITCHES, fp)
    return [(i, k) for i in sorted(gi) for k in sorted(pi)]


def geometry(data, i):
    return cache.geometry_of(scenario_of(data["shape"][i], True).swimmer)


def solve(path=OUT, workers=2):
    data = load()
    wall = np.nonzero(data["wall"])[0]
    rows, nodes, frees, jobs = [], [], [], []
    for i in wall:
        g = geometry(data, i)
        frees.append((g, 6, np.inf, 0.0))
        for a, k in needed_nodes(g, data["clearance"][i] / g["b"], data["pitch"][i]):
            rows.append(i)
            nodes.append((a, k))
            jobs.append((g, 6, COARSE_GAPS[a], COARSE_PITCHES[k]))
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers) as pool:
        samples = list(pool.map(_job, jobs, chunksize=4))
        frees = [f[0] for f in pool.map(_job, frees)]
    print(f"solved {len(jobs)} nodes of {len(wall)} samples in "
          f"{time.perf_counter() - t0:.0f} s", flush=True)
    np.savez(path, sample=np.array(rows), node=np.array(nodes), samples=np.array(samples),
             free_sample=wall, free=np.array(frees))


def corrected_table(data, coarse, i, correct=True):
    """The sample's table: carried, corrected at the stored coarse nodes."""
    g = geometry(data, i)
    pitches = cache.table_pitches(g)
    sources = [(w, cache._shipped(g0, 6), g0) for w, g0 in cache.source_weights(g)]
    lg = np.log(np.array(GAP_NODES))
    carried = sum(w * table_entries(s.table, s.log_gaps, s.pitches, pitches)
                  for w, s, _ in sources)
    if correct:
        cc = sum(w * excess_at(s.table, s.log_gaps, s.pitches) for w, s, _ in sources)
        old = sum(w * normalised_coarse(g0, *shipped_coarse(cache.table_key(g0, 6), 6))
                  for w, _, g0 in sources)
        free = coarse["free"][np.nonzero(coarse["free_sample"] == i)[0][0]]
        delta = np.zeros_like(cc)
        for j in np.nonzero(coarse["sample"] == i)[0]:
            a, k = coarse["node"][j]
            delta[a, k] = normalised_coarse(g, coarse["samples"][j], free) - old[a, k]
        carried = corrected_excess(carried, np.exp(lg), pitches, cc, delta)
    corr = project_excess(carried)
    coeffs = np.moveaxis(fourier_coefficients(np.moveaxis(corr, 2, 0)), 0, 2)
    return (hermite_table(lg, pitches, coeffs), data["free"][i], lg, pitches)


def velocities(data, coarse, index, correct=True):
    """Reference and model observables at the stored wall samples ``index``."""
    ref, cal = [], []
    for i in index:
        sc = scenario_of(data["shape"][i], True)
        P = make_consts(sc.swimmer, sc.fluid, sc.wall, corrected_table(data, coarse, i,
                                                                       correct))
        v = np.zeros(6)
        q = data["quaternion"][i]
        swimmer_velocity(data["position"][i], q, float(data["phase"][i]), np.zeros(3),
                         np.zeros((3, 3)), P, make_workspace(P), 0.0, v)
        ref.append(observables(data["velocity"][i], q))
        cal.append(observables(v, q))
    return np.array(ref), np.array(cal)


def report(path=OUT, correct=True):
    data = load()
    with np.load(path) as f:
        coarse = {k: f[k] for k in f.files}
    wall = np.nonzero(data["wall"])[0]
    t0 = time.perf_counter()
    ref, cal = velocities(data, coarse, wall, correct)
    print(f"{'corrected' if correct else 'carried'}: {len(wall)} wall samples, "
          f"{time.perf_counter() - t0:.0f} s")
    b = data["shape"][wall, 1]
    near = data["clearance"][wall] < b
    print("| samples | n | " + " | ".join(f"{name}: median / max rel. error"
                                         for name in NAMES) + " | within tolerance |")
    print("|---" * 7 + "|")
    for label, mask in (("wall", np.ones(len(wall), bool)), ("clearance < b", near),
                        ("clearance >= b", ~near)):
        ok = within(ref[mask], cal[mask]).all(axis=1)
        cells = []
        for k in range(4):
            rel = np.abs(cal[mask, k] - ref[mask, k]) / np.abs(ref[mask, k])
            cells.append(f"{100 * np.median(rel):.2g} % / {100 * rel.max():.2g} %")
        print(f"| {label} | {mask.sum()} | " + " | ".join(cells) + f" | {ok.sum()} |")
    print("within each tolerance:", within(ref, cal).sum(axis=0), "of", len(wall))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--solve", action="store_true")
    parser.add_argument("--none", action="store_true", help="also the uncorrected carry")
    args = parser.parse_args()
    if args.solve:
        solve()
    report()
    if args.none:
        report(correct=False)


if __name__ == "__main__":
    main()
