"""Gymnasium environments on the mtbsim plant (``import mtbsim.gym`` registers them).

- ``mtbsim/Steer-v0``: heading tracking. The agent sets the magnet's yaw relative to
  the cell's observed yaw once per controller period; the arm keeps the magnet over
  the cell (the paper's x/y PID) and the yaw cascade's inner loops track the yaw.

Spaces (float32): the action ``a`` in ``[-1, 1]`` sets the magnet's yaw relative to
the cell's, ``Δψ = a π/2`` rad (:attr:`SteerEnv.action_scale`; ``info`` holds the
offset applied, ``magnet_yaw_offset_rad``, and the scale, ``action_scale_rad``). The
observation, in SI, is ``[e_θ, θ_sw, θ_3 − θ_sw, θ̇_3, I_3, θ_ref]`` (rad, rad, rad,
rad/s, A, rad), the angles wrapped to ``[-π, π]``, the yaw rate and current within
their physical bounds (twice the no-load speed ``V/G_b`` and twice ``V/R``: the
supply plus the back-EMF at no-load speed). The entries are not normalised: their
typical magnitudes are :attr:`SteerEnv.observation_scale`, ``[0.1 rad, π rad, 0.5
rad, 1 rad/s, 10 A, π rad]`` (divide by it for entries of order one, e.g. with
``gymnasium.wrappers.TransformObservation``, or let SB3's ``VecNormalize`` do it).
The reward of each period is ``-[(w_θ e_θ² + w_p |e_xy|²) T + w_E max(E, 0)]`` with
the weights of ``control.reward`` (:class:`mtbsim.model.arm_params.Reward`), each
term in ``info`` (``cost_heading``, ``cost_position``, ``cost_energy``). The weights
make the task dominate: on paper-i a uniformly random action's energy term is at most
about a fifth of its heading term (~360 W with the lead as a stop, the yaw motor at
stall; ~0.04 W with the default command limit), the zero action's under 0.1 %. The energy
term is clipped at zero, so the reward never turns positive while a motor
regenerates. An episode ends (``terminated``) when the cell leaves the camera's field
of view, and is ``truncated`` at the scenario's duration.

A scenario with a ``[population]`` gives the environment of its tracked cell
(``control.track``, an index): that cell's drawn moment, tail rate, size and start
pose. The cells do not interact, so the others would not change what it observes;
they are not stepped.

``cell_model="phase-averaged"`` gives the fast plant (:data:`FAST_PLANT`: the
phase-averaged cell, the PWM's mean voltage, the inner loops at the swimmer step,
its loop compiled without reference counting), about ten times cheaper per step
(docs/performance.md). ``vary={key: distribution}`` (the syntax of a
study's inputs and ``[population.vary]``) draws the magnet (``arm.magnet*``), the cell
(``swimmer.*``, ``size_factor``) and the noise (``fluid.*``, ``sensing.*``) of each
episode at ``reset``, after the initial yaw and the noise seed, from the same seeded
stream; the draws are in the reset's ``info["varied"]``.

``reset(seed=...)`` seeds everything random: the cell's initial yaw, drawn uniformly
within ``±yaw_spread`` (default π/6) of the scenario's, and the thermal noise (on in
Steer-v0 by default) and the camera's noise of a scenario that has them; a seeded
rollout of the same actions is bit-identical.

- ``mtbsim/PathFollow-v0``: the same action on a path (default: the ``path-square``
  preset, seen through its camera with a Kalman filter, thermal noise on); the
  observation's last entry is the estimated cross-track distance (m; scale: the
  guidance's look-ahead distance) instead of the reference, the reward penalises the
  true cross-track distance, and the episode ends when the path is complete or the
  cell is lost.

Both take ``render_mode`` (None, or "rgb_array": :meth:`SteerEnv.render` returns a
top view of the cell, its heading, the magnet's yaw and the reference as an RGB array,
which SB3's ``make_vec_env`` asks for; ``mtbsim animate`` draws saved runs) and
pickle as a fresh environment of the same arguments (what vector
environments in spawned processes need; call ``reset`` after unpickling). The first
environment of a fresh install compiles the closed-loop kernels (minutes): a warning
through :mod:`logging` (logger ``mtbsim``) says so.

``gymnasium.make_vec(id, num_envs=N)`` gives both as vector environments that step
``N`` plants in one call on threads (:mod:`mtbsim.gym_vector`).

``import mtbsim`` alone does not load Gymnasium; this module does (the ``gym`` extra).
"""

