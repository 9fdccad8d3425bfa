"""Command-line interface: a thin adapter (parse -> load -> simulate -> save).

Nothing heavy is imported at module level, so that ``--help`` answers at once: each
command imports what it needs when it runs.
"""

import argparse
import os
import sys
from pathlib import Path

from mtbsim import __version__

MAIN_JOB = ("paper-i", "paper-ii", "msr1-bulk", "msr1-wall", "msr1-uturn")
"""Scenarios run by ``make run``."""

DESCRIPTION = """\
Simulate a magnetotactic bacterium steered by a magnet on a PPR robot arm
(Tabak 2020), and look at the results: figures, exports, animations, reports."""

EXAMPLES = """\
examples:
  mtbsim presets                              list the shipped scenarios
  mtbsim keys swimmer                         every key of [swimmer], its unit and default
  mtbsim run paper-i                          results/paper-i/ (result.nc, metrics, figures)
  mtbsim run msr1-wall --duration "2 s" --set swimmer.tail_rate="130 Hz"
  mtbsim plot results/paper-i --format pdf    redraw the figures of a saved result
  mtbsim export results/paper-i --to mat      results/paper-i/result.mat for MATLAB
  mtbsim animate results/paper-i              results/paper-i/animation.mp4
  mtbsim report results/paper-i               results/paper-i/report.html

Run `mtbsim COMMAND --help` for the options of a command."""


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return value


def _window(text: str) -> tuple[float, float]:
    try:
        t0, t1 = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected T0,T1 in seconds, got {text!r}") from None
    if not 0 <= t0 < t1:
        raise argparse.ArgumentTypeError(f"expected 0 <= T0 < T1, got {text!r}")
    return t0, t1


def _add(sub, name: str, summary: str, description: str, examples: str = ""):
    epilog = f"examples:\n{examples}" if examples else None
    return sub.add_parser(name, help=summary, description=description, epilog=epilog,
                          formatter_class=argparse.RawDescriptionHelpFormatter)


