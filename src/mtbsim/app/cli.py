"""Command-line interface: a thin adapter (parse -> load -> simulate -> save)."""

import argparse
import os
import sys
from pathlib import Path

from mtbsim import __version__
from mtbsim.app.config import ConfigError, load_scenario, parse_assignment, preset_names
from mtbsim.app.study import STUDY_COMMANDS, add_study_commands, study_command
from mtbsim.simulate.runs import SimulationError

MAIN_JOB = ("paper-i", "paper-ii", "msr1-bulk", "msr1-wall", "msr1-uturn")
"""Scenarios run by ``make run``."""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mtbsim", description=__doc__)
    p.add_argument("--version", action="version", version=f"mtbsim {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run one or more scenarios and save their results")
    run.add_argument("scenarios", nargs="+", metavar="SCENARIO",
                     help="preset name or TOML file")
    run.add_argument("--out", default="results", type=Path,
                     help="output folder; each result goes to OUT/<scenario name>")
    run.add_argument("--duration", type=float, help="simulated time, s")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scenario key, e.g. --set simulation.dt=1e-4")
    run.add_argument("--no-figures", action="store_true", help="skip the figures")
    run.add_argument("--jobs", type=int, default=len(os.sched_getaffinity(0)),
                     help="scenarios run in parallel (default: every core)")

    val = sub.add_parser("validate", help="check a scenario and print it resolved")
    val.add_argument("scenario", metavar="SCENARIO")
    val.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")

    sw = sub.add_parser("sweep", help="run a scenario once per value of one key")
    sw.add_argument("scenario", metavar="SCENARIO")
    sw.add_argument("key", metavar="KEY", help="dotted key, e.g. arm.limits.lead_angle")
    sw.add_argument("values", nargs="+", metavar="VALUE", help="values (TOML syntax)")
    sw.add_argument("--out", default="results/sweep.csv", type=Path, help="CSV file")
    sw.add_argument("--duration", type=float, help="simulated time, s")
    sw.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    sw.add_argument("--jobs", type=int, default=len(os.sched_getaffinity(0)))

    add_study_commands(sub)
    sub.add_parser("presets", help="list the shipped scenario presets")
    bench = sub.add_parser("bench", help="print the benchmark table")
    bench.add_argument("--quick", action="store_true",
                       help="skip the batch, memory and start-up measurements")
    main_job = sub.add_parser("run-main", help="the main job of `make run`")
    main_job.add_argument("--out", default="results", type=Path)
    return p


def _load(name: str, assignments: list[str], duration: float | None):
    overrides = dict(parse_assignment(a) for a in assignments)
    if duration is not None:
        overrides["simulation.duration"] = duration
    return load_scenario(name, **overrides)


def _run_one(scenario, out: Path, figures: bool) -> str:
    """Simulate one scenario, streaming its series to disk, and save its result."""
    import shutil
    import tempfile

    from mtbsim.app.api import simulate

    out.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=f".{scenario.name}.run.", dir=out))
    try:
        result = simulate(scenario, stream_to=scratch / "result.nc")
        path = result.save(out / scenario.name, figures=figures)
        result.close()
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    m = result.metrics
    return (f"{scenario.name}: {m['simulated_time_s']:.3g} s simulated in "
            f"{m['wall_time_s']:.3g} s -> {path}")


def _run(names, out: Path, assignments, duration, figures: bool, jobs: int) -> None:
    scenarios = [_load(n, assignments, duration) for n in names]  # validate all first
    if jobs > 1 and len(scenarios) > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=min(jobs, len(scenarios))) as pool:
            futures = [pool.submit(_run_one, s, out, figures) for s in scenarios]
            for future in futures:
                print(future.result())
    else:
        for scenario in scenarios:
            print(_run_one(scenario, out, figures))


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``mtbsim`` command; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "presets":
            for name in preset_names():
                print(name)
        elif args.command == "validate":
            from mtbsim.app.config import scenario_to_toml

            print(scenario_to_toml(_load(args.scenario, args.set, None)), end="")
        elif args.command == "run":
            _run(args.scenarios, args.out, args.set, args.duration, not args.no_figures,
                 args.jobs)
        elif args.command == "sweep":
            from mtbsim.app.study import sweep, sweep_units, write_csv

            overrides = dict(parse_assignment(a) for a in args.set)
            if args.duration is not None:
                overrides["simulation.duration"] = args.duration
            values = [parse_assignment(f"v={v}")[1] for v in args.values]
            rows = sweep(args.scenario, args.key, values, workers=args.jobs, **overrides)
            units = sweep_units(args.scenario, args.key, rows)
            print(f"{len(rows)} runs -> {write_csv(rows, args.out, units)}")
        elif args.command in STUDY_COMMANDS:
            return study_command(args)
        elif args.command == "bench":
            from mtbsim.app.bench import main as bench_main

            return bench_main(["--quick"] if args.quick else [])
        elif args.command == "run-main":
            _run(MAIN_JOB, args.out, [], None, True, len(os.sched_getaffinity(0)))
    except (ConfigError, SimulationError) as exc:
        print(f"mtbsim: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
