"""Geared DC motors driving the PPR arm's joints, and exact joint propagation.

Paper eqs. (8)-(9) with their units fixed (docs/model.md, "The PPR arm"):
joint j is driven by a DC motor through a gear of ratio ``r`` (motor turns per output
turn, 66 in the paper) and, for a prismatic joint, a rack/pinion/screw conversion
``d = kappa * theta_gear`` (``kappa = 0.02 m``). Per joint the state is
``x = [q, qdot, I]`` (m or rad, m/s or rad/s, A) and

    M_eff qddot   = G_t I - F_limit,                 F_limit = k (q - q_anchor) + b qdot,
    L dI/dt + R I = V - G_b qdot,

with the gains (``joint_gains``)

    prismatic: G_t = K_t r / kappa  (N/A),      G_b = K_b r / kappa  (V s/m),
    revolute:  G_t = K_t r          (N m/A),    G_b = K_b r          (V s/rad),

and the effective inertia (``joint_inertia``) ``M_eff = D_jj (+ J_rotor r^2/kappa^2)``
or ``D_33 (+ J_rotor r^2)``, ``D = diag(m1 + m2 + m3, m2 + m3, I_3z)`` (paper, below
eq. 9; rotor inertia left out by the paper, optional here). Gravity, Coriolis and
friction terms vanish or are not modelled (paper, below eq. 9). ``K_t`` and ``K_b`` are
separate parameters: with the datasheet values ``K_t = 78.6 mN m/A`` and
``K_b = 60/(2 pi k_n) = 78.9 mV s/rad`` (``k_n = 121 rpm/V``) they differ by 0.4 %.

Character of the free joint (limit off): the eigenvalues of the [qdot, I] block are
``-R/(2L) +- sqrt(R^2/(4L^2) - G_t G_b/(M_eff L))``. With the electrical time constant
``L/R = 0.48 ms`` longer than the mechanical one ``M_eff R/(G_t G_b)`` the joint is an
underdamped electromechanical (LC-like) oscillator: the bare yaw joint (``M_eff = I_3z =
4e-6 kg m^2``) rings at ``sqrt(G_t G_b/(M_eff L)) = 6.2e4 rad/s`` (9.9 kHz, quality
factor ~30); with the rotor inertia (0.059 kg m^2) it is overdamped.
"""

import numpy as np

from mtbsim.physics.dh import PRISMATIC, REVOLUTE
from mtbsim.physics.expm import expm_affine, expm_work
from mtbsim.physics.jit import njit
from mtbsim.physics.typing import FloatArray


def joint_work() -> FloatArray:
    """Scratch memory for ``joint_propagate`` (the ``expm_affine`` work array, (8, 3, 4))."""
    return expm_work()


@njit(cache=True)
def back_emf_constant(speed_constant: float) -> float:
    """Back-EMF constant ``K_b = 60 / (2 pi k_n)``, V s/rad, from ``k_n`` in rpm/V."""
    return 60.0 / (2.0 * np.pi * speed_constant)


@njit(entry=True, cache=True)
def joint_gains(kind: int, K_t: float, K_b: float, r: float, kappa: float) -> tuple[float, float]:
    """Joint-side motor gains ``(G_t, G_b)`` through gear and screw (docs/model.md, eq. 8 fix).

    Parameters
    ----------
    kind : int
        ``PRISMATIC`` or ``REVOLUTE`` (``mtbsim.physics.dh``).
    K_t : float
        Motor torque constant, N m/A.
    K_b : float
        Motor back-EMF constant, V s/rad.
    r : float
        Gear ratio, motor turns per output turn (66 for 1:66).
    kappa : float
        Output rotation -> translation conversion ``d = kappa theta``, m/rad
        (prismatic only).

    Returns
    -------
    G_t : float
        Joint force per ampere, N/A (prismatic) or N m/A (revolute).
    G_b : float
        Back-EMF per joint velocity, V s/m (prismatic) or V s/rad (revolute).
    """
    if kind == PRISMATIC:
        return K_t * r / kappa, K_b * r / kappa
    if kind == REVOLUTE:
        return K_t * r, K_b * r
    raise ValueError("joint kind must be REVOLUTE (0) or PRISMATIC (1)")