def _scenario_options(p, duration: bool = True) -> None:
    if duration:
        p.add_argument("--duration", metavar="TIME",
                       help='simulated time: seconds or a quantity such as "2 s" or '
                            '"500 ms" (sets simulation.duration)')
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help='override a scenario key (repeatable), e.g. --set '
                        'swimmer.tail_rate="130 Hz"; see `mtbsim keys`')


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mtbsim", description=DESCRIPTION, epilog=EXAMPLES,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"mtbsim {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    cores = len(os.sched_getaffinity(0))

    run = _add(sub, "run", "run one or more scenarios and save their results",
               "Run scenarios and save each under OUT/<scenario name>/: result.nc (time "
               "series with units),\nmetrics.json, scenario.toml (resolved, in SI) and "
               "the figures. A run longer than ~2 s\nshows a progress bar on stderr.",
               "  mtbsim run paper-i\n  mtbsim run paper-i paper-ii --jobs 2\n"
               '  mtbsim run my.toml --duration "2 s" --set fluid.viscosity="1 cP" '
               "--out runs")
    run.add_argument("scenarios", nargs="+", metavar="SCENARIO",
                     help="preset name (see `mtbsim presets`) or TOML file")
    run.add_argument("--out", default="results", type=Path,
                     help="output folder; each result goes to OUT/<scenario name> "
                          "(default: results)")
    _scenario_options(run)
    run.add_argument("--no-figures", action="store_true", help="skip the figures")
    run.add_argument("--jobs", type=_jobs, default=cores, metavar="N",
                     help=f"scenarios run in parallel, at least 1 (default: every core, "
                          f"{cores})")
    run.add_argument("--quiet", action="store_true",
                     help="no progress bar and no compilation notice")

    val = _add(sub, "validate", "check a scenario and print it resolved (SI units)",
               "Load a scenario with its overrides, validate it and print it as TOML with "
               "every value\nin SI units (loadable again).",
               "  mtbsim validate msr1-uturn\n"
               "  mtbsim validate paper-i --set control.gains.K_p31=10")
    val.add_argument("scenario", metavar="SCENARIO", help="preset name or TOML file")
    _scenario_options(val, duration=False)

    sw = _add(sub, "sweep", "run a scenario once per value of one key",
              "Run a scenario once per value of one dotted key on every core and write "
              "one CSV row of\nmetrics per value.",
              '  mtbsim sweep paper-i arm.limits.lead_angle 0 \'"5 deg"\' \'"10 deg"\' '
              "--duration 1")
    sw.add_argument("scenario", metavar="SCENARIO", help="preset name or TOML file")
    sw.add_argument("key", metavar="KEY", help="dotted key, e.g. arm.limits.lead_angle")
    sw.add_argument("values", nargs="+", metavar="VALUE",
                    help='values in TOML syntax (a quantity in quotes: \'"5 deg"\')')
    sw.add_argument("--out", default="results/sweep.csv", type=Path,
                    help="CSV file (default: results/sweep.csv)")
    _scenario_options(sw)
    sw.add_argument("--jobs", type=_jobs, default=cores, metavar="N",
                    help=f"runs in parallel, at least 1 (default: every core, {cores})")
    sw.add_argument("--quiet", action="store_true",
                    help="no progress bar and no compilation notice")

    _add(sub, "presets", "list the shipped scenarios with their descriptions",
         "List the scenario presets shipped with mtbsim, each with the first sentence of "
         "its\ndescription.")

    keys = _add(sub, "keys", "list every scenario key: type, unit, default, source",
                "List the keys of a scenario file: type, SI unit, default (with its "
                "source) and allowed\nvalues. docs/scenario.md holds the same reference.",
                "  mtbsim keys\n  mtbsim keys swimmer\n  mtbsim keys arm.motor")
    keys.add_argument("section", nargs="?", metavar="SECTION",
                      help="only this table and the tables under it, e.g. swimmer, "
                           "control.reference")

    plot = _add(sub, "plot", "redraw every figure of a saved result",
                "Redraw the figures of a saved result folder without simulating (the "
                "same code draws\na run's own figures).",
                "  mtbsim plot results/paper-i\n"
                "  mtbsim plot results/paper-i --format pdf --out paper-figures\n"
                "  mtbsim plot results/paper-i --inset 2.0,2.1 --dpi 200")
    plot.add_argument("directory", type=Path, metavar="DIR", help="a result folder")
    plot.add_argument("--format", choices=("png", "pdf", "svg"), default="png",
                      help="file format (default: png)")
    plot.add_argument("--dpi", type=_positive, default=100, metavar="N",
                      help="resolution of raster figures, dots per inch (default: 100)")
    plot.add_argument("--out", type=Path, metavar="FOLDER",
                      help="where to write the figures (default: DIR)")
    plot.add_argument("--inset", type=_window, metavar="T0,T1",
                      help="time window of the zoomed insets, s (default: 0.1 s around "
                           "the largest heading error)")

    exp = _add(sub, "export", "write the time series as CSV, MATLAB .mat or Parquet",
               "Write the time series of a saved result with their units: csv (one column "
               "per component,\nthe unit in the header), mat (MATLAB: one variable per "
               "series and a struct `units`) or\nparquet (units in the column metadata).",
               "  mtbsim export results/paper-i --to mat\n"
               "  mtbsim export results/paper-i --to csv --out paper-i.csv")
    exp.add_argument("directory", type=Path, metavar="DIR", help="a result folder")
    exp.add_argument("--to", required=True, choices=("csv", "mat", "parquet"),
                     help="file format")
    exp.add_argument("--out", type=Path, metavar="FILE",
                     help="output file (default: DIR/result.<format>)")
    exp.add_argument("--force", action="store_true", help="overwrite an existing file")

    ani = _add(sub, "animate", "render a top-view animation of a saved result",
               "Render the top view of a saved run: the cell (drawn to scale in a "
               "magnified inset), its\ntrajectory, the magnet's footprint and yaw, the "
               "field direction at the cell and the time.\nmp4 needs imageio-ffmpeg, gif "
               "Pillow (both installed with mtbsim).",
               "  mtbsim animate results/paper-i\n"
               "  mtbsim animate results/msr1-uturn --out uturn.gif --speed 2")
    ani.add_argument("directory", type=Path, metavar="DIR", help="a result folder")
    ani.add_argument("--out", type=Path, metavar="FILE",
                     help="FILE.mp4 or FILE.gif (default: DIR/animation.mp4)")
    ani.add_argument("--speed", type=_positive, default=1.0, metavar="X",
                     help="simulated seconds per second of video (default: 1)")
    ani.add_argument("--fps", type=_jobs, default=25, metavar="N",
                     help="frames per second of video (default: 25)")
    ani.add_argument("--force", action="store_true", help="overwrite an existing file")

    rep = _add(sub, "report", "write a one-page HTML report of a saved result",
               "Write a self-contained HTML page (figures embedded, no server needed): "
               "the scenario,\nits metrics, the energy balance, the figures and the "
               "provenance of the result.",
               "  mtbsim report results/paper-i")
    rep.add_argument("directory", type=Path, metavar="DIR", help="a result folder")
    rep.add_argument("--out", type=Path, metavar="FILE",
                     help="output file (default: DIR/report.html)")
    rep.add_argument("--force", action="store_true", help="overwrite an existing file")

    bench = _add(sub, "bench", "print the benchmark table",
                 "Measure speed, memory and start-up (the table of docs/performance.md).")
    bench.add_argument("--quick", action="store_true",
                       help="skip the batch, memory and start-up measurements")
    main_job = _add(sub, "run-main", "the main job of `make run`",
                    f"Run {', '.join(MAIN_JOB)} with their figures.")
    main_job.add_argument("--out", default="results", type=Path,
                          help="output folder (default: results)")
    return p


def _load(name: str, assignments: list[str], duration: str | None):
    from mtbsim.app.config import load_scenario, parse_assignment

    overrides = dict(parse_assignment(a) for a in assignments)
    if duration is not None:
        overrides["simulation.duration"] = duration
    return load_scenario(name, **overrides)


def _run_one(scenario, out: Path, figures: bool, quiet: bool = True) -> str:
    """Simulate one scenario, streaming its series to disk, and save its result."""
    import shutil
    import tempfile

    from mtbsim.app.api import simulate
    from mtbsim.app.progress import RunProgress

    out.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=f".{scenario.name}.run.", dir=out))
    bar = RunProgress(scenario.name, scenario.simulation.duration, quiet=quiet)
    try:
        result = simulate(scenario, stream_to=scratch / "result.nc", progress=bar.update)
        bar.close()
        path = result.save(out / scenario.name, figures=figures)
        result.close()
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    m = result.metrics
    return (f"{scenario.name}: {m['simulated_time_s']:.3g} s simulated in "
            f"{m['wall_time_s']:.3g} s -> {path}")


