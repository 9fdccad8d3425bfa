"""Geared DC motor joints: datasheet limits, exact propagation, energy bookkeeping."""

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import example, given, settings
from hypothesis import strategies as st
from numba import njit

from mtbsim.physics.dh import PRISMATIC, REVOLUTE
from mtbsim.physics.expm import expm_affine, expm_work
from mtbsim.physics.joint_limits import limit_stiffness_damping
from mtbsim.physics.motor import (
    back_emf_constant,
    joint_gains,
    joint_inertia,
    joint_propagate,
    joint_work,
    ppr_mass_diagonal,
)

# Maxon EC 45 flat, 50 W, 48 V winding (maxon catalogue, see NOTES.md).
R_M = 3.61  # Ohm
L_M = 1.73e-3  # H
K_T = 78.6e-3  # N m/A
K_N = 121.0  # rpm/V
J_ROTOR = 135e-7  # kg m^2 (135 g cm^2)
NO_LOAD_RPM = 5740.0
STALL_A = 13.0
V_SUPPLY = 48.0
GEAR = 66.0
KAPPA = 0.02
LINK_MASS = 2.025  # kg, aluminium 5 x 5 x 30 cm
I3Z = 4e-6  # kg m^2, 2 cm N52 cube: 0.06 kg * (2 * 0.02^2) / 12
E_AL, NU_AL = 68.9e9, 0.33

K_B = back_emf_constant(K_N)


def _system(M, Gt, Gb, R, L, k, b, qa, V):
    A = np.array([[0.0, 1.0, 0.0], [-k / M, -b / M, Gt / M], [0.0, -Gb / L, -R / L]])
    c = np.array([0.0, k * qa / M, V / L])
    return A, c


def _expm_reference(x0, V, dt, M, Gt, Gb, R, L, k, b, qa):
    """scipy.linalg.expm of the unscaled augmented system [[A dt, c dt], [0, 0]].

    Written in ``q - q_anchor`` so that the forcing column holds only ``V/L`` (with
    ``k q_anchor / M`` in it the unscaled matrix loses ~4 digits in scipy's expm).
    """
    A, c = _system(M, Gt, Gb, R, L, k, b, 0.0, V)
    Ah = np.zeros((4, 4))
    Ah[:3, :3] = A * dt
    Ah[:3, 3] = c * dt
    shift = np.array([qa, 0.0, 0.0])
    return (sla.expm(Ah) @ np.r_[x0 - shift, 1.0])[:3] + shift


def _propagate(x0, V, dt, M, Gt, Gb, R, L, k=0.0, b=0.0, qa=0.0):
    out = np.zeros(3)
    res = joint_propagate(np.asarray(x0, float), V, dt, M, Gt, Gb, R, L, k, b, qa, out,
                          joint_work())
    return out, res


def _energy_error(x, x_ref, x0, M, L, k, dt):
    """Error in the energy-like norm (sqrt(k) q, sqrt(M) qdot, sqrt(L) I), relative."""
    w = np.array([max(np.sqrt(k), np.sqrt(M) / dt), np.sqrt(M), np.sqrt(L)])
    return np.linalg.norm(w * (x - x_ref)) / (np.linalg.norm(w * x_ref) + np.linalg.norm(w * x0))


def _yaw_joint(rotor=False):
    Gt, Gb = joint_gains(REVOLUTE, K_T, K_B, GEAR, KAPPA)
    M = joint_inertia(REVOLUTE, I3Z, J_ROTOR if rotor else 0.0, GEAR, KAPPA)
    k, b = limit_stiffness_damping(REVOLUTE, E_AL, NU_AL, KAPPA, M, 2.0)
    return M, Gt, Gb, k, b


def _x_joint(rotor=False):
    Gt, Gb = joint_gains(PRISMATIC, K_T, K_B, GEAR, KAPPA)
    D11, _, _ = ppr_mass_diagonal(LINK_MASS, LINK_MASS, 0.06, I3Z)
    M = joint_inertia(PRISMATIC, D11, J_ROTOR if rotor else 0.0, GEAR, KAPPA)
    k, b = limit_stiffness_damping(PRISMATIC, E_AL, NU_AL, KAPPA, M, 2.0)
    return M, Gt, Gb, k, b


