"""Boundary-integral reference: regularized Stokeslets with a plane-wall image system.

The method of regularized Stokeslets (Cortez, SIAM J. Sci. Comput. 23:1204, 2001;
Cortez, Fauci & Medovikov, Phys. Fluids 17:031504, 2005) with the blob
``phi_eps(r) = 15 eps^4 / (8 pi (r^2 + eps^2)^(7/2))``: a force ``f`` at ``X`` gives

    8 pi mu u_i(x) = S_ij(x - X) f_j,
    S_ij(r) = delta_ij (r^2 + 2 eps^2) / R^3 + r_i r_j / R^3,   R = sqrt(r^2 + eps^2).

Near the no-slip wall ``z = z_wall`` the image system of Ainley, Durkin, Embid,
Boindala & Cortez, J. Comput. Phys. 227:4600 (2008), with the sign of one term
corrected by Smith, Proc. R. Soc. A 465:3605 (2009) (:func:`image_tensor`), makes the
velocity vanish exactly on the wall for every ``eps`` (tested). With ``h`` the height
of the source above the wall, ``X*`` its mirror image, ``r* = x - X*``,
``R* = sqrt(|r*|^2 + eps^2)``, ``D = diag(1, 1, -1)``:

    8 pi mu u_i = [S_ij(r) - S_ij(r*)] f_j
                - 2 h^2 D_ij (3 eps^2 / R*^5) f_j                        (blob)
                + 2 h^2 [D_ij / R*^3 - 3 r*_i r*_j D_jj / R*^5] f_j      (potential dipole)
                + 2 h [delta_i3 D_jj r*_j (R*^2 + 4 eps^2)/R*^5 - D_ij r*_3 / R*^3
                       + delta_j3 r*_i / R*^3 + 3 r*_3 r*_i r*_j D_jj / R*^5] f_j
                                                                          (Stokes doublet)
                - (6 h eps^2 / R*^5) [delta_i3 r*_j - delta_ij r*_3] f_j  (rotlet)

(as ``eps -> 0`` this is Blake's 1971 image system, tested).

Discretisation:

* the head, a prolate spheroid (semi-axes ``a, b, b``), by point forces on its surface
  (:func:`spheroid_surface`): rings about the body axis with a local spacing
  ``h = min(pi rho_c, max(2 (z - z_wall), pi b / 2)) / n``, ``rho_c`` the smaller principal
  radius of curvature (fine at the slender head's poles) and ``z - z_wall`` the distance
  to the wall (fine in the lubrication gap), ``n`` the resolution; each point's
  regularization is its own spacing, ``eps = EPS_SURFACE sqrt(area)``, and the leading
  smoothing error of the regularized layer, ``-(eps / 4 mu)(I - nn) f / area``, is added
  back on the diagonal (:func:`smoothing_correction`), which leaves an error
  ``O(n^-2)`` (measured: free sphere 0.2 % at ``n = 12``, spheroid ``b/a = 0.2``
  0.5 % at ``n = 8``);
* the flagellum by its centreline, cut into straight segments of constant force
  density (the regularized Stokeslet segments of Cortez, J. Comput. Phys. 375:783,
  2018): the free-space kernel is integrated over each segment in closed form
  (:func:`segment_stokeslet`), the image part by Gauss-Legendre. The regularization of a
  line of blobs matches slender-body theory of a filament of radius ``a_f`` (Johnson
  1980: ``8 pi mu u = [(I + tt) 2 ln(2l/a_f) + I - 3tt] f`` at the middle of a straight
  rod of half-length ``l``) when ``eps = sqrt(e) a_f`` (derived in :func:`line_epsilon`).

The rigid-body problem of the whole swimmer
(:func:`mtbsim.physics.hydro.stokeslet_swimmer.swimmer_problem`): collocation at the
points and segment midpoints, ``A f = u``, one dense LU solve for several right-hand
sides (the six rigid motions of the whole body and the tail's rotation relative to
it), the head-tail interaction included. Every matrix maps ``[U; Omega]`` to the ``[F; T]`` the body
exerts on the fluid, about a given reference point, lab frame; SI units.
"""

import numpy as np

from mtbsim.physics.jit import njit
from mtbsim.physics.typing import FloatArray

