"""Resistive-force theory of the helical flagellum (paper eqs. 2-3).

Geometry (body frame, origin at the head centre): a helix of radius ``R_h``, pitch
``lambda`` (wavelength along the axis), axial length ``L``, attached at
``x = -x_attach`` and extending along body ``-x``,

    p(s) = (-x_attach - s, R_h cos(chi k s + phi), R_h sin(chi k s + phi)),  0 <= s <= L,

``k = 2 pi / lambda``. As a space curve it is left-handed for ``chi = +1`` and
right-handed for ``chi = -1``. The tail turns rigidly relative to the body about body
x (through the head centre) at ``Omega_tail``, so ``phi`` advances at ``Omega_tail``.
No amplitude ramp at the hook.

Local resistance per unit arc length ``C = C_t t t^T + C_n (I - t t^T)``, ``t`` the unit
tangent, ``C_t = 2 pi mu / Lambda_t``, ``C_n = 4 pi mu / Lambda_n``:

* free space, ``coeff_model = GRAY_HANCOCK``: Gray & Hancock, J. Exp. Biol. 32:802
  (1955), ``Lambda_t = ln(2 lambda / a) - 1/2``, ``Lambda_n = ln(2 lambda / a) + 1/2``;
* free space, ``coeff_model = LIGHTHILL``: Lighthill, SIAM Rev. 18:161 (1976),
  ``Lambda_t = ln(2 q / a)``, ``Lambda_n = ln(2 q / a) + 1/2``, ``q = 0.09 Lambda``,
  ``Lambda = sqrt(lambda^2 + (2 pi R_h)^2)`` the wavelength along the filament;
* near the wall, segment centreline height ``h``: Katz, Blake & Paveri-Fontana,
  J. Fluid Mech. 72:529 (1975) (``a << h << L``, motion parallel to the wall),
  ``Lambda_t = Lambda_n = ln(2 h / a)``. The stronger resistance to motion normal to
  the wall is not included (no verified formula found): the parallel value is used
  for every normal direction.

Blend (:func:`wall_logs`): ``Lambda_t`` is the smooth minimum
``-(1/2) ln(exp(-2 ln(2h/a)) + exp(-2 Lambda_t_free)) = ln(2 h_eff / a)``,
``h_eff = h h_c / sqrt(h^2 + h_c^2)``, ``h_c`` the height where the two logarithms are
equal (within ``(1/2) ln 2`` of the smaller one, relative offset ``(h_c/h)^2`` far
away). ``Lambda_n = Lambda_t + (Lambda_n_free - Lambda_t_free) h^2/(h^2 + h_c^2)``: the
equal logarithms of KBPF at the wall, the free-space pair far away. One logarithm per
segment. ``h`` is clamped at ``MIN_HEIGHT_RATIO * a``; the coefficients are positive,
finite and non-increasing in ``h`` at and below contact (``Lambda_t >= ln(2.2) -
(1/2) ln 2 > 0`` for any free-space logarithm above ``ln 2.2``, i.e. any slender
filament) and larger than the free-space values everywhere.

The 6x6 tail resistance about the head centre, lab frame, is eq. (2)-(3):
``K = int [C, -C S; S C, -S C S] dl`` with ``S = [p_lab - r_head]_x`` and ``dl`` the arc
length, integrated with the midpoint rule in ``s`` (``dl = |dp/ds| ds``). Hydrodynamic
interaction between the segments and with the head is neglected (RFT).

Evaluation (:func:`tail_resistance_lab`): the integrand is a handful of moments of the
body-frame position, tangent and ``p x t``, which are polynomials in ``x``, ``cos psi``
and ``sin psi``; they are summed in the body frame (22 weighted sums) and rotated to the
lab once, ``K_lab = blkdiag(R, R) K_body blkdiag(R, R)^T`` (exact for a proper rotation:
``R (p x t) = (R p) x (R t)``, ``R [v]_x R^T = [R v]_x``). ``cos psi, sin psi`` of the
segments follow from the rotation recurrence by the constant step ``chi k ds`` (rounding
grows like ``n`` ulps: below ``1e-15`` for 40 segments, ``3e-14`` for 2000).
"""

