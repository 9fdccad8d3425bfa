"""Parameter studies: sweep one scenario key over values, on every core."""

import csv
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


def sweep(scenario, key: str, values, workers: int | None = None, progress=None,
          **overrides) -> list:
    """Run ``scenario`` once per value of the dotted ``key``; returns one row per run.

    Every scenario is validated before any runs, so a bad value fails at once with a
    message naming the key. Rows hold the value and the flattened metrics;
    ``progress`` is called with 1 as each run finishes.
    """
    values = list(values)
    scenarios = [load_scenario(scenario, **{**overrides, key: v}) for v in values]
    results = simulate_many(scenarios, workers=workers, keep_series=False,
                            progress=progress)
    return [{key: v, **flatten(m)} for v, m in zip(values, results, strict=True)]


def write_csv(rows: list, path: str | Path) -> Path:
    """Write sweep rows as CSV (one column per metric), atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    columns = list(dict.fromkeys(k for row in rows for k in row))
    with tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)
    return path
