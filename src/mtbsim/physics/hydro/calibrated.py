"""The fast hydrodynamic model calibrated on the regularized-Stokeslet reference.

The whole swimmer's resistance ``K`` (6x6, about the head centre) and the propulsive
wrench per unit tail rate ``p`` (6) are functions of the pose relative to the wall only
through three numbers: the head's gap ``delta = h - z_half`` (:func:`.head.spheroid_half_height`),
the pitch ``theta`` of the body axis and the angle ``psi = phi + rho`` of the
flagellum about the body axis (tail phase plus body roll; the head is axisymmetric and
the wall is invariant under yaw and horizontal shifts). In the heading frame
(the lab turned by the yaw ``beta`` about z) the reference gives, once per geometry,
``K'(delta, theta, psi)`` and ``p'(delta, theta, psi)`` on a grid
(:func:`table_node`; the head's wall resistance in all six directions with its
translation-rotation coupling, the flagellum's near-wall resistance including the
wall-normal direction, and their interaction, all from one rigid-body solve). At run
time (:func:`calibrated_resistance`):

* ``psi``: trigonometric interpolation of the ``N_PSI`` equally spaced samples (their
  discrete Fourier coefficients are stored);
* ``delta``: monotone cubic Hermite interpolation (Fritsch & Butland slopes, stored) in
  ``ln delta`` between the nodes ``GAP_NODES * b`` (the yaw and pitch rates curve
  between them, and a pitched cell's values change steeply where its flagellum reaches
  the wall: no overshoot);
  below the first node the value there (the contact springs act at contact); above the
  last node linear in ``1/h`` to the free-space value at ``1/h = 0`` (wall effects decay
  like ``1/h``);
* ``theta``: monotone cubic Hermite between the nodes ``PITCH_NODES`` (slopes from the
  four nearest, as for the gap), held beyond them;
* rotated to the lab: ``K = T K' T^T``, ``p = T p'``, ``T = blkdiag(Rz(beta), Rz(beta))``.

Nodes where the flagellum would reach below the wall (a pitched cell low down) are
computed with the centreline nodes held
:data:`~mtbsim.physics.hydro.stokeslets.TAIL_CLEARANCE` filament radii above it.
"""

import numpy as np
from numba import njit

from mtbsim.physics.hydro.head import spheroid_half_height
from mtbsim.physics.hydro.stokeslets import swimmer_problem

GAP_NODES = (0.2, 0.35, 0.6, 1.0, 1.6, 2.6, 4.5, 8.0, 16.0)
"""Head gaps of the table, in units of the semi-minor axis ``b``."""
PITCH_NODES = (-0.2, -0.08, -0.04, -0.02, -0.008, 0.0, 0.008, 0.02, 0.04, 0.08, 0.2)
"""Pitches of the table, rad (nose up positive). Dense near zero: a cell lying almost
flat near the wall turns its yaw rate over with a pitch of less than 0.01 rad (the
flagellum's far end comes within a micrometre of the wall, docs/validation.md)."""
N_PSI = 6
"""Samples of the flagellum angle ``psi`` over one turn."""
N_ENTRIES = 42
"""Stored numbers per node: the 36 entries of ``K'`` (row-major), then the 6 of ``p'``."""


def heading_rotation(pitch, psi):
    """Body -> heading-frame rotation ``Ry(-pitch) Rx(psi)`` (nose up for pitch > 0)."""
    c, s = np.cos(pitch), np.sin(pitch)
    ry = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
    c, s = np.cos(psi), np.sin(psi)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    return ry @ rx