import numpy as np

from mtbsim.physics.jit import njit
from mtbsim.physics.typing import FloatArray

GRAY_HANCOCK = 0
LIGHTHILL = 1
LIGHTHILL_Q = 0.09
MIN_HEIGHT_RATIO = 1.1


@njit(cache=True)
def free_space_logs(coeff_model: int, pitch: float, helix_radius: float,
                    filament_radius: float) -> tuple[float, float]:
    """Free-space RFT logarithms ``(Lambda_t, Lambda_n)`` (dimensionless).

    ``coeff_model``: ``GRAY_HANCOCK`` (0) or ``LIGHTHILL`` (1), see the module docstring.
    Lengths in m.
    """
    if coeff_model == LIGHTHILL:
        arc_wavelength = np.sqrt(pitch * pitch + (2.0 * np.pi * helix_radius) ** 2)
        base = np.log(2.0 * LIGHTHILL_Q * arc_wavelength / filament_radius)
        return base, base + 0.5
    base = np.log(2.0 * pitch / filament_radius)
    return base - 0.5, base + 0.5


@njit(cache=True)
def crossover_height(log_free: float, filament_radius: float) -> float:
    """Height, m, where the wall logarithm ``ln(2h/a)`` equals ``log_free``."""
    return 0.5 * filament_radius * np.exp(log_free)


@njit(cache=True)
def _wall_ratio(height, filament_radius, h_cross):
    """``w = (h_eff / h_c)^2 = h^2 / (h^2 + h_c^2)`` (dimensionless) of :func:`wall_logs`.

    ``height`` (m) is clamped at ``MIN_HEIGHT_RATIO * filament_radius``.
    """
    h = max(height, MIN_HEIGHT_RATIO * filament_radius)
    h2 = h * h
    return h2 / (h2 + h_cross * h_cross)


@njit(cache=True)
def _wall_log_t(ratio, scale_sq):
    """``Lambda_t = ln(2 h_eff / a) = (1/2) ln(scale_sq w)``, ``scale_sq = (2 h_c / a)^2``."""
    return 0.5 * np.log(scale_sq * ratio)


@njit(cache=True)
def wall_logs(height: float, filament_radius: float, h_cross: float,
              normal_offset: float) -> tuple[float, float]:
    """Near-wall RFT logarithms ``(Lambda_t, Lambda_n)`` (dimensionless), one log.

    ``Lambda_t = ln(2 h_eff / a)``, ``h_eff = h h_c / sqrt(h^2 + h_c^2)``: the smooth
    minimum ``-(1/2) ln(exp(-2 ln(2h/a)) + exp(-2 Lambda_t_free))`` of the wall and
    free-space logarithms (``h_c`` from :func:`crossover_height` of ``Lambda_t_free``).
    ``Lambda_n = Lambda_t + normal_offset w`` with ``w = (h_eff/h_c)^2 = h^2/(h^2 + h_c^2)``
    rising from 0 at the wall (KBPF: ``Lambda_n = Lambda_t``) to 1 far away (the
    free-space offset ``Lambda_n - Lambda_t``). ``height`` is clamped at
    ``MIN_HEIGHT_RATIO * filament_radius``. Evaluated as
    ``Lambda_t = (1/2) ln((2 h_c / a)^2 w)``: one division and one log, no square root.
    """
    w = _wall_ratio(height, filament_radius, h_cross)
    scale = 2.0 * h_cross / filament_radius
    log_t = _wall_log_t(w, scale * scale)
    return log_t, log_t + normal_offset * w