@pytest.mark.parametrize("norm", [1e-3, 0.1, 0.5, 1.5, 4.0, 50.0, 3e3])
def test_expm_affine_matches_scipy(norm):
    """All Padé degrees (3, 5, 7, 9, 13 with squaring) against scipy.linalg.expm."""
    rng = np.random.default_rng(int(norm * 1000))
    for _ in range(10):
        P, S = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
        A = np.column_stack([-P @ P.T - 0.2 * np.eye(3) + S - S.T, rng.normal(size=3)])
        # (the symmetric part of B is negative definite: exp(B) stays bounded)
        A *= norm / np.abs(np.vstack([A, np.zeros(4)])).sum(axis=0).max()
        Ah = np.vstack([A, np.zeros(4)])
        ref = sla.expm(Ah)
        W = expm_work()
        W[0] = A
        expm_affine(W)
        assert np.abs(W[1] - ref[:3]).max() <= 1e-13 * max(1.0, norm) * np.abs(ref).max()


def test_constants_and_gains():
    assert K_B == pytest.approx(0.0789198, rel=1e-6)  # V s/rad
    assert K_B / K_T - 1 == pytest.approx(0.0041, abs=1e-4)  # K_t, K_b differ by 0.4 %
    Gt, Gb = joint_gains(PRISMATIC, K_T, K_B, GEAR, KAPPA)
    assert (Gt, Gb) == pytest.approx((K_T * 66 / 0.02, K_B * 66 / 0.02))  # 259 N/A, V s/m
    Gt, Gb = joint_gains(REVOLUTE, K_T, K_B, GEAR, KAPPA)
    assert (Gt, Gb) == pytest.approx((5.1876, 5.2086), rel=1e-4)
    # Rotor inertia reflected through 66:1: 0.0588 kg m^2 on the yaw joint (NOTES.md),
    # 147 kg on a prismatic joint (through kappa = 2 cm).
    assert joint_inertia(REVOLUTE, I3Z, J_ROTOR, GEAR, KAPPA) == pytest.approx(0.058810, rel=1e-4)
    assert joint_inertia(PRISMATIC, 0.0, J_ROTOR, GEAR, KAPPA) == pytest.approx(147.015, rel=1e-5)
    assert ppr_mass_diagonal(1.0, 2.0, 3.0, 4.0) == (6.0, 5.0, 4.0)
    with pytest.raises(ValueError):
        joint_gains(7, K_T, K_B, GEAR, KAPPA)


def test_no_load_speed_and_stall_current():
    M, Gt, Gb, k, b = _yaw_joint(rotor=True)
    x, _ = _propagate([0.0, 0.0, 0.0], V_SUPPLY, 2.0, M, Gt, Gb, R_M, L_M)  # ~250 tau_m
    motor_speed = x[1] * GEAR  # rad/s at the motor shaft
    assert motor_speed == pytest.approx(V_SUPPLY / K_B, rel=1e-10)
    assert x[2] == pytest.approx(0.0, abs=1e-9)  # no friction: no no-load current
    rpm = motor_speed * 60 / (2 * np.pi)
    assert rpm == pytest.approx(V_SUPPLY * K_N, rel=1e-12)  # 5808 rpm
    assert rpm / NO_LOAD_RPM - 1 == pytest.approx(0.0118, abs=1e-4)  # datasheet 5740 rpm
    # Stall: the joint blocked by its (stiff) limit spring-damper.
    x, _ = _propagate([0.0, 0.0, 0.0], V_SUPPLY, 0.05, M, Gt, Gb, R_M, L_M, k, b, 0.0)
    assert x[2] == pytest.approx(V_SUPPLY / R_M, rel=1e-10)  # 13.30 A
    assert x[2] / STALL_A - 1 == pytest.approx(0.0228, abs=1e-4)  # datasheet 13 A
    assert x[0] == pytest.approx(Gt * V_SUPPLY / (R_M * k), rel=1e-8)  # static deflection


