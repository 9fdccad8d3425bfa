"""RK4 in stages (simulate.swimmer_step.rk4_stages, issue 17): the closed loop's split
call is the whole step bit for bit, stage 0 is the evaluation, and the step is of
fourth order, at random poses in bulk and near the wall."""

import numpy as np
import pytest

import mtbsim
from mtbsim.model.swimmer import make_workspace
from mtbsim.simulate.swimmer_step import N_STATE, rk4_stages, swimmer_rhs
from mtbsim.simulate.system import compile_system


def _system(preset):
    return compile_system(mtbsim.load_scenario(preset))


def _poses(system, n, rng):
    """Random orientations (pitched, tilted) at heights from near contact to bulk."""
    P = system.swimmer
    for _ in range(n):
        q = rng.normal(size=4)
        y = np.concatenate([system.y0[:3], q / np.linalg.norm(q)])
        if P.wall:
            y[2] = P.z_wall + P.a * rng.uniform(1.05, 4.0)  # head clear of the wall
        yield y


def _step(system, y, dt, first, last, k=None):
    P = system.swimmer
    k = np.zeros((4, N_STATE)) if k is None else k
    B, G, v, ytmp = np.zeros(3), np.zeros((3, 3)), np.zeros(6), np.zeros(N_STATE)
    n = rk4_stages(0.01, y, dt, system.tail_phase0, system.field, system.field, P,
                   make_workspace(P), B, G, v, k, ytmp, first, last)
    return n, k


@pytest.mark.parametrize("preset", ["msr1-bulk", "msr1-wall"])
def test_stage_zero_then_the_rest_is_the_whole_step_and_stage_zero_the_evaluation(preset):
    system = _system(preset)
    P, dt = system.swimmer, system.dt
    for y in _poses(system, 6, np.random.default_rng(7)):
        whole, split = y.copy(), y.copy()
        _step(system, whole, dt, 0, 3)
        n0, k = _step(system, split, dt, 0, 0)
        assert np.array_equal(split, y)  # stage 0 alone leaves y
        _step(system, split, dt, 1, 3, k)
        assert np.array_equal(split, whole)
        dy = np.zeros(N_STATE)
        n = swimmer_rhs(0.01, y.copy(), system.tail_phase0, system.field, P,
                        make_workspace(P), np.zeros(3), np.zeros((3, 3)), dt, np.zeros(6),
                        dy)
        assert n == n0 and np.array_equal(k[0], dy)
        assert abs(np.linalg.norm(whole[3:]) - 1.0) < 1e-15


def test_the_step_is_of_fourth_order_in_bulk():
    system = _system("msr1-bulk")
    for y in _poses(system, 3, np.random.default_rng(3)):
        span = 4 * system.dt
        ends = []
        for m in (1, 2, 64):  # m steps over the span; 64 is the reference
            x = y.copy()
            for j in range(m):
                P = system.swimmer
                k, ytmp = np.zeros((4, N_STATE)), np.zeros(N_STATE)
                rk4_stages(0.01 + j * span / m, x, span / m, system.tail_phase0,
                           system.field, system.field, P, make_workspace(P), np.zeros(3),
                           np.zeros((3, 3)), np.zeros(6), k, ytmp, 0, 3)
            ends.append(x)
        e1 = np.linalg.norm(ends[0][:3] - ends[2][:3])
        e2 = np.linalg.norm(ends[1][:3] - ends[2][:3])
        assert e2 > 0 and 10.0 < e1 / e2 < 24.0  # 2^4 = 16 for fourth order
