"""Joint limits set by the swimmer (eqs. 10-12): rules, wrap-around, impacts, sticking,
release and the energy balance of the constrained joint."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from mtbsim.physics.dh import PRISMATIC, REVOLUTE
from mtbsim.physics.joint_limits import (
    DAMP_ALWAYS,
    DAMP_GROWING,
    N_LIMIT_ENERGIES,
    SIDE_JOINT,
    SIDE_SWIMMER,
    limit_bounds,
    limit_bounds_angle,
    limit_stiffness_damping,
    limited_segment,
    may_reach_bound,
    restitution,
    wrap_angle,
)
from mtbsim.physics.motor import (
    back_emf_constant,
    joint_gains,
    joint_inertia,
    joint_propagate,
    joint_work,
)

E_AL, NU_AL, KAPPA, XI = 68.9e9, 0.33, 0.02, 2.0
I3Z = 4e-6  # kg m^2, 2 cm N52 cube
R_M, L_M, K_T, K_B = 3.61, 1.73e-3, 78.6e-3, back_emf_constant(121.0)


def _overdamped(p0, v0, wn, xi, t):
    """Closed form of p'' + 2 xi wn p' + wn^2 p = 0, xi > 1."""
    l1 = -wn * (xi - np.sqrt(xi * xi - 1))
    l2 = -wn * (xi + np.sqrt(xi * xi - 1))
    c2 = (v0 - l1 * p0) / (l2 - l1)
    return (p0 - c2) * np.exp(l1 * t) + c2 * np.exp(l2 * t)


def test_stiffness_and_damping_rules():
    k, b = limit_stiffness_damping(PRISMATIC, E_AL, NU_AL, KAPPA, 6.075, XI)
    assert k == pytest.approx(68.9e9 * 0.02)  # k_d = E kappa = 1.38e9 N/m
    assert b == pytest.approx(2 * XI * np.sqrt(k / 6.075) * 6.075)
    assert np.sqrt(k / 6.075) == pytest.approx(1.506e4, rel=1e-3)  # omega_n ~ 2e4 rad/s
    k, b = limit_stiffness_damping(REVOLUTE, E_AL, NU_AL, KAPPA, I3Z, XI)
    assert k == pytest.approx(68.9e9 / 2.66)  # k_theta = E / (2 + 2 nu) = 2.59e10
    assert np.sqrt(k / I3Z) == pytest.approx(8.047e7, rel=1e-3)  # omega_n ~ 8e7 rad/s
    assert b == pytest.approx(4 * np.sqrt(k * I3Z))
    with pytest.raises(ValueError):
        limit_stiffness_damping(5, E_AL, NU_AL, KAPPA, I3Z, XI)


@pytest.mark.parametrize(
    ("q_sw", "lead", "side", "interval", "rates"),
    [
        (0.10, 0.01, SIDE_JOINT, (0.0, 0.11), (0.0, 0.3)),  # origin .. swimmer + lead
        (-0.10, 0.01, SIDE_JOINT, (-0.11, 0.0), (0.3, 0.0)),
        (0.005, 0.01, SIDE_JOINT, (-0.005, 0.015), (0.3, 0.3)),  # lead past the origin
        (0.0, 0.0, SIDE_JOINT, (0.0, 0.0), (0.0, 0.3)),  # literal, at the origin: held
        (0.10, 0.01, SIDE_SWIMMER, (-np.inf, 0.11), (0.0, 0.3)),  # only q > q_sw + lead
        (-0.10, 0.01, SIDE_SWIMMER, (-0.11, np.inf), (0.3, 0.0)),
        (0.0, 0.01, SIDE_SWIMMER, (-np.inf, np.inf), (0.0, 0.0)),  # sgn(0) = 0: no limit
    ],
)
def test_allowed_interval_is_where_s_q_minus_q_sw_is_within_the_lead(q_sw, lead, side,
                                                                    interval, rates):
    lo, hi, u_lo, u_hi = limit_bounds(q_sw, 0.3, lead, side, 0.0)
    assert (lo, hi) == pytest.approx(interval, abs=1e-15)
    # ends at the swimmer's coordinate move with it; an end at the origin stays
    assert (u_lo, u_hi) == rates
    # the definition, s (q - q_sw) <= lead with s = sgn(q) or sgn(q_sw), on a grid
    for q in np.linspace(-0.2, 0.2, 401):
        s = np.sign(q) if side == SIDE_JOINT else np.sign(q_sw)
        if abs(q - lo) > 1e-12 and abs(q - hi) > 1e-12:
            assert (lo <= q <= hi) == (s * (q - q_sw) <= lead), q