@njit(cache=True)
def rft_coefficients(height: float, filament_radius: float, viscosity: float, log_t_free: float,
                     log_n_free: float, wall: bool) -> tuple[float, float]:
    """Tangential and normal resistance per unit length ``(C_t, C_n)``, N s/m^2.

    Parameters
    ----------
    height : float
        Height of the segment centreline above the wall, m (clamped at
        ``MIN_HEIGHT_RATIO * filament_radius``).
    filament_radius : float
        m.
    viscosity : float
        Pa s.
    log_t_free, log_n_free : float
        Free-space logarithms from :func:`free_space_logs`.
    wall : bool
        False gives the free-space coefficients, True :func:`wall_logs`.
    """
    log_t = log_t_free
    log_n = log_n_free
    if wall:
        log_t, log_n = wall_logs(height, filament_radius,
                                 crossover_height(log_t_free, filament_radius),
                                 log_n_free - log_t_free)
    return 2.0 * np.pi * viscosity / log_t, 4.0 * np.pi * viscosity / log_n


@njit(cache=True)
def tail_propulsion_lab(K_tail: FloatArray, R: FloatArray, tail_rate: float,
                        out: FloatArray) -> None:
    """Wrench of the fluid on the tail turning relative to the body, swimmer at rest.

    The tail's velocity relative to the body is ``v_rel = omega_t x (p - r_head)``,
    ``omega_t = tail_rate R e_x``; integrating ``-C v_rel`` (and its moment) over the
    segments equals ``-K_tail [0; omega_t]`` exactly (same segments, linearity).

    Parameters
    ----------
    K_tail : ndarray (6, 6)
        Tail resistance about the head centre, lab frame.
    R : ndarray (3, 3)
        Body -> lab rotation.
    tail_rate : float
        ``Omega_tail``, rad/s, positive about body +x.
    out : ndarray (6,)
        Overwritten with ``[F; T]`` (N, N m, torque about the head centre, lab frame).
    """
    wx = tail_rate * R[0, 0]
    wy = tail_rate * R[1, 0]
    wz = tail_rate * R[2, 0]
    for i in range(6):
        out[i] = -(K_tail[i, 3] * wx + K_tail[i, 4] * wy + K_tail[i, 5] * wz)


