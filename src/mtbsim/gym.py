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
(:class:`mtbsim.model.arm_params.Reward`). An episode ends (``terminated``) when the
cell leaves the camera's field of view, and is ``truncated`` at the scenario's
duration. Seeding only through ``reset(seed=...)`` (it seeds the thermal noise and
the camera's noise of a scenario that has them).

- ``mtbsim/PathFollow-v0``: the same action on a path (default: the ``path-square``
  preset, seen through its camera with a Kalman filter, thermal noise on); the
  observation's last entry is the estimated cross-track distance instead of the
  reference, the reward penalises the true cross-track distance, and the episode
  ends when the path is complete or the cell is lost.

``import mtbsim`` alone does not load Gymnasium; this module does.
"""

from mtbsim.app.extras import require

require("gym", "mtbsim.gym")

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mtbsim.app.config import load_scenario
from mtbsim.control.guidance import G_CROSS
from mtbsim.simulate.plant import Plant

__all__ = ["PathFollowEnv", "SteerEnv"]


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
        terminated = self._terminated()
        truncated = self.plant.done and not terminated
        return self._vector(self._obs), -self._cost(self._obs, info), terminated, \
            truncated, info

    def _cost(self, obs: dict, info: dict) -> float:
        w = self.reward_weights
        e_theta = obs["heading_reference"] - obs["swimmer_yaw"]
        e_xy = obs["swimmer_position"][:2] - obs["magnet_pose"][:2]
        return (w.heading * e_theta**2 + w.position * float(e_xy @ e_xy)) \
            * self.plant.period + w.energy * info["energy_J"]

    def _terminated(self) -> bool:
        return self.plant.lost


class PathFollowEnv(SteerEnv):
    """Path following through the magnet's yaw (``mtbsim/PathFollow-v0``).

    The scenario's reference is a path (default: the ``path-square`` preset, seen
    through its camera with a Kalman filter, thermal noise on). The agent sets the
    magnet's yaw relative to the cell's estimated yaw once per period. Observation
    ``[e_los, θ_sw, θ_3 − θ_sw, θ̇_3, I_3, e_ct]``: the heading error to the
    line-of-sight reference of the guidance (what the paper's cascade would be fed),
    the estimated yaw, the magnet's lead, its yaw rate and current, and the estimated
    cross-track distance (m). Reward per period ``-[(w_θ e_los² + w_p e_ct²) T + w_E E]``
    with the true cross-track distance; the episode ends (``terminated``) when the path
    is complete or the cell leaves the camera's field of view, and is ``truncated`` at
    the scenario's duration.
    """

    def __init__(self, scenario="path-square", overrides: dict | None = None):
        super().__init__(scenario, overrides)
        from mtbsim.model.guidance_params import PathReference

        if not isinstance(self.scenario.control.reference, PathReference):
            raise ValueError("control.reference.kind: PathFollow-v0 needs a path "
                             f"reference, got {self.scenario.control.reference.kind!r}")
        high = self.observation_space.high.copy()
        high[5] = 10.0 * self.scenario.control.reference.look_ahead + 1e-3
        self.observation_space = spaces.Box(-high, high, dtype=np.float64)

    def _vector(self, obs: dict) -> np.ndarray:
        vec = super()._vector(obs)
        vec[5] = self.plant.RS.guide[G_CROSS]  # the guidance's, on the estimate
        return np.clip(vec, self.observation_space.low, self.observation_space.high)

    def _cost(self, obs: dict, info: dict) -> float:
        w = self.reward_weights
        e_los = obs["heading_reference"] - obs["swimmer_yaw"]
        e_ct = self.plant.RS.monitor[G_CROSS]  # the truth's
        return (w.heading * e_los**2 + w.position * e_ct**2) * self.plant.period \
            + w.energy * info["energy_J"]

    def _terminated(self) -> bool:
        return self.plant.lost or self.plant.RS.acc[8] >= 0.0  # lost or path complete


gym.register(id="mtbsim/Steer-v0", entry_point="mtbsim.gym:SteerEnv")
gym.register(id="mtbsim/PathFollow-v0", entry_point="mtbsim.gym:PathFollowEnv")