@given(st.floats(-np.pi + 0.01, np.pi - 0.01), st.floats(-np.pi + 0.01, np.pi - 0.01),
       st.floats(0.0, 0.2), st.integers(-3, 3), st.integers(-3, 3),
       st.sampled_from([SIDE_JOINT, SIDE_SWIMMER]))
@settings(max_examples=150, deadline=None)
def test_angle_limit_is_periodic(theta, theta_sw, lead, n, m, side):
    """The † / †† cases of (12): shifting either angle by 2 pi shifts the bounds with the
    joint's own branch."""
    # away from the switching surfaces, where the rounding of the 2 pi shifts decides
    assume(min(abs(theta), abs(theta_sw), abs(abs(theta_sw) - lead)) > 1e-9)
    ref = limit_bounds_angle(theta, theta_sw, 0.2, lead, side)
    got = limit_bounds_angle(theta + 2 * np.pi * n, theta_sw + 2 * np.pi * m, 0.2, lead,
                             side)
    assert got[2:] == ref[2:]
    assert np.array(got[:2]) == pytest.approx(np.array(ref[:2]) + 2 * np.pi * n, abs=1e-12)


@given(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(0.0, 0.2),
       st.sampled_from([SIDE_JOINT, SIDE_SWIMMER]))
@settings(max_examples=150, deadline=None)
def test_angle_limit_equals_linear_limit_without_wrap(theta, theta_sw, lead, side):
    assume(abs(abs(theta_sw) - lead) > 1e-9)  # the branch rounding decides there
    lin = limit_bounds(theta_sw, 0.2, lead, side, 0.0)
    ang = limit_bounds_angle(theta, theta_sw, 0.2, lead, side)
    assert ang[2:] == lin[2:]
    assert np.array(ang[:2]) == pytest.approx(np.array(lin[:2]), abs=1e-15)


def test_wrap_across_pi():
    """Joint at 179 deg, swimmer at -179 deg: 2 deg apart across the branch cut."""
    th, th_sw = np.deg2rad(179.0), np.deg2rad(-179.0)
    lo, hi, _, _ = limit_bounds_angle(th, th_sw, 0.0, 0.0, SIDE_JOINT)
    assert lo == pytest.approx(0.0) and hi == pytest.approx(np.deg2rad(181.0))
    lo, hi, _, _ = limit_bounds_angle(th_sw, th, 0.0, 0.0, SIDE_SWIMMER)
    assert lo == -np.inf and hi == pytest.approx(th_sw - np.deg2rad(2.0))


def _penalty_rebound(xi, rule, wn=1e6):
    """Rebound speed ratio of the penalty spring-damper, resolved in time (exact steps)."""
    M = 1.0
    k = wn * wn * M
    b = 2.0 * xi * wn * M
    dt = 1e-3 / wn
    x, out, work = np.array([-dt, 1.0, 0.0]), np.zeros(3), joint_work()
    for _ in range(int(40.0 / (wn * dt))):
        active = x[0] > 0.0
        damped = active and (rule == DAMP_ALWAYS or x[1] > 0.0)
        joint_propagate(x, 0.0, dt, M, 0.0, 0.0, R_M, L_M, k if active else 0.0,
                        b if damped else 0.0, 0.0, out, work)
        x[:] = out
        if x[0] < 0.0 and x[1] < 0.0:
            return -x[1]
    return 0.0


