"""Vector environments: many independent plants stepped in one call.

``gymnasium.make_vec("mtbsim/Steer-v0", num_envs=N)`` (the registered
``vector_entry_point``; ``vectorization_mode="vector_entry_point"`` names it) or
``SteerVectorEnv(N, ...)`` gives a :class:`gymnasium.vector.VectorEnv` of ``N``
``mtbsim/Steer-v0`` environments (``PathFollowVectorEnv``: of ``mtbsim/PathFollow-v0``).
One :meth:`PlantVectorEnv.step` advances all ``N`` plants over one controller period:
each of ``threads`` threads of this process steps its share of the plants in one
compiled call that releases the GIL (:class:`mtbsim.simulate.plant_batch.PlantBatch`:
the command, the period and the read of what the agent observes), and the
observations, rewards and infos of all plants are then computed at once, with the
single environment's operations. Each plant is the single environment's own, with its
own seed and noise stream, so environment ``i`` of a vector environment returns what
a single environment returns for the same seed and actions, bit for bit, for any
number of threads.

Conventions are Gymnasium's (those of :class:`gymnasium.vector.SyncVectorEnv`):
``reset(seed=s)`` seeds environment ``i`` with ``s + i`` (or takes a list of seeds);
``autoreset_mode`` "NextStep" (default: the step after an episode's end resets that
environment, ignores its action and returns reward 0) or "SameStep" (the ending step
returns the reset observation, the final one in ``info["final_obs"]`` and
``info["final_info"]``); infos are dicts of arrays with their ``_key`` masks;
``reset(options={"reset_mask": mask})`` resets the environments of ``mask`` only.
"""

import itertools
import logging
import os
import threading
import weakref
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from mtbsim.app.config.extras import require

require("gym", "mtbsim.gym_vector")

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import ArrayLike, NDArray

import mtbsim.gym  # noqa: F401  (registers the single environments)
from mtbsim.simulate.plant_batch import (
    R_ENERGY,
    R_ORIENTATION,
    R_POSITION,
    R_TIME,
    R_YAW,
    PlantBatch,
)

__all__ = ["PathFollowVectorEnv", "PlantVectorEnv", "SteerVectorEnv"]


class _Helper:
    """A thread that runs one piece of work at a time when told to: two locks hand the
    work over and back (a pool's futures and queues cost ~20 µs more per handover, at
    every step of the environments)."""

    def __init__(self) -> None:
        self._go, self._done = threading.Lock(), threading.Lock()
        self._go.acquire()
        self._done.acquire()
        self._work: Callable[[], None] | None = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._serve, name="mtbsim-vector-helper",
                                        daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        while True:
            self._go.acquire()
            if self._work is None:
                return
            try:
                self._work()
            except BaseException as exc:  # re-raised by join() in the caller
                self._error = exc
            self._done.release()

    def start(self, work: Callable[[], None]) -> None:
        """Run ``work()`` on the thread (the last work joined)."""
        self._work = work
        self._go.release()

    def join(self) -> None:
        """Wait for the work started last; raise its exception."""
        self._done.acquire()
        error, self._error = self._error, None
        if error is not None:
            raise error

    def stop(self) -> None:
        """Let the thread end (no work running; it is not waited for)."""
        self._work = None
        self._go.release()


def _stop_helpers(helpers: list[_Helper]) -> None:
    for helper in helpers:
        helper.stop()


def _run_shares(helpers: list[_Helper], works: list[Callable[[], None]]) -> None:
    """``works[0]()`` on the calling thread and ``works[k]()`` on ``helpers[k - 1]`` at
    once; returns when all have ended, raising the first exception."""
    started = []
    try:
        for helper, work in zip(helpers, works[1:], strict=False):
            helper.start(work)
            started.append(helper)
        works[0]()
    finally:  # no helper still steps a plant once this returns or raises
        errors = []
        for helper in started:
            try:
                helper.join()
            except BaseException as exc:
                errors.append(exc)
    if errors:
        raise errors[0]