EPS_SURFACE = 1.0
"""Regularization of a surface point over its spacing, ``eps / sqrt(area)``. With
``eps`` about the spacing the point sum is an accurate quadrature of the smoothed layer,
whose own ``O(eps)`` error is corrected analytically (:func:`smoothing_correction`);
0.3-1.5 tried on the free sphere, 1 the most accurate with the correction."""
LINE_EPSILON_RATIO = np.sqrt(np.e)
"""``eps / a_f`` of a line of blobs equivalent to a filament of radius ``a_f``."""
GAUSS_IMAGE = 4
"""Gauss-Legendre points per segment for the image part of the segment kernel."""
MIN_RESOLUTION = 4
"""Coarsest resolution accepted by the model records (about 3 % from the converged free
speed of the MSR-1 swimmer, docs/validation.md)."""
WALL_GRADING = 2.0
"""Surface spacing over the distance to the wall at resolution 1 (``h = 2 z / n`` near it)."""
MIN_WALL_SPACING = 0.5
"""The wall refinement stops at half the free spacing ``pi b / n``: gaps below
about ``0.8 b`` are resolved less finely (a cost limit)."""
TAIL_CLEARANCE = 3.0
"""Lowest height of the flagellum's centreline nodes, in filament radii above the wall:
a pose that would put the flagellum lower (kept off in the simulation by the contact
springs) is solved with those nodes raised to it."""

_GL4_X = np.array([-0.8611363115940526, -0.3399810435848563,
                   0.3399810435848563, 0.8611363115940526])
_GL4_W = np.array([0.3478548451374538, 0.6521451548625461,
                   0.6521451548625461, 0.3478548451374538])


@njit(entry=True, cache=True)
def line_epsilon(filament_radius: float) -> float:
    """Regularization ``eps = sqrt(e) a_f``, m, of a centreline of blobs.

    The line integral of ``S_ij`` along a straight line of half-length ``l >> eps``,
    at its middle, is ``(2 ln(2l/eps) + 2)`` across and ``4 ln(2l/eps)`` along the line;
    slender-body theory gives ``2 ln(2l/a_f) + 1`` and ``4 ln(2l/a_f) - 2``. Both agree
    for ``ln(eps/a_f) = 1/2``.
    """
    return LINE_EPSILON_RATIO * filament_radius


@njit(cache=True, inline="always")
def _stokeslet_add(rx, ry, rz, eps, scale, out):
    """``out += scale S(r)`` (free regularized Stokeslet, without ``1/(8 pi mu)``)."""
    r2 = rx * rx + ry * ry + rz * rz
    e2 = eps * eps
    ir = 1.0 / np.sqrt(r2 + e2)
    ir3 = ir * ir * ir * scale
    iso = (r2 + 2.0 * e2) * ir3
    r = (rx, ry, rz)
    for i in range(3):
        for j in range(3):
            out[i, j] += r[i] * r[j] * ir3
        out[i, i] += iso


@njit(cache=True)
def image_tensor(x: FloatArray, X: FloatArray, eps: float, z_wall: float, scale: float,
                 out: FloatArray) -> None:
    """``out += scale * (8 pi mu)`` times the wall images' velocity per unit force.

    Everything of the Ainley et al. (2008) system except the primary Stokeslet
    (module docstring); ``x`` the target, ``X`` the source (3,), m; ``out`` (3, 3).
    """
    h = X[2] - z_wall
    rx = x[0] - X[0]
    ry = x[1] - X[1]
    rz = (x[2] - z_wall) + h
    R2 = rx * rx + ry * ry + rz * rz
    e2 = eps * eps
    iR = 1.0 / np.sqrt(R2 + e2)
    iR3 = iR * iR * iR
    iR5 = iR3 * iR * iR
    r = (rx, ry, rz)
    D = (1.0, 1.0, -1.0)
    # minus the mirrored Stokeslet
    iso = (R2 + 2.0 * e2) * iR3
    for i in range(3):
        for j in range(3):
            v = -r[i] * r[j] * iR3
            if i == j:
                v -= iso
                # blob, potential dipole, doublet's -D r3/R^3, rotlet's +delta_ij r3
                v += D[i] * (-6.0 * h * h * e2 * iR5 + 2.0 * h * h * iR3
                             - 2.0 * h * rz * iR3)
                v += 6.0 * h * e2 * iR5 * rz
            # potential dipole
            v -= 6.0 * h * h * r[i] * r[j] * D[j] * iR5
            # Stokes doublet
            v += 6.0 * h * rz * r[i] * r[j] * D[j] * iR5
            if i == 2:
                v += 2.0 * h * D[j] * r[j] * (R2 + 4.0 * e2) * iR5
                v -= 6.0 * h * e2 * iR5 * r[j]
            if j == 2:
                v += 2.0 * h * r[i] * iR3
            out[i, j] += scale * v