@njit(cache=True, error_model="numpy")
def tail_resistance_lab(r_head: FloatArray, R: FloatArray, phase: float, helix_radius: float,
                        pitch: float, length: float, filament_radius: float, x_attach: float,
                        chirality: float, tail_rate: float, n_segments: int, viscosity: float,
                        wall: bool, z_wall: float, coeff_model: int, K_out: FloatArray,
                        prop_out: FloatArray, points_out: FloatArray) -> None:
    """Tail resistance, propulsive wrench and segment positions in one call (eqs. 2-3).

    Parameters
    ----------
    r_head : ndarray (3,)
        Head centre in the lab (the reference point), m.
    R : ndarray (3, 3)
        Body -> lab rotation.
    phase : float
        Tail phase ``phi``, rad.
    helix_radius, pitch, length, filament_radius : float
        ``R_h``, ``lambda``, axial length ``L``, filament radius ``a``; m.
    x_attach : float
        Attachment at body ``x = -x_attach`` (the rear pole, ``a`` of the head), m.
    chirality : float
        ``chi = +1`` (left-handed) or ``-1`` (right-handed).
    tail_rate : float
        ``Omega_tail``, rad/s, relative to the body about body +x.
    n_segments : int
        Midpoint-rule segments.
    viscosity : float
        Pa s.
    wall : bool
        Use the near-wall coefficients.
    z_wall : float
        Height of the wall plane, m.
    coeff_model : int
        ``GRAY_HANCOCK`` or ``LIGHTHILL``.
    K_out : ndarray (6, 6)
        Overwritten with ``K_tail`` (symmetric positive definite for a helix).
    prop_out : ndarray (6,)
        Overwritten with the propulsive wrench, :func:`tail_propulsion_lab`.
    points_out : ndarray (n_segments, 3)
        Overwritten with the lab positions of the segment midpoints, m.

    Notes
    -----
    Per segment, body frame, ``p = (x, R_h c, R_h s)``, ``t = (t_a, -tau s, tau c)``
    (``c, s = cos psi, sin psi``, ``t_a = -1/|dp/ds|``, ``tau = chi R_h k / |dp/ds|``),
    ``u = p x t``, ``C = C_n I + (C_t - C_n) t t^T``, ``-C S = -C_n S + (C_t - C_n) t u^T``
    and ``-S C S = C_n (|p|^2 I - p p^T) + (C_t - C_n) u u^T``: every block is a sum of
    ``alpha_n = C_n dl`` times one of 9 monomials in ``(x, c, s)`` and of
    ``beta_n = (C_t - C_n) dl`` times one of 13, rotated to the lab at the end. With the
    wall the weights are computed first, in three short loops (heights and ``w``; the
    logarithms; the two coefficients) parked in ``points_out[:, :2]``, which the last
    loop overwrites with the positions. Division by zero is not trapped
    (``error_model="numpy"``), and the helpers taking arrays are inlined, so the kernel
    carries no exception paths and no reference-count updates.
    """
    k = 2.0 * np.pi / pitch
    ds = length / n_segments
    rk = helix_radius * k
    stretch = np.sqrt(1.0 + rk * rk)  # |dp/ds|
    two_pi_mu_dl = 2.0 * np.pi * viscosity * ds * stretch
    log_t_free, log_n_free = free_space_logs(coeff_model, pitch, helix_radius, filament_radius)
    dpsi = chirality * k * ds
    cos_step = np.cos(dpsi)
    sin_step = np.sin(dpsi)
    psi0 = phase + 0.5 * dpsi
    # the segments: x_n = x0 - n ds, psi_n = psi0 + n dpsi (midpoints)
    helix = (-x_attach - 0.5 * ds, ds, np.cos(psi0), np.sin(psi0), cos_step, sin_step,
             n_segments)
    if wall:
        _wall_weights(helix, r_head[2] - z_wall, R[2, 0], helix_radius * R[2, 1],
                      helix_radius * R[2, 2], filament_radius,
                      crossover_height(log_t_free, filament_radius), log_n_free - log_t_free,
                      two_pi_mu_dl, points_out)
    alpha = 2.0 * two_pi_mu_dl / log_n_free  # C_n dl
    beta = two_pi_mu_dl / log_t_free - alpha  # (C_t - C_n) dl
    moments_beta = _beta_moments(helix, wall, beta, points_out)
    moments_alpha = _alpha_moments_points(helix, wall, alpha, r_head, R, helix_radius,
                                          points_out)
    _assemble_lab(moments_alpha, moments_beta, R, helix_radius, -1.0 / stretch,
                  chirality * rk / stretch, K_out)
    tail_propulsion_lab(K_out, R, tail_rate, prop_out)


@njit(cache=True, error_model="numpy")
def tail_midpoints_lab(r_head: FloatArray, R: FloatArray, phase: float, helix_radius: float,
                       pitch: float, length: float, x_attach: float, chirality: float,
                       n_segments: int, points_out: FloatArray) -> None:
    """Lab positions (m) of the segment midpoints of :func:`tail_resistance_lab`, alone
    (the contact springs' sample points when the resistance comes from elsewhere).

    Body frame ``p_n = (-x_attach - (n + 1/2) ds, R_h cos psi_n, R_h sin psi_n)``,
    ``psi_n = phase + chi k (n + 1/2) ds``, ``ds = L / n_segments``; lab
    ``r_head + R p_n``. ``points_out`` (n_segments, 3).
    """
    k = 2.0 * np.pi / pitch
    ds = length / n_segments
    dpsi = chirality * k * ds
    cos_step, sin_step = np.cos(dpsi), np.sin(dpsi)
    psi0 = phase + 0.5 * dpsi
    c, sn = np.cos(psi0), np.sin(psi0)  # psi_n by the angle-addition recurrence
    for n in range(n_segments):
        x = -x_attach - (n + 0.5) * ds
        for i in range(3):
            points_out[n, i] = (r_head[i] + R[i, 0] * x
                                + helix_radius * (R[i, 1] * c + R[i, 2] * sn))
        c, sn = c * cos_step - sn * sin_step, sn * cos_step + c * sin_step