import logging
import math
from pathlib import Path

from mtbsim.app.config.extras import require

require("gym", "mtbsim.gym")

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

from mtbsim.app.config.loading import load_scenario
from mtbsim.app.run.plant import Plant
from mtbsim.simulate.plant_batch import (
    R_ENERGY,
    R_ORIENTATION,
    R_POSITION,
    R_TIME,
    R_YAW,
    PlantBatch,
    agent_outcomes,
)

__all__ = ["FAST_PLANT", "PathFollowEnv", "SteerEnv"]

FAST_PLANT = {"swimmer.model": "phase-averaged", "control.pwm_mode": "averaged"}
"""The keys of ``cell_model="phase-averaged"`` (with ``control.sample_time`` set to the
scenario's ``simulation.dt``): the cell's flagellar wobble, the PWM's switching
ripple and the 20 kHz inner-loop sampling, which an agent acting at 100 Hz does not
see, are averaged out. On paper-i the heading error rms is 0.00636 rad against the
resolved 0.00678 and the yaw drive spends 0.9 mJ instead of 0.84 J in 4 s (the
wobble the inner loop no longer chases; docs/performance.md)."""


class SteerEnv(gym.Env):
    """Heading tracking through the magnet's yaw (``mtbsim/Steer-v0``).

    Parameters
    ----------
    scenario : str or Path
        A closed-loop preset or TOML file (default: ``"paper-i"``).
    overrides : dict, optional
        Dotted scenario keys, e.g. ``{"simulation.duration": 1.0}``; on top of
        :attr:`default_overrides`.
    render_mode : None or "rgb_array"
        Gymnasium's argument: "rgb_array" makes :meth:`render` return an image.
    yaw_spread : float
        Half-width of the uniform draw of the cell's initial yaw around the
        scenario's at each ``reset``, rad (0: always the scenario's).
    cell_model : str
        "resolved" (default: the scenario as it is) or "phase-averaged": the fast plant
        of :data:`FAST_PLANT` (the phase-averaged cell, the PWM's mean voltage, the
        inner loops sampled at the swimmer step ``simulation.dt``), several times
        cheaper per step; ``overrides`` still override its keys.

    Attributes
    ----------
    observation_scale : numpy.ndarray
        Typical magnitude of each observation entry, in its unit (estimates: heading
        error 0.1 rad, the angles π, the magnet's lead 0.5 rad, its yaw rate 1 rad/s,
        the yaw motor's current 10 A; PathFollow's cross-track entry: the look-ahead
        distance, m).
    """

    metadata = {"render_modes": ["rgb_array"]}  # noqa: RUF012 (Gymnasium's attribute)
    _path = False
    """Whether the observation's last entry, the distance of the reward and the end are
    the path's (PathFollow-v0; :func:`~mtbsim.simulate.plant_batch.agent_outcomes`)."""
    action_scale = np.pi / 2
    """The magnet's yaw offset, rad, of the action 1 (the action ``a`` in [-1, 1] sets
    the offset ``a π/2``)."""
    default_overrides = {"noise.thermal": True}  # noqa: RUF012
    """Steer-v0 on paper-i with thermal noise, so that seeds differ."""

    def __init__(self, scenario: str | Path = "paper-i", overrides: dict | None = None,
                 render_mode: str | None = None, yaw_spread: float = np.pi / 6,
                 cell_model: str = "resolved", vary: dict | None = None):
        if cell_model not in ("resolved", "phase-averaged"):
            raise ValueError(f"cell_model {cell_model!r}: expected 'resolved' or "
                             "'phase-averaged'")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: expected None or 'rgb_array' "
                             "(mtbsim animate draws saved runs)")
        if not 0.0 <= yaw_spread <= np.pi:
            raise ValueError(f"yaw_spread {yaw_spread!r}: expected 0 to pi rad")
        self._arguments = (scenario, overrides, render_mode, yaw_spread, cell_model, vary)
        self.render_mode = render_mode
        self.yaw_spread = float(yaw_spread)
        merged = {**self.default_overrides, **(overrides or {})}
        if cell_model == "phase-averaged":  # the fast plant
            dt = load_scenario(scenario, **merged).simulation.dt
            merged = {**FAST_PLANT, "control.sample_time": dt, **merged}
        self.scenario, size = _single_cell(scenario, merged)
        self._source, self._size = (scenario, merged), size
        self.vary = _vary_inputs(self.scenario, vary or {})
        _warn_if_cold()
        self.plant = Plant(self.scenario, size_factor=size)
        self._batch = None  # the plant in a batch of one (PlantBatch), from reset
        self._delta = np.zeros(1)
        self.reward_weights = w = self.scenario.control.reward
        self._weights = np.array([w.heading, w.position, w.energy])
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.plant.period)}
        c, motor = self.scenario.control, self.scenario.arm.motor
        rate = 2.0 * c.supply_voltage / (motor.back_emf_constant * motor.gear_ratio)
        current = 2.0 * c.supply_voltage / motor.resistance
        high = np.array([np.pi, np.pi, np.pi, rate, current, np.pi], dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.observation_scale = np.array([0.1, np.pi, 0.5, 1.0, 10.0, np.pi])
        self._low, self._high = self.observation_space.low, self.observation_space.high

    def __reduce__(self):
        """Pickle as the arguments: unpickling builds a fresh environment."""
        return type(self), self._arguments

    def reset(self, *, seed: int | None = None,
              options: dict | None = None) -> tuple[NDArray[np.float32], dict]:
        info = self._restart(seed)
        self._batch = PlantBatch([self.plant])
        rows = self._batch.rows
        self._batch.read(0)
        return self._outcomes(rows[0:1])[0][0], info

    def _restart(self, seed: int | None) -> dict:
        """:meth:`reset` up to the plant's reset, and its ``info``: the plant's arrays
        are new, so the batch that steps it must take them again (its ``refresh``);
        this environment's own batch is dropped until :meth:`reset` makes it again."""
        super().reset(seed=seed)
        self._batch = None
        initial = self.scenario.initial
        yaw = initial.yaw + self.np_random.uniform(-self.yaw_spread, self.yaw_spread)
        noise_seed = int(self.np_random.integers(2**31 - 1))
        info = {}
        scenario = self.scenario
        if self.vary:  # the rig of this episode, drawn after the yaw and the seed
            drawn = {inp.key: inp.value(float(u))
                     for inp, u in zip(self.vary, self.np_random.random(len(self.vary)),
                                       strict=True)}
            scenario, size = self._drawn_scenario(drawn)
            self.plant.size_factor = size
            info["varied"] = drawn
        self.plant.scenario = scenario.with_overrides(**{"initial.yaw": float(yaw)})
        self.plant.reset(seed=noise_seed)
        return {"time": self.plant.time, **info}

    def _drawn_scenario(self, drawn: dict) -> tuple:
        """The scenario and cell size factor of the values ``drawn`` for ``vary``'s keys
        (SI), on top of the environment's scenario; ConfigError naming ``vary`` where a
        draw makes an invalid scenario (a cell below the wall, ...)."""
        from mtbsim.app.config.errors import ConfigError

        source, merged = self._source
        size = self._size * drawn.get(VARY_SIZE, 1.0)
        keys = {k: v for k, v in drawn.items() if k != VARY_SIZE}
        try:
            scenario, _ = _single_cell(source, {**merged, **_dotted(self.scenario, keys)})
        except ConfigError as exc:
            raise ConfigError(f"vary: the draw {drawn} makes an invalid scenario: "
                              f"{exc}") from None
        return scenario, size

    def step(self, action: ArrayLike) -> tuple[NDArray[np.float32], float, bool, bool, dict]:
        action = np.asarray(action, dtype=float).reshape(-1)
        if action.shape != (1,) or not math.isfinite(action[0]):
            raise ValueError(f"action must be one finite number, got {action!r}")
        if self._batch is None:
            raise RuntimeError("call reset() before step()")
        delta = self._delta
        delta[0] = min(max(float(action[0]), -1.0), 1.0) * self.action_scale
        self._batch.step(_FIRST, delta)
        self._batch.count_period(_FIRST)
        rows = self._batch.rows
        obs, reward, terms, terminated, truncated = self._outcomes(rows)
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), \
            self._step_info(rows[0], float(delta[0]), terms[:, 0])

    def _outcomes(self, rows: np.ndarray) -> tuple:
        """Observations (n, 6), rewards (n,), cost terms (3, n), terminated and
        truncated (n,) of read rows ``rows`` (:class:`~mtbsim.simulate.plant_batch.
        PlantBatch`'s) after a period, by one compiled function for one environment
        or many (:func:`~mtbsim.simulate.plant_batch.agent_outcomes`)."""
        n = rows.shape[0]
        obs = np.empty((n, 6), dtype=np.float32)
        terms, reward, ended = np.empty((3, n)), np.empty(n), np.empty((2, n), dtype=bool)
        agent_outcomes(rows, self._path, self._low, self._high, self._weights,
                       self.plant.period, obs, terms, reward, ended)
        return obs, reward, terms, ended[0], ended[1]

    def _step_info(self, row: np.ndarray, delta: float, terms: np.ndarray) -> dict:
        """A step's ``info`` from its read row, yaw offset and cost terms."""
        return {"time": float(row[R_TIME]),
                "swimmer_position": row[R_POSITION:R_POSITION + 3].copy(),
                "swimmer_orientation": row[R_ORIENTATION:R_ORIENTATION + 4].copy(),
                "swimmer_yaw": float(row[R_YAW]), "clipped_commands": self.plant.clipped,
                "energy_J": float(row[R_ENERGY]), "magnet_yaw_offset_rad": delta,
                "action_scale_rad": self.action_scale, "cost_heading": float(terms[0]),
                "cost_position": float(terms[1]), "cost_energy": float(terms[2])}

    def render(self) -> NDArray[np.uint8] | None:
        """With ``render_mode="rgb_array"``: a top view (:data:`RENDER_SIZE` pixels
        square, :data:`RENDER_SPAN` m across, centred on the magnet) of the cell (white
        dot and heading), the magnet's yaw (red), the heading reference (green) and the
        path of PathFollow (grey), as an RGB array; None otherwise."""
        if self.render_mode != "rgb_array":
            return None
        plant = self.plant
        image = np.zeros((RENDER_SIZE, RENDER_SIZE, 3), dtype=np.uint8)
        centre = plant.spec.centre
        cell = plant.loop.y[0:2] - centre[0:2]
        reach = 0.35 * RENDER_SPAN
        _line(image, np.zeros(2), reach, float(plant.loop.joints[2, 0]), (220, 40, 40))
        _line(image, cell, reach, plant.reference(), (40, 200, 40))
        _line(image, cell, 0.5 * reach, float(plant.loop.yaw[0]), (255, 255, 255))
        _dot(image, cell, (255, 255, 255))
        return image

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

    default_overrides = {}  # noqa: RUF012  (path-square has its noise)
    _path = True

    def __init__(self, scenario: str | Path = "path-square", overrides: dict | None = None,
                 render_mode: str | None = None, yaw_spread: float = np.pi / 6,
                 cell_model: str = "resolved", vary: dict | None = None):
        super().__init__(scenario, overrides, render_mode, yaw_spread, cell_model, vary)
        from mtbsim.model.guidance_params import PathReference

        if not isinstance(self.scenario.control.reference, PathReference):
            raise ValueError("control.reference.kind: PathFollow-v0 needs a path "
                             f"reference, got {self.scenario.control.reference.kind!r}")
        high = self.observation_space.high.copy()
        look_ahead = self.scenario.control.reference.look_ahead
        high[5] = np.float32(10.0 * look_ahead + 1e-3)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.observation_scale[5] = look_ahead

