"""Command-line interface: a thin adapter (parse -> load -> simulate -> save).

``mtbsim run`` checks everything it can before any run starts: the scenarios, their
result folders ``OUT/<name>`` (distinct, not locked by another process, free or, with
``--force``, an earlier mtbsim result), the output folder and the free disk space. A run
with ``--set`` overrides and no name of its own is named after them
(:func:`variant_name`). The runs go to worker processes; SIGINT or SIGTERM stops them,
removes their scratch folders and exits with 128 + the signal number.
"""

import argparse
import contextlib
import hashlib
import math
import os
import re
import shutil
import signal
import sys
from pathlib import Path

from mtbsim import __version__
from mtbsim.app.config import ConfigError, load_scenario, parse_assignment, preset_names
from mtbsim.app.result import OutputError, check_target, lock, remove_scratch, staged
from mtbsim.model.scenario import NAME_LENGTH
from mtbsim.simulate.runs import SimulationError

MAIN_JOB = ("paper-i", "paper-ii", "msr1-bulk", "msr1-wall", "msr1-uturn")
"""Scenarios run by ``make run``."""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mtbsim", description=__doc__.split("\n\n")[0])
    p.add_argument("--version", action="version", version=f"mtbsim {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run one or more scenarios and save their results")
    run.add_argument("scenarios", nargs="+", metavar="SCENARIO",
                     help="preset name or TOML file")
    run.add_argument("--out", default="results", type=Path,
                     help="output folder; each result goes to OUT/<scenario name>")
    run.add_argument("--name", help="name of the run and its result folder (one scenario; "
                     "default: the scenario's name, with the --set overrides appended)")
    run.add_argument("--force", action="store_true",
                     help="replace earlier mtbsim results of the same name (never other "
                     "files)")
    run.add_argument("--allow-large", action="store_true",
                     help="run even if the time series may not fit the free disk space")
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

    sub.add_parser("presets", help="list the shipped scenario presets")
    bench = sub.add_parser("bench", help="print the benchmark table")
    bench.add_argument("--quick", action="store_true",
                       help="skip the batch, memory and start-up measurements")
    main_job = sub.add_parser("run-main", help="the main job of `make run`")
    main_job.add_argument("--out", default="results", type=Path)
    return p


def variant_name(base: str, assignments: list[str]) -> str:
    """The result name of a run with ``--set`` overrides and no name of its own.

    ``base__key_value__key_value`` with every run of characters other than letters,
    digits, ``.``, ``-`` and ``_`` replaced by ``_``, e.g. ``paper-i`` with
    ``arm.magnet_height=0.1`` gives ``paper-i__arm.magnet_height_0.1``. A name longer
    than the limit becomes ``base__`` and 12 hex digits of a hash of the overrides.
    """
    parts = [base]
    for text in assignments:
        key, raw = (s.strip() for s in text.split("=", 1))
        parts.append(re.sub(r"[^A-Za-z0-9._-]+", "_", f"{key}={raw}").strip("_"))
    name = "__".join(parts)
    if len(name) > NAME_LENGTH:
        digest = hashlib.sha256("\n".join(assignments).encode()).hexdigest()[:12]
        name = f"{base[:NAME_LENGTH - 14]}__{digest}"
    return name


def _load(source: str, assignments: list[str], duration: float | None,
          name: str | None = None):
    """Load a scenario with the CLI's overrides; ``--set`` overrides without a name
    (``--name`` or ``--set name=...``) give the run a :func:`variant_name`."""
    overrides = dict(parse_assignment(a) for a in assignments)
    if duration is not None:
        overrides["simulation.duration"] = duration
    if name is not None:
        overrides["name"] = name
    scenario = load_scenario(source, **overrides)
    if name is None and "name" not in overrides and assignments:
        scenario = load_scenario(source, **overrides,
                                 name=variant_name(scenario.name, assignments))
    return scenario


def _targets(sources: list[str], scenarios, out: Path) -> list[Path]:
    """Result folder of each run; refuses two runs that would write the same one."""
    seen: dict[str, int] = {}
    for i, scenario in enumerate(scenarios):
        target = os.path.abspath(out / scenario.name)
        if target in seen:
            j = seen[target]
            raise ConfigError(f"name: {sources[j]!r} and {sources[i]!r} would both write "
                              f"{out / scenario.name}; give each run its own name "
                              "(name = \"...\" in the file, or --name)")
        seen[target] = i
    return [out / s.name for s in scenarios]


