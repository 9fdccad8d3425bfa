"""A new cell shape's calibration table from a shipped one, in milliseconds: the
shipped table corrected by what the cheap model predicts between the two shapes.

The calibrated table (:mod:`mtbsim.physics.hydro.calibrated`) stores, per node
``(d, theta, psi)`` (clearance in units of the head's semi-minor axis ``b``, pitch,
tail-frame angle), the normalised wall excess ``dK_t``, ``dp_t`` over free space, and
the free-space ``K_t``, ``p_t``. For a shape ``g`` near a shape ``g0`` whose table was
built from the reference, every stored number ``X`` is transferred as

    X(g) = X_ref(g0) + [X_cheap(g) - X_cheap(g0)]                  (additive)

at the same normalised node, the cheap model being the package's resistive-force
theory with its wall-corrected coefficients (:mod:`.rft`) plus the head's
spheroid-wall resistance (:mod:`.head`), evaluated by the very kernels the ``rft``
model steps with. The errors the cheap model makes (the head-tail interaction, the
normal-to-wall filament resistance, the spheroid's near-wall shape) are largely the
same for two close shapes and cancel in the difference; what is left is measured at
random shapes and poses against the reference (``benchmarks/shape_random.py``,
docs/validation.md). The transferred excess is projected back to positive
semidefinite where it strays (the negative eigenvalues set to zero), as the run-time
kernel does anyway. Plain NumPy over compiled kernels; ~1800 cheap evaluations (one
compiled loop, :func:`node_excess`).
"""

import numpy as np

from mtbsim.physics.hydro.calibrated import (
    GAP_NODES,
    N_ENTRIES,
    N_L,
    N_PSI,
    lowest_offset,
    scales,
    wall_correction,
)
from mtbsim.physics.hydro.calibrated_table import (
    fourier_coefficients,
    hermite_table,
    lower_entries,
    tail_frame_samples,
    tail_rotation,
)
from mtbsim.physics.hydro.head import head_resistance_lab
from mtbsim.physics.hydro.rft import LIGHTHILL, tail_resistance_lab
from mtbsim.physics.hydro.shape_correction import corrected_excess
from mtbsim.physics.jit import njit
from mtbsim.physics.typing import FloatArray

CHEAP_SEGMENTS_PER_TURN = 24
"""RFT segments per helical turn of the cheap model (the midpoint rule's error in
``K`` is below 0.1 % at this density)."""


def _envelope(g):
    return g["a"], g["b"], g["helix_radius"] + g["filament_radius"], g["a"] + g["length"]


def cheap_node(geometry: dict, clearance: float, pitch: float) -> FloatArray:
    """Tail-frame ``K`` and ``p`` (unit viscosity, SI) of the cheap model at the
    ``N_PSI`` angles of one node, laid out as the reference's node samples
    ``(N_PSI, 42)`` (``K`` row-major, then ``p``); ``clearance`` in units of ``b``,
    ``inf`` for free space."""
    g = geometry
    a, b, r_env, tail_end = _envelope(g)
    wall = bool(np.isfinite(clearance))
    height = 0.0
    if wall:
        height = clearance * b + lowest_offset(np.sin(pitch), np.cos(pitch), a, b, r_env,
                                               tail_end)
    n_seg = max(8, int(np.ceil(CHEAP_SEGMENTS_PER_TURN * g["length"] / g["pitch"])))
    r = np.array([0.0, 0.0, height])
    K_head = np.empty((6, 6))
    K_tail = np.empty((6, 6))
    prop = np.empty(6)
    points = np.empty((n_seg, 3))
    out = np.empty((N_PSI, 42))
    for j in range(N_PSI):
        psi = 2.0 * np.pi * j / N_PSI
        R = np.ascontiguousarray(tail_rotation(pitch, psi))
        head_resistance_lab(a, b, b, 1.0, R, height, wall, K_head)
        tail_resistance_lab(r, R, 0.0, g["helix_radius"], g["pitch"], g["length"],
                            g["filament_radius"], a, g["chirality"], 1.0, n_seg, 1.0, wall,
                            0.0, LIGHTHILL, K_tail, prop, points)
        Kt, pt = tail_frame_samples(K_head + K_tail, prop, pitch, psi)
        out[j, :36] = (0.5 * (Kt + Kt.T)).ravel()
        out[j, 36:] = pt
    return out