def table_node(geometry, viscosity, resolution, gap, pitch):
    """Reference ``K'`` and ``p'`` at one (gap, pitch) node for the ``N_PSI`` angles.

    Parameters
    ----------
    geometry : dict
        ``a, b, helix_radius, pitch, length, filament_radius, chirality`` (m; +-1).
    viscosity : float
        Pa s.
    resolution : int
        Head rings; the flagellum gets ``2 resolution`` segments per turn.
    gap : float
        Head gap, m; ``inf`` for free space.
    pitch : float
        rad.

    Returns
    -------
    ndarray (N_PSI, N_ENTRIES)
        Samples at ``psi_j = 2 pi j / N_PSI``.
    """
    out = np.empty((N_PSI, N_ENTRIES))
    wall = np.isfinite(gap)
    for j in range(N_PSI):
        R = heading_rotation(pitch, 2.0 * np.pi * j / N_PSI)
        height = gap + spheroid_half_height(geometry["a"], geometry["b"], R) if wall else 0.0
        K, prop, _, _ = swimmer_problem(
            **geometry, R=R, centre=np.array([0.0, 0.0, height]), phase=0.0, z_wall=0.0,
            wall=wall, viscosity=viscosity, n_rings=resolution,
            segments_per_turn=2 * resolution)
        out[j, :36] = K.ravel()
        out[j, 36:] = prop
    return out


