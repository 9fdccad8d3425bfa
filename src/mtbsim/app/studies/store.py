"""``DIR/runs.parquet``: the rows of a study, appended as runs finish.

The table is a Parquet dataset directory: every flush writes one part file
``part-<time>-<random>.parquet`` under a temporary name and renames it (atomic on one
file system), so an interrupted study loses nothing that finished and never leaves a
half-written part. ``pandas.read_parquet(DIR / "runs.parquet")`` and
``pyarrow.dataset`` read the whole directory; :func:`read_runs` also does.
The units of the input and metric columns are stored in the schema's metadata
(key ``units``, a JSON object ``{column: unit}``).
"""

import json
import os
import time
import uuid
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

STATUS_OK = "ok"
STATUS_FAILED = "failed"
BOOK_COLUMNS = ("run_id", "status", "wall_time_s", "cpu_time_s", "error", "worker")
"""Columns of every row besides the inputs and metrics."""


def metric_unit(name: str) -> str:
    """The SI unit in a metric's name (``heading_error_rms_rad`` -> ``rad``), in UDUNITS
    spelling (``rad s-1``) as in ``result.nc``."""
    base = name.split(".")[0]
    for suffix, unit in (("_m_s", "m s-1"), ("_rad_s", "rad s-1"), ("_rad", "rad"),
                         ("_m", "m"), ("_s", "s"), ("_J", "J"), ("_A", "A"), ("_V", "V")):
        if base.endswith(suffix):
            return unit
    return "1"


class RunStore:
    """The runs table of one study directory."""

    def __init__(self, directory: str | Path):
        self.path = Path(directory) / "runs.parquet"

    def parts(self) -> list[Path]:
        """The finished part files, oldest first."""
        return sorted(self.path.glob("part-*.parquet")) if self.path.is_dir() else []

    def read(self) -> pd.DataFrame:
        """Every row so far (parts may differ in columns: they are aligned)."""
        frames = [pd.read_parquet(p) for p in self.parts()]
        frames = [f for f in frames if len(f)]
        if not frames:
            return pd.DataFrame(columns=list(BOOK_COLUMNS))
        return pd.concat(frames, ignore_index=True)

    def finished(self) -> set[str]:
        """Run ids with a row (ok or failed): a rerun skips them."""
        parts = self.parts()
        if not parts:
            return set()
        return {i for p in parts for i in pq.read_table(p, columns=["run_id"])["run_id"]
                .to_pylist()}

    def append(self, rows: list[dict], units: dict) -> Path | None:
        """Write ``rows`` as one new part file (atomically); returns its path."""
        if not rows:
            return None
        self.path.mkdir(parents=True, exist_ok=True)
        table = pa.Table.from_pandas(pd.DataFrame(rows), preserve_index=False)
        meta = dict(table.schema.metadata or {})
        meta[b"units"] = json.dumps(units).encode()
        table = table.replace_schema_metadata(meta)
        name = f"part-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet"
        tmp = self.path / f".{name}.tmp"
        pq.write_table(table, tmp)
        os.replace(tmp, self.path / name)
        return self.path / name

    def units(self) -> dict:
        """``{column: unit}`` merged over the part files."""
        out = {}
        for part in self.parts():
            meta = pq.read_schema(part).metadata or {}
            out.update(json.loads(meta.get(b"units", b"{}")))
        return out


def read_runs(directory: str | Path) -> pd.DataFrame:
    """The runs table of a study directory (one row per finished run)."""
    return RunStore(directory).read()