_FIRST = np.zeros(1, dtype=np.int64)
"""The single environment's plant in its batch of one."""

VARY_SIZE = "size_factor"
"""The ``vary`` key that scales the whole cell (as a population's ``size_factor``)."""

VARY_PREFIXES = ("arm.magnet", "swimmer.", "fluid.", "sensing.")
"""The scenario keys ``vary`` may draw: the magnet (``arm.magnet.remanence``,
``arm.magnet.dimension[i]``, ``arm.magnet_height``), the cell (``swimmer.*``, and
:data:`VARY_SIZE`) and the noise (``fluid.temperature`` for the thermal noise,
``sensing.position_noise``, ``sensing.orientation_noise``, ``sensing.latency``, ...)."""


def _vary_inputs(scenario, vary: dict) -> tuple:
    """The distributions of ``vary`` (``{key: {distribution = ..., ...}}``, the syntax
    of a study's inputs and ``[population.vary]``), checked: ConfigError naming the
    key."""
    from mtbsim.app.config.errors import ConfigError
    from mtbsim.app.config.inputs import distribution_input

    if not isinstance(vary, dict):
        raise ConfigError(f"vary: expected a table of distributions, got {vary!r}")
    out = []
    for key, spec in vary.items():
        if key != VARY_SIZE and not key.startswith(VARY_PREFIXES):
            raise ConfigError(f"vary.{key}: not a key of the magnet, the cell or the noise "
                              f"(keys under {', '.join(VARY_PREFIXES)} or {VARY_SIZE})")
        base = (1.0, "1") if key == VARY_SIZE else None
        try:
            out.append(distribution_input(scenario, key, spec, f"vary.{key}", base))
        except ConfigError as exc:
            raise ConfigError(str(exc).replace("inputs.", "vary.", 1)) from None
    return tuple(out)


