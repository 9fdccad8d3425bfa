"""Gymnasium environments on the mtbsim plant (``import mtbsim.gym`` registers them).

- ``mtbsim/Steer-v0``: heading tracking. The agent sets the magnet's yaw relative to
  the cell's observed yaw once per controller period; the arm keeps the magnet over
  the cell (the paper's x/y PID) and the yaw cascade's inner loops track the yaw.

Spaces (SI): the action is ``[Δψ]``, rad, in ``[-π/2, π/2]`` (magnet yaw minus the
cell's yaw); the observation is ``[e_θ, θ_sw, θ_3 − θ_sw, θ̇_3, I_3, θ_ref]`` (rad,
rad, rad, rad/s, A, rad), float64, the angles wrapped to ``[-π, π]``, the yaw rate and
current within their physical bounds (twice the no-load speed ``V/G_b`` and twice
``V/R``: the supply plus the back-EMF at no-load speed). The reward of each period is
``-[(w_θ e_θ² + w_p |e_xy|²) T + w_E E]`` with the weights of ``control.reward``
(:class:`mtbsim.model.arm_params.Reward`). An episode ends (``truncated``) at the
scenario's duration. Seeding only through ``reset(seed=...)``.

``import mtbsim`` alone does not load Gymnasium; this module does.
"""

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mtbsim.app.config import load_scenario
from mtbsim.simulate.plant import Plant

__all__ = ["SteerEnv"]


class SteerEnv(gym.Env):
    """Heading tracking through the magnet's yaw (``mtbsim/Steer-v0``).

    Parameters
    ----------
    scenario : str or Path
        A closed-loop preset or TOML file (default: ``"paper-i"``).
    overrides : dict, optional
        Dotted scenario keys, e.g. ``{"simulation.duration": 1.0}``.
    """

    metadata = {"render_modes": ()}  # noqa: RUF012 (Gymnasium's class attribute)

    def __init__(self, scenario="paper-i", overrides: dict | None = None):
        overrides = {**(overrides or {}), "control.kind": "python",
                     "control.command": "magnet"}
        self.scenario = load_scenario(scenario, **overrides)
        self.plant = Plant(self.scenario)
        self.reward_weights = self.scenario.control.reward
        self.action_space = spaces.Box(-np.pi / 2, np.pi / 2, shape=(1,), dtype=np.float64)
        c, motor = self.scenario.control, self.scenario.arm.motor
        rate = 2.0 * c.supply_voltage / (motor.back_emf_constant * motor.gear_ratio)
        current = 2.0 * c.supply_voltage / motor.resistance
        high = np.array([np.pi, np.pi, np.pi, rate, current, np.pi])
        self.observation_space = spaces.Box(-high, high, dtype=np.float64)
        self._obs = None

    def _vector(self, obs: dict) -> np.ndarray:
        yaw, ref = obs["swimmer_yaw"], obs["heading_reference"]
        angles = np.array([ref - yaw, yaw, obs["magnet_pose"][2] - yaw, ref])
        wrapped = (angles + np.pi) % (2.0 * np.pi) - np.pi
        vec = np.array([wrapped[0], wrapped[1], wrapped[2], obs["joint_velocity"][2],
                        obs["motor_current"][2], wrapped[3]])
        return np.clip(vec, self.observation_space.low, self.observation_space.high)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._obs = self.plant.reset(seed=seed)
        return self._vector(self._obs), {"time": self._obs["time"]}

    def step(self, action):
        action = np.asarray(action, dtype=float).reshape(-1)
        if action.shape != (1,) or not np.isfinite(action[0]):
            raise ValueError(f"action must be one finite number, got {action!r}")
        delta = float(np.clip(action[0], -np.pi / 2, np.pi / 2))
        pos, yaw = self._obs["swimmer_position"], self._obs["swimmer_yaw"]
        self._obs, info = self.plant.step([pos[0], pos[1], yaw + delta])
        obs = self._obs
        w = self.reward_weights
        e_theta = obs["heading_reference"] - obs["swimmer_yaw"]
        e_xy = obs["swimmer_position"][:2] - obs["magnet_pose"][:2]
        cost = (w.heading * e_theta**2 + w.position * float(e_xy @ e_xy)) \
            * self.plant.period + w.energy * info["energy_J"]
        return self._vector(obs), -cost, False, self.plant.done, info


gym.register(id="mtbsim/Steer-v0", entry_point="mtbsim.gym:SteerEnv")