@njit(entry=True, cache=True)
def joint_inertia(kind: int, link_inertia: float, J_rotor: float, r: float, kappa: float) -> float:
    """Effective joint inertia ``M_eff``, kg (prismatic) or kg m^2 (revolute).

    ``link_inertia`` is the diagonal entry ``D_jj`` of the arm's mass matrix (see
    ``ppr_mass_diagonal``); the motor rotor ``J_rotor`` (kg m^2) is reflected through the
    gear (``r^2``) and the screw (``1/kappa^2``). Pass ``J_rotor = 0`` for the paper's
    model.
    """
    if kind == PRISMATIC:
        return link_inertia + J_rotor * (r / kappa) ** 2
    if kind == REVOLUTE:
        return link_inertia + J_rotor * r * r
    raise ValueError("joint kind must be REVOLUTE (0) or PRISMATIC (1)")


@njit(entry=True, cache=True)
def ppr_mass_diagonal(m1: float, m2: float, m3: float, I3z: float) -> tuple[float, float, float]:
    """Diagonal ``(D11, D22, D33) = (m1 + m2 + m3, m2 + m3, I3z)`` of the PPR mass matrix.

    Paper, text below eq. (9): kg, kg, kg m^2 (``I3z``: the magnet's mass moment of
    inertia about the vertical).
    """
    return m1 + m2 + m3, m2 + m3, I3z


NEGLIGIBLE_STEP = 1e-300
"""The shortest step :func:`joint_propagate` takes, s: below it the state holds (to
rounding it does: ``dt`` times any finite rate vanishes beside the state), and the
exact step's scaling ``1/dt`` would overflow for a subnormal ``dt`` (a PWM on-time of a
duty ~1e-307, which a heading error of that size commands)."""