@pytest.mark.parametrize("joint", ["yaw", "yaw_rotor", "x", "x_rotor"])
@pytest.mark.parametrize("limit", [False, True])
@pytest.mark.parametrize("dt", [1e-7, 1e-6, 1e-5, 2e-4, 1e-3])
def test_propagate_matches_scipy_expm(joint, limit, dt):
    M, Gt, Gb, k, b = (_yaw_joint if joint.startswith("yaw") else _x_joint)(
        rotor=joint.endswith("rotor"))
    if not limit:
        k = b = 0.0
    rng = np.random.default_rng(int(dt * 1e7) + 7 * limit)
    for _ in range(5):
        x0 = rng.normal(size=3) * [1e-3, 1.0, 1.0]
        qa = rng.normal() * 1e-3
        V = rng.choice([-48.0, 0.0, 48.0])
        x, _ = _propagate(x0, V, dt, M, Gt, Gb, R_M, L_M, k, b, qa)
        ref = _expm_reference(x0, V, dt, M, Gt, Gb, R_M, L_M, k, b, qa)
        assert _energy_error(x, ref, x0, M, L_M, k, dt) < 1e-10


@njit(cache=True)
def _trapezoidal(A, c, x0, dt, n):
    """Reference: n steps of the implicit trapezoidal rule (A-stable), increment form."""
    h = dt / n
    J = np.linalg.inv(np.eye(3) - 0.5 * h * A) * h
    x = x0.copy()
    f = np.zeros(3)
    for _ in range(n):
        for i in range(3):
            f[i] = A[i, 0] * x[0] + A[i, 1] * x[1] + A[i, 2] * x[2] + c[i]
        for i in range(3):
            x[i] += J[i, 0] * f[0] + J[i, 1] * f[1] + J[i, 2] * f[2]
    return x


@pytest.mark.parametrize("dt", [1e-6, 2e-4, 1e-3])
def test_stiff_limit_matches_fine_step_implicit_solution(dt):
    """Yaw joint without rotor inertia (tau_m 0.5 us) against the limit (omega_n 8e7 rad/s).

    The reference takes steps with |lambda_max| h <= 0.05 (up to 6e6 steps).
    """
    M, Gt, Gb, k, b = _yaw_joint()
    x0, qa, V = np.array([1e-3, 0.0, 0.5]), 2e-4, 48.0
    A, c = _system(M, Gt, Gb, R_M, L_M, k, b, qa, V)
    n = int(np.ceil(np.abs(np.linalg.eigvals(A)).max() * dt / 0.05))
    ref = _trapezoidal(A, c, x0, dt, n)
    x, _ = _propagate(x0, V, dt, M, Gt, Gb, R_M, L_M, k, b, qa)
    assert _energy_error(x, ref, x0, M, L_M, k, dt) < 1e-9
    np.testing.assert_allclose(x[[0, 2]], ref[[0, 2]], rtol=1e-9)


def test_non_stiff_matches_fine_step_rk4():
    M, Gt, Gb, k, b = _x_joint(rotor=True)
    k, b = 2e4, 50.0  # a soft spring so that RK4 resolves everything
    x0, qa, V, dt = np.array([0.01, -0.2, 1.0]), 0.005, 48.0, 0.02
    A, c = _system(M, Gt, Gb, R_M, L_M, k, b, qa, V)
    n = 20000
    h = dt / n
    y = x0.copy()
    for _ in range(n):
        k1 = A @ y + c
        k2 = A @ (y + 0.5 * h * k1) + c
        k3 = A @ (y + 0.5 * h * k2) + c
        k4 = A @ (y + h * k3) + c
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    x, _ = _propagate(x0, V, dt, M, Gt, Gb, R_M, L_M, k, b, qa)
    np.testing.assert_allclose(x, y, rtol=1e-11, atol=1e-14)


