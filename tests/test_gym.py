"""The Gymnasium environments as RL libraries use them (issue 21): the checks of
stable-baselines3's ``check_env`` written out (python bools, float32 spaces,
observations inside their space, ``render_mode``, pickling for spawned vector envs),
seeding of Steer-v0's initial state and noise, the clipped energy term, and SB3's own
checker where stable-baselines3 is installed.

stable-baselines3 is in the ``rl`` extra (``make test`` installs it); without it its
checker's test is skipped. The SB3 adapter and ``make_vec_env`` are tested in
tests/test_gym_sb3.py.
"""

import logging
import pickle
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from mtbsim.gym import PathFollowEnv, SteerEnv  # noqa: E402  (registers the envs)
from mtbsim.simulate.plant_batch import N_READ, R_ENERGY  # noqa: E402

SHORT = {"simulation.duration": 0.05}
IDS = ["mtbsim/Steer-v0", "mtbsim/PathFollow-v0"]


@pytest.fixture(scope="module", params=IDS)
def env(request):
    return gym.make(request.param, overrides=SHORT)


def _rollout(env, seed, actions=5):
    obs, _ = env.reset(seed=seed)
    out, rewards = [obs], []
    for i in range(actions):
        obs, reward, terminated, truncated, _ = env.step(np.float32([0.1 * np.sin(i)]))
        out.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(out), np.array(rewards)


def test_step_returns_python_types_and_float32_observations_inside_the_space(env):
    space = env.observation_space
    assert space.dtype == np.float32 and env.action_space.dtype == np.float32
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32 and space.contains(obs) and isinstance(info, dict)
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert type(terminated) is bool and type(truncated) is bool  # not numpy.bool
        assert type(reward) is float and reward <= 0.0
        assert obs.dtype == np.float32 and space.contains(obs)
        if terminated or truncated:
            break
    assert truncated  # 0.05 s: the duration ends it


def test_the_observation_scales_are_documented_per_entry(env):
    scale = env.unwrapped.observation_scale
    assert scale.shape == env.observation_space.shape and np.all(scale > 0)
    if isinstance(env.unwrapped, PathFollowEnv):
        assert scale[5] == env.unwrapped.scenario.control.reference.look_ahead


def test_render_mode_is_an_argument_and_make_passes_it(env):
    made = gym.make(env.spec.id, overrides=SHORT, render_mode=None)
    assert made.unwrapped.render_mode is None and made.unwrapped.render() is None
    with pytest.raises(ValueError, match="render_mode 'human'"):
        type(env.unwrapped)(overrides=SHORT, render_mode="human")


def test_rgb_array_renders_the_cell_the_magnet_and_the_reference(env):
    """SB3's make_vec_env passes render_mode="rgb_array": an image of the top view,
    which changes as the cell moves."""
    made = gym.make(env.spec.id, overrides=SHORT, render_mode="rgb_array")
    assert "rgb_array" in made.metadata["render_modes"] and made.metadata["render_fps"] > 0
    made.reset(seed=0)
    first = made.render()
    assert first.shape == (128, 128, 3) and first.dtype == np.uint8
    colours = {tuple(c) for c in first.reshape(-1, 3)}
    assert {(255, 255, 255), (220, 40, 40), (40, 200, 40)} <= colours
    for _ in range(3):
        made.step(np.float32([1.0]))
    assert not np.array_equal(made.render(), first)


def test_the_action_is_normalised_and_its_physical_scale_is_in_info():
    """Action a in [-1, 1] -> magnet yaw offset a pi/2 (clipped beyond), in info."""
    env = SteerEnv(overrides=SHORT, yaw_spread=0.0)
    assert env.action_space.low[0] == -1.0 and env.action_space.high[0] == 1.0
    env.reset(seed=0)
    for a, offset in ((0.5, np.pi / 4), (-1.0, -np.pi / 2), (3.0, np.pi / 2)):
        yaw = float(env.plant.rig_state.pose[2])
        *_, info = env.step(np.float32([a]))
        assert info["action_scale_rad"] == np.pi / 2
        assert info["magnet_yaw_offset_rad"] == pytest.approx(offset, rel=1e-7)
        assert env.plant.loop.command[2] == pytest.approx(yaw + offset, rel=1e-7, abs=1e-7)


def test_the_task_dominates_a_random_policys_return():
    """With the default weights a uniformly random action's energy term is well below
    its heading term in every episode (issue: the energy term made doing nothing the
    best policy); the terms in info add up to the reward."""
    env = SteerEnv(overrides={"simulation.duration": 1.0})
    env.action_space.seed(1)
    for seed in range(4):
        env.reset(seed=seed)
        total = np.zeros(3)
        while True:
            _, reward, terminated, truncated, info = env.step(env.action_space.sample())
            terms = np.array([info["cost_heading"], info["cost_position"],
                              info["cost_energy"]])
            assert reward == pytest.approx(-terms.sum(), rel=1e-12)
            total += terms
            if terminated or truncated:
                break
        assert total[2] < 0.5 * total[0], (seed, total)
        # it does spend (0.04 J in 1 s; ~360 W while the random lead drove the yaw into
        # the stop of eq. (12) at stall: the lead is now a limit of the command)
        assert info["energy_J"] > 0.01