def normalised(geometry: dict, samples: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(K_hat, p_hat)`` of node samples (..., 42): lengths in units of ``b``."""
    S, S_p = scales(geometry["b"])
    K = samples[..., :36].reshape(*samples.shape[:-1], 6, 6) / np.outer(S, S)
    return K, samples[..., 36:] / S_p


def cheap_entries(geometry: dict, pitches: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The cheap model's stored numbers at every node: ``(corr, free)``, ``corr``
    (n_gap, n_pitch, N_PSI, N_ENTRIES) the normalised tail-frame excess (lower
    triangle of ``dK_t``, then ``dp_t``), ``free`` (N_ENTRIES) the free space."""
    K0, p0 = normalised(geometry, cheap_node(geometry, np.inf, 0.0))
    free_K, free_p = K0.mean(axis=0), p0.mean(axis=0)
    corr = np.empty((len(GAP_NODES), len(pitches), N_PSI, N_ENTRIES))
    for i, gap in enumerate(GAP_NODES):
        for k, pitch in enumerate(pitches):
            K, p = normalised(geometry, cheap_node(geometry, gap, float(pitch)))
            corr[i, k, :, :N_L] = lower_entries(K - free_K)
            corr[i, k, :, N_L:] = p - free_p
    return corr, np.concatenate((lower_entries(free_K), free_p))


def table_entries(table: FloatArray, log_gaps: FloatArray, pitches: FloatArray,
                  new_pitches: FloatArray) -> FloatArray:
    """A table's interpolated excess at its clearance nodes, the pitches
    ``new_pitches`` and the ``N_PSI`` angles: (n_gap, n_pitch, N_PSI, N_ENTRIES)
    (one compiled loop, :func:`node_excess`)."""
    psi = 2.0 * np.pi * np.arange(N_PSI) / N_PSI
    out = np.empty((len(log_gaps), len(new_pitches), N_PSI, N_ENTRIES))
    node_excess(table, log_gaps, pitches, np.exp(log_gaps),
                np.asarray(new_pitches, dtype=float), np.cos(psi), np.sin(psi), out)
    return out


@njit(entry=True, cache=True)
def node_excess(table: FloatArray, log_gaps: FloatArray, pitches: FloatArray,
                gaps: FloatArray, new_pitches: FloatArray, cos_psi: FloatArray,
                sin_psi: FloatArray, out: FloatArray) -> None:
    """:func:`wall_correction` of ``table`` at every clearance ``gaps``, pitch
    ``new_pitches`` and angle (``cos_psi``, ``sin_psi``) into ``out`` (n_gap, n_pitch,
    n_psi, N_ENTRIES): the values of a call per node from Python, bit for bit
    (tests/test_shape_transfer.py)."""
    scratch = np.zeros((3, N_ENTRIES))
    for i in range(gaps.shape[0]):
        for k in range(new_pitches.shape[0]):
            for j in range(cos_psi.shape[0]):
                wall_correction(table, log_gaps, pitches, gaps[i], 1e30, new_pitches[k],
                                cos_psi[j], sin_psi[j], scratch)
                for e in range(N_ENTRIES):
                    out[i, k, j, e] = scratch[0, e]


def project_excess(corr: FloatArray) -> FloatArray:
    """``corr`` (..., N_ENTRIES) with each ``dK_t`` (its first ``N_L`` entries, the
    lower triangle) replaced by its nearest positive-semidefinite matrix."""
    rows, cols = np.tril_indices(6)
    out = corr.copy()
    dK = np.zeros((*corr.shape[:-1], 6, 6))
    dK[..., rows, cols] = corr[..., :N_L]
    dK[..., cols, rows] = corr[..., :N_L]
    w, V = np.linalg.eigh(dK)
    if np.all(w >= 0.0):
        return out
    dK = np.einsum("...ik,...k,...jk->...ij", V, np.maximum(w, 0.0), V)
    out[..., :N_L] = dK[..., rows, cols]
    return out


def _diagonal_ratio(new_corr, old_corr, floor):
    """``sqrt`` of the ratio of the diagonals of the cheap ``dK_t`` (…, 6), ``floor``
    a relative floor on the old diagonal (far from the wall it vanishes)."""
    diag = np.array([i * (i + 1) // 2 + i for i in range(6)])
    new_d, old_d = new_corr[..., diag], old_corr[..., diag]
    top = np.maximum(np.abs(old_d).max(axis=tuple(range(old_d.ndim - 1)), keepdims=True),
                     1e-300)
    return np.sqrt(np.maximum(new_d, floor * top) / np.maximum(old_d, floor * top))


def scaled_excess(corr: FloatArray, d: FloatArray) -> FloatArray:
    """``D dK_t D`` and ``dp_i d_i d_3`` (the propulsion is the excess's column of the
    tail's own rotation, index 3) for ``D = diag(d)`` (…, 6)."""
    rows, cols = np.tril_indices(6)
    out = corr.copy()
    out[..., :N_L] = corr[..., :N_L] * d[..., rows] * d[..., cols]
    out[..., N_L:] = corr[..., N_L:] * d * d[..., 3:4]
    return out


def _unpack(record):
    """``(K, p)`` (6, 6), (6,) of a record (…, N_ENTRIES): lower triangle, then ``p``."""
    rows, cols = np.tril_indices(6)
    K = np.zeros((*record.shape[:-1], 6, 6))
    K[..., rows, cols] = record[..., :N_L]
    K[..., cols, rows] = record[..., :N_L]
    return K, record[..., N_L:]


def far_field_excess(corr: FloatArray, old_free: FloatArray, new_free: FloatArray) -> FloatArray:
    """The wall's excess carried by the far-field image law: the wall answers the net
    wrench the body exerts, ``dK = K G K``, ``dp = K G p`` with ``G`` the wall's image
    mobility, so with ``G = K0^-1 dK0 K0^-1`` from the source,
    ``dK = M dK0 M^T``, ``dp = M dK0 K0^-1 p``, ``M = K K0^-1`` (free-space ``K``, ``p``
    of the new shape, ``K0`` of the source; normalised, tail frame)."""
    K0, _ = _unpack(old_free)
    K1, p1 = _unpack(new_free)
    inv0 = np.linalg.inv(K0)
    M = K1 @ inv0
    dK0, _ = _unpack(corr)
    rows, cols = np.tril_indices(6)
    out = np.empty_like(corr)
    dK = M @ dK0 @ M.T
    out[..., :N_L] = dK[..., rows, cols]
    out[..., N_L:] = np.einsum("ij,...jk,k->...i", M, dK0, inv0 @ p1)
    return out


def transferred_excess(source: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
                       source_geometry: dict, geometry: dict, pitches: FloatArray,
                       free: FloatArray, mode: str = "none") -> FloatArray:
    """The normalised excess (n_gap, n_pitch, N_PSI, N_ENTRIES) of ``geometry`` at its
    nodes, carried from the reference-built ``source`` table ``(table, free, log_gaps,
    pitches)`` of ``source_geometry``; ``free`` the new shape's free-space record.

    ``mode``: ``"none"``, the source's normalised excess as it is (the measured
    choice, docs/validation.md); ``"additive"``, plus the cheap model's difference;
    ``"ratio"``, each row and column scaled by the square root of the ratio of the
    cheap model's diagonals; ``"free-ratio"``, the same with the ratio of the
    reference free-space diagonals."""
    table, src_free, log_gaps, src_pitches = source
    shipped = table_entries(table, log_gaps, src_pitches, pitches)
    if mode == "none":
        return shipped
    if mode == "far-field":
        return far_field_excess(shipped, src_free, free)
    if mode == "free-ratio":
        return scaled_excess(shipped, _diagonal_ratio(free, src_free, 0.0))
    new_corr, _ = cheap_entries(geometry, pitches)
    old_corr, _ = cheap_entries(source_geometry, pitches)
    if mode == "additive":
        return shipped + new_corr - old_corr
    if mode == "ratio":
        return scaled_excess(shipped, _diagonal_ratio(new_corr, old_corr, 1e-9))
    raise ValueError(f"unknown transfer mode {mode!r}")


def transferred_table(sources: list, geometry: dict, pitches: FloatArray, free: FloatArray,
                      mode: str = "none",
                      correction: tuple[FloatArray, FloatArray] | None = None) -> FloatArray:
    """The Hermite table (:func:`hermite_table`) of ``geometry`` on its pitch nodes
    ``pitches`` (:func:`~mtbsim.physics.hydro.calibrated_table.pitch_nodes`) from
    ``sources``, ``(weight, source table, source geometry)`` with weights summing to
    1: the weighted mean of :func:`transferred_excess` of each (a convex combination,
    so positive semidefinite where each is), projected back to positive semidefinite
    where it strays. ``correction``: ``(carried, delta)`` at the coarse nodes of
    :func:`~mtbsim.physics.hydro.shape_correction.corrected_excess`, applied to the
    mean before the projection."""
    corr = sum(w * transferred_excess(src, g0, geometry, pitches, free, mode)
               for w, src, g0 in sources)
    log_gaps = sources[0][1][2]
    if correction is not None:
        corr = corrected_excess(corr, np.exp(log_gaps), pitches, *correction)
    corr = project_excess(corr)
    coeffs = np.moveaxis(fourier_coefficients(np.moveaxis(corr, 2, 0)), 0, 2)
    return hermite_table(log_gaps, pitches, coeffs)