@njit(cache=True)
def joint_propagate(x: FloatArray, V: float, dt: float, M_eff: float, G_t: float, G_b: float,
                    R: float, L: float, k_lim: float, b_lim: float, q_anchor: float,
                    out3: FloatArray, work: FloatArray) -> tuple[float, float, float]:
    """Exact step of one joint's linear electromechanical ODE over ``dt``.

    Parameters
    ----------
    x : ndarray, shape (3,)
        State ``[q, qdot, I]`` at the start of the step (m or rad, m/s or rad/s, A).
    V : float
        Terminal voltage, held constant over the step, V.
    dt : float
        Step, s (``dt >= 0``; below :data:`NEGLIGIBLE_STEP` the state is kept).
    M_eff, G_t, G_b, R, L : float
        Effective inertia, torque and back-EMF gains (``joint_gains``), winding
        resistance (Ohm, > 0) and inductance (H, > 0).
    k_lim, b_lim, q_anchor : float
        Limit spring (N/m or N m/rad) and damper (N s/m or N m s/rad), held over the
        step, and the spring's rest point: ``F_limit = k_lim (q - q_anchor) + b_lim
        qdot`` (a penalty limit; the closed loop treats its limits as constraints,
        ``joint_limits.limited_segment``, and passes zeros).
    out3 : ndarray, shape (3,)
        Overwritten with the state at ``t + dt``; may alias ``x``.
    work : ndarray, shape (8, 3, 4)
        Scratch (``joint_work``).

    Returns
    -------
    charge : float
        ``int I dt`` over the step, C.
    energy_in : float
        Electrical energy delivered, ``int V I dt = V int I dt``, J.
    dissipated : float
        ``energy_in - Delta E_w`` with the stored energy
        ``E_w = (G_b/G_t) (M qdot^2/2 + k (q - q_anchor)^2/2) + L I^2/2``:
        exactly ``int R I^2 dt + (G_b/G_t) b_lim int qdot^2 dt``, i.e. the resistive
        loss when ``b_lim = 0`` (J). With ``G_t = 0`` the mechanical part is left out
        (exact for ``G_t = G_b = 0``).

    Notes
    -----
    ``dx/dt = A x + c`` is linear with constant coefficients over the step, so
    ``x(dt) = x0 + phi_1(A dt) dt (A x0 + c)``, ``phi_1(z) = (e^z - 1)/z``; the increment is
    the last column of ``exp([[A dt, f dt], [0, 0]])`` with ``f = A x0 + c`` (C. Van
    Loan, IEEE Trans. Autom. Control 23:395, 1978), computed by ``expm_affine``. Before the
    exponential the state is scaled to energy-like variables
    ``z = (sqrt(M) w q, sqrt(M) qdot, sqrt(L) I)``, ``w = max(sqrt(k/M), 1/dt)``:
    its couplings are (nearly) skew-symmetric and its diagonal dissipative, which keeps
    the number of squarings small and the result accurate for stiff limits (relative
    error <= 1e-12 in this energy norm against an eigen-decomposition reference for
    ``omega_n dt`` up to 8e4). The charge follows
    exactly from the electrical equation, ``R int I = V dt - G_b Dq - L DI``, and the
    dissipation from the energy identity
    ``dE_w/dt = V I - R I^2 - (G_b/G_t) b qdot^2``.
    """
    q0 = x[0]
    v0 = x[1]
    i0 = x[2]
    if dt < NEGLIGIBLE_STEP:  # zero, or a subnormal piece whose 1/dt would overflow
        out3[0] = q0
        out3[1] = v0
        out3[2] = i0
        return 0.0, 0.0, 0.0
    sM = np.sqrt(M_eff)
    sL = np.sqrt(L)
    w = max(np.sqrt(k_lim / M_eff), 1.0 / dt)
    s0 = sM * w
    g0 = s0 * v0 * dt
    g1 = sM * (G_t * i0 - k_lim * (q0 - q_anchor) - b_lim * v0) / M_eff * dt
    g2 = sL * (V - R * i0 - G_b * v0) / L * dt
    W = work
    W[0, 0, 0] = 0.0
    W[0, 0, 1] = w * dt
    W[0, 0, 2] = 0.0
    W[0, 1, 0] = -k_lim / (M_eff * w) * dt
    W[0, 1, 1] = -b_lim / M_eff * dt
    W[0, 1, 2] = G_t / (sM * sL) * dt
    W[0, 2, 0] = 0.0
    W[0, 2, 1] = -G_b / (sM * sL) * dt
    W[0, 2, 2] = -R / L * dt
    na = max(abs(W[0, 1, 0]), abs(W[0, 0, 1]) + abs(W[0, 1, 1]) + abs(W[0, 2, 1]),
             abs(W[0, 1, 2]) + abs(W[0, 2, 2]))
    ng = abs(g0) + abs(g1) + abs(g2)
    # scale the forcing column to the matrix (capped: a denormal forcing must not overflow)
    mu = min(na / ng, 1e200) if ng > 0.0 and na > 0.0 else 1.0
    W[0, 0, 3] = mu * g0
    W[0, 1, 3] = mu * g1
    W[0, 2, 3] = mu * g2
    expm_affine(W)
    dq = W[1, 0, 3] / (mu * s0)
    dv = W[1, 1, 3] / (mu * sM)
    di = W[1, 2, 3] / (mu * sL)
    out3[0] = q0 + dq
    out3[1] = v0 + dv
    out3[2] = i0 + di
    return step_energies(V, dt, M_eff, G_t, G_b, R, L, k_lim, q0 - q_anchor, v0, i0,
                         dq, dv, di)


