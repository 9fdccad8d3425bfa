"""The whole swimmer as one regularized-Stokeslet problem, and its extrapolation in
the resolution: the reference the calibrated model's table is built from.

The kernels, the head's surface and the flagellum's centreline are
:mod:`mtbsim.physics.hydro.stokeslets` (the method and its sources are described
there); here they are put together: collocation at the head's points and the
flagellum's segment midpoints, ``A f = u``, one dense LU solve for the six rigid
motions of the whole body and the tail's rotation relative to it, the head-tail
interaction included (:func:`swimmer_problem`), and the Richardson extrapolation of
two resolutions (:func:`extrapolated_problem`).
"""

import numpy as np

from mtbsim.physics.hydro.stokeslets import (
    TAIL_CLEARANCE,
    assemble,
    collocation_sites,
    helix_nodes,
    line_epsilon,
    rigid_rhs,
    spheroid_surface,
    wrenches,
)
from mtbsim.physics.typing import FloatArray


def segments_for(length: float, pitch: float, segments_per_turn: int) -> int:
    """Number of flagellum segments: ``segments_per_turn`` per helical turn (at least 4)."""
    return max(4, int(np.ceil(segments_per_turn * length / pitch)))


REFINED_TOLERANCE = 1e-12
"""Largest residual of :func:`refined_solve`, relative to each right-hand side's largest
entry (the double-precision LU leaves ~1e-15; at 1e-12 the solutions agree to ~1e-13)."""
MAX_REFINEMENTS = 6
"""Refinement steps before :func:`refined_solve` falls back to the double-precision LU."""


def refined_solve(A: FloatArray, rhs: FloatArray) -> FloatArray:
    """``A^-1 rhs`` by mixed-precision iterative refinement (as LAPACK's ``dsgesv``).

    The LU factorisation, the cost, is taken in single precision (half the time of
    double's on the development machine); the solution is then corrected in double
    precision with the residual ``rhs - A x`` until every column's is below
    :data:`REFINED_TOLERANCE` of that column's scale (one or two steps for the
    reference's collocation matrices, condition number ~1e8, measured). Where it does not
    converge in :data:`MAX_REFINEMENTS` steps (the single-precision LU too inaccurate,
    or the matrix singular), the double-precision solve of :func:`numpy.linalg.solve`.
    """
    from scipy.linalg import lu_factor, lu_solve

    # the C-ordered copy is A^T in LAPACK's (Fortran) order: factor that, solve transposed
    lu = lu_factor(A.astype(np.float32).T, overwrite_a=True, check_finite=False)
    x = lu_solve(lu, rhs.astype(np.float32), trans=1, check_finite=False).astype(np.float64)
    scale = REFINED_TOLERANCE * np.abs(rhs).max(axis=0)
    for _ in range(MAX_REFINEMENTS):
        r = rhs - A @ x
        if np.all(np.abs(r).max(axis=0) <= scale):
            return x
        x += lu_solve(lu, r.astype(np.float32), trans=1, check_finite=False)
    return np.linalg.solve(A, rhs)