@njit(cache=True, error_model="numpy", inline="always")
def _wall_weights(helix, height0, r20, r21, r22, filament_radius, h_cross, normal_offset,
                  two_pi_mu_dl, weights_out):
    """Near-wall ``(C_n dl, (C_t - C_n) dl)`` per segment into ``weights_out[:, :2]``.

    ``helix = (x0, ds, cos psi0, sin psi0, cos dpsi, sin dpsi, n)``; the height of segment
    ``n`` is ``height0 + r20 x_n + r21 cos psi_n + r22 sin psi_n`` (``r2j`` the lab-z row of
    ``R``, times ``R_h`` for ``j = 1, 2``), m. Three loops (ratio, log, coefficients) keep
    the log call away from the divisions.
    """
    x0, ds, cos_psi, sin_psi, cos_step, sin_step, n_segments = helix
    for n in range(n_segments):
        height = height0 + r20 * (x0 - n * ds) + r21 * cos_psi + r22 * sin_psi
        weights_out[n, 0] = _wall_ratio(height, filament_radius, h_cross)
        c = cos_psi * cos_step - sin_psi * sin_step
        sin_psi = sin_psi * cos_step + cos_psi * sin_step
        cos_psi = c
    scale = 2.0 * h_cross / filament_radius
    scale_sq = scale * scale
    for n in range(n_segments):
        weights_out[n, 1] = _wall_log_t(weights_out[n, 0], scale_sq)
    for n in range(n_segments):
        log_t = weights_out[n, 1]
        log_n = log_t + normal_offset * weights_out[n, 0]
        inv = two_pi_mu_dl / (log_t * log_n)  # one division for both coefficients
        alpha = 2.0 * log_t * inv
        weights_out[n, 0] = alpha
        weights_out[n, 1] = log_n * inv - alpha


@njit(cache=True, error_model="numpy", inline="always")
def _beta_moments(helix, wall, beta, weights):
    """Sums of ``beta_n`` times ``1, s, c, s^2, s c, x, x c, x s, x s c, x s^2, x^2,
    x^2 c^2, x^2 s c`` over the segments (``beta`` constant, or ``weights[:, 1]`` with the
    wall); SI units of ``beta`` (N s/m) times those of the monomial (m^k)."""
    x0, ds, cos_psi, sin_psi, cos_step, sin_step, n_segments = helix
    b0 = bs = bc = bss = bsc = bx = bxc = bxs = bxsc = bxss = bxx = bxxcc = bxxsc = 0.0
    for n in range(n_segments):
        if wall:
            beta = weights[n, 1]
        x = x0 - n * ds
        c = cos_psi
        s = sin_psi
        b_s = beta * s
        b_x = beta * x
        b_xc = b_x * c
        b0 += beta
        bs += b_s
        bc += beta * c
        bss += b_s * s
        bsc += b_s * c
        bx += b_x
        bxc += b_xc
        bxs += b_x * s
        bxsc += b_xc * s
        bxss += b_x * s * s
        bxx += b_x * x
        bxxcc += b_xc * x * c
        bxxsc += b_xc * x * s
        t = cos_psi * cos_step - sin_psi * sin_step
        sin_psi = sin_psi * cos_step + cos_psi * sin_step
        cos_psi = t
    return (b0, bs, bc, bss, bsc, bx, bxc, bxs, bxsc, bxss, bxx, bxxcc, bxxsc)


