"""The cost of varying the cell's shape in a Monte Carlo study and in a population.

Study: ``-n`` runs of the msr1-wall preset (``--duration`` s each) drawn at random over
the head's semi-major axis and the tail length (each ±20 %, every run a new shape, its
table carried with ``hydro.new_shape = --mode`` from an empty cache), against the same
study at fixed shape (the magnetic moment drawn instead), on a local cluster of
``--workers`` processes. Population: ``--cells`` cells varying the same two lengths
(one process). Prints the wall times and the per-run overhead of the tables, in wall
time and in the workers' CPU time (each run's ``cpu_time_s``).
``python benchmarks/shape_study.py [-n 40] [--mode carry] [--cells 20]``.
"""

import argparse
import os
import tempfile
import time
from pathlib import Path


def study_tree(n, duration, mode, shape):
    inputs = ({"swimmer.head_semi_major": {"low": 0.8, "high": 1.2, "relative": True},
               "swimmer.tail_length": {"low": 0.8, "high": 1.2, "relative": True}}
              if shape else
              {"swimmer.magnetic_moment": {"low": 0.8, "high": 1.2, "relative": True}})
    return {"scenario": "msr1-wall", "metrics": ["mean_speed_m_s"],
            "overrides": {"simulation.duration": duration, "hydro.new_shape": mode},
            "design": {"kind": "random", "samples": n, "seed": 1}, "inputs": inputs}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=40)
    parser.add_argument("--duration", type=float, default=1.0)
    parser.add_argument("--mode", default="carry", choices=("carry", "transfer"))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cells", type=int, default=20)
    args = parser.parse_args()
    os.environ["MTBSIM_CACHE_DIR"] = tempfile.mkdtemp(prefix="mtbsim-shape-study-")
    from mtbsim.app.config.loading import load_scenario
    from mtbsim.app.run.population import simulate_population
    from mtbsim.app.studies import run_study

    times, cpu = {}, {}
    for shape in (False, True):
        out = Path(tempfile.mkdtemp(prefix="mtbsim-shape-study-out-"))
        t0 = time.perf_counter()
        res = run_study(study_tree(args.n, args.duration, args.mode, shape), out,
                        workers=args.workers, progress=False, analyse=False)
        times[shape] = time.perf_counter() - t0
        ok = int((res.runs["status"] == "ok").sum())
        cpu[shape] = float(res.runs["cpu_time_s"].mean())
        print(f"study, {'shape varied' if shape else 'fixed shape '}: {args.n} runs of "
              f"{args.duration} s, {ok} ok, {times[shape]:.1f} s on {args.workers} workers "
              f"(a run {cpu[shape]:.3f} s of a worker's CPU, mean)")
    print(f"ratio {times[True] / times[False]:.2f}; overhead per new shape "
          f"{(times[True] - times[False]) * args.workers / args.n:.2f} s of one worker, "
          f"{cpu[True] - cpu[False]:.3f} s of its CPU (the runs' thread time: less "
          f"sensitive to the machine's other load)")
    vary = {"swimmer.head_semi_major": {"low": 0.8, "high": 1.2, "relative": True},
            "swimmer.tail_length": {"low": 0.8, "high": 1.2, "relative": True}}
    sc = load_scenario("msr1-wall", **{"simulation.duration": args.duration,
                                       "hydro.new_shape": args.mode,
                                       "population": {"size": args.cells, "seed": 1,
                                                      "vary": vary}})
    t0 = time.perf_counter()
    simulate_population(sc)
    print(f"population of {args.cells} cells varying head and tail length, "
          f"{args.duration} s: {time.perf_counter() - t0:.1f} s (one process)")


if __name__ == "__main__":
    main()
