"""The environments through stable-baselines3 (the ``rl`` extra; skipped without it):
SB3's standard entry point ``make_vec_env`` with its defaults (it asks for
``render_mode="rgb_array"``), and the adapter of the package's vector environment
(:class:`mtbsim.gym_sb3.SB3VecEnv`) against SB3's own ``DummyVecEnv`` of the single
environments: the same observations, rewards, ends, terminal observations and
``TimeLimit.truncated`` flags for the same seeds and actions, across autoresets."""

import numpy as np
import pytest

pytest.importorskip("gymnasium")
pytest.importorskip("stable_baselines3", reason="stable-baselines3 (the rl extra)")

import gymnasium as gym
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

import mtbsim.gym  # noqa: F401
from mtbsim.gym_sb3 import SB3VecEnv
from mtbsim.simulate.plant_batch import N_READ, R_ENERGY

SHORT = {"simulation.duration": 0.03}  # 3 periods: episodes end within the tests


def test_make_vec_env_works_with_its_defaults():
    venv = make_vec_env("mtbsim/Steer-v0", n_envs=4)
    assert venv.num_envs == 4 and venv.render_mode == "rgb_array"
    obs = venv.reset()
    assert obs.shape == (4, 6) and obs.dtype == np.float32
    obs, rewards, dones, infos = venv.step(np.zeros((4, 1), np.float32))
    assert rewards.shape == (4,) and not dones.any() and "cost_heading" in infos[0]
    assert venv.get_images()[0].shape == (128, 128, 3)
    venv.close()


@pytest.mark.parametrize("env_id", ["mtbsim/Steer-v0", "mtbsim/PathFollow-v0"])
def test_the_adapter_returns_what_dummy_vec_env_returns(env_id):
    n, steps = 3, 9
    overrides = {"simulation.duration": 0.06} if "Path" in env_id else SHORT
    ours = SB3VecEnv(n, env_id, threads=2, overrides=overrides)
    ref = DummyVecEnv([lambda: gym.make(env_id, overrides=overrides) for _ in range(n)])
    assert ours.observation_space == ref.observation_space
    assert ours.action_space == ref.action_space
    for venv in (ours, ref):
        venv.seed(11)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    assert [i.keys() for i in ours.reset_infos] == [i.keys() for i in ref.reset_infos]
    rng = np.random.default_rng(2)
    ended = 0
    for _ in range(steps):
        actions = rng.uniform(-1, 1, size=(n, 1)).astype(np.float32)
        a, b = ours.step(actions), ref.step(actions)
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])
        assert a[1].dtype == b[1].dtype
        np.testing.assert_array_equal(a[2], b[2])
        for ia, ib in zip(a[3], b[3], strict=True):
            assert ia.keys() == ib.keys()
            assert ia["TimeLimit.truncated"] == ib["TimeLimit.truncated"]
            if "terminal_observation" in ib:
                np.testing.assert_array_equal(ia["terminal_observation"],
                                              ib["terminal_observation"])
        ended += int(a[2].sum())
    assert ended >= n  # the comparison crossed autoresets
    assert ours.get_attr("action_scale") == [np.pi / 2] * n
    rows = np.zeros((1, N_READ))
    rows[0, R_ENERGY] = 1.0  # 1 J spent, nothing else: the energy weight's cost
    terms = ours.env_method("_outcomes", rows, indices=0)[0][2]
    assert terms.sum() == ours.envs[0].reward_weights.energy
    ours.close()


def test_vec_monitor_counts_the_adapters_episodes():
    venv = VecMonitor(SB3VecEnv(2, overrides=SHORT))
    venv.seed(0)
    venv.reset()
    episodes = []
    for _ in range(4):
        *_, infos = venv.step(np.zeros((2, 1), np.float32))
        episodes += [i["episode"] for i in infos if "episode" in i]
    assert len(episodes) == 2 and all(e["l"] == 3 for e in episodes)