@given(st.floats(0.01, 0.99), st.sampled_from([1e-6, 1e-4, 1e-3]), st.integers(0, 1000))
@example(0.875, 1e-4, 12)  # the halves' charges cancel 8-fold: 2e-9 of the sum
@settings(max_examples=40, deadline=None)
def test_two_half_steps_equal_one_step(frac, dt, seed):
    """Exact flow: propagating dt equals propagating frac dt, then (1 - frac) dt."""
    rng = np.random.default_rng(seed)
    M, Gt, Gb, k, b = _yaw_joint(rotor=bool(seed % 2))
    x0, qa, V = rng.normal(size=3) * [1e-3, 1.0, 1.0], rng.normal() * 1e-3, 48.0
    x, r = _propagate(x0, V, dt, M, Gt, Gb, R_M, L_M, k, b, qa)
    x1, r1 = _propagate(x0, V, frac * dt, M, Gt, Gb, R_M, L_M, k, b, qa)
    x2, r2 = _propagate(x1, V, (1 - frac) * dt, M, Gt, Gb, R_M, L_M, k, b, qa)
    assert _energy_error(x2, x, x0, M, L_M, k, dt) < 1e-10
    # rounding is relative to the halves, which may cancel (opposite currents)
    assert abs(r1[0] + r2[0] - r[0]) <= 1e-9 * (abs(r1[0]) + abs(r2[0])) + 1e-15


def test_zero_step_is_identity():
    M, Gt, Gb, _, _ = _yaw_joint()
    x, res = _propagate([0.1, 2.0, 3.0], 48.0, 0.0, M, Gt, Gb, R_M, L_M)
    np.testing.assert_array_equal(x, [0.1, 2.0, 3.0])
    assert res == (0.0, 0.0, 0.0)


def _van_loan_integrals(x0, V, dt, M, Gt, Gb, R, L, k, b, qa):
    """Reference int x dt and int x x^T dt over the step (Van Loan 1978).

    Evaluated with scipy.linalg.expm in the shifted, scaled variables
    ``z = S (x - [qa, 0, 0])``, ``S = diag(max(sqrt(k), sqrt(M)/dt), sqrt(M), sqrt(L))``,
    ``y = [z, 1]``: ``int y`` from ``exp([[Ah, y0], [0, 0]] h)``, ``int y y^T = F22^T F12``
    of ``exp([[-Ah, y0 y0^T], [0, Ah^T]] h)``, summed over sub-intervals ``h``.
    """
    A, c = _system(M, Gt, Gb, R, L, k, b, 0.0, V)
    S = np.array([max(np.sqrt(k), np.sqrt(M) / dt), np.sqrt(M), np.sqrt(L)])
    Ah = np.zeros((4, 4))
    Ah[:3, :3], Ah[:3, 3] = S[:, None] * A / S[None, :], S * c
    shift = np.array([qa, 0.0, 0.0])
    y = np.r_[S * (x0 - shift), 1.0]
    # Sub-intervals with ||Ah h|| <= 1: -Ah in the Van Loan block grows like exp(+|lambda| h).
    m = int(np.ceil(np.abs(Ah * dt).sum(axis=0).max()))
    h = dt / m
    step = sla.expm(Ah * h)
    int_y, gram_z = np.zeros(4), np.zeros((4, 4))
    for _ in range(m):
        C = np.zeros((5, 5))
        C[:4, :4], C[:4, 4] = Ah, y
        int_y += sla.expm(C * h)[:4, 4]
        C = np.zeros((8, 8))
        C[:4, :4], C[:4, 4:], C[4:, 4:] = -Ah, np.outer(y, y), Ah.T
        F = sla.expm(C * h)
        gram_z += F[4:, 4:].T @ F[:4, 4:]
        y = step @ y
    int_y = int_y[:3] / S + shift * dt
    gram_z = gram_z[:3, :3]
    return int_y, gram_z / np.outer(S, S)  # velocity and current blocks need no shift