def test_an_env_pickles_as_a_fresh_env_of_the_same_arguments(env):
    copy = pickle.loads(pickle.dumps(env))
    assert copy.unwrapped.scenario == env.unwrapped.scenario
    a, ra = _rollout(env, seed=11)
    b, rb = _rollout(copy, seed=11)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ra, rb)


def test_steer_seeds_reach_the_initial_state_and_the_noise():
    env = gym.make("mtbsim/Steer-v0", overrides=SHORT)
    (a, ra), (b, rb), (c, _) = _rollout(env, 1), _rollout(env, 1), _rollout(env, 2)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ra, rb)
    assert not np.array_equal(a[0], c[0])  # another initial yaw
    yaws = {float(env.reset(seed=s)[0][1]) for s in range(8)}
    assert len(yaws) == 8 and all(abs(y) <= np.pi / 6 + 1e-6 for y in yaws)
    # the noise alone: the same initial yaw, another noise seed, another trajectory
    still = gym.make("mtbsim/Steer-v0", overrides=SHORT, yaw_spread=0.0)
    (d, _), (e, _) = _rollout(still, 1), _rollout(still, 2)
    np.testing.assert_array_equal(d[0], e[0])
    assert not np.array_equal(d, e)


def test_the_energy_term_never_pays(monkeypatch):
    """A regenerating motor (negative energy) earns nothing: reward <= 0."""
    env = SteerEnv(overrides=SHORT)
    env.reset(seed=0)
    rows = np.zeros((2, N_READ))  # no heading error, the magnet over the cell
    rows[:, R_ENERGY] = -5.0, 2.0
    _, reward, terms, *_ = env._outcomes(rows)
    np.testing.assert_array_equal(reward, [0.0, -2.0 * env.reward_weights.energy])
    np.testing.assert_array_equal(terms[2], [0.0, 2.0 * env.reward_weights.energy])


def test_a_cold_kernel_cache_is_announced_through_logging(monkeypatch, caplog):
    import mtbsim.app.run.kernels as kernels

    monkeypatch.setattr(kernels, "is_cold", lambda mode: mode == "closed-loop")
    with caplog.at_level(logging.WARNING, logger="mtbsim"):
        SteerEnv(overrides=SHORT)
    messages = [r.getMessage() for r in caplog.records]
    assert len(messages) == 1 and "compiling the kernels (once per machine" in messages[0]
    monkeypatch.setattr(kernels, "is_cold", lambda mode: False)
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="mtbsim"):
        SteerEnv(overrides=SHORT)
    assert not caplog.records


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_checker_passes_without_warnings(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, overrides=SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the action box is [-1, 1]: no warning
        check_env(env.unwrapped)


@pytest.mark.parametrize("env_id", IDS)
def test_stable_baselines3_checker_passes(env_id):
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker",
                              reason="stable-baselines3 is not installed (the rl "
                                     "extra)")
    env = gym.make(env_id, overrides=SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the action box is [-1, 1]: no warning
        sb3.check_env(env.unwrapped, warn=True)


def test_a_population_scenario_gives_the_tracked_cells_environment():
    """The environment observes cell ``control.track``: the same as a single-cell
    scenario made of that cell's draws (moment, tail rate, start pose, and its size
    through the plant), and not the same as another cell's."""
    from mtbsim.app.config.loading import ConfigError, load_scenario
    from mtbsim.app.config.population import draw_cells

    vary = {"swimmer.magnetic_moment": {"low": 1e-16, "high": 3e-16},
            "size_factor": {"low": 0.8, "high": 1.2},
            "initial.yaw": {"low": -0.5, "high": 0.5}}
    pop = {**SHORT, "population": {"size": 3, "seed": 4, "vary": vary}, "control.track": 2}
    env = SteerEnv(overrides=pop, yaw_spread=0.0)
    d = draw_cells(load_scenario("paper-i", **pop))
    assert env.scenario.population is None and env.plant.size_factor == d.size[2]
    assert env.scenario.swimmer.magnetic_moment == d.moment[2]
    assert env.scenario.initial.yaw == d.yaw[2]
    a, _ = _rollout(env, seed=1)
    b, _ = _rollout(SteerEnv(overrides={**pop, "control.track": 0}, yaw_spread=0.0), seed=1)
    assert not np.array_equal(a, b)
    single = SteerEnv(overrides=SHORT)
    single.reset(seed=1)
    assert env.plant.swimmer.b == pytest.approx(d.size[2] * single.plant.swimmer.b, rel=1e-12)
    assert env.plant.swimmer.moment == d.moment[2]
    with pytest.raises(ConfigError, match=r'^control\.track: "centroid"'):
        SteerEnv(overrides={**pop, "control.track": "centroid"})