def _dotted(scenario, values: dict) -> dict:
    """Dotted overrides of drawn values (SI): a vector component ``key[i]`` becomes the
    scenario's vector with its drawn components set."""
    from mtbsim.app.config.inputs import lookup

    out = {}
    for key, value in values.items():
        if key.endswith("]"):
            name, index = key[:-1].split("[")
            vector = list(out.get(name, lookup(scenario, name)))
            vector[int(index)] = value
            out[name] = vector
        else:
            out[key] = value
    return out


RENDER_SIZE = 128
"""Side of :meth:`SteerEnv.render`'s image, pixels."""
RENDER_SPAN = 200e-6
"""Width of the lab that :meth:`SteerEnv.render` shows, m."""


def _pixel(point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of lab offsets ``point`` (2, n) from the magnet, m (x right,
    y up), clipped to the image."""
    scale = RENDER_SIZE / RENDER_SPAN
    col = np.clip(np.round(RENDER_SIZE / 2 + point[0] * scale), 0, RENDER_SIZE - 1)
    row = np.clip(np.round(RENDER_SIZE / 2 - point[1] * scale), 0, RENDER_SIZE - 1)
    return row.astype(int), col.astype(int)


def _line(image: np.ndarray, start: np.ndarray, length: float, angle: float,
          colour: tuple) -> None:
    """Draw a segment from ``start`` (m) of ``length`` (m) at ``angle`` (rad)."""
    t = np.linspace(0.0, length, 2 * RENDER_SIZE)
    points = np.stack([start[0] + t * math.cos(angle), start[1] + t * math.sin(angle)])
    image[_pixel(points)] = colour


def _dot(image: np.ndarray, point: np.ndarray, colour: tuple) -> None:
    """Draw a 3-pixel square at ``point`` (m)."""
    row, col = _pixel(point.reshape(2, 1))
    image[max(row[0] - 1, 0):row[0] + 2, max(col[0] - 1, 0):col[0] + 2] = colour


def _single_cell(scenario, overrides: dict):
    """The environment's scenario (commanded from Python at the "magnet" level) and
    its cell's size factor: a scenario with a ``[population]`` gives its tracked cell
    (``mtbsim.app.run.population.tracked_cell``)."""
    python = {"control.kind": "python", "control.command": "magnet"}
    loaded = load_scenario(scenario, **overrides)
    if loaded.population is None:
        return load_scenario(scenario, **overrides, **python), 1.0
    from mtbsim.app.run.population import tracked_cell

    single, size = tracked_cell(loaded)
    return single.with_overrides(**python), size  # validated as a python-kind loop


def _warn_if_cold() -> None:
    """Warn (logging) when the closed-loop kernels are not yet in numba's cache."""
    from mtbsim.app.run.kernels import COMPILE_SECONDS, is_cold

    if is_cold("closed-loop"):
        logging.getLogger("mtbsim").warning(
            "mtbsim: compiling the kernels (once per machine, about %d s on an idle 2-core "
            "machine); the first step waits for it", COMPILE_SECONDS["closed-loop"])


gym.register(id="mtbsim/Steer-v0", entry_point="mtbsim.gym:SteerEnv",
             vector_entry_point="mtbsim.gym_vector:SteerVectorEnv")
gym.register(id="mtbsim/PathFollow-v0", entry_point="mtbsim.gym:PathFollowEnv",
             vector_entry_point="mtbsim.gym_vector:PathFollowVectorEnv")
