"""Parameter sweeps: ``sweep`` one scenario key over values on every core (studies of
many keys: :mod:`mtbsim.app.studies`, the CLI glue: :mod:`mtbsim.app.studies.commands`)."""

import csv
from pathlib import Path

from mtbsim.app.config.loading import load_scenario
from mtbsim.app.run.api import simulate_many


def flatten(metrics: dict) -> dict:
    """Nested metrics as one level: ``{"position_error_max_m.x": ...}``."""
    out = {}
    for key, value in metrics.items():
        if isinstance(value, dict):
            out.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            out[key] = value
    return out


def sweep(scenario, key: str, values, workers: int | None = None, progress=None,
          **overrides) -> list:
    """Run ``scenario`` once per value of the dotted ``key``; returns one row per run.

    Every scenario is validated before any runs, so a bad value fails at once with a
    message naming the key. Rows hold the value in SI and the flattened metrics;
    ``progress`` is called with 1 as each run finishes.
    """
    from mtbsim.app.config.inputs import resolve_key

    scenarios = [load_scenario(scenario, **{**overrides, key: v}) for v in values]
    si = [resolve_key(s, key, str(scenario))[0] for s in scenarios]
    results = simulate_many(scenarios, workers=workers, keep_series=False,
                            progress=progress)
    return [{key: v, **flatten(m)} for v, m in zip(si, results, strict=True)]


def sweep_units(scenario, key: str, rows: list) -> dict:
    """``{column: SI unit}`` of sweep rows: the key's unit and each metric's."""
    from mtbsim.app.config.inputs import key_unit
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
