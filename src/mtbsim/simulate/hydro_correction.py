"""The coarse reference solves that correct a transferred table
(:mod:`mtbsim.physics.hydro.shape_correction`): the new shape's reference at the
coarse nodes, extrapolated from the resolutions :func:`coarse_resolutions`, and the
shipped shapes' at the same nodes (shipped beside their tables,
``mtbsim/hydro_tables/<key>-coarse.npz``)."""

from __future__ import annotations

import logging
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from importlib import resources

import numpy as np

from mtbsim.physics.hydro.calibrated import N_PSI, lowest_offset
from mtbsim.physics.hydro.calibrated_table import tail_frame_samples, tail_rotation
from mtbsim.physics.hydro.shape_correction import (
    COARSE_GAPS,
    COARSE_PITCHES,
    COARSE_PSI,
    coarse_excess,
    coarse_nodes,
)
from mtbsim.physics.hydro.stokeslet_swimmer import RESOLUTION_STEP, extrapolated_problem

logger = logging.getLogger(__name__)

SECONDS_PER_SAMPLE = 0.25
"""Cost, s, of one coarse sample's pair of reference solves (resolutions 4 and 6) at one
tail-frame angle on one core of the 2-core development machine, for the announced
time (measured: docs/validation.md)."""


def coarse_resolutions(resolution: int) -> tuple[int, int]:
    """The two resolutions whose Richardson extrapolation
    (:func:`~mtbsim.physics.hydro.stokeslet_swimmer.richardson`) is a coarse sample at
    the table's ``resolution``: ``(resolution - RESOLUTION_STEP, resolution)``. The
    resolution's own error in the excess differs between shapes (at a thin filament
    it is ~20 % of the speed at resolution 6), so an unextrapolated difference of two
    shapes does not cancel it (docs/model.md)."""
    return resolution - RESOLUTION_STEP, resolution


def _solve(geometry: dict, resolution: int, clearance: float, pitch: float,
           psi: float) -> np.ndarray:
    """Tail-frame ``K`` (36, row-major) and ``p`` (6) of the reference, extrapolated
    (:func:`coarse_resolutions` of ``resolution``; unit viscosity, SI);
    ``clearance`` in units of ``b``, ``inf`` for free space."""
    g = geometry
    wall = bool(np.isfinite(clearance))
    height = 0.0
    if wall:
        height = clearance * g["b"] + lowest_offset(
            np.sin(pitch), np.cos(pitch), g["a"], g["b"], g["helix_radius"]
            + g["filament_radius"], g["a"] + g["length"])
    R = tail_rotation(pitch, psi)
    K, p = extrapolated_problem(**g, R=R, centre=np.array([0.0, 0.0, height]), phase=0.0,
                                z_wall=0.0, wall=wall, viscosity=1.0,
                                resolution=coarse_resolutions(resolution)[0])
    Kt, pt = tail_frame_samples(K, p, pitch, psi)
    return np.concatenate(((0.5 * (Kt + Kt.T)).ravel(), pt))


def _job(job: tuple) -> np.ndarray:
    geometry, resolution, clearance, pitch = job
    if not np.isfinite(clearance):
        return _solve(geometry, resolution, clearance, 0.0, 0.0)[None, :]
    return np.array([_solve(geometry, resolution, clearance, pitch, 2.0 * np.pi * j / N_PSI)
                     for j in COARSE_PSI])


def coarse_samples(geometry: dict, resolution: int,
                   workers: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """The extrapolated reference (:func:`_solve`) of ``geometry`` at the coarse nodes
    and in free space: ``(samples, free)``, (len(COARSE_GAPS), len(COARSE_PITCHES),
    len(COARSE_PSI), 42) and (42,), SI, unit viscosity (``workers`` processes; one
    inside a daemonic process)."""
    jobs = [(geometry, resolution, g, p) for g, p in coarse_nodes()]
    jobs.append((geometry, resolution, np.inf, 0.0))
    if multiprocessing.current_process().daemon:
        workers = 1
    n_samples = len(coarse_nodes()) * len(COARSE_PSI) + 1
    logger.warning("mtbsim: a new cell shape: correcting its carried table with %d reference "
                   "solves (%d at each of the resolutions %d and %d; about %.0f s on %d "
                   "process(es))", 2 * n_samples, n_samples, *coarse_resolutions(resolution),
                   n_samples * SECONDS_PER_SAMPLE / max(workers, 1), workers)
    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            out = list(pool.map(_job, jobs))
    else:
        out = [_job(job) for job in jobs]
    samples = np.array(out[:-1]).reshape(len(COARSE_GAPS), len(COARSE_PITCHES),
                                         len(COARSE_PSI), 42)
    return samples, out[-1][0]


def normalised_coarse(geometry: dict, samples: np.ndarray, free: np.ndarray) -> np.ndarray:
    """The normalised excess (…, N_ENTRIES) of :func:`coarse_samples`' output."""
    from mtbsim.physics.hydro.calibrated import scales

    S, S_p = scales(geometry["b"])
    K = samples[..., :36].reshape(*samples.shape[:-1], 6, 6) / np.outer(S, S)
    K0 = free[:36].reshape(6, 6) / np.outer(S, S)
    return coarse_excess(K, samples[..., 36:] / S_p, K0, free[36:] / S_p)


def shipped_coarse(key: str, resolution: int) -> tuple[np.ndarray, np.ndarray] | None:
    """The shipped shape ``key``'s (:func:`~mtbsim.simulate.hydro_cache.table_key`)
    :func:`coarse_samples` at ``resolution``, or None where the file is missing or
    holds other nodes or resolutions."""
    path = resources.files("mtbsim") / "hydro_tables" / f"{key}-coarse.npz"
    if not path.is_file():
        return None
    with resources.as_file(path) as p, np.load(p) as data:
        if (tuple(data["gaps"]) != COARSE_GAPS
                or not np.allclose(data["pitches"], COARSE_PITCHES)
                or tuple(data["psi"]) != COARSE_PSI
                or "resolutions" not in data.files
                or tuple(data["resolutions"]) != coarse_resolutions(resolution)):
            return None
        return data["samples"], data["free"]
