"""The calibration table of the fast hydrodynamic model: built once per geometry, on disk.

The table (:mod:`mtbsim.physics.hydro.calibrated`) depends on the swimmer's shape and
the reference's resolution only (it is stored for unit viscosity; resistance and
propulsion scale with ``mu``). The tables of the shipped species at the default
resolution come with the package (``mtbsim/hydro_tables/``); any other is kept in
``$XDG_CACHE_HOME/mtbsim/hydro/<hash>.npz`` (default ``~/.cache``; ``MTBSIM_CACHE_DIR``
overrides the folder), the hash taken over the geometry, the resolution, the table's
nodes and a format version. Writing goes to a temporary file renamed into place, so a
reader never sees half a table; a file that cannot be read is rebuilt.
"""

import hashlib
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from importlib import resources
from pathlib import Path
from typing import NamedTuple

import numpy as np

from mtbsim.physics.hydro.calibrated import (
    GAP_NODES,
    N_PSI,
    PITCH_NODES,
    fourier_coefficients,
    free_space_layer,
    monotone_slopes,
    table_node,
)

FORMAT_VERSION = 3


class HydroTableError(ValueError):
    """The calibration table cannot be built for this geometry."""


class HydroTable(NamedTuple):
    """Fourier coefficients of the table and its nodes (SI, unit viscosity)."""

    table: np.ndarray
    log_gaps: np.ndarray
    pitches: np.ndarray


def geometry_of(swimmer) -> dict:
    """The shape parameters the table depends on, from a Swimmer record (SI)."""
    return {"a": swimmer.head_semi_major, "b": swimmer.head_semi_minor,
            "helix_radius": swimmer.helix_radius, "pitch": swimmer.helix_pitch,
            "length": swimmer.tail_length, "filament_radius": swimmer.filament_radius,
            "chirality": float(swimmer.chirality)}


def cache_dir() -> Path:
    """The folder of the cached tables."""
    override = os.environ.get("MTBSIM_CACHE_DIR")
    if override:
        return Path(override)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "mtbsim" / "hydro"


def table_key(geometry: dict, resolution: int) -> str:
    """Hash of everything the table depends on."""
    blob = json.dumps({"geometry": {k: float(f"{v:.12g}") for k, v in geometry.items()},
                       "resolution": resolution, "gaps": GAP_NODES, "pitches": PITCH_NODES,
                       "n_psi": N_PSI, "version": FORMAT_VERSION}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def _node(job):
    geometry, resolution, gap, pitch = job
    return table_node(geometry, 1.0, resolution, gap, pitch)


def _progress(done: int, total: int) -> None:
    width = 30
    filled = width * done // total
    sys.stderr.write(f"\rmtbsim: building the hydrodynamic table [{'#' * filled}"
                     f"{'.' * (width - filled)}] {done}/{total}")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def build_table(geometry: dict, resolution: int, workers: int = 2,
                progress: bool = True) -> HydroTable:
    """Compute the table from the reference (minutes; ``workers`` processes).

    Raises
    ------
    HydroTableError
        When a node fails (singular system, non-finite or non-positive resistance).
    """
    b = geometry["b"]
    jobs = [(geometry, resolution, g * b, p) for g in GAP_NODES for p in PITCH_NODES]
    jobs.append((geometry, resolution, np.inf, 0.0))
    results = [None] * len(jobs)
    try:
        if workers > 1:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                mapped = pool.map(_node, jobs)
                for i, res in enumerate(mapped):
                    results[i] = res
                    if progress:
                        _progress(i + 1, len(jobs))
        else:
            for i, job in enumerate(jobs):
                results[i] = _node(job)
                if progress:
                    _progress(i + 1, len(jobs))
    except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
        raise HydroTableError(f"hydro.model: cannot build the calibration table for "
                              f"this geometry: {exc}") from None
    samples = np.empty((len(GAP_NODES) + 1, len(PITCH_NODES), N_PSI, 42))
    for k, res in enumerate(results[:-1]):
        samples[k // len(PITCH_NODES), k % len(PITCH_NODES)] = res
    samples[-1] = free_space_layer(results[-1])
    # the reference is symmetric up to its discretisation error: keep the symmetric part
    K = samples[..., :36].reshape(*samples.shape[:3], 6, 6)
    K = 0.5 * (K + np.swapaxes(K, -1, -2))
    samples[..., :36] = K.reshape(*samples.shape[:3], 36)
    if not np.all(np.isfinite(samples)) or np.any(np.linalg.eigvalsh(K) <= 0.0):
        raise HydroTableError("hydro.model: cannot build the calibration table for this "
                              "geometry: the reference resistance is not positive definite "
                              "(does the flagellum cut through the head?)")
    coeffs = np.moveaxis(fourier_coefficients(np.moveaxis(samples, 2, 0)), 0, 2)
    log_gaps = np.log(np.array(GAP_NODES) * b)
    slopes = np.zeros_like(coeffs)
    slopes[:-1] = monotone_slopes(log_gaps, coeffs[:-1])
    table = np.concatenate((coeffs, slopes), axis=-1)
    return HydroTable(np.ascontiguousarray(table), log_gaps, np.array(PITCH_NODES))


def _read(path) -> HydroTable | None:
    try:
        with np.load(path) as data:
            return HydroTable(data["table"], data["log_gaps"], data["pitches"])
    except (OSError, KeyError, ValueError):
        return None  # unreadable: rebuilt


def load_or_build(geometry: dict, resolution: int, workers: int = 2,
                  progress: bool = True) -> HydroTable:
    """The table for ``geometry``: shipped, cached, or built and stored on first use."""
    name = f"{table_key(geometry, resolution)}.npz"
    shipped = resources.files("mtbsim") / "hydro_tables" / name
    if shipped.is_file():
        with resources.as_file(shipped) as p:
            table = _read(p)
        if table is not None:
            return table
    path = cache_dir() / name
    if path.is_file():
        table = _read(path)
        if table is not None:
            return table
    table = build_table(geometry, resolution, workers, progress)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp{os.getpid()}.npz")
        np.savez(tmp, table=table.table, log_gaps=table.log_gaps, pitches=table.pitches)
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only cache: the table is used without being stored
    return table


class ReferenceNotStepped(HydroTableError):
    """``hydro.model = "reference"`` asked of a time-stepped run."""


def hydro_table_for(scenario):
    """The calibration table a scenario's run needs (None for ``rft``).

    Raises
    ------
    HydroTableError
        If the table cannot be built, or for ``"reference"``, which is evaluated pose by
        pose (:func:`mtbsim.simulate.hydro_validation.reference_velocity`), 0.1-1 s
        per evaluation, and is not time-stepped.
    """
    hydro = scenario.hydro
    if hydro.model == "rft":
        return None
    if hydro.model == "reference":
        raise ReferenceNotStepped(
            "hydro.model: 'reference' is evaluated pose by pose (docs/validation.md), "
            "0.1-1 s per evaluation, and is not time-stepped; use 'calibrated'")
    return load_or_build(geometry_of(scenario.swimmer), hydro.resolution,
                         workers=min(2, os.cpu_count() or 1))