def _run(names, out: Path, assignments, duration, figures: bool, jobs: int,
         quiet: bool = False) -> None:
    from mtbsim.app.progress import BatchProgress, cold_cache_notice

    scenarios = [_load(n, assignments, duration) for n in names]  # validate all first
    notice = None if quiet else cold_cache_notice(s.mode for s in scenarios)
    if notice:
        print(notice, file=sys.stderr, flush=True)
    if jobs > 1 and len(scenarios) > 1:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        batch = BatchProgress(len(scenarios), quiet=quiet)
        with ProcessPoolExecutor(max_workers=min(jobs, len(scenarios))) as pool:
            futures = [pool.submit(_run_one, s, out, figures) for s in scenarios]
            for future in as_completed(futures):
                future.result()
                batch.update()
        batch.close()
        for future in futures:
            print(future.result())
    else:
        for scenario in scenarios:
            print(_run_one(scenario, out, figures, quiet=quiet))


def _presets() -> None:
    from mtbsim.app.config import preset_descriptions

    rows = preset_descriptions()
    width = max(len(name) for name in rows)
    for name, text in rows.items():
        print(f"{name:<{width}}  {text}")


def _keys(section: str | None) -> None:
    from mtbsim.app.config import ConfigError
    from mtbsim.app.keys import as_text, select

    try:
        print(as_text(select(section)), end="")
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def _sweep(args) -> None:
    from mtbsim.app.config import parse_assignment
    from mtbsim.app.progress import BatchProgress, cold_cache_notice
    from mtbsim.app.study import sweep, write_csv

    overrides = dict(parse_assignment(a) for a in args.set)
    if args.duration is not None:
        overrides["simulation.duration"] = args.duration
    values = [parse_assignment(f"v={v}")[1] for v in args.values]
    notice = None if args.quiet else cold_cache_notice(
        [_load(args.scenario, args.set, args.duration).mode])
    if notice:
        print(notice, file=sys.stderr, flush=True)
    batch = BatchProgress(len(values), quiet=args.quiet)
    rows = sweep(args.scenario, args.key, values, workers=args.jobs,
                 progress=batch.update, **overrides)
    batch.close()
    print(f"{len(rows)} runs -> {write_csv(rows, args.out)}")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``mtbsim`` command; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "presets":
            _presets()
        elif args.command == "keys":
            _keys(args.section)
        elif args.command == "validate":
            from mtbsim.app.config import scenario_to_toml

            print(scenario_to_toml(_load(args.scenario, args.set, None)), end="")
        elif args.command == "run":
            _run(args.scenarios, args.out, args.set, args.duration, not args.no_figures,
                 args.jobs, args.quiet)
        elif args.command == "sweep":
            _sweep(args)
        elif args.command == "plot":
            from mtbsim.app.plots import plot_saved

            files = plot_saved(args.directory, args.out, fmt=args.format, dpi=args.dpi,
                               inset=args.inset)
            print(f"{len(files)} figures -> {files[0].parent if files else args.directory}")
        elif args.command == "export":
            from mtbsim.app.export import export

            print(export(args.directory, args.to, args.out, force=args.force))
        elif args.command == "animate":
            from mtbsim.app.animate import animate

            print(animate(args.directory, args.out, speed=args.speed, fps=args.fps,
                          force=args.force))
        elif args.command == "report":
            from mtbsim.app.report import write_report

            print(write_report(args.directory, args.out, force=args.force))
        elif args.command == "bench":
            from mtbsim.app.bench import main as bench_main

            return bench_main(["--quick"] if args.quick else [])
        elif args.command == "run-main":
            _run(MAIN_JOB, args.out, [], None, True, len(os.sched_getaffinity(0)))
    except Exception as exc:
        from mtbsim.app.config import ConfigError  # imported only once there is an error
        from mtbsim.simulate.runs import SimulationError

        if not isinstance(exc, ConfigError | SimulationError):
            raise
        print(f"mtbsim: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
