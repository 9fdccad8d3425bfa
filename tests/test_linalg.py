"""Compiled linear-algebra helpers against numpy/scipy."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from mtbsim.physics.linalg import quat_rate, quat_to_matrix, solve_spd, wrap_angle

quats = st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
    lambda q: np.linalg.norm(q) > 0.1)


@given(quats)
@settings(max_examples=50, deadline=None)
def test_quaternion_matrix_matches_scipy(q):
    q = np.array(q)
    R = np.zeros((3, 3))
    quat_to_matrix(q, R)
    ref = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()  # scipy: x, y, z, w
    np.testing.assert_allclose(R, ref, atol=1e-12)


def test_quaternion_rate_is_lab_angular_velocity():
    rng = np.random.default_rng(2)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    omega = rng.normal(size=3)
    dq = np.zeros(4)
    quat_rate(q, omega, dq)
    h = 1e-6
    R0, R1 = np.zeros((3, 3)), np.zeros((3, 3))
    quat_to_matrix(q, R0)
    quat_to_matrix(q + h * dq, R1)
    Rdot = (R1 - R0) / h
    W = Rdot @ R0.T  # = [omega]_x for a lab-frame angular velocity
    np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], omega, rtol=1e-5, atol=1e-5)


@given(st.integers(0, 10_000))
@settings(max_examples=30, deadline=None)
def test_cholesky_solve_matches_numpy(seed):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(6, 6))
    A = A @ A.T + 1e-3 * np.eye(6)
    b = rng.normal(size=6)
    x = np.zeros(6)
    assert solve_spd(A, b, np.zeros((6, 6)), x)
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-8, atol=1e-10)


def test_cholesky_rejects_indefinite():
    A = np.diag([1.0, -1.0, 1.0])
    assert not solve_spd(A, np.ones(3), np.zeros((3, 3)), np.zeros(3))


def test_wrap_angle_into_half_open_interval():
    for a in (-7.0, -np.pi, -1.0, 0.0, np.pi, 4.0, 100.0):
        w = wrap_angle(a)
        assert -np.pi < w <= np.pi
        assert np.isclose(np.cos(w), np.cos(a)) and np.isclose(np.sin(w), np.sin(a))
    assert wrap_angle(0.3) == 0.3


def test_bracket_finds_the_interval_as_searchsorted_does():
    from mtbsim.physics.linalg import bracket

    rng = np.random.default_rng(3)
    xs = np.cumsum(rng.uniform(0.1, 2.0, 17))
    for x in rng.uniform(xs[0], xs[-1], 200):
        i = bracket(xs, x)
        assert i == np.searchsorted(xs, x, side="right") - 1
        assert xs[i] <= x < xs[i + 1]