@pytest.mark.parametrize(("xi", "rule"), [(2.0, DAMP_GROWING), (1.0, DAMP_GROWING),
                                          (0.3, DAMP_GROWING), (2.0, DAMP_ALWAYS),
                                          (0.3, DAMP_ALWAYS)])
def test_restitution_is_the_rebound_of_the_resolved_penalty_element(xi, rule):
    assert restitution(xi, rule) == pytest.approx(_penalty_rebound(xi, rule), abs=3e-3)


def test_restitution_of_the_paper_limit():
    # closed form for xi = 2 with the damper only while penetrating (the paper's rule)
    wn = 1.0
    l1, l2 = -wn * (2 - np.sqrt(3)), -wn * (2 + np.sqrt(3))
    t_max = np.log(l2 / l1) / (l1 - l2)
    e = wn * (np.exp(l1 * t_max) - np.exp(l2 * t_max)) / (l1 - l2)
    assert restitution(2.0, DAMP_GROWING) == pytest.approx(e, rel=1e-12)
    assert e == pytest.approx(0.2186, abs=1e-4)
    assert restitution(2.0, DAMP_ALWAYS) == 0.0


def _yaw_joint(rotor):
    Gt, Gb = joint_gains(REVOLUTE, K_T, K_B, 66.0, KAPPA)
    M = joint_inertia(REVOLUTE, I3Z, 135e-7 if rotor else 0.0, 66.0, KAPPA)
    k, _ = limit_stiffness_damping(REVOLUTE, E_AL, NU_AL, KAPPA, M, XI)
    return M, Gt, Gb, np.pi * np.sqrt(M / k)


def _segment(x, V, dur, bounds, e_rest, joint, t_off=0.0):
    M, Gt, Gb, tc = joint
    en = np.zeros(N_LIMIT_ENERGIES)
    limited_segment(x, V, dur, t_off, *bounds, e_rest, tc, M, Gt, Gb, R_M, L_M, en,
                    np.zeros(3), joint_work())
    return en


def _stored(x, joint):
    M, Gt, Gb, _ = joint
    return 0.5 * Gb / Gt * M * x[1] ** 2 + 0.5 * L_M * x[2] ** 2


def test_free_segment_is_the_exact_propagation():
    joint = _yaw_joint(True)
    M, Gt, Gb, _ = joint
    x0 = np.array([0.01, 0.2, 0.3])
    ref, work = np.zeros(3), joint_work()
    c, e_in, loss = joint_propagate(x0, 12.0, 5e-5, M, Gt, Gb, R_M, L_M, 0.0, 0.0, 0.0, ref,
                                    work)
    for bounds in ((-np.inf, 0.0, np.inf, 0.0), (-1.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0102, 0.0)):
        x = x0.copy()
        en = _segment(x, 12.0, 5e-5, bounds, 0.0, joint)
        assert x == pytest.approx(ref, rel=1e-12, abs=1e-15)
        assert en[:3] == pytest.approx([c, e_in, loss], rel=1e-10)
        assert en[3] == en[4] == 0.0


@given(st.floats(-48.0, 48.0), st.floats(-1e-3, 1e-3), st.floats(-1.0, 1.0),
       st.floats(-20.0, 20.0), st.floats(-1e-3, 1e-3), st.floats(-1.0, 1.0), st.booleans())
