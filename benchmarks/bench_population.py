"""Population throughput against single-cell runs (issue: populations).

Prints cell-seconds simulated per wall-clock second per core for

- a single-cell run (``mtbsim.simulate`` of ``msr1-wall`` with thermal noise, in
  memory, its default 1 kHz output), one process;
- a free-swimming population near the wall with thermal noise (the same cell, drawn
  moments, tail rates, sizes and start poses; 20 ms output), on 1 thread and on every
  core;

and the wall time of a 1000-cell, 10 s population near the wall (``--cells``,
``--duration``; extrapolated from the measured rate unless ``--full``). ``--model``
picks the population's swimmer (``population.model``: ``resolved``, the single
cell's model, or ``phase-averaged``; ``--averaged-dt`` its step). The load average is
printed with the numbers: the machine may be shared.

    python benchmarks/bench_population.py [--cells 1000] [--duration 10] [--full]
        [--model phase-averaged] [--averaged-dt 1e-3]
"""

import argparse
import os
import time

from bench_table import population_rate, population_scenario, single_cell_rate
from mtbsim.app.run.population import simulate_population


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cells", type=int, default=1000)
    p.add_argument("--duration", type=float, default=10.0)
    p.add_argument("--sample-cells", type=int, default=16,
                   help="cells of the timed population (default 16)")
    p.add_argument("--sample-duration", type=float, default=1.0)
    p.add_argument("--full", action="store_true", help="run the whole large population")
    p.add_argument("--model", choices=("resolved", "phase-averaged"), default="resolved",
                   help="population.model (default resolved)")
    p.add_argument("--averaged-dt", type=float, default=1e-3,
                   help="population.averaged_dt, s (default 1e-3)")
    a = p.parse_args()
    model = {"population.model": a.model, "population.averaged_dt": a.averaged_dt}
    cores = len(os.sched_getaffinity(0))
    print(f"load average before: {os.getloadavg()[0]:.2f} ({cores} cores)")
    single = single_cell_rate(a.sample_duration)
    one = population_rate(a.sample_cells, a.sample_duration, 1, model)
    every = population_rate(a.sample_cells, a.sample_duration, cores, model)
    print("| measurement | cell-s per wall s | per core |")
    print("|---|---|---|")
    print(f"| single-cell run, msr1-wall + thermal noise, {a.sample_duration:g} s | "
          f"{single:.3g} | {single:.3g} |")
    what = a.model + (f", step {a.averaged_dt:g} s" if a.model != "resolved" else "")
    print(f"| population of {a.sample_cells} ({what}), 1 thread | {one:.3g} | {one:.3g} |")
    print(f"| population of {a.sample_cells} ({what}), {cores} threads | {every:.3g} | "
          f"{every / cores:.3g} |")
    print(f"| ratio per core, population ({cores} threads) / single run | "
          f"{every / cores / single:.3g}x | |")
    if a.full:
        start = time.perf_counter()
        simulate_population(population_scenario(a.cells, a.duration, model), threads=cores)
        wall = time.perf_counter() - start
        how = "measured"
    else:
        wall = a.cells * a.duration / every
        how = "extrapolated"
    print(f"| {a.cells} cells x {a.duration:g} s near the wall, {cores} threads "
          f"({how}) | {wall / 60:.3g} min | |")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
