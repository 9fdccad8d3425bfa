"""The carried wall excess of a new shape corrected by its own reference at a few
coarse nodes (``hydro.new_shape = "transfer"``, :mod:`.shape_transfer`).

The transfer (:mod:`.shape_transfer`) carries the shipped shapes' normalised wall
excess ``E_c`` to a new shape unchanged; near the wall that is off by ~10-100 %
(docs/validation.md). Here the new shape's own reference is solved at the coarse
nodes :data:`COARSE_GAPS` x :data:`COARSE_PITCHES` x :data:`COARSE_PSI` (540
samples, and one in free space, each extrapolated in the resolution from 4 and 6), and
the carried excess is corrected by the difference at those nodes,

    delta(n) = X(g, n) - sum_s w_s X(g_s, n)

(``X`` the excess of the extrapolated reference, ``g_s`` the shipped shapes with the
transfer's weights ``w_s``, whose ``X`` at the coarse nodes ships with the package, so a
coarse node of the corrected table is the source's table plus the change of shape).
The excess at resolution 6 alone did not do: its own error depends on the shape (at a
thin filament the free speed at resolution 6 is 20 % below the extrapolated one) and did
not cancel in the difference (98 of 100 random near-wall samples within every tolerance;
extrapolated, 100, docs/validation.md). The correction is interpolated to every node of
the new table in the *relative* form ``r_ij = delta_ij / sqrt(c_i c_j)`` (``c`` the
carried excess's diagonal; for ``dp`` the column of the tail's own rotation, index 3),
bilinear in ``(ln d, theta)`` over the coarse nodes and held beyond them, at each of the
``N_PSI`` angles (three angles by harmonics 0 and 1, the first version, met every
tolerance at 77 of 100 random near-wall samples, all six at 90, docs/validation.md), and
multiplied back by ``sqrt(c_i c_j)`` there: the wall's excess grows steeply towards the
wall, its relative change with shape does not. The result is projected back to positive
semidefinite where it strays (:func:`.shape_transfer.project_excess`). Plain NumPy.
"""

import numpy as np

from mtbsim.physics.hydro.calibrated import N_ENTRIES, N_L, N_PSI, wall_correction
from mtbsim.physics.typing import FloatArray

COARSE_GAPS = (0.12, 0.32, 0.8, 2.0, 5.0, 16.0)
"""Clearances of the correction's nodes, in units of ``b`` (nodes of the table)."""
COARSE_PITCHES = (-np.pi / 2, -1.25, -1.0, -0.6, -0.35, -0.2, -0.1, 0.0, 0.1, 0.2, 0.35, 0.6,
                  1.0, 1.25, np.pi / 2)
