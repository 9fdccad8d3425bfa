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

from __future__ import annotations

import functools
import hashlib
import json
import logging
import multiprocessing
import os
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from mtbsim.model.hydro_models import hydro_model
from mtbsim.model.shape_envelope import (
    geometry_of,
    shape_distance,
    shape_of,
    shipped_geometries,
    transfer_source,
)
from mtbsim.physics.hydro.calibrated import GAP_NODES, N_PSI, lowest_offset, scales
from mtbsim.physics.hydro.calibrated_table import (
    fourier_coefficients,
    hermite_table,
    lower_entries,
    node_entries,
    pitch_nodes,
    tail_frame_samples,
    tail_rotation,
)
from mtbsim.physics.hydro.shape_transfer import transferred_table
from mtbsim.physics.hydro.stokeslet_swimmer import extrapolated_problem

if TYPE_CHECKING:
    from mtbsim.model.hydro_params import Hydro
    from mtbsim.model.scenario import Scenario
    from mtbsim.model.swimmer_params import Swimmer

logger = logging.getLogger(__name__)

FORMAT_VERSION = 5
SECONDS_PER_NODE = 0.8
"""Cost, s, of one sample of a node (one angle ``psi``: the reference at resolutions 6
and 8) on one core of the 2-core development machine, averaged over a table's nodes
(measured idle; near the wall up to 1.3 s), for the announced build time."""


class HydroTableError(ValueError):
    """The calibration table cannot be built for this geometry."""


class HydroTable(NamedTuple):
    """The wall correction's table, the free-space values and the nodes (normalised)."""

    table: np.ndarray
    free: np.ndarray
    log_gaps: np.ndarray
    pitches: np.ndarray


def cache_dir() -> Path:
    """The folder of the cached tables."""
    override = os.environ.get("MTBSIM_CACHE_DIR")
    if override:
        return Path(override)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "mtbsim" / "hydro"


