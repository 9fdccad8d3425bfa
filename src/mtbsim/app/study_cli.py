"""The ``mtbsim study`` and ``mtbsim tune`` commands: their arguments and dispatch.

Light on purpose (the CLI's ``--help`` imports it): the engine, :mod:`mtbsim.app.studies`,
is imported only when one of the commands runs.
"""

import os
from pathlib import Path


def add_study_commands(sub) -> None:
    """Add the ``study`` and ``tune`` subcommands to the CLI's subparsers."""
    for command, text in (("study", "run a study file (designs, sensitivity, Monte "
                                    "Carlo) on a Dask cluster"),
                          ("tune", "tune gains of a study file (optuna, NSGA-II) on a "
                                   "Dask cluster")):
        p = sub.add_parser(command, help=text)
        p.add_argument("study", metavar="STUDY", type=Path,
                       help="a study file, or the name of a packaged study "
                            "(paper-i-sobol, paper-i-morris, paper-i-moment-mc, paper-i-tune)")
        p.add_argument("--out", type=Path, help="output folder (default: results/<name>)")
        p.add_argument("--scheduler", metavar="ADDRESS",
                       help="a running Dask scheduler, tcp://HOST:PORT (default: a local "
                            "cluster of --workers processes)")
        p.add_argument("--workers", type=int, default=len(os.sched_getaffinity(0)),
                       help="local worker processes (default: every core)")
        p.add_argument("--no-progress", action="store_true", help="no progress bar")
        if command == "tune":
            p.add_argument("--trials", type=int, help="total trials (default: the file's)")


STUDY_COMMANDS = ("study", "tune")
"""Subcommands handled by :func:`study_command`."""


def study_command(args) -> int:
    """Run ``mtbsim study`` or ``mtbsim tune``; ConfigError propagates (exit 2)."""
    from mtbsim.app.studies import run_study
    from mtbsim.app.studies.spec import load_study

    study = load_study(args.study)
    out = args.out or Path("results") / study.name
    common = {"scheduler": args.scheduler, "workers": args.workers,
              "progress": not args.no_progress}
    if args.command == "tune":
        from mtbsim.app.studies.tuning import run_tuning

        res = run_tuning(study, out, trials=args.trials, **common)
        print(f"{study.name}: {res.executed} trials run, front of {len(res.front)} -> {out}")
        for ref, c in res.chosen.items():
            print(f"  beats {ref}: trial {c['trial']} -> {c['file']}")
        return 0
    res = run_study(study, out, **common)
    failed = int((res.runs["status"] != "ok").sum())
    print(f"{study.name}: {len(res.runs)} runs ({res.executed} executed, {failed} failed) "
          f"-> {out / 'runs.parquet'}")
    for f in res.analysis.get("files", []):
        print(f"  {f}")
    if "skipped" in res.analysis:
        print(f"  analysis skipped: {res.analysis['skipped']}")
    return 0