@pytest.mark.parametrize("limit", [False, True])
def test_charge_and_dissipation_match_van_loan(limit):
    M, Gt, Gb, k, b = _x_joint()
    if not limit:
        k = b = 0.0
    rng = np.random.default_rng(3)
    for dt in [1e-6, 1e-4, 2e-4, 1e-3]:
        x0, qa, V = rng.normal(size=3) * [1e-6, 0.01, 1.0], 1e-6, 48.0
        _, (charge, e_in, diss) = _propagate(x0, V, dt, M, Gt, Gb, R_M, L_M, k, b, qa)
        int_y, gram = _van_loan_integrals(x0, V, dt, M, Gt, Gb, R_M, L_M, k, b, qa)
        assert charge == pytest.approx(int_y[2], rel=1e-9)
        assert e_in == pytest.approx(V * int_y[2], rel=1e-9)
        expected = R_M * gram[2, 2] + (Gb / Gt) * b * gram[1, 1]
        assert diss == pytest.approx(expected, rel=1e-8)


def test_energy_balance_over_pwm_switching():
    """int V I = int R I^2 + Delta(M qdot^2/2) + Delta(L I^2/2), K_b = K_t, limit off."""
    Gt, Gb = joint_gains(PRISMATIC, K_T, K_T, GEAR, KAPPA)
    M = ppr_mass_diagonal(LINK_MASS, LINK_MASS, 0.06, I3Z)[0]
    period = 2e-4  # 5 kHz PWM
    x = np.zeros(3)
    out = np.zeros(3)
    work = joint_work()
    e_in = e_diss = e_joule_ref = 0.0
    for n in range(100):
        duty = 0.5 + 0.45 * np.sin(2 * np.pi * n / 60)
        sign = 1.0 if n % 50 < 30 else -1.0
        for V, dt in ((sign * V_SUPPLY, duty * period), (0.0, (1 - duty) * period)):
            _, gram = _van_loan_integrals(x, V, dt, M, Gt, Gb, R_M, L_M, 0.0, 0.0, 0.0)
            e_joule_ref += R_M * gram[2, 2]
            _, ein, ediss = joint_propagate(x, V, dt, M, Gt, Gb, R_M, L_M, 0.0, 0.0, 0.0, out,
                                            work)
            x[:] = out
            e_in += ein
            e_diss += ediss
    stored = 0.5 * M * x[1] ** 2 + 0.5 * L_M * x[2] ** 2
    assert abs(x[1]) > 0.01  # the joint did move
    assert e_in == pytest.approx(e_joule_ref + stored, rel=1e-10)
    assert e_diss == pytest.approx(e_joule_ref, rel=1e-10)


@pytest.mark.parametrize("dt", [0.0, 5e-324, 1e-310, 0.9e-300])
def test_a_subnormal_step_keeps_the_state_finite(dt):
    """A PWM on-time of a duty ~1e-307 (a heading error of 5e-307 rad, found by the
    scenario fuzz) is a subnormal piece: its exact step's scaling 1/dt overflowed and
    the matrix exponential of an infinite matrix left the state NaN (JIT) or raised
    (Python). Below NEGLIGIBLE_STEP the state holds, as it does to rounding."""
    Gt, Gb = joint_gains(REVOLUTE, K_T, K_B, GEAR, KAPPA)
    M = joint_inertia(REVOLUTE, I3Z, J_ROTOR, GEAR, KAPPA)
    x0 = np.array([0.1, -0.3, 0.7])
    out, (charge, energy_in, dissipated) = _propagate(x0, V_SUPPLY, dt, M, Gt, Gb, R_M, L_M)
    np.testing.assert_array_equal(out, x0)
    assert (charge, energy_in, dissipated) == (0.0, 0.0, 0.0)
    # just above it the step is the exact one (finite, and the state moves by ~dt f)
    out, _ = _propagate(x0, V_SUPPLY, 1e-290, M, Gt, Gb, R_M, L_M)
    assert np.all(np.isfinite(out))