def table_key(geometry: dict, resolution: int) -> str:
    """Hash of everything the table depends on: the shape (similar cells share one),
    the resolution, the nodes and a format version."""
    blob = json.dumps({"shape": {k: float(f"{v:.10g}") for k, v in shape_of(geometry).items()},
                       "resolution": resolution, "gaps": GAP_NODES, "n_psi": N_PSI,
                       "version": FORMAT_VERSION}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def _envelope(geometry):
    return (geometry["a"], geometry["b"], geometry["helix_radius"] + geometry["filament_radius"],
            geometry["a"] + geometry["length"])


def table_pitches(geometry: dict) -> np.ndarray:
    """The pitch nodes of the geometry's table (:func:`pitch_nodes`)."""
    return pitch_nodes(*_envelope(geometry))


def table_jobs(geometry: dict, resolution: int) -> list:
    """The reference solves of one table, one job per (clearance, pitch) row and one
    for free space: ``(geometry, resolution, clearance / b, pitch)``; independent, so
    they can run on any worker (:func:`node_samples`)."""
    jobs = [(geometry, resolution, g, float(p)) for g in GAP_NODES
            for p in table_pitches(geometry)]
    jobs.append((geometry, resolution, np.inf, 0.0))
    return jobs


def node_samples(job: tuple[dict, int, float, float]) -> np.ndarray:
    """Tail-frame ``K`` and ``p`` (unit viscosity, SI) at the ``N_PSI`` angles of one
    job: (N_PSI, 42), the 36 entries of ``K`` row-major then ``p``."""
    geometry, resolution, clearance, pitch = job
    a, b, r_env, tail_end = _envelope(geometry)
    wall = bool(np.isfinite(clearance))
    height = 0.0
    if wall:
        height = clearance * b + lowest_offset(np.sin(pitch), np.cos(pitch), a, b, r_env,
                                               tail_end)
    out = np.empty((N_PSI, 42))
    for j in range(N_PSI):
        psi = 2.0 * np.pi * j / N_PSI
        R = tail_rotation(pitch, psi)
        K, prop = extrapolated_problem(**geometry, R=R, centre=np.array([0.0, 0.0, height]),
                                       phase=0.0, z_wall=0.0, wall=wall, viscosity=1.0,
                                       resolution=resolution)
        Kt, pt = tail_frame_samples(K, prop, pitch, psi)
        out[j, :36] = (0.5 * (Kt + Kt.T)).ravel()
        out[j, 36:] = pt
    return out


def assemble_table(geometry: dict, results: list) -> HydroTable:
    """The table from :func:`node_samples` of every job of :func:`table_jobs`.

    Raises
    ------
    HydroTableError
        When a node is not finite, or its resistance, or the wall's excess over free
        space, is not positive definite.
    """
    b = geometry["b"]
    pitches = table_pitches(geometry)
    S, S_p = scales(b)
    jobs = table_jobs(geometry, 6)
    samples = np.array(results)  # (n_jobs, N_PSI, 42)
    K = samples[..., :36].reshape(*samples.shape[:2], 6, 6) / np.outer(S, S)
    if not np.all(np.isfinite(samples)) or np.any(np.linalg.eigvalsh(K) <= 0.0):
        raise HydroTableError("hydro.model: cannot build the calibration table for this "
                              "geometry: the reference resistance is not positive definite "
                              "(does the flagellum cut through the head?)")
    free_K = K[-1].mean(axis=0)
    free_p = (samples[-1, :, 36:] / S_p).mean(axis=0)
    try:
        corr = np.array([node_entries(r, job[3], free_K, free_p, b)
                         for job, r in zip(jobs[:-1], samples[:-1], strict=True)])
    except np.linalg.LinAlgError:
        raise HydroTableError("hydro.model: cannot build the calibration table for this "
                              "geometry: the wall's excess resistance is not positive "
                              "definite at a node (the reference is not resolved there)"
                              ) from None
    free = np.concatenate((lower_entries(free_K), free_p))
    corr = corr.reshape(len(GAP_NODES), len(pitches), N_PSI, -1)
    coeffs = np.moveaxis(fourier_coefficients(np.moveaxis(corr, 2, 0)), 0, 2)
    log_gaps = np.log(np.array(GAP_NODES))
    return HydroTable(hermite_table(log_gaps, pitches, coeffs), free, log_gaps, pitches)


def build_table(geometry: dict, resolution: int, workers: int = 2,
                progress: Callable[[int], None] | None = None) -> HydroTable:
    """Compute the table from the reference (minutes; ``workers`` processes, one inside
    a daemonic process such as a Dask worker, which may not start children).

    The expected time is announced first as a warning on the ``mtbsim`` logger (the
    work takes minutes); ``progress``, when given, is called with 1 after each node
    (``len(table_jobs(geometry, resolution))`` calls in all), e.g. a progress bar's
    ``update``. Nothing is written to stderr here.

    Raises
    ------
    HydroTableError
        When a node fails (singular system, non-finite or non-positive resistance).
    """
    jobs = table_jobs(geometry, resolution)
    if multiprocessing.current_process().daemon:
        workers = 1
    minutes = len(jobs) * N_PSI * SECONDS_PER_NODE / max(workers, 1) / 60.0
    hint = ("; this shape is within the transfer's envelope: hydro.new_shape = "
            "\"transfer\" gives its table in a few minutes, \"carry\" in seconds "
            "(their errors: docs/validation.md)"
            if transfer_source(geometry, resolution) is not None else "")
    logger.warning("mtbsim: a new cell shape: building its hydrodynamic table once for "
                   "this machine (%d reference solves, about %.0f min on %d process(es))%s",
                   len(jobs) * N_PSI, minutes, workers, hint)
    results = [None] * len(jobs)
    try:
        if workers > 1:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                for i, res in enumerate(pool.map(node_samples, jobs)):
                    results[i] = res
                    if progress is not None:
                        progress(1)
        else:
            for i, job in enumerate(jobs):
                results[i] = node_samples(job)
                if progress is not None:
                    progress(1)
    except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
        raise HydroTableError(f"hydro.model: cannot build the calibration table for "
                              f"this geometry: {exc}") from None
    return assemble_table(geometry, results)


def _read(path) -> HydroTable | None:
    try:
        with np.load(path) as data:
            return HydroTable(data["table"], data["free"], data["log_gaps"], data["pitches"])
    except (OSError, KeyError, ValueError):
        return None  # unreadable: rebuilt


def source_weights(geometry: dict) -> list[tuple[float, dict]]:
    """``(weight, shipped geometry)`` of every shipped shape: inverse squared
    :func:`shape_distance` weights summing to 1 (1 at a shipped shape itself), smooth
    in every shape parameter."""
    shapes = list(shipped_geometries().values())
    d = np.array([shape_distance(geometry, g) for g in shapes])
    if np.any(d < 1e-12):
        w = (d < 1e-12).astype(float)
    else:
        w = d ** -2.0
    w /= w.sum()
    return [(float(wi), g) for wi, g in zip(w, shapes, strict=True) if wi > 0.0]


TRANSFER_MODE = "none"
"""How the wall's excess is carried to the new shape
(:func:`~mtbsim.physics.hydro.shape_transfer.transferred_table`), chosen by the
measurements at random shapes of docs/validation.md."""


def free_samples(geometry: dict, resolution: int) -> np.ndarray:
    """The reference's tail-frame ``K`` and ``p`` in free space (unit viscosity, SI),
    (1, 42) as :func:`node_samples` lays them out: one angle, for in free space the
    tail frame's values do not depend on it (the ``N_PSI`` samples of the table's
    free-space job agree to 1e-15, measured for MSR-1). Solved by mixed-precision
    refinement (``refined``: half the time of the double-precision solve, its values
    to ~1e-13, tests/test_shape_transfer.py)."""
    K, prop = extrapolated_problem(**geometry, R=np.eye(3), centre=np.zeros(3), phase=0.0,
                                   z_wall=0.0, wall=False, viscosity=1.0,
                                   resolution=resolution, refined=True)
    Kt, pt = tail_frame_samples(K, prop, 0.0, 0.0)
    return np.concatenate(((0.5 * (Kt + Kt.T)).ravel(), pt))[None, :]


def free_record(geometry: dict, resolution: int) -> np.ndarray:
    """The free-space record of ``geometry`` from the reference (:func:`free_samples`),
    normalised as :func:`assemble_table` makes it."""
    try:
        samples = free_samples(geometry, resolution)
    except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
        raise HydroTableError(f"hydro.model: cannot build the calibration table for "
                              f"this geometry: {exc}") from None
    S, S_p = scales(geometry["b"])
    K = samples[:, :36].reshape(-1, 6, 6) / np.outer(S, S)
    K = K.mean(axis=0)
    if not np.all(np.isfinite(samples)) or np.any(np.linalg.eigvalsh(K) <= 0.0):
        raise HydroTableError("hydro.model: cannot compute the free-space resistance of "
                              "this geometry: the reference resistance is not positive "
                              "definite (does the flagellum cut through the head?)")
    return np.concatenate((lower_entries(K), (samples[:, 36:] / S_p).mean(axis=0)))


TRANSFER_VERSION = 1
"""Version of the transfer (its weights and method), in the cached file's name with
:data:`TRANSFER_MODE`: a change of either is a new file, never a stale table."""
CORRECTION_VERSION = 3
"""Version of the coarse-node correction (:mod:`.hydro_correction`), in the name of a
corrected table's cached file."""


def _transfer_path(geometry: dict, resolution: int, correct: bool = False) -> Path:
    tag = f"-corrected-v{CORRECTION_VERSION}" if correct else ""
    return (cache_dir() / f"{table_key(geometry, resolution)}-transfer-v{TRANSFER_VERSION}"
            f"-{TRANSFER_MODE}{tag}.npz")


def _correction(geometry: dict, resolution: int, sources: list,
                workers: int) -> tuple[np.ndarray, np.ndarray]:
    """``(carried, delta)`` at the coarse nodes (:mod:`.hydro_correction`): the
    new shape's extrapolated reference solved there, the shipped shapes' read (an
    error where one is missing or stale)."""
    from mtbsim.physics.hydro.shape_correction import excess_at
    from mtbsim.simulate.hydro_correction import (
        coarse_samples,
        normalised_coarse,
        shipped_coarse,
    )

    shipped = [shipped_coarse(table_key(g, resolution), resolution) for _, _, g in sources]
    stale = [table_key(g, resolution) for (_, _, g), s in zip(sources, shipped, strict=True)
             if s is None]
    if stale:
        raise HydroTableError(
            f"hydro.new_shape = \"transfer\": the shipped coarse samples "
            f"mtbsim/hydro_tables/{stale[0]}-coarse.npz are missing or are not those of "
            f"this version (nodes and resolutions); reinstall mtbsim, or use "
            f"\"carry\" or \"build\"")
    try:
        new = normalised_coarse(geometry, *coarse_samples(geometry, resolution, workers))
    except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
        raise HydroTableError(f"hydro.model: cannot correct the transferred table of "
                              f"this geometry: {exc}") from None
    old = sum(w * normalised_coarse(g, *s)
              for (w, _, g), s in zip(sources, shipped, strict=True))
    carried = sum(w * excess_at(src.table, src.log_gaps, src.pitches) for w, src, _ in sources)
    return carried, new - old


def transferred(geometry: dict, resolution: int, correct: bool = False,
                workers: int = 2) -> HydroTable | None:
    """The table of ``geometry`` carried from the shipped ones (seconds: one
    free-space reference solve; stored in the cache beside the built tables), or None
    outside the envelope: the free space from the reference, the wall's excess the
    :func:`source_weights` mean of the shipped tables' (the transfer of
    :mod:`mtbsim.physics.hydro.shape_transfer`, :data:`TRANSFER_MODE`); ``correct``:
    corrected by the new shape's own reference at the coarse nodes
    (:mod:`mtbsim.physics.hydro.shape_correction`; 1082 solves, about a minute on
    ``workers`` processes)."""
    if transfer_source(geometry, resolution) is None:
        return None
    path = _transfer_path(geometry, resolution, correct)
    if path.is_file():
        table = _read(path)
        if table is not None:
            return table
    sources = [(w, _shipped(g, resolution), g) for w, g in source_weights(geometry)]
    if any(src is None for _, src, _ in sources):
        return None
    pitches = table_pitches(geometry)
    free = free_record(geometry, resolution)
    correction = _correction(geometry, resolution, sources, workers) if correct else None
    table = transferred_table([(w, tuple(src), g) for w, src, g in sources], geometry,
                              pitches, free, TRANSFER_MODE, correction)
    out = HydroTable(table, free, sources[0][1].log_gaps.copy(), pitches)
    _write(path, out)
    return out


def _shipped(geometry: dict, resolution: int) -> HydroTable | None:
    """The shipped table of a shipped shape (read once per process: every carried
    shape reads its sources'; the arrays are shared, never written)."""
    return _shipped_named(f"{table_key(geometry, resolution)}.npz")


@functools.lru_cache(maxsize=16)
def _shipped_named(name: str) -> HydroTable | None:
    shipped = resources.files("mtbsim") / "hydro_tables" / name
    if shipped.is_file():
        with resources.as_file(shipped) as p:
            return _read(p)
    return None


def find_table(geometry: dict, resolution: int, transfer: bool = False,
               correct: bool = False, workers: int = 2) -> HydroTable | None:
    """The shipped or cached table of this shape, else (``transfer``) the one
    transferred from the shipped shapes (:func:`transferred`, ``correct``ed at the
    coarse nodes), or None when it must be built."""
    table = _find_stored(geometry, resolution)
    if table is None and transfer:
        table = transferred(geometry, resolution, correct, workers)
    return table


def _find_stored(geometry: dict, resolution: int) -> HydroTable | None:
    name = f"{table_key(geometry, resolution)}.npz"
    shipped = resources.files("mtbsim") / "hydro_tables" / name
    if shipped.is_file():
        with resources.as_file(shipped) as p:
            table = _read(p)
        if table is not None:
            return table
    path = cache_dir() / name
    if path.is_file():
        return _read(path)
    return None


def store_table(geometry: dict, resolution: int, table: HydroTable) -> None:
    """Write ``table`` to the cache (a temporary file renamed into place)."""
    _write(cache_dir() / f"{table_key(geometry, resolution)}.npz", table)


def _write(path: Path, table: HydroTable) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp{os.getpid()}.npz")
        np.savez(tmp, table=table.table, free=table.free, log_gaps=table.log_gaps,
                 pitches=table.pitches)
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only cache: the table is used without being stored


def load_or_build(geometry: dict, resolution: int, workers: int = 2,
                  progress: Callable[[int], None] | None = None,
                  transfer: bool = False, correct: bool = False) -> HydroTable:
    """The table for ``geometry``: shipped, cached, transferred (``transfer``, within
    the envelope: :func:`transferred`, ``correct``ed at the coarse nodes), or built
    and stored on first use."""
    table = find_table(geometry, resolution, transfer, correct, workers)
    if table is None:
        table = build_table(geometry, resolution, workers, progress)
        store_table(geometry, resolution, table)
    return table


def missing_tables(scenarios: Iterable[Scenario]) -> list[tuple[dict, int]]:
    """The distinct ``(geometry, resolution)`` of ``scenarios`` whose calibrated table is
    neither shipped nor cached nor transferred (``hydro.new_shape = "transfer"``
    within the envelope): the ones to build (one per shape: similar cells share a
    table)."""
    out = {}
    for sc in scenarios:
        if not hydro_model(sc.hydro.model).table:
            continue
        geometry = geometry_of(sc.swimmer)
        key = table_key(geometry, sc.hydro.resolution)
        transfer = sc.hydro.new_shape in TRANSFERS
        if (key not in out and find_table(geometry, sc.hydro.resolution, False) is None
                and not (transfer and transfer_source(geometry, sc.hydro.resolution))):
            out[key] = (geometry, sc.hydro.resolution)
    return list(out.values())


TRANSFERS = ("transfer", "carry")
"""The ``hydro.new_shape`` values that carry a new shape's table from the shipped ones
(``transfer`` corrected at the coarse nodes, ``carry`` not)."""


class ReferenceNotStepped(HydroTableError):
    """``hydro.model = "reference"`` asked of a time-stepped run."""


def hydro_table_for(hydro: Hydro, swimmer: Swimmer) -> HydroTable | None:
    """The calibration table a run of the Hydro and Swimmer records needs (None for
    ``rft``).

    Raises
    ------
    HydroTableError
        If the table cannot be built, or for ``"reference"``, which is evaluated pose by
        pose (:func:`mtbsim.simulate.hydro_validation.reference_velocity`), 0.1-1 s
        per evaluation, and is not time-stepped.
    """
    model = hydro_model(hydro.model)
    if model.kernel is None:
        raise ReferenceNotStepped(model.refusal)
    if not model.table:
        return None
    return load_or_build(geometry_of(swimmer), hydro.resolution,
                         workers=min(2, os.cpu_count() or 1),
                         transfer=hydro.new_shape in TRANSFERS,
                         correct=hydro.new_shape == "transfer")