@njit(cache=True)
def blakelet(x: FloatArray, X: FloatArray, eps: float, z_wall: float, wall: bool,
             out: FloatArray) -> None:
    """Velocity per unit force, ``8 pi mu u = out f``, of a regularized point force.

    ``wall`` False: the free-space regularized Stokeslet; True: with the wall images.
    ``x`` target, ``X`` source (3,), m; ``out`` (3, 3) overwritten.
    """
    for i in range(3):
        for j in range(3):
            out[i, j] = 0.0
    _stokeslet_add(x[0] - X[0], x[1] - X[1], x[2] - X[2], eps, 1.0, out)
    if wall:
        image_tensor(x, X, eps, z_wall, 1.0, out)


@njit(cache=True)
def segment_stokeslet(x: FloatArray, P0: FloatArray, P1: FloatArray, eps: float,
                      out: FloatArray) -> None:
    """``out += int_0^l S(x - P(s)) ds`` over the straight segment ``P0 -> P1``, exact.

    With ``t`` the unit tangent, ``d = x - P0``, ``c = d.t``, ``d_p = d - c t``,
    ``q^2 = |d_p|^2 + eps^2`` and ``u = s - c``, ``R^2 = u^2 + q^2``:
    ``int S = I (J + eps^2 I0) + d_p d_p I0 - (d_p t + t d_p) I1 + t t I2``,
    ``J = [asinh(u/q)]``, ``I0 = [u/(q^2 R)]``, ``I1 = [-1/R]``, ``I2 = J - q^2 I0``
    (Cortez 2018). Units: m^0 (the kernel integrated over m).
    """
    tx = P1[0] - P0[0]
    ty = P1[1] - P0[1]
    tz = P1[2] - P0[2]
    length = np.sqrt(tx * tx + ty * ty + tz * tz)
    tx /= length
    ty /= length
    tz /= length
    dx = x[0] - P0[0]
    dy = x[1] - P0[1]
    dz = x[2] - P0[2]
    c = dx * tx + dy * ty + dz * tz
    px = dx - c * tx
    py = dy - c * ty
    pz = dz - c * tz
    q2 = px * px + py * py + pz * pz + eps * eps
    q = np.sqrt(q2)
    u0 = -c
    u1 = length - c
    R0 = np.sqrt(u0 * u0 + q2)
    R1 = np.sqrt(u1 * u1 + q2)
    J = np.arcsinh(u1 / q) - np.arcsinh(u0 / q)
    I0 = (u1 / R1 - u0 / R0) / q2
    I1 = 1.0 / R0 - 1.0 / R1
    I2 = J - q2 * I0
    iso = J + eps * eps * I0
    p = (px, py, pz)
    t = (tx, ty, tz)
    for i in range(3):
        for j in range(3):
            out[i, j] += p[i] * p[j] * I0 - (p[i] * t[j] + t[i] * p[j]) * I1 + t[i] * t[j] * I2
        out[i, i] += iso


@njit(cache=True)
def segment_blakelet(x: FloatArray, P0: FloatArray, P1: FloatArray, eps: float, z_wall: float,
                     wall: bool, out: FloatArray) -> None:
    """``8 pi mu u = out f``: velocity at ``x`` of the force density ``f`` (N/m) on
    the segment ``P0 -> P1`` (free part exact, image part by 4-point Gauss-Legendre).
    ``out`` (3, 3) overwritten."""
    for i in range(3):
        for j in range(3):
            out[i, j] = 0.0
    segment_stokeslet(x, P0, P1, eps, out)
    if wall:
        length = np.sqrt((P1[0] - P0[0]) ** 2 + (P1[1] - P0[1]) ** 2 + (P1[2] - P0[2]) ** 2)
        X = np.empty(3)
        for g in range(GAUSS_IMAGE):
            s = 0.5 * (1.0 + _GL4_X[g])
            for k in range(3):
                X[k] = P0[k] + s * (P1[k] - P0[k])
            image_tensor(x, X, eps, z_wall, 0.5 * length * _GL4_W[g], out)