@njit(cache=True, error_model="numpy", inline="always")
def _alpha_moments_points(helix, wall, alpha, r_head, R, helix_radius, points_out):
    """Sums of ``alpha_n`` times ``1, x, c, s, x^2, x c, x s, c^2, c s`` (``alpha``
    constant, or ``points_out[:, 0]`` with the wall), and the lab midpoints
    ``r_head + R p_n`` written to ``points_out`` (m)."""
    x0, ds, cos_psi, sin_psi, cos_step, sin_step, n_segments = helix
    hx, hy, hz = r_head[0], r_head[1], r_head[2]
    r00, r10, r20 = R[0, 0], R[1, 0], R[2, 0]
    r01, r11, r21 = helix_radius * R[0, 1], helix_radius * R[1, 1], helix_radius * R[2, 1]
    r02, r12, r22 = helix_radius * R[0, 2], helix_radius * R[1, 2], helix_radius * R[2, 2]
    a0 = ax = ac = as_ = axx = axc = axs = acc = acs = 0.0
    for n in range(n_segments):
        if wall:
            alpha = points_out[n, 0]
        x = x0 - n * ds
        c = cos_psi
        s = sin_psi
        points_out[n, 0] = hx + (r00 * x + r01 * c + r02 * s)
        points_out[n, 1] = hy + (r10 * x + r11 * c + r12 * s)
        points_out[n, 2] = hz + (r20 * x + r21 * c + r22 * s)
        a_x = alpha * x
        a_c = alpha * c
        a0 += alpha
        ax += a_x
        ac += a_c
        as_ += alpha * s
        axx += a_x * x
        axc += a_x * c
        axs += a_x * s
        acc += a_c * c
        acs += a_c * s
        t = cos_psi * cos_step - sin_psi * sin_step
        sin_psi = sin_psi * cos_step + cos_psi * sin_step
        cos_psi = t
    return (a0, ax, ac, as_, axx, axc, axs, acc, acs)


@njit(cache=True, error_model="numpy", inline="always")
def _assemble_lab(moments_alpha, moments_beta, R, rho, t_a, tau, K):
    """Write the lab-frame ``K_tail`` from the body-frame moments (see the Notes of
    :func:`tail_resistance_lab`); ``rho = R_h`` (m), ``t_a``, ``tau`` the tangent's
    constants (dimensionless)."""
    a0, ax, ac, as_, axx, axc, axs, acc, acs = moments_alpha
    b0, bs, bc, bss, bsc, bx, bxc, bxs, bxsc, bxss, bxx, bxxcc, bxxsc = moments_beta
    ass = a0 - acc  # s^2 = 1 - c^2
    bcc = b0 - bss
    bxcc = bx - bxss
    bxxss = bxx - bxxcc
    ra = rho * t_a  # u = (rho tau, ra s - tau x c, -tau x s - ra c)
    rt = rho * tau
    tt = tau * tau
    at = ra * tau
    rr = rho * rho
    # sum alpha p and sum beta u
    my = rho * ac
    mz = rho * as_
    ux = rt * b0
    uy = ra * bs - tau * bxc
    uz = -tau * bxs - ra * bc
    rot = (R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2])
    # K11 = sum alpha I + R (sum beta t t^T) R^T
    _write_sym(K, 0, _congruence_sym(rot, t_a * t_a * b0, -t_a * tau * bs, t_a * tau * bc,
                                     tt * bss, -tt * bsc, tt * bcc), a0)
    # K22 = sum alpha |p|^2 I + R (sum beta u u^T - sum alpha p p^T) R^T
    _write_sym(K, 3, _congruence_sym(rot,
                                     rt * ux - axx,
                                     rt * uy - rho * axc,
                                     rt * uz - rho * axs,
                                     ra * ra * bss - 2.0 * at * bxsc + tt * bxxcc - rr * acc,
                                     at * (bxcc - bxss) - ra * ra * bsc + tt * bxxsc - rr * acs,
                                     tt * bxxss + 2.0 * at * bxsc + ra * ra * bcc - rr * ass),
               axx + rr * a0)
    # K12 = R (sum beta t u^T - [sum alpha p]_x) R^T, K21 = K12^T
    k12 = _congruence(rot,
                      t_a * ux, t_a * uy + mz, t_a * uz - my,
                      -tau * rt * bs - mz, tau * (tau * bxsc - ra * bss),
                      tau * (tau * bxss + ra * bsc) + ax,
                      tau * rt * bc + my, tau * (ra * bsc - tau * bxcc) - ax,
                      -tau * (tau * bxsc + ra * bcc))
    for i in range(3):
        for j in range(3):
            K[i, 3 + j] = k12[3 * i + j]
            K[3 + j, i] = k12[3 * i + j]