"""Pitches of the correction's nodes, rad (nodes of the table)."""
COARSE_PSI = tuple(range(N_PSI))
"""Tail-frame angles of the correction's nodes: indices of the table's ``N_PSI``
angles ``2 pi j / N_PSI`` (all of them; :func:`_psi_interpolate` also takes three
equally spaced ones, harmonics 0 and 1)."""
DIAG = np.array([i * (i + 1) // 2 + i for i in range(6)])
"""Positions of the diagonal of ``dK_t`` in a record's lower triangle."""


def coarse_nodes() -> list[tuple[float, float]]:
    """``(clearance / b, pitch)`` of every coarse node, gaps outer."""
    return [(g, p) for g in COARSE_GAPS for p in COARSE_PITCHES]


def _weights(nodes: FloatArray, x: float) -> tuple[int, float]:
    """Index ``i`` and weight ``t`` of ``x`` between ``nodes[i]`` and ``nodes[i+1]``
    (clamped: held beyond the ends)."""
    x = min(max(x, nodes[0]), nodes[-1])
    i = int(np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, len(nodes) - 2))
    return i, float((x - nodes[i]) / (nodes[i + 1] - nodes[i]))


def _scale(c: FloatArray, floor: FloatArray) -> FloatArray:
    """``sqrt(c_i c_j)`` per entry of a record (..., N_ENTRIES) from the diagonal of
    its ``dK_t``, floored at ``floor`` (6,)."""
    d = np.sqrt(np.maximum(c[..., DIAG], floor))
    rows, cols = np.tril_indices(6)
    out = np.empty(c.shape)
    out[..., :N_L] = d[..., rows] * d[..., cols]
    out[..., N_L:] = d * d[..., 3:4]
    return out


def _psi_interpolate(r: FloatArray) -> FloatArray:
    """Values at the ``N_PSI`` angles from the ``len(COARSE_PSI)`` equally spaced
    samples of axis -2 (harmonics 0 and 1)."""
    if len(COARSE_PSI) == N_PSI:
        return r
    psi_c = 2.0 * np.pi * np.array(COARSE_PSI) / N_PSI
    n = len(COARSE_PSI)
    a0 = r.mean(axis=-2)
    a1 = 2.0 / n * np.tensordot(r, np.cos(psi_c), axes=([-2], [0]))
    b1 = 2.0 / n * np.tensordot(r, np.sin(psi_c), axes=([-2], [0]))
    psi = 2.0 * np.pi * np.arange(N_PSI) / N_PSI
    return (a0[..., None, :] + a1[..., None, :] * np.cos(psi)[:, None]
            + b1[..., None, :] * np.sin(psi)[:, None])


def corrected_excess(carried: FloatArray, gaps: FloatArray, pitches: FloatArray,
                     carried_coarse: FloatArray, delta: FloatArray,
                     relative: bool = True) -> FloatArray:
    """The carried excess ``carried`` (n_gap, n_pitch, N_PSI, N_ENTRIES) at the nodes
    ``gaps`` (clearance / b) x ``pitches`` corrected by ``delta`` at the coarse nodes
    (len(COARSE_GAPS), len(COARSE_PITCHES), len(COARSE_PSI), N_ENTRIES), where the
    carried excess is ``carried_coarse``; relative form (module docstring), or
    (``relative=False``) the difference itself interpolated."""
    floor = 1e-9 * np.abs(carried[..., DIAG]).max(axis=(0, 1, 2))
    r = delta / _scale(carried_coarse, floor) if relative else delta
    r = _psi_interpolate(r)  # (n_cg, n_cp, N_PSI, N_ENTRIES)
    lg_c = np.log(np.array(COARSE_GAPS))
    p_c = np.array(COARSE_PITCHES)
    out = np.empty(carried.shape)
    for i, g in enumerate(gaps):
        gi, gt = _weights(lg_c, float(np.log(g)))
        for k, p in enumerate(pitches):
            pk, pt = _weights(p_c, float(p))
            rr = ((1 - gt) * ((1 - pt) * r[gi, pk] + pt * r[gi, pk + 1])
                  + gt * ((1 - pt) * r[gi + 1, pk] + pt * r[gi + 1, pk + 1]))
            out[i, k] = carried[i, k] + (rr * _scale(carried[i, k], floor) if relative
                                         else rr)
    assert out.shape[-1] == N_ENTRIES
    return out


def excess_at(table: FloatArray, log_gaps: FloatArray, pitches: FloatArray) -> FloatArray:
    """A table's interpolated excess at the coarse nodes (len(COARSE_GAPS),
    len(COARSE_PITCHES), len(COARSE_PSI), N_ENTRIES)."""
    scratch = np.zeros((3, N_ENTRIES))
    out = np.empty((len(COARSE_GAPS), len(COARSE_PITCHES), len(COARSE_PSI), N_ENTRIES))
    for i, gap in enumerate(COARSE_GAPS):
        for k, pitch in enumerate(COARSE_PITCHES):
            for jj, j in enumerate(COARSE_PSI):
                psi = 2.0 * np.pi * j / N_PSI
                wall_correction(table, log_gaps, pitches, gap, 1e30, float(pitch),
                                np.cos(psi), np.sin(psi), scratch)
                out[i, k, jj] = scratch[0]
    return out


def coarse_excess(K_hat: FloatArray, p_hat: FloatArray, free_K: FloatArray,
                  free_p: FloatArray) -> FloatArray:
    """The normalised excess records (..., N_ENTRIES) of normalised ``K_hat`` (..., 6, 6)
    and ``p_hat`` (..., 6) over the free-space ``free_K``, ``free_p`` of the same
    resolution."""
    rows, cols = np.tril_indices(6)
    return np.concatenate(((K_hat - free_K)[..., rows, cols], p_hat - free_p), axis=-1)
