"""Parameter studies: ``sweep`` one scenario key over values on every core, and the
``mtbsim study`` / ``mtbsim tune`` commands (the engine is :mod:`mtbsim.app.studies`,
imported only when one of them runs)."""

import csv
import os
from pathlib import Path

from mtbsim.app.api import simulate_many
from mtbsim.app.config import load_scenario


def flatten(metrics: dict) -> dict:
    """Nested metrics as one level: ``{"position_error_max_m.x": ...}``."""
    out = {}
    for key, value in metrics.items():
        if isinstance(value, dict):
            out.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            out[key] = value
    return out


def sweep(scenario, key: str, values, workers: int | None = None, **overrides) -> list:
    """Run ``scenario`` once per value of the dotted ``key``; returns one row per run.

    Every scenario is validated before any runs, so a bad value fails at once with a
    message naming the key. Rows hold the value in SI and the flattened metrics.
    """
    from mtbsim.app.studies.spec import resolve_key

    scenarios = [load_scenario(scenario, **{**overrides, key: v}) for v in values]
    si = [resolve_key(s, key, str(scenario))[0] for s in scenarios]
    results = simulate_many(scenarios, workers=workers, keep_series=False)
    return [{key: v, **flatten(m)} for v, m in zip(si, results, strict=True)]


def sweep_units(scenario, key: str, rows: list) -> dict:
    """``{column: SI unit}`` of sweep rows: the key's unit and each metric's."""
    from mtbsim.app.studies.spec import key_unit
    from mtbsim.app.studies.store import metric_unit

    units = {k: metric_unit(k) for row in rows for k in row}
    units[key] = key_unit(load_scenario(scenario), key)
    return units


def write_csv(rows: list, path: str | Path, units: dict | None = None) -> Path:
    """Write sweep rows as CSV (one column per metric), atomically.

    Values are in SI; with ``units`` each header is ``name [unit]``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    columns = list(dict.fromkeys(k for row in rows for k in row))
    units = units or {}
    with tmp.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([f"{c} [{units[c]}]" if c in units else c for c in columns])
        writer.writerows([row.get(c, "") for c in columns] for row in rows)
    tmp.replace(path)
    return path


def add_study_commands(sub) -> None:
    """Add the ``study`` and ``tune`` subcommands to the CLI's subparsers."""
    for command, text in (("study", "run a study file (designs, sensitivity, Monte "
                                    "Carlo) on a Dask cluster"),
                          ("tune", "tune gains of a study file (optuna, NSGA-II) on a "
                                   "Dask cluster")):
        p = sub.add_parser(command, help=text)
        p.add_argument("study", metavar="STUDY.toml", type=Path)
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