@njit(cache=True)
def _congruence_sym(rot, xx, xy, xz, yy, yz, zz):
    """Upper triangle ``(xx, xy, xz, yy, yz, zz)`` of ``R M R^T``, ``M`` symmetric
    (``rot`` the row-major entries of ``R``)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
    t00 = r00 * xx + r01 * xy + r02 * xz
    t01 = r00 * xy + r01 * yy + r02 * yz
    t02 = r00 * xz + r01 * yz + r02 * zz
    t10 = r10 * xx + r11 * xy + r12 * xz
    t11 = r10 * xy + r11 * yy + r12 * yz
    t12 = r10 * xz + r11 * yz + r12 * zz
    t20 = r20 * xx + r21 * xy + r22 * xz
    t21 = r20 * xy + r21 * yy + r22 * yz
    t22 = r20 * xz + r21 * yz + r22 * zz
    return (t00 * r00 + t01 * r01 + t02 * r02,
            t00 * r10 + t01 * r11 + t02 * r12,
            t00 * r20 + t01 * r21 + t02 * r22,
            t10 * r10 + t11 * r11 + t12 * r12,
            t10 * r20 + t11 * r21 + t12 * r22,
            t20 * r20 + t21 * r21 + t22 * r22)


@njit(cache=True)
def _congruence(rot, xx, xy, xz, yx, yy, yz, zx, zy, zz):
    """``R M R^T`` as a row-major 9-tuple for a general ``M``."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
    t00 = r00 * xx + r01 * yx + r02 * zx
    t01 = r00 * xy + r01 * yy + r02 * zy
    t02 = r00 * xz + r01 * yz + r02 * zz
    t10 = r10 * xx + r11 * yx + r12 * zx
    t11 = r10 * xy + r11 * yy + r12 * zy
    t12 = r10 * xz + r11 * yz + r12 * zz
    t20 = r20 * xx + r21 * yx + r22 * zx
    t21 = r20 * xy + r21 * yy + r22 * zy
    t22 = r20 * xz + r21 * yz + r22 * zz
    return (t00 * r00 + t01 * r01 + t02 * r02,
            t00 * r10 + t01 * r11 + t02 * r12,
            t00 * r20 + t01 * r21 + t02 * r22,
            t10 * r00 + t11 * r01 + t12 * r02,
            t10 * r10 + t11 * r11 + t12 * r12,
            t10 * r20 + t11 * r21 + t12 * r22,
            t20 * r00 + t21 * r01 + t22 * r02,
            t20 * r10 + t21 * r11 + t22 * r12,
            t20 * r20 + t21 * r21 + t22 * r22)


@njit(cache=True, error_model="numpy", inline="always")
def _write_sym(K, i0, upper, diag):
    """Write ``diag I +`` the symmetric 3x3 block with ``upper = (xx, xy, xz, yy, yz, zz)``
    at ``K[i0:i0+3, i0:i0+3]``."""
    xx, xy, xz, yy, yz, zz = upper
    K[i0, i0] = xx + diag
    K[i0, i0 + 1] = xy
    K[i0, i0 + 2] = xz
    K[i0 + 1, i0] = xy
    K[i0 + 1, i0 + 1] = yy + diag
    K[i0 + 1, i0 + 2] = yz
    K[i0 + 2, i0] = xz
    K[i0 + 2, i0 + 1] = yz
    K[i0 + 2, i0 + 2] = zz + diag