def swimmer_problem(
    a: float, b: float, helix_radius: float, pitch: float, length: float, filament_radius: float,
    chirality: float, R: FloatArray, centre: FloatArray, phase: float, z_wall: float, wall: bool,
    viscosity: float, n_rings: int, segments_per_turn: int, refined: bool = False,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Head and flagellum as one rigid-body problem, the head-tail interaction included.

    Parameters
    ----------
    a, b : float
        Head semi-axes, m.
    helix_radius, pitch, length, filament_radius : float
        Flagellum geometry (:mod:`.rft`), m; attached at the rear pole ``x = -a``.
    chirality : float
        +1 left-handed, -1 right-handed.
    R : ndarray (3, 3)
        Body -> lab rotation.
    centre : ndarray (3,)
        Head centre in the lab (the reference point), m.
    phase : float
        Tail phase, rad.
    z_wall : float
        Wall plane, m.
    wall : bool
        Include the wall.
    viscosity : float
        Pa s.
    n_rings, segments_per_turn : int
        Resolution of the head (:func:`spheroid_surface`) and of the flagellum.
    refined : bool
        Solve by :func:`refined_solve` (single-precision LU refined in double, half the
        time; the same solution to ~1e-13) instead of the double-precision LU.

    Returns
    -------
    K : ndarray (6, 6)
        Resistance of the whole swimmer about the head centre, lab frame.
    prop : ndarray (6,)
        Wrench of the fluid on the swimmer, per rad/s of tail rotation about body +x
        relative to the body, swimmer at rest (N s, N m s).
    K_head, K_tail : ndarray (6, 6)
        The parts of ``K`` carried by the head's and the flagellum's forces (their sum
        is ``K``; each includes the other part's influence).
    """
    R = np.asarray(R, dtype=float)
    centre = np.asarray(centre, dtype=float)
    points, eps, normals, areas = spheroid_surface(a, b, n_rings, R, centre, z_wall, wall)
    n_seg = segments_for(length, pitch, segments_per_turn)
    body_nodes = np.empty((n_seg + 1, 3))
    helix_nodes(phase, helix_radius, pitch, length, a, chirality, n_seg, body_nodes)
    nodes = body_nodes @ R.T + centre
    if wall:
        nodes[:, 2] = np.maximum(nodes[:, 2], z_wall + TAIL_CLEARANCE * filament_radius)
    eps_line = np.full(n_seg, line_epsilon(filament_radius))
    n_p = points.shape[0]
    n = n_p + n_seg
    A = np.empty((3 * n, 3 * n))
    assemble(points, eps, normals, areas, nodes, eps_line, z_wall, wall, viscosity, A)
    sites = np.empty((n, 3))
    w = collocation_sites(points, nodes, sites)
    rhs = np.zeros((3 * n, 7))
    rigid_rhs(sites, centre, rhs)
    rhs[3 * n_p:, 6] = np.cross(R[:, 0], sites[n_p:] - centre).ravel()
    f = refined_solve(A, rhs) if refined else np.linalg.solve(A, rhs)
    head = np.empty((6, 7))
    tail = np.empty((6, 7))
    wrenches(sites, w, centre, f, 0, n_p, head)
    wrenches(sites, w, centre, f, n_p, n, tail)
    total = head + tail
    return total[:, :6], -total[:, 6], head[:, :6], tail[:, :6]


CONVERGENCE_ORDER = 2.5
"""Observed order ``p`` of the reference's error ``~ n^-p`` in the near-wall yaw rate
and the free speed of the MSR-1 swimmer (resolutions 6-12, docs/validation.md); used by
:func:`extrapolated_problem`."""
RESOLUTION_STEP = 2
"""The second resolution of the extrapolation is ``n + RESOLUTION_STEP``."""


def extrapolated_problem(a: float, b: float, helix_radius: float, pitch: float, length: float,
                         filament_radius: float, chirality: float, R: FloatArray,
                         centre: FloatArray, phase: float, z_wall: float, wall: bool,
                         viscosity: float, resolution: int,
                         refined: bool = False) -> tuple[FloatArray, FloatArray]:
    """``(K, prop)`` of :func:`swimmer_problem` extrapolated in the resolution.

    Richardson extrapolation from ``n`` and ``n2 = n + RESOLUTION_STEP`` with the
    error ``~ n^-p`` (:data:`CONVERGENCE_ORDER`):
    ``X = X_n2 + (X_n2 - X_n) n^p / (n2^p - n^p)``. Where the extrapolated resistance
    would not be positive definite (not seen) the finer solve is returned.
    ``refined``: both solves by :func:`refined_solve` (:func:`swimmer_problem`).
    """
    out = []
    for n in (resolution, resolution + RESOLUTION_STEP):
        K, prop, _, _ = swimmer_problem(a, b, helix_radius, pitch, length, filament_radius,
                                        chirality, R, centre, phase, z_wall, wall, viscosity,
                                        n, 2 * n, refined)
        out.append((0.5 * (K + K.T), prop))
    (K1, p1), (K2, p2) = out
    n2 = resolution + RESOLUTION_STEP
    K = richardson(K1, K2, resolution, n2)
    if np.any(np.linalg.eigvalsh(K) <= 0.0):
        return K2, p2
    return K, richardson(p1, p2, resolution, n2)


def richardson(coarse: FloatArray, fine: FloatArray, n1: int, n2: int) -> FloatArray:
    """The Richardson extrapolation of a quantity solved at the resolutions ``n1 < n2``:
    ``X = X_n2 + (X_n2 - X_n1) n1^p / (n2^p - n1^p)``, error ``~ n^-p``
    (:data:`CONVERGENCE_ORDER`)."""
    c = float(n1)**CONVERGENCE_ORDER / (float(n2)**CONVERGENCE_ORDER
                                        - float(n1)**CONVERGENCE_ORDER)
    return fine + c * (fine - coarse)