@njit(cache=True)
def step_energies(V: float, dt: float, M_eff: float, G_t: float, G_b: float, R: float, L: float,
                  k_lim: float, z0: float, v0: float, i0: float, dq: float, dv: float,
                  di: float) -> tuple[float, float, float]:
    """Charge, electrical energy in and dissipation of one exact step (see
    :func:`joint_propagate`), from the increments ``dq, dv, di`` and the start state
    ``(z0 = q0 - q_anchor, v0, i0)``.

    ``R int I dt = V dt - G_b Dq - L DI`` (the electrical equation integrated) and
    ``dissipated = energy_in - Delta E_w``,
    ``E_w = (G_b/G_t) (M qdot^2/2 + k (q - q_anchor)^2/2) + L I^2/2``.
    """
    charge = (V * dt - G_b * dq - L * di) / R
    energy_in = V * charge
    rho = G_b / G_t if G_t != 0.0 else 0.0
    d_stored = (
        rho * (0.5 * M_eff * dv * (2.0 * v0 + dv) + 0.5 * k_lim * dq * (2.0 * z0 + dq))
        + 0.5 * L * di * (2.0 * i0 + di)
    )
    return charge, energy_in, energy_in - d_stored


@njit(entry=True, cache=True)
def joint_step_map(dt: float, M_eff: float, G_t: float, G_b: float, R: float, L: float,
                   k_lim: float, b_lim: float, Phi: FloatArray, g: FloatArray,
                   work: FloatArray) -> None:
    """Transition matrix and voltage response of one joint over a fixed step ``dt``.

    With ``z = [q - q_anchor, qdot, I]`` the step is ``z(dt) = Phi z(0) + g V`` for a
    constant voltage ``V`` (the spring's anchor drops out in these coordinates).
    ``Phi`` (3, 3) and ``g`` (3,) are computed column by column with
    :func:`joint_propagate`, so they carry its accuracy; a run computes them once per
    limit mode and reuses them for every full-length step (:func:`joint_propagate_mapped`).
    """
    x = np.zeros(3)
    out = np.zeros(3)
    for c in range(3):
        x[:] = 0.0
        x[c] = 1.0
        joint_propagate(x, 0.0, dt, M_eff, G_t, G_b, R, L, k_lim, b_lim, 0.0, out, work)
        for r in range(3):
            Phi[r, c] = out[r]
    x[:] = 0.0
    joint_propagate(x, 1.0, dt, M_eff, G_t, G_b, R, L, k_lim, b_lim, 0.0, out, work)
    for r in range(3):
        g[r] = out[r]


@njit(cache=True)
def joint_propagate_mapped(x: FloatArray, V: float, dt: float, Phi: FloatArray, g: FloatArray,
                           M_eff: float, G_t: float, G_b: float, R: float, L: float, k_lim: float,
                           q_anchor: float, out3: FloatArray) -> tuple[float, float, float]:
    """Exact step of length ``dt`` with a precomputed :func:`joint_step_map`.

    Same state, arguments and returns as :func:`joint_propagate` (``Phi``, ``g`` must
    be the map for this ``dt``, limit stiffness and damping); costs a 3x3 product.
    """
    z0 = x[0] - q_anchor
    v0 = x[1]
    i0 = x[2]
    dq = Phi[0, 0] * z0 + Phi[0, 1] * v0 + Phi[0, 2] * i0 + g[0] * V - z0
    dv = Phi[1, 0] * z0 + Phi[1, 1] * v0 + Phi[1, 2] * i0 + g[1] * V - v0
    di = Phi[2, 0] * z0 + Phi[2, 1] * v0 + Phi[2, 2] * i0 + g[2] * V - i0
    out3[0] = x[0] + dq
    out3[1] = v0 + dv
    out3[2] = i0 + di
    return step_energies(V, dt, M_eff, G_t, G_b, R, L, k_lim, z0, v0, i0, dq, dv, di)