def fourier_coefficients(samples):
    """Real DFT of ``samples`` (N_PSI, ...) along axis 0: ``[a0, a1, b1, ..., a_{N/2}]``,
    so that ``f(psi) = sum c_k e_k(psi)`` with ``e = [1, cos psi, sin psi, ...,
    cos(N/2 psi)]`` (:func:`_psi_basis`) interpolates the samples."""
    n = samples.shape[0]
    psi = 2.0 * np.pi * np.arange(n) / n
    coeffs = np.empty_like(samples)
    coeffs[0] = samples.mean(axis=0)
    for k in range(1, n // 2 + 1):
        c = np.cos(k * psi)
        s = np.sin(k * psi)
        if 2 * k == n:
            coeffs[n - 1] = np.tensordot(c, samples, axes=(0, 0)) / n
        else:
            coeffs[2 * k - 1] = 2.0 * np.tensordot(c, samples, axes=(0, 0)) / n
            coeffs[2 * k] = 2.0 * np.tensordot(s, samples, axes=(0, 0)) / n
    return coeffs


def monotone_slopes(x, y):
    """Fritsch-Butland slopes ``dy/dx`` at the nodes ``x`` (n,) of ``y`` (n, ...):
    the weighted harmonic mean of the neighbouring secants where they agree in sign,
    zero where they do not, the one-sided secant at the ends. The cubic Hermite
    interpolant with these slopes has no overshoot."""
    h = np.diff(x)
    d = np.diff(y, axis=0) / h.reshape(-1, *([1] * (y.ndim - 1)))
    m = np.empty_like(y)
    m[0] = d[0]
    m[-1] = d[-1]
    for i in range(1, len(x) - 1):
        h1, h2 = h[i - 1], h[i]
        d1, d2 = d[i - 1], d[i]
        same = d1 * d2 > 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            w = 3.0 * (h1 + h2) / ((2.0 * h2 + h1) / d1 + (h2 + 2.0 * h1) / d2)
        m[i] = np.where(same, w, 0.0)
    return m


def free_space_layer(free_samples):
    """Free-space samples (taken at pitch 0) rotated to every table pitch.

    ``free_samples`` (N_PSI, N_ENTRIES) in the heading frame at pitch 0; returns
    (n_pitch, N_PSI, N_ENTRIES).
    """
    out = np.empty((len(PITCH_NODES), *free_samples.shape))
    for i, th in enumerate(PITCH_NODES):
        c, s = np.cos(th), np.sin(th)
        ry = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
        T = np.zeros((6, 6))
        T[:3, :3] = ry
        T[3:, 3:] = ry
        for j in range(free_samples.shape[0]):
            K = free_samples[j, :36].reshape(6, 6)
            out[i, j, :36] = (T @ K @ T.T).ravel()
            out[i, j, 36:] = T @ free_samples[j, 36:]
    return out


@njit(cache=True, inline="always")
def _bracket(nodes, x):
    """Index ``i`` and weight ``w`` of ``x`` between ``nodes[i]`` and ``nodes[i + 1]``,
    clamped to the ends (``w`` in [0, 1])."""
    n = nodes.shape[0]
    if x <= nodes[0]:
        return 0, 0.0
    if x >= nodes[n - 1]:
        return n - 2, 1.0
    i = 0
    while nodes[i + 1] < x:
        i += 1
    return i, (x - nodes[i]) / (nodes[i + 1] - nodes[i])


@njit(cache=True, error_model="numpy")
def calibrated_resistance(table, log_gaps, pitches, a, b, R, height, phase, scratch, K_out,
                          prop_out):
    """Swimmer resistance and propulsion per unit tail rate from the calibration table.

    Parameters
    ----------
    table : ndarray (n_gap + 1, n_pitch, N_PSI, 2 N_ENTRIES)
        Fourier coefficients in ``psi`` of ``K'`` and ``p'`` (module docstring), then
        their slopes in ``ln delta`` (:func:`monotone_slopes`); the last gap layer is
        free space.
    log_gaps : ndarray (n_gap,)
        ``ln`` of the gap nodes (m).
    pitches : ndarray (n_pitch,)
        Pitch nodes, rad.
    a, b : float
        Head semi-axes, m.
    R : ndarray (3, 3)
        Body -> lab rotation.
    height : float
        Head centre above the wall, m; ``inf`` for no wall.
    phase : float
        Tail phase, rad.
    scratch : ndarray (5, N_ENTRIES)
        Work space (no allocation): the values at four pitch nodes and the result
        (``N_ENTRIES >= N_PSI``).
    K_out : ndarray (6, 6)
        Overwritten with ``K`` (lab, about the head centre).
    prop_out : ndarray (6,)
        Overwritten with the fluid's wrench per rad/s of tail rate (lab).
    """
    ex, ey, ez = R[0, 0], R[1, 0], R[2, 0]
    beta = np.arctan2(ey, ex)
    theta = np.arcsin(min(1.0, max(-1.0, ez)))
    cb, sb = np.cos(beta), np.sin(beta)
    # roll rho of R = Rz(beta) Ry(-theta) Rx(rho): body y is (0, cos rho, sin rho) after
    # undoing the yaw and the pitch
    ct, st = np.cos(theta), np.sin(theta)
    hx = cb * R[0, 1] + sb * R[1, 1]
    ny = -sb * R[0, 1] + cb * R[1, 1]
    roll = np.arctan2(-st * hx + ct * R[2, 1], ny)
    psi = phase + roll
    n_c = table.shape[2]
    n_gap = log_gaps.shape[0]
    n_e = table.shape[3] // 2
    gap = height - spheroid_half_height(a, b, R)
    # gap: cubic Hermite in ln(gap) with the stored monotone slopes, clamped to the
    # ends; above the last node linear in 1/h towards free space
    free_w = 0.0
    x = log_gaps[n_gap - 1]
    if not np.isfinite(height):
        free_w = 1.0
    elif gap >= np.exp(log_gaps[n_gap - 1]):
        h_top = np.exp(log_gaps[n_gap - 1]) + (height - gap)
        free_w = 1.0 - h_top / height
    else:
        x = max(np.log(max(gap, 1e-300)), log_gaps[0])
    i_g, t = _bracket(log_gaps, x)
    dx = log_gaps[i_g + 1] - log_gaps[i_g]
    t2 = t * t
    t3 = t2 * t
    live = 1.0 - free_w
    h00 = (2.0 * t3 - 3.0 * t2 + 1.0) * live
    h10 = (t3 - 2.0 * t2 + t) * dx * live
    h01 = (-2.0 * t3 + 3.0 * t2) * live
    h11 = (t3 - t2) * dx * live
    # pitch: the gap-interpolated values at the four nodes around theta, then a
    # monotone cubic Hermite in theta (C1; held beyond the end nodes)
    n_p = pitches.shape[0]
    th = min(max(theta, pitches[0]), pitches[n_p - 1])
    i_p, t_p = _bracket(pitches, th)
    p0 = min(max(i_p - 1, 0), n_p - 4)
    for c in range(n_c):  # the Fourier basis in psi, kept in the result row meanwhile
        if c == 0:
            scratch[4, c] = 1.0
        elif c % 2 == 1:
            scratch[4, c] = np.cos(((c + 1) // 2) * psi)
        else:
            scratch[4, c] = np.sin((c // 2) * psi)
    for k in range(4):
        ip = p0 + k
        for e in range(n_e):
            scratch[k, e] = 0.0
        for c in range(n_c):
            bc = scratch[4, c]
            a0 = bc * h00
            a1 = bc * h10
            a2 = bc * h01
            a3 = bc * h11
            af = bc * free_w
            for e in range(n_e):
                scratch[k, e] += (a0 * table[i_g, ip, c, e]
                                  + a1 * table[i_g, ip, c, n_e + e]
                                  + a2 * table[i_g + 1, ip, c, e]
                                  + a3 * table[i_g + 1, ip, c, n_e + e]
                                  + af * table[n_gap, ip, c, e])
    # the bracket [i_p, i_p + 1] is rows j0, j0 + 1 of the scratch
    j0 = i_p - p0
    hp = pitches[i_p + 1] - pitches[i_p]
    q2 = t_p * t_p
    q3 = q2 * t_p
    g00 = 2.0 * q3 - 3.0 * q2 + 1.0
    g10 = (q3 - 2.0 * q2 + t_p) * hp
    g01 = -2.0 * q3 + 3.0 * q2
    g11 = (q3 - q2) * hp
    for e in range(n_e):
        y0 = scratch[j0, e]
        y1 = scratch[j0 + 1, e]
        d = (y1 - y0) / hp
        m0 = d
        m1 = d
        if j0 > 0:
            m0 = _fb_slope(pitches[i_p] - pitches[i_p - 1], hp,
                           (y0 - scratch[j0 - 1, e]) / (pitches[i_p] - pitches[i_p - 1]), d)
        if j0 + 2 < 4:
            h2 = pitches[i_p + 2] - pitches[i_p + 1]
            m1 = _fb_slope(hp, h2, d, (scratch[j0 + 2, e] - y1) / h2)
        scratch[4, e] = g00 * y0 + g10 * m0 + g01 * y1 + g11 * m1
    vals = scratch[4]
    # K = T K' T^T with T = blkdiag(Rz, Rz), p = T p'
    for bi in range(2):
        for bj in range(2):
            for i in range(3):
                for j in range(3):
                    s = 0.0
                    for k in range(3):
                        rk = _rz(cb, sb, i, k)
                        if rk == 0.0:
                            continue
                        for m in range(3):
                            rm = _rz(cb, sb, j, m)
                            if rm != 0.0:
                                s += rk * vals[(3 * bi + k) * 6 + 3 * bj + m] * rm
                    K_out[3 * bi + i, 3 * bj + j] = s
        for i in range(3):
            s = 0.0
            for k in range(3):
                s += _rz(cb, sb, i, k) * vals[36 + 3 * bi + k]
            prop_out[3 * bi + i] = s


@njit(cache=True, inline="always")
def _fb_slope(h1, h2, d1, d2):
    """Fritsch-Butland slope at a node between secants ``d1`` (step ``h1``) and ``d2``
    (step ``h2``): zero where they differ in sign (as :func:`monotone_slopes`)."""
    if d1 * d2 <= 0.0:
        return 0.0
    return 3.0 * (h1 + h2) / ((2.0 * h2 + h1) / d1 + (h2 + 2.0 * h1) / d2)


@njit(cache=True, inline="always")
def _rz(c, s, i, k):
    """Entry ``(i, k)`` of the rotation by ``(c, s) = (cos, sin)`` about z."""
    if i == 2 or k == 2:
        return 1.0 if i == k else 0.0
    if i == k:
        return c
    return -s if i == 0 else s