def _size(n: float) -> str:
    units = ("B", "kB", "MB", "GB", "TB", "PB")
    i = min(int(math.log10(max(n, 1.0)) // 3), len(units) - 1)
    return f"{n / 1000**i:.3g} {units[i]}"


def _check_disk(scenarios, out: Path) -> None:
    """Refuse runs whose series cannot fit the free space of ``out``'s file system
    (``out`` exists)."""
    from mtbsim.app.api import output_bytes

    need = sum(output_bytes(s) for s in scenarios)
    free = shutil.disk_usage(out).free
    if need > free:
        raise ConfigError(f"simulation.duration: the time series would need about "
                          f"{_size(need)}, {out} has {_size(free)} free; shorten the run, "
                          "raise simulation.output_interval or pass --allow-large")


def _duration_text(seconds: float) -> str:
    for unit, size in (("years", 3.156e7), ("days", 86400.0), ("h", 3600.0),
                       ("min", 60.0)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


LONG_RUN_STEPS = 200_000
"""Runs with more swimmer steps get a wall-time estimate (a short timed run first)."""

LONG_RUN_S = 60.0
"""Expected wall time above which a run is announced, s."""


def _announce_long_runs(scenarios) -> None:
    from mtbsim.app.api import expected_wall_time
    from mtbsim.simulate.runs import step_counts

    for scenario in scenarios:
        sim = scenario.simulation
        if step_counts(sim.duration, sim.dt, sim.output_interval)[0] < LONG_RUN_STEPS:
            continue
        wall = expected_wall_time(scenario)
        if wall > LONG_RUN_S:
            print(f"mtbsim: {scenario.name}: {sim.duration:.3g} s simulated will take about "
                  f"{_duration_text(wall)} on this machine", file=sys.stderr, flush=True)


def _run_one(scenario, target: Path, figures: bool, force: bool) -> str:
    """Simulate one scenario, streaming its series into a scratch folder that becomes
    its result folder ``target`` at the end (the caller holds the lock)."""
    from mtbsim.app.api import simulate

    with staged(target, force) as folder:
        result = simulate(scenario, stream_to=folder / "result.nc")
        result.write_files(folder, figures)
        result.close()
    return (f"{scenario.name}: {result.metrics['simulated_time_s']:.3g} s simulated in "
            f"{result.provenance['wall_time_s']:.3g} s -> {target}")


def _worker_signals() -> None:
    """A parallel worker ignores Ctrl-C (the parent stops it) and dies on SIGTERM."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


RUN_ERRORS = (ConfigError, OutputError, SimulationError, OSError)


def _execute(scenarios, targets, figures: bool, force: bool, jobs: int, stop) -> list[str]:
    """Run every scenario in worker processes, printing one line per finished run;
    returns the errors of the runs that failed (the others still finish and are saved).

    The runs go to workers even with ``jobs == 1`` so that this process only waits and
    notices a signal within 0.1 s whatever the workers are computing.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    errors = []
    # fork: the workers start at once with the modules already imported
    pool = ProcessPoolExecutor(max(1, min(jobs, len(scenarios))), initializer=_worker_signals,
                               mp_context=multiprocessing.get_context("fork"))
    try:
        futures = [pool.submit(_run_one, s, t, figures, force)
                   for s, t in zip(scenarios, targets, strict=True)]
        for scenario, future in zip(scenarios, futures, strict=True):
            while not future.done():
                stop.check()
                wait([future], timeout=0.1)
            try:
                print(future.result(), flush=True)
            except (*RUN_ERRORS, BrokenProcessPool) as exc:
                errors.append(f"{scenario.name}: {_message(exc)}")
    except BaseException:  # interrupted: stop the workers now
        for child in multiprocessing.active_children():
            child.terminate()
        raise
    finally:
        pool.shutdown(cancel_futures=True)
    return errors


def _run(sources, out: Path, assignments, duration, figures: bool, jobs: int, stop, *,
         name: str | None = None, force: bool = False, allow_large: bool = False) -> None:
    """Check everything that can be checked, then run: scenarios, names, free disk
    space, result folders and their locks, before any run starts."""
    if name is not None and len(sources) > 1:
        raise ConfigError(f"name: --name names one run, but {len(sources)} scenarios "
                          "were given")
    scenarios = [_load(s, assignments, duration, name) for s in sources]
    targets = _targets(list(sources), scenarios, out)
    with contextlib.ExitStack() as stack:
        for target in targets:
            stack.enter_context(lock(target))
        for target in targets:
            check_target(target, force)
        if not allow_large:
            _check_disk(scenarios, out)
        try:
            _announce_long_runs(scenarios)
            stop.check()
            errors = _execute(scenarios, targets, figures, force, jobs, stop)
        finally:  # after an interruption: what killed workers left behind
            for target in targets:
                remove_scratch(target)
    if errors:
        raise _RunsFailed(errors)


class _RunsFailed(Exception):
    """Some runs failed; the others are saved."""


class Interrupted(BaseException):
    """SIGINT or SIGTERM arrived; unwinds the command so that it can clean up."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


class _Stop:
    """Catches SIGINT and SIGTERM while a command runs.

    The handler raises :class:`Interrupted` at once, and also records the signal: an
    exception raised in a finalizer or weakref callback is swallowed by Python, so the
    run loop also calls :meth:`check`. Later signals are ignored (the clean-up runs in
    peace); the previous handlers come back on :meth:`restore`.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.signum = None
        self._previous = {sig: signal.signal(sig, self._handle) for sig in self.SIGNALS}

    def _handle(self, signum, frame) -> None:
        self.signum = signum
        for sig in self.SIGNALS:
            signal.signal(sig, signal.SIG_IGN)
        raise Interrupted(signum)

    def check(self) -> None:
        """Raise :class:`Interrupted` if a signal has arrived."""
        if self.signum is not None:
            raise Interrupted(self.signum)

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def _message(exc: BaseException) -> str:
    """One line for an error: a file-system error as path and reason."""
    if isinstance(exc, OSError) and exc.strerror:
        return f"{exc.filename}: {exc.strerror}" if exc.filename else exc.strerror
    return str(exc)


def _check_csv_target(path: Path) -> None:
    """Refuse a sweep's CSV path that cannot be written, before any run."""
    import tempfile

    if path.is_dir():
        raise OutputError(f"{path}: is a folder; --out names the CSV file")
    parent = path.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=parent):
            pass
    except FileExistsError:
        raise OutputError(f"{parent}: exists and is not a folder") from None
    except OSError as exc:
        raise OutputError(f"{parent}: cannot write here: {exc.strerror or exc}") from None


def _command(args, stop) -> int:
    if args.command == "presets":
        for name in preset_names():
            print(name)
    elif args.command == "validate":
        from mtbsim.app.config import scenario_to_toml

        print(scenario_to_toml(_load(args.scenario, args.set, None)), end="")
    elif args.command == "run":
        _run(args.scenarios, args.out, args.set, args.duration, not args.no_figures,
             args.jobs, stop, name=args.name, force=args.force, allow_large=args.allow_large)
    elif args.command == "sweep":
        from mtbsim.app.study import sweep, write_csv

        _check_csv_target(args.out)
        overrides = dict(parse_assignment(a) for a in args.set)
        if args.duration is not None:
            overrides["simulation.duration"] = args.duration
        values = [parse_assignment(f"v={v}")[1] for v in args.values]
        rows = sweep(args.scenario, args.key, values, workers=args.jobs, **overrides)
        print(f"{len(rows)} runs -> {write_csv(rows, args.out)}")
    elif args.command == "bench":
        from mtbsim.app.bench import main as bench_main

        return bench_main(["--quick"] if args.quick else [])
    elif args.command == "run-main":
        _run(MAIN_JOB, args.out, [], None, True, len(os.sched_getaffinity(0)), stop,
             force=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``mtbsim`` command; returns the exit status.

    Exit status: 0 done; 2 bad input, an output that cannot be written, or a failed
    run (one line each on stderr); for ``run``, 128 + the signal number (130 Ctrl-C,
    143 SIGTERM) when interrupted, after removing the unfinished results.
    """
    args = _parser().parse_args(argv)
    stop = _Stop() if args.command in ("run", "run-main") else None
    try:
        return _command(args, stop)
    except (ConfigError, OutputError, SimulationError, OSError) as exc:
        print(f"mtbsim: error: {_message(exc)}", file=sys.stderr)
    except _RunsFailed as exc:
        for line in exc.args[0]:
            print(f"mtbsim: error: {line}", file=sys.stderr)
    except Interrupted as exc:
        print(f"mtbsim: interrupted by {signal.Signals(exc.signum).name}; unfinished "
              "results removed", file=sys.stderr)
        return 128 + exc.signum
    finally:
        if stop is not None:
            stop.restore()
    return 2


if __name__ == "__main__":
    sys.exit(main())