def spheroid_surface(
    a: float, b: float, n_rings: int, R: FloatArray | None = None, centre: FloatArray | None = None,
    z_wall: float = 0.0, wall: bool = False, grading: float = WALL_GRADING,
    min_wall_spacing: float = MIN_WALL_SPACING,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Lab-frame surface points of a prolate spheroid and their regularizations.

    Rings about the body axis, placed along the meridian of the generating ellipse
    (``x = a cos t``, ``rho = b sin t``) with the ring step the smallest local size on
    the ring; on each ring the points are spaced by the local size along the ring:

        h(p) = min(pi rho_c(p), max(grading (z(p) - z_wall), min_wall_spacing pi b)) / n_rings
        h(p) = pi rho_c(p) / n_rings                                  (without)

    ``rho_c`` the smaller principal radius of curvature. Near the wall the spacing
    follows the distance to it, which resolves the lubrication gap. Each point gets
    ``eps = EPS_SURFACE sqrt(area)``, its area the ring step times the step along the
    ring there.

    Parameters
    ----------
    a, b : float
        Semi-axes, m (``a >= b``; ``a = b`` a sphere), ``a`` along body x.
    n_rings : int
        Resolution ``n``: the spacing is ``pi rho_c / n`` away from the wall.
    R : ndarray (3, 3), optional
        Body -> lab rotation (default identity).
    centre : ndarray (3,), optional
        Lab position of the centre, m (default origin).
    z_wall : float
        Wall plane, m.
    wall : bool
        Grade the spacing towards the wall.
    grading : float
        ``h / (z - z_wall)`` at ``n_rings = 1`` (dimensionless).
    min_wall_spacing : float
        Lower bound of the wall refinement, in units of ``pi b / n_rings`` (0: none).

    Returns
    -------
    points : ndarray (n, 3)
        Lab positions, m.
    eps : ndarray (n,)
        Regularizations, m.
    """
    R = np.eye(3) if R is None else np.asarray(R, dtype=float)
    centre = np.zeros(3) if centre is None else np.asarray(centre, dtype=float)
    t = np.linspace(0.0, np.pi, 2001)
    tm = 0.5 * (t[1:] + t[:-1])
    dsm = np.hypot(np.diff(a * np.cos(t)), np.diff(b * np.sin(t)))
    phi = np.linspace(0.0, 2.0 * np.pi, 721)
    phim = 0.5 * (phi[1:] + phi[:-1])

    def size(x, rho, ang):
        # the smaller principal radius of curvature of the surface there; ``x``, ``rho``
        # scalars or (k, 1) columns against the angles ``ang`` (m,): (m,) or (k, m)
        q = np.sqrt((a * rho / b) ** 2 + (b * x / a) ** 2)
        curv = np.minimum(q**3 / (a * b), b * q / a)
        h = np.pi * curv / n_rings
        if not wall:
            return np.broadcast_to(h, np.broadcast_shapes(np.shape(x), np.shape(ang)))
        z = centre[2] - z_wall + R[2, 0] * x + rho * (R[2, 1] * np.cos(ang) + R[2, 2] * np.sin(ang))
        wall_h = np.maximum(grading * z, min_wall_spacing * np.pi * b) / n_rings
        return np.minimum(h, wall_h)

    # ring step: the finest size on the ring, every ring at once (tests/test_stokeslets.py
    # checks it against the ring-by-ring loop)
    ring_h = size(a * np.cos(tm)[:, None], b * np.sin(tm)[:, None], phim).min(axis=1)
    count = np.concatenate(([0.0], np.cumsum(dsm / ring_h)))
    n_r = max(3, round(count[-1]))
    rows, areas = [], []
    for k in range(n_r):
        c_k = (k + 0.5) * count[-1] / n_r
        u = np.interp(c_k, count, t)
        x, rho = a * np.cos(u), b * np.sin(u)
        ds_k = np.interp(u, tm, ring_h) * count[-1] / n_r
        dl = rho * np.diff(phi) / size(x, rho, phim)
        cum = np.concatenate(([0.0], np.cumsum(dl)))
        m = max(3, round(cum[-1]))
        ang = np.interp((np.arange(m) + 0.25 + 0.5 * (k % 2)) * cum[-1] / m, cum, phi)
        step = size(x, rho, ang) * cum[-1] / m
        rows.append(np.column_stack((np.full(m, x), rho * np.cos(ang), rho * np.sin(ang))))
        areas.append(ds_k * step)
    body = np.vstack(rows)
    area = np.concatenate(areas)
    normal = body / np.array([a * a, b * b, b * b])
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    return body @ R.T + centre, EPS_SURFACE * np.sqrt(area), normal @ R.T, area


@njit(entry=True, cache=True)
def helix_nodes(phase: float, helix_radius: float, pitch: float, length: float, x_attach: float,
                chirality: float, n_segments: int, out: FloatArray) -> None:
    """Body-frame nodes of the segmented flagellum centreline, ``n_segments + 1``.

    The curve of :mod:`.rft`: ``(-x_attach - s, R_h cos(chi k s + phi),
    R_h sin(chi k s + phi))``, ``0 <= s <= L``, ``k = 2 pi / pitch``, at equal steps in
    ``s``, but at the radius ``R_h / cos(k ds / 2)``, so that the midpoints of the
    chords (the collocation sites) lie on the helix. ``out`` (n_segments + 1, 3), m.
    """
    k = 2.0 * np.pi / pitch
    radius = helix_radius / np.cos(0.5 * k * length / n_segments)
    for i in range(n_segments + 1):
        s = length * i / n_segments
        psi = chirality * k * s + phase
        out[i, 0] = -x_attach - s
        out[i, 1] = radius * np.cos(psi)
        out[i, 2] = radius * np.sin(psi)


@njit(cache=True)
def smoothing_correction(eps: float, n: FloatArray, area: float, viscosity: float, A: FloatArray,
                         m: int) -> None:
    """Add the leading smoothing error of the regularized single layer to block ``m``.

    Over a plane, ``int (S_eps - S_0) dA = -2 pi eps (I - n n)`` exactly (the isotropic
    part integrates to zero, the dyadic part to ``-2 pi eps`` times the tangential
    projector), so a smooth traction ``f/area`` gives the velocity error
    ``-(eps / (4 mu area)) (I - n n) f``; it is added back, leaving ``O(eps^2)``.
    """
    c = eps / (4.0 * viscosity * area)
    for i in range(3):
        for j in range(3):
            v = -n[i] * n[j]
            if i == j:
                v += 1.0
            A[3 * m + i, 3 * m + j] += c * v


@njit(entry=True, cache=True)
def assemble(points: FloatArray, eps_point: FloatArray, normals: FloatArray, areas: FloatArray,
             nodes: FloatArray, eps_line: FloatArray, z_wall: float, wall: bool, viscosity: float,
             A: FloatArray) -> None:
    """Collocation matrix ``A`` (3n, 3n): velocities at the collocation sites per unit
    unknown, for ``n = n_points + n_segments`` unknowns (point forces, N, then segment
    force densities, N/m).

    Parameters
    ----------
    points : ndarray (n_points, 3)
        Lab positions of the point forces, m (also collocation sites).
    eps_point : ndarray (n_points,)
        Their regularizations, m.
    normals, areas : ndarray (n_points, 3), (n_points,)
        Unit outward normals and surface areas of the points (m^2), for the local
        correction of the smoothing error (:func:`smoothing_correction`); zero areas
        for none.
    nodes : ndarray (n_segments + 1, 3)
        Lab nodes of the segmented centreline, m (collocation at the midpoints); zero
        rows for no line.
    eps_line : ndarray (n_segments,)
        Regularization of each segment, m.
    z_wall : float
        Wall plane, m.
    wall : bool
        Include the image system.
    viscosity : float
        Pa s.
    A : ndarray (3n, 3n)
        Overwritten, m/(N s) for point unknowns, m^2/(N s) for density unknowns.
    """
    n_p = points.shape[0]
    n_s = max(nodes.shape[0] - 1, 0)
    n = n_p + n_s
    G = np.empty((3, 3))
    x = np.empty(3)
    c = 1.0 / (8.0 * np.pi * viscosity)
    for m in range(n):
        if m < n_p:
            for k in range(3):
                x[k] = points[m, k]
        else:
            for k in range(3):
                x[k] = 0.5 * (nodes[m - n_p, k] + nodes[m - n_p + 1, k])
        for s in range(n):
            if s < n_p:
                blakelet(x, points[s], eps_point[s], z_wall, wall, G)
            else:
                segment_blakelet(x, nodes[s - n_p], nodes[s - n_p + 1], eps_line[s - n_p], z_wall,
                                 wall, G)
            for i in range(3):
                for j in range(3):
                    A[3 * m + i, 3 * s + j] = c * G[i, j]
        if m < n_p and areas[m] > 0.0:
            smoothing_correction(eps_point[m], normals[m], areas[m], viscosity, A, m)


@njit(entry=True, cache=True)
def collocation_sites(points: FloatArray, nodes: FloatArray, out: FloatArray) -> FloatArray:
    """Point positions, then segment midpoints, into ``out`` (n, 3), m; returns also the
    weight of each unknown in the total force (1 for a point, the length for a segment)."""
    n_p = points.shape[0]
    n_s = max(nodes.shape[0] - 1, 0)
    w = np.empty(n_p + n_s)
    for m in range(n_p):
        out[m] = points[m]
        w[m] = 1.0
    for s in range(n_s):
        for k in range(3):
            out[n_p + s, k] = 0.5 * (nodes[s, k] + nodes[s + 1, k])
        w[n_p + s] = np.sqrt(np.sum((nodes[s + 1] - nodes[s]) ** 2))
    return w


@njit(entry=True, cache=True)
def rigid_rhs(sites: FloatArray, ref: FloatArray, rhs: FloatArray) -> None:
    """The six rigid motions about ``ref`` at the sites: column ``c`` of ``rhs`` (3n, >=6)
    is the velocity of unit ``[U; Omega]`` mode ``c`` (m/s per m/s or per rad/s)."""
    n = sites.shape[0]
    for m in range(n):
        d = sites[m] - ref
        for c in range(6):
            for i in range(3):
                rhs[3 * m + i, c] = 0.0
        for i in range(3):
            rhs[3 * m + i, i] = 1.0
        # Omega x d for unit Omega along e_c
        rhs[3 * m + 1, 3] = -d[2]
        rhs[3 * m + 2, 3] = d[1]
        rhs[3 * m + 0, 4] = d[2]
        rhs[3 * m + 2, 4] = -d[0]
        rhs[3 * m + 0, 5] = -d[1]
        rhs[3 * m + 1, 5] = d[0]


@njit(entry=True, cache=True)
def wrenches(sites: FloatArray, weights: FloatArray, ref: FloatArray, forces: FloatArray,
             first: int, last: int, out: FloatArray) -> None:
    """Total ``[F; T]`` about ``ref`` of the unknowns ``first..last-1`` for every column of
    ``forces`` (3n, c); ``out`` (6, c) overwritten (N, N m per unit column)."""
    n_c = forces.shape[1]
    for c in range(n_c):
        for i in range(6):
            out[i, c] = 0.0
        for m in range(first, last):
            fx = weights[m] * forces[3 * m, c]
            fy = weights[m] * forces[3 * m + 1, c]
            fz = weights[m] * forces[3 * m + 2, c]
            dx = sites[m, 0] - ref[0]
            dy = sites[m, 1] - ref[1]
            dz = sites[m, 2] - ref[2]
            out[0, c] += fx
            out[1, c] += fy
            out[2, c] += fz
            out[3, c] += dy * fz - dz * fy
            out[4, c] += dz * fx - dx * fz
            out[5, c] += dx * fy - dy * fx


def rigid_resistance(points: FloatArray, eps_point: FloatArray, normals: FloatArray,
                     areas: FloatArray, nodes: FloatArray, eps_line: FloatArray, ref: FloatArray,
                     z_wall: float, wall: bool, viscosity: float) -> FloatArray:
    """6x6 resistance about ``ref`` of one rigid body made of the points and the line.

    Returns ``K`` (6, 6): ``[F; T] = K [U; Omega]``, lab frame (N s/m, N s, N m s).
    """
    n = points.shape[0] + max(nodes.shape[0] - 1, 0)
    A = np.empty((3 * n, 3 * n))
    assemble(points, eps_point, normals, areas, nodes, np.asarray(eps_line, dtype=float),
             z_wall, wall, viscosity, A)
    sites = np.empty((n, 3))
    w = collocation_sites(points, nodes, sites)
    rhs = np.empty((3 * n, 6))
    rigid_rhs(sites, ref, rhs)
    f = np.linalg.solve(A, rhs)
    K = np.empty((6, 6))
    wrenches(sites, w, ref, f, 0, n, K)
    return K
