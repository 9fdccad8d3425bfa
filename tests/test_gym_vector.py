"""The vector environments (issue 19, item 7): one call steps many plants on threads.

Gymnasium's own :class:`~gymnasium.vector.SyncVectorEnv` of the single environment is
the reference: for the same seeds and actions the vector environment returns the same
observations, rewards, ends, autoresets and infos, for either autoreset mode and any
number of threads.
"""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import mtbsim.gym  # noqa: E402, F401  (registers the environments)
from mtbsim.gym_vector import PlantVectorEnv, SteerVectorEnv  # noqa: E402

SHORT = {"simulation.duration": 0.03}  # 3 periods: an episode ends within the test


def _actions(n_envs, steps, seed=5):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.5, 1.5, size=(steps, n_envs, 1)).astype(np.float32)


def _run(vec, actions, seed):
    obs, info = vec.reset(seed=seed)
    out = [(obs, None, None, None, info)]
    for a in actions:
        out.append(vec.step(a))
    return out


def _assert_same(a, b):
    for (oa, ra, ta, ua, ia), (ob, rb, tb, ub, ib) in zip(a, b, strict=True):
        np.testing.assert_array_equal(oa, ob)
        if ra is not None:
            np.testing.assert_array_equal(ra, rb)
            np.testing.assert_array_equal(ta, tb)
            np.testing.assert_array_equal(ua, ub)
        assert ia.keys() == ib.keys()
        for key in ia:
            if key == "final_obs":
                for x, y in zip(ia[key], ib[key], strict=True):
                    np.testing.assert_array_equal(x, y)
            elif key != "final_info":
                np.testing.assert_array_equal(ia[key], ib[key])


@pytest.mark.parametrize("mode", ["NextStep", "SameStep"])
def test_the_vector_env_returns_what_gymnasiums_sync_vector_env_returns(mode):
    n, steps = 3, 8  # two episode ends per environment
    actions = _actions(n, steps)
    ours = gym.make_vec("mtbsim/Steer-v0", num_envs=n, vectorization_mode="vector_entry_point",
                        overrides=SHORT, threads=2, autoreset_mode=mode)
    ref = gym.make_vec("mtbsim/Steer-v0", num_envs=n, vectorization_mode="sync",
                       overrides=SHORT, vector_kwargs={"autoreset_mode": mode})
    assert isinstance(ours.unwrapped, PlantVectorEnv)
    assert ours.metadata["autoreset_mode"].value == mode
    a, b = _run(ours, actions, seed=7), _run(ref, actions, seed=7)
    _assert_same(a, b)
    ended = np.array([t | u for _, _, t, u, _ in a[1:]])
    assert ended.sum() >= n  # the comparison saw autoresets
    if mode == "NextStep":  # the step after an end is a reset: reward 0, not ended
        after = np.argwhere(ended[:-1])
        assert len(after) and all(a[s + 2][1][i] == 0.0 and not ended[s + 1, i]
                                  for s, i in after)
    else:
        s, i = np.argwhere(ended)[0]
        assert a[s + 1][4]["_final_obs"][i]
        assert not np.array_equal(a[s + 1][4]["final_obs"][i], a[s + 1][0][i])


def test_the_threads_do_not_change_the_result():
    actions = _actions(4, 4, seed=2)
    one = _run(SteerVectorEnv(4, threads=1, overrides=SHORT), actions, seed=3)
    two = _run(SteerVectorEnv(4, threads=2, overrides=SHORT), actions, seed=3)
    _assert_same(one, two)
    assert not np.array_equal(one[-1][0][0], one[-1][0][1])  # the plants differ


def test_environment_i_is_the_single_env_seeded_with_seed_plus_i():
    n, actions = 3, _actions(3, 2, seed=4)
    vec = SteerVectorEnv(n, overrides=SHORT)
    rows = _run(vec, actions, seed=20)
    for i in range(n):
        env = gym.make("mtbsim/Steer-v0", overrides=SHORT)
        obs, _ = env.reset(seed=20 + i)
        np.testing.assert_array_equal(obs, rows[0][0][i])
        for k, a in enumerate(actions):
            obs, reward, *_ = env.step(a[i])
            np.testing.assert_array_equal(obs, rows[k + 1][0][i])
            assert reward == rows[k + 1][1][i]
    listed = vec.reset(seed=[21, 20, 22])[0]
    np.testing.assert_array_equal(listed[[1, 0, 2]], rows[0][0])
    with pytest.raises(ValueError, match="seed: 2 seeds for num_envs=3"):
        vec.reset(seed=[1, 2])


def test_each_environment_passes_gymnasiums_checker_and_the_spaces_batch():
    from gymnasium.utils.env_checker import check_env

    vec = SteerVectorEnv(2, overrides=SHORT)
    assert vec.observation_space.shape == (2, *vec.single_observation_space.shape)
    assert vec.action_space.shape == (2, 1)
    obs, _ = vec.reset(seed=0)
    assert obs.dtype == np.float32 and vec.observation_space.contains(obs)
    for env in vec.envs:
        check_env(env)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"num_envs": 0}, "num_envs 0"), ({"num_envs": 2, "threads": -1}, "threads -1"),
    ({"num_envs": 2, "autoreset_mode": "Disabled"}, "autoreset_mode 'Disabled'")])