@settings(max_examples=200, deadline=None)
def test_the_reach_test_never_misses_a_contact(V, q0, v0, i0, gap, u, rotor):
    """Where ``may_reach_bound`` is false (the stepper then propagates freely), the free
    motion stays clear of both bounds over the whole segment."""
    M, Gt, Gb, _ = _yaw_joint(rotor)
    h = 5e-5
    hi, lo = q0 + abs(gap), q0 - abs(gap)
    x = np.array([q0, v0, i0])
    if may_reach_bound(x, V, h, lo, u, hi, u, M, Gb / Gt * M, Gt, Gb, R_M, L_M):
        return
    out, work = np.zeros(3), joint_work()
    for t in np.linspace(0.0, h, 41)[1:]:
        joint_propagate(x, V, t, M, Gt, Gb, R_M, L_M, 0.0, 0.0, 0.0, out, work)
        assert lo + u * t - 1e-15 <= out[0] <= hi + u * t + 1e-15  # rad; underflow aside


@pytest.mark.parametrize("rotor", [True, False])
def test_impact_then_sticking_with_the_motor_pushing(rotor):
    """Driven at +48 V into a bound at 1 mrad: the joint stops there (inelastic, the
    default), then the locked rotor's current rises to V/R; the kinetic energy at the
    impact is the impact loss, and the balance closes."""
    joint = _yaw_joint(rotor)
    x = np.array([0.0, 0.0, 0.0])
    bounds = (-np.inf, 0.0, 1e-3, 0.0)
    en = np.zeros(N_LIMIT_ENERGIES)
    for _ in range(200):  # 10 ms in control steps
        en += _segment(x, 48.0, 5e-5, bounds, 0.0, joint)
        assert x[0] <= 1e-3 + 1e-15
    assert x[0] == 1e-3 and x[1] == 0.0
    assert x[2] == pytest.approx(48.0 / R_M, rel=1e-3 if rotor else 1e-6)
    assert en[3] > 0.0 and en[4] == 0.0
    assert en[1] == pytest.approx(en[2] + en[3] + _stored(x, joint), rel=1e-12)


def test_release_when_the_current_reverses():
    """Stuck at the bound at +I, the voltage reversed: released when I = 0, at
    t = (L/R) ln((I0 - I_inf) / (-I_inf)), then moving away."""
    joint = _yaw_joint(True)
    i0, V = 2.0, -24.0
    i_inf = V / R_M
    t_release = L_M / R_M * np.log((i0 - i_inf) / (-i_inf))
    x = np.array([1e-3, 0.0, i0])
    bounds = (-np.inf, 0.0, 1e-3, 0.0)
    _segment(x, V, 0.999 * t_release, bounds, 0.0, joint)
    assert x[0] == 1e-3 and x[1] == 0.0 and x[2] > 0.0
    x = np.array([1e-3, 0.0, i0])
    en = _segment(x, V, 2 * t_release, bounds, 0.0, joint)
    assert x[0] < 1e-3 and x[1] < 0.0 and x[2] < 0.0
    assert en[1] == pytest.approx(en[2] + en[3] + _stored(x, joint)
                                  - 0.5 * L_M * i0 ** 2, rel=1e-10)


def test_stuck_joint_moves_with_a_moving_bound_and_feels_its_back_emf():
    joint = _yaw_joint(True)
    Gb = joint[2]
    u = 0.5  # rad/s, the bound retreats in +theta; the motor pushes in +theta
    x = np.array([0.0, u, 1.0])
    bounds = (-np.inf, 0.0, 0.0, u)
    en = np.zeros(N_LIMIT_ENERGIES)
    for k in range(400):
        en += _segment(x, 12.0, 5e-5, bounds, 0.0, joint, t_off=k * 5e-5)
    T = 400 * 5e-5
    assert x[0] == pytest.approx(u * T, rel=1e-12) and x[1] == u
    assert x[2] == pytest.approx((12.0 - Gb * u) / R_M, rel=1e-6)
    # the motor pushes the limit along: it does work on it, G_b u int I dt
    assert en[4] == pytest.approx(Gb * u * en[0], rel=1e-12) and en[4] > 0.0
    stored = _stored(x, joint) - _stored(np.array([0.0, u, 1.0]), joint)
    assert en[1] == pytest.approx(en[2] + en[3] + en[4] + stored, rel=1e-12)


