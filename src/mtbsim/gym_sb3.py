"""The package's vector environment as a stable-baselines3 ``VecEnv`` (the ``rl`` extra).

``SB3VecEnv(n_envs, "mtbsim/Steer-v0", **kwargs)`` steps ``n_envs`` plants in one call
on threads (:class:`mtbsim.gym_vector.PlantVectorEnv`) and speaks SB3's vector API:
``reset()`` returns the observations only (seeds from :meth:`seed`, ``seed + i`` for
environment ``i``, used at the next reset); ``step`` returns ``(obs, rewards, dones,
infos)`` with float32 rewards, ``dones = terminated | truncated``, one info dict per
environment; an environment that ends is reset at once (SB3's convention), its last
observation in ``info["terminal_observation"]``, ``info["TimeLimit.truncated"]`` set
as :class:`~stable_baselines3.common.vec_env.DummyVecEnv` sets it, and the reset's
info in ``reset_infos``. For the same seeds and actions it returns what
``DummyVecEnv`` of the single environments returns (``make_vec_env(env_id,
n_envs)`` without its ``Monitor``): wrap it in
:class:`~stable_baselines3.common.vec_env.VecMonitor` for the episode statistics
that SB3's logger prints::

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from mtbsim.gym_sb3 import SB3VecEnv

    env = VecMonitor(SB3VecEnv(8, "mtbsim/Steer-v0", cell_model="phase-averaged"))
    PPO("MlpPolicy", env).learn(100_000)

stable-baselines3 brings PyTorch; ``pip install "mtbsim[rl]"``. On a machine without
a GPU, the CPU build of PyTorch (installed first, from PyTorch's own index) is a
fraction of the size of the default CUDA one.
"""

from collections.abc import Iterable, Sequence
from typing import Any

from mtbsim.app.config.extras import require

require("rl", "mtbsim.gym_sb3")

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import ArrayLike, NDArray
from stable_baselines3.common.vec_env import VecEnv

from mtbsim.gym_vector import PlantVectorEnv

__all__ = ["SB3VecEnv"]


class SB3VecEnv(VecEnv):
    """``n_envs`` environments of ``env_id`` as one SB3 ``VecEnv``, stepped on threads.

    Parameters
    ----------
    n_envs : int
        Number of environments.
    env_id : str
        ``"mtbsim/Steer-v0"`` or ``"mtbsim/PathFollow-v0"``.
    threads : int
        Threads that step the plants (0: every core available); the results do not
        depend on it.
    **kwargs
        The single environment's arguments (``scenario``, ``overrides``,
        ``cell_model``, ``vary``, ``yaw_spread``, ``render_mode``).
    """

    def __init__(self, n_envs: int, env_id: str = "mtbsim/Steer-v0", threads: int = 0,
                 **kwargs: Any):
        self.vec = PlantVectorEnv(n_envs, env_id, threads,
                                  autoreset_mode=AutoresetMode.SAME_STEP, **kwargs)
        self.envs = self.vec.envs
        super().__init__(self.vec.num_envs, self.vec.single_observation_space,
                         self.vec.single_action_space)
        self._actions = np.zeros((self.num_envs, *self.action_space.shape), np.float32)

    def reset(self) -> NDArray[np.float32]:
        obs, infos = self.vec.reset(seed=list(self._seeds))
        self.reset_infos = [_unbatched(infos, i) for i in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: ArrayLike) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[NDArray[np.float32], NDArray[np.float32],
                                 NDArray[np.bool_], list[dict]]:
        actions = np.asarray(self._actions, dtype=float).reshape(self.num_envs, -1)
        obs, rewards, terminated, truncated, batched = self.vec.step(actions)
        infos = []
        for i in range(self.num_envs):
            info = _unbatched(batched, i)
            if terminated[i] or truncated[i]:  # ended and reset: the step's info, last obs
                final = info.pop("final_info")
                info.pop("final_obs")
                self.reset_infos[i] = info
                info = {**final, "terminal_observation": batched["final_obs"][i]}
            info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            infos.append(info)
        return (obs.astype(np.float32, copy=False), rewards.astype(np.float32),
                terminated | truncated, infos)

    def close(self) -> None:
        self.vec.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [env.render() for env in self.envs]

    def _targets(self, indices: Any) -> list[gym.Env]:
        return [self.envs[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: int | Iterable[int] | None = None
                 ) -> list[Any]:
        return [getattr(env, attr_name) for env in self._targets(indices)]

    def set_attr(self, attr_name: str, value: Any,
                 indices: int | Iterable[int] | None = None) -> None:
        for env in self._targets(indices):
            setattr(env, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any,
                   indices: int | Iterable[int] | None = None,
                   **method_kwargs: Any) -> list[Any]:
        return [getattr(env, method_name)(*method_args, **method_kwargs)
                for env in self._targets(indices)]

    def env_is_wrapped(self, wrapper_class: type,
                       indices: int | Iterable[int] | None = None) -> list[bool]:
        return [isinstance(env, wrapper_class) for env in self._targets(indices)]


def _unbatched(infos: dict, i: int) -> dict:
    """Environment ``i``'s info dict from Gymnasium's batched infos (arrays with their
    ``_key`` masks; nested dicts batched alike)."""
    out = {}
    for key, value in infos.items():
        if key.startswith("_") or not infos.get(f"_{key}", np.ones(i + 1, bool))[i]:
            continue
        out[key] = _unbatched(value, i) if isinstance(value, dict) else value[i]
    return out