def test_bad_arguments_are_refused_naming_them(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SteerVectorEnv(**kwargs, overrides=SHORT)


def test_the_path_following_vector_env_matches_the_sync_one():
    actions, short = _actions(2, 7, seed=8), {"simulation.duration": 0.06}  # > latency
    ours = gym.make_vec("mtbsim/PathFollow-v0", num_envs=2, overrides=short)
    ref = gym.make_vec("mtbsim/PathFollow-v0", num_envs=2, vectorization_mode="sync",
                       overrides=short)
    assert isinstance(ours.unwrapped, PlantVectorEnv)  # the default mode for these ids
    _assert_same(_run(ours, actions, seed=1), _run(ref, actions, seed=1))


def test_a_masked_reset_resets_those_environments_only_as_gymnasium_does():
    actions = _actions(3, 2, seed=9)
    mask = np.array([True, False, True])
    runs = []
    for vec in (SteerVectorEnv(3, overrides=SHORT),
                gym.make_vec("mtbsim/Steer-v0", num_envs=3, vectorization_mode="sync",
                             overrides=SHORT)):
        out = _run(vec, actions, seed=4)
        obs, info = vec.reset(seed=[30, 31, 32], options={"reset_mask": mask})
        out.append((obs, None, None, None, info))
        out.append(vec.step(actions[0]))
        runs.append(out)
    _assert_same(*runs)
    np.testing.assert_array_equal(runs[0][-2][0][1], runs[0][-3][0][1])  # kept
    assert not np.array_equal(runs[0][-2][0][0], runs[0][-3][0][0])  # reset
    with pytest.raises(ValueError, match=r"reset_mask"):
        SteerVectorEnv(2, overrides=SHORT).reset(options={"reset_mask": np.array([1, 0])})


def test_a_vector_reset_leaves_no_env_with_a_stale_batch():
    """A vector env's reset of environment i reset its plant and refreshed both the
    env's own batch of one and the vector's batch (~0.3 ms twice); now only the
    vector's: the env's own is dropped, so stepping that env alone asks for its reset
    instead of stepping arrays its plant no longer has."""
    vec = SteerVectorEnv(2, overrides=SHORT)
    obs, _ = vec.reset(seed=3)
    env = vec.envs[1]
    assert env._batch is None
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        env.step(np.zeros(1, np.float32))
    fresh = gym.make("mtbsim/Steer-v0", overrides=SHORT)
    np.testing.assert_array_equal(obs[1], fresh.reset(seed=4)[0])  # seed + i
    np.testing.assert_array_equal(env.reset(seed=4)[0], obs[1])
    env.step(np.zeros(1, np.float32))  # its own batch again


def test_a_cold_kernel_cache_is_announced_once_for_all_the_plants(monkeypatch, caplog):
    import logging

    import mtbsim.app.run.kernels as kernels

    monkeypatch.setattr(kernels, "is_cold", lambda mode: mode == "closed-loop")
    with caplog.at_level(logging.WARNING, logger="mtbsim"):
        SteerVectorEnv(3, overrides=SHORT)
    messages = [r.getMessage() for r in caplog.records]
    assert len(messages) == 1 and "compiling the kernels" in messages[0]
    with caplog.at_level(logging.WARNING, logger="mtbsim"):
        logging.getLogger("mtbsim").warning("after")  # the filter is gone
    assert caplog.records[-1].getMessage() == "after"


def test_a_helper_threads_exception_reaches_the_caller_and_the_threads_end():
    """The pool's futures were replaced by a lock pair per helper thread: its
    exception must still reach the step's caller, the next step must run, and the
    threads must end with the environment (close, or garbage collection)."""
    import gc

    from mtbsim.gym_vector import _Helper, _run_shares

    helpers = [_Helper()]
    ran = []

    def fail():
        raise ZeroDivisionError("in the helper")

    with pytest.raises(ZeroDivisionError, match="in the helper"):
        _run_shares(helpers, [lambda: ran.append(0), fail])
    _run_shares(helpers, [lambda: ran.append(1), lambda: ran.append(2)])
    assert sorted(ran) == [0, 1, 2]
    helpers[0].stop()
    helpers[0]._thread.join(5)
    assert not helpers[0]._thread.is_alive()

    vec = SteerVectorEnv(3, overrides=SHORT, threads=2)
    vec.reset(seed=1)
    threads = [h._thread for h in vec._helpers]
    assert threads and all(t.is_alive() for t in threads)
    vec.close()
    for t in threads:
        t.join(5)
    assert not any(t.is_alive() for t in threads)
    vec = SteerVectorEnv(3, overrides=SHORT, threads=2)
    threads = [h._thread for h in vec._helpers]
    del vec
    gc.collect()
    for t in threads:
        t.join(5)
    assert not any(t.is_alive() for t in threads)