def test_bouncing_joint_with_the_papers_damping_rule_comes_to_rest():
    """DAMP_GROWING: each impact returns e = 0.22 of the speed; the bounces of the
    joint pushed into the bound end in sticking (no Zeno sequence, no energy gain)."""
    joint = _yaw_joint(False)
    e = restitution(XI, DAMP_GROWING)
    x = np.array([0.0, 0.0, 0.0])
    bounds = (-1.0, 0.0, 1e-3, 0.0)
    en = np.zeros(N_LIMIT_ENERGIES)
    for _ in range(100):
        en += _segment(x, 48.0, 5e-5, bounds, e, joint)
    assert x[0] == 1e-3 and x[1] == 0.0
    assert en[1] == pytest.approx(en[2] + en[3] + _stored(x, joint), rel=1e-12)


@given(st.floats(-48.0, 48.0), st.floats(-1.0, 1.0), st.floats(-5.0, 5.0),
       st.floats(-10.0, 10.0), st.floats(1e-4, 1e-2), st.floats(-2.0, 2.0),
       st.floats(-2.0, 2.0), st.booleans(), st.sampled_from([0.0, 0.2186]),
       st.integers(0, 2**31))
@settings(max_examples=60, deadline=None)
def test_constrained_joint_is_passive_and_stays_within_its_bounds(
        V, q0, v0, i0, width, u_lo, u_hi, rotor, e_rest, seed):
    """Random PWM-like voltage sequences against moving bounds, control steps of 50 us
    (omega_n h ~ 4e3 on the bare yaw joint): the energy balance closes exactly, the
    joint never leaves the interval, the current stays below 2 V/R plus what the
    bounds' speeds can induce."""
    joint = _yaw_joint(rotor)
    Gb = joint[2]
    rng = np.random.default_rng(seed)
    lo = q0 - width * rng.uniform(0.0, 1.0)
    hi = lo + width
    x = np.array([np.clip(q0, lo, hi), v0, i0])
    e0 = _stored(x, joint)
    en = np.zeros(N_LIMIT_ENERGIES)
    h, n = 5e-5, 60
    u_lo, u_hi = min(u_lo, u_hi), max(u_lo, u_hi)  # the interval only grows
    i_max = max(abs(i0), 2 * 48.0 / R_M) + Gb * max(abs(u_lo), abs(u_hi)) / R_M
    for k in range(n):
        levels = rng.choice([-1.0, 0.0, 1.0], size=3)
        cuts = np.sort(rng.uniform(0.0, h, size=2))
        durs = np.diff(np.concatenate([[0.0], cuts, [h]]))
        t_off = k * h
        for d, lev in zip(durs, levels, strict=True):
            en += _segment(x, lev * abs(V), d, (lo, u_lo, hi, u_hi), e_rest, joint,
                           t_off=t_off)
            t_off += d
            tol = 1e-12 * (abs(lo) + abs(hi) + width)
            assert lo + u_lo * t_off - tol <= x[0] <= hi + u_hi * t_off + tol
            assert abs(x[2]) <= i_max * (1 + 1e-9)
    assert en[2] >= -1e-15 and en[3] >= -1e-15
    scale = max(abs(en[1]), en[2] + en[3], abs(en[4]), 1e-12)
    assert abs(en[1] - en[2] - en[3] - en[4] - (_stored(x, joint) - e0)) <= 1e-9 * scale


@given(st.floats(-50.0, 50.0))
@settings(max_examples=100, deadline=None)
def test_wrap_angle(x):
    y = wrap_angle(x)
    assert -np.pi < y <= np.pi
    assert abs(np.angle(np.exp(1j * (y - x)))) < 1e-12
    assert wrap_angle(y) == pytest.approx(y, abs=1e-15)


def test_wrap_angle_branch():
    assert wrap_angle(np.pi) == np.pi
    assert wrap_angle(-np.pi) == np.pi
    assert wrap_angle(3 * np.pi / 2) == pytest.approx(-np.pi / 2)