class PlantVectorEnv(VectorEnv):
    """``num_envs`` environments of ``env_class`` stepped together on threads.

    Parameters
    ----------
    num_envs : int
        Number of environments (plants).
    env_id : str
        The registered single environment (``"mtbsim/Steer-v0"``,
        ``"mtbsim/PathFollow-v0"``); each plant is ``gymnasium.make(env_id,
        **kwargs).unwrapped``.
    threads : int
        Threads that step the plants (0: every core available, at most ``num_envs``);
        the results do not depend on it.
    autoreset_mode : str or AutoresetMode
        "NextStep" (default) or "SameStep".
    **kwargs
        The single environment's arguments (``scenario``, ``overrides``,
        ``render_mode``, ``yaw_spread``).
    """

    def __init__(self, num_envs: int, env_id: str = "mtbsim/Steer-v0", threads: int = 0,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 **kwargs: Any):
        if int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs {num_envs!r}: expected a whole number >= 1")
        if threads < 0:
            raise ValueError(f"threads {threads!r}: expected 0 (every core) or more")
        mode = AutoresetMode(autoreset_mode)
        if mode == AutoresetMode.DISABLED:
            raise ValueError("autoreset_mode 'Disabled': expected 'NextStep' or 'SameStep'")
        kwargs.pop("max_episode_steps", None)  # make_vec passes the spec's (None)
        self.num_envs = int(num_envs)
        self.envs = [gym.make(env_id, **kwargs).unwrapped]
        with _once(logging.getLogger("mtbsim")):  # a cold cache is announced once
            self.envs += [gym.make(env_id, **kwargs).unwrapped
                          for _ in range(self.num_envs - 1)]
        first = self.envs[0]
        self.render_mode = first.render_mode
        self.metadata = {**first.metadata, "autoreset_mode": mode}
        self.autoreset_mode = mode
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(first.observation_space, self.num_envs)
        self.action_space = batch_space(first.action_space, self.num_envs)
        self.threads = min(threads or len(os.sched_getaffinity(0)), self.num_envs)
        # the calling thread is one of the threads
        self._helpers = [_Helper() for _ in range(self.threads - 1)]
        # the threads end with the environment: on close(), or when it is collected
        self._stop = weakref.finalize(self, _stop_helpers, self._helpers)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._obs = np.zeros(self.observation_space.shape, self.observation_space.dtype)
        self._all = np.arange(self.num_envs)
        self._shares = np.array_split(self._all, self.threads)  # a step of every plant
        self._delta = np.zeros(self.num_envs)
        self._batch = None  # every plant in one PlantBatch, from the first reset

    def _map(self, work, items):
        """``work(i, items[i])`` for every environment, on the threads; results in order.

        Each thread takes the next environment not yet taken (the plants' periods cost
        unequal times), so which thread steps which plant varies; the results do not.
        """
        results = [None] * self.num_envs
        taken = itertools.count()  # next() is atomic under the GIL

        def drain():
            while (i := next(taken)) < self.num_envs:
                results[i] = work(i, items[i])

        _run_shares(self._helpers, [drain] * self.threads)
        return results

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict | None = None) -> tuple[NDArray[np.float32], dict]:
        """Reset every environment (see the module docstring for ``seed``), or those of
        ``options["reset_mask"]`` (a bool array (N,)), whose rows alone change."""
        if seed is None:
            seed = [None] * self.num_envs
        elif isinstance(seed, int | np.integer):
            seed = [int(seed) + i for i in range(self.num_envs)]
        if len(seed) != self.num_envs:
            raise ValueError(f"seed: {len(seed)} seeds for num_envs={self.num_envs}")
        options = dict(options or {})
        mask = np.asarray(options.pop("reset_mask", np.ones(self.num_envs, bool)))
        if mask.shape != (self.num_envs,) or mask.dtype != bool:
            raise ValueError(f"options['reset_mask']: expected a bool array of shape "
                             f"({self.num_envs},), got {mask!r}")

        def reset_one(i, s):
            return self.envs[i]._restart(s) if mask[i] else None

        results = self._map(reset_one, seed)
        if self._batch is None and all(env.plant.loop is not None for env in self.envs):
            self._batch = PlantBatch([env.plant for env in self.envs])
        infos = {}
        for i, info in enumerate(results):
            if info is not None:
                self._obs[i] = self._first_obs(i)
                infos = self._add_info(infos, info, i)
        self._autoreset[mask] = False
        return self._obs.copy(), infos

    def _first_obs(self, i: int) -> NDArray[np.float32]:
        """Environment ``i``'s observation after its reset (its plant's arrays taken
        again), as its own :meth:`~mtbsim.gym.SteerEnv.reset` returns it; before every
        environment has been reset once, from its own batch of one."""
        if self._batch is None:
            env = self.envs[i]
            env._batch = batch = PlantBatch([env.plant])
            row = batch.read(0)
        else:
            self._batch.refresh(i)
            row = self._batch.read(i)
        return self.envs[0]._outcomes(row[None, :])[0][0]

    def step(self, actions: ArrayLike) -> tuple[NDArray[np.float32], NDArray[np.float64],
                                                NDArray[np.bool_], NDArray[np.bool_], dict]:
        """Advance every environment by one period (one action each, shape (N, 1)).

        The environments that step are advanced in one compiled call per thread
        (:class:`~mtbsim.simulate.plant_batch.PlantBatch`: the GIL released), their
        observations, rewards and infos computed for all of them at once, as the
        single environment computes its own (the same operations on the same rows)."""
        if self._batch is None:
            raise RuntimeError("call reset() before step()")
        actions = np.asarray(actions, dtype=float).reshape(self.num_envs, -1)
        if actions.shape[1] != 1 or not np.isfinite(actions).all():
            i = int(np.argmin(np.isfinite(actions).all(axis=1)))
            raise ValueError(f"action must be one finite number, got {actions[i]!r} "
                             f"(environment {i})")
        first = self.envs[0]
        resets = {}
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            for i in np.flatnonzero(self._autoreset):
                resets[i] = self._reset_env(i)
        which = np.flatnonzero(~self._autoreset) if resets else self._all
        delta = self._delta
        delta[which] = np.clip(actions[which, 0], -1.0, 1.0) * first.action_scale
        self._step_plants(which, delta)
        self._batch.count_period(which)
        rows = self._batch.rows[which]
        obs, reward, terms, terminated, truncated = first._outcomes(rows)
        self._obs[which] = obs
        rewards = np.zeros(self.num_envs)
        ended = np.zeros(self.num_envs, dtype=bool)
        cut = np.zeros(self.num_envs, dtype=bool)
        rewards[which], ended[which], cut[which] = reward, terminated, truncated
        finals = {}
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            for k in np.flatnonzero(terminated | truncated):
                i = which[k]
                finals[i] = {"final_obs": obs[k],
                             "final_info": self.envs[i]._step_info(rows[k], float(delta[i]),
                                                                   terms[:, k])}
                resets[i] = self._reset_env(i)
        for i, (o, _) in resets.items():
            self._obs[i] = o
        self._autoreset = ended | cut
        if resets:
            infos = self._mixed_infos(which, rows, delta, terms, resets, finals)
        else:
            infos = self._infos(rows, delta, terms)
        return self._obs.copy(), rewards, ended, cut, infos

    def _reset_env(self, i: int) -> tuple:
        """Reset environment ``i`` (its own seed stream) and take its plant's arrays:
        its observation and info."""
        info = self.envs[i]._restart(None)
        return self._first_obs(i), info

    def _step_plants(self, which: np.ndarray, delta: np.ndarray) -> None:
        """Step the plants ``which`` one period: their contiguous shares on the
        threads (each share one compiled call that releases the GIL)."""
        if not self._helpers or len(which) < 2:
            self._batch.step(which, delta)
            return
        shares = self._shares if which is self._all else \
            np.array_split(which, min(self.threads, len(which)))
        step = self._batch.step
        _run_shares(self._helpers, [lambda share=share: step(share, delta)
                                    for share in shares])

    def _infos(self, rows: np.ndarray, delta: np.ndarray, terms: np.ndarray) -> dict:
        """The infos of a step where every environment stepped, as
        :meth:`~gymnasium.vector.VectorEnv._add_info` batches the single ones'."""
        n = self.num_envs
        values = {"time": rows[:, R_TIME].copy(),
                  "swimmer_position": rows[:, R_POSITION:R_POSITION + 3].copy(),
                  "swimmer_orientation": rows[:, R_ORIENTATION:R_ORIENTATION + 4].copy(),
                  "swimmer_yaw": rows[:, R_YAW].copy(),
                  "clipped_commands": np.array([e.plant.clipped for e in self.envs]),
                  "energy_J": rows[:, R_ENERGY].copy(),
                  "magnet_yaw_offset_rad": delta.copy(),
                  "action_scale_rad": np.full(n, self.envs[0].action_scale),
                  "cost_heading": terms[0], "cost_position": terms[1],
                  "cost_energy": terms[2]}
        infos = {}
        stepped = np.ones(n, dtype=np.bool_)
        for key, value in values.items():
            infos[key] = value
            infos[f"_{key}"] = stepped.copy()
        return infos

    def _mixed_infos(self, which, rows, delta, terms, resets: dict, finals: dict) -> dict:
        """The infos of a step where some environments reset, one by one."""
        infos = {}
        stepped = {i: k for k, i in enumerate(which)}
        for i in range(self.num_envs):
            if i in finals:
                infos = self._add_info(infos, finals[i], i)
            if i in resets:
                info = resets[i][1]
            else:
                k = stepped[i]
                info = self.envs[i]._step_info(rows[k], float(delta[i]), terms[:, k])
            infos = self._add_info(infos, info, i)
        return infos

    def close_extras(self, **kwargs: Any) -> None:
        """Stop the threads."""
        self._stop()
        self._helpers = []


@contextmanager
def _once(logger: logging.Logger) -> Iterator[None]:
    """Drop ``logger``'s warnings within the block (the other plants' construction
    repeats the first one's)."""
    def drop(record):
        return record.levelno != logging.WARNING

    logger.addFilter(drop)
    try:
        yield
    finally:
        logger.removeFilter(drop)


class SteerVectorEnv(PlantVectorEnv):
    """``num_envs`` :class:`~mtbsim.gym.SteerEnv` (``mtbsim/Steer-v0``) in one."""

    def __init__(self, num_envs: int, threads: int = 0,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 **kwargs: Any):
        super().__init__(num_envs, "mtbsim/Steer-v0", threads, autoreset_mode, **kwargs)


class PathFollowVectorEnv(PlantVectorEnv):
    """``num_envs`` :class:`~mtbsim.gym.PathFollowEnv` (``mtbsim/PathFollow-v0``)."""

    def __init__(self, num_envs: int, threads: int = 0,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 **kwargs: Any):
        super().__init__(num_envs, "mtbsim/PathFollow-v0", threads, autoreset_mode, **kwargs)
