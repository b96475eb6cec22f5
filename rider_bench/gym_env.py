"""A Gymnasium environment over the benchmark's episode loop.

`RiderNavEnv` drives the same :class:`rider_bench.sim.episode.Episode` the benchmark uses, so the
worlds, sensors and failure checks are identical; only the interface differs. The reward is the
paper's eq. (2) (:mod:`rider_bench.rewards`) computed from the episode's privileged ground truth:

* r_goal  = decrease of ``route_remaining`` (metres left along the route) this step,
* r_align = max(-1, -|heading_error|) (heading vs the direction to the next waypoint),
* r_obs   = -sum 1/d over obstacles nearer than ``rewards.D_MIN``.

Optional terminal terms (``goal_bonus``, ``failure_penalty``) are not in the paper and are 0 by
default; a training script that sets them must say so.

Observation (a ``Dict``):

* ``image``: uint8 (48, 64, 4), RGB and depth scaled to 0-255 over ``DEPTH_RANGE_M``
  (``image_mode="separate"`` gives ``rgb`` uint8 (48, 64, 3) and ``depth`` float32 metres instead),
* ``elevation``: float32 (32, 32), robot-centric heights in metres (0 where unknown),
* ``state``: float32 (15,), :meth:`RobotState.vector` (noisy IMU / odometry, as measured),
* ``goal``: float32 (4,), next waypoint (x, y) then final goal (x, y) in the robot frame.

Action: ``Box([-1, 1]^2)``; ``a[0]`` maps linearly onto ``v_range`` (fractions of the task's
max speed, default the symmetric limits) and ``a[1]`` onto [-max_omega, max_omega].

Rates: by default a frame arrives on every control tick (obs_hz == control_hz). With a slower
``obs_hz`` the env repeats the last observation on ticks without a new frame, which is what a
memoryless policy sees when it runs faster than its sensors.

Routes: each reset drives the section's route, a random stretch of it (``segment_length``), or
with ``route_sampling="map"`` a fresh random route across the whole section (RIDER's collection
sampler, :mod:`rider_bench.privileged_routes`; privileged ground truth, for training only).

``import rider_bench.gym_env`` registers ``RiderBench/Urban-v0`` and ``RiderBench/Marsh-v0``
(``section="train"`` unless the caller passes another).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from rider_bench.planner import CAMERA_SHAPE, ELEVATION_SHAPE, STATE_DIM, Action, Observation, Task
from rider_bench.rewards import FINAL_WEIGHTS, reward_terms
from rider_bench.sim.sensors import SensorConfig
from rider_bench.trial import EpisodeConfig
from rider_bench.worlds.world import World

DEPTH_RANGE_M = SensorConfig().camera_range  # depth at this range (nothing hit) maps to 255
ELEVATION_LIMIT_M = 10.0  # elevation values are clipped to +-this (keeps the Box finite)
GOAL_LIMIT_M = 5000.0  # robot-frame coordinates are clipped to +-this
STATE_LIMIT = 1.0e4
IMAGE_MODES = ("rgbd", "separate")
# Reasons that end an episode by the agent's own doing (terminated); "timeout" is a time limit
# (truncated). The harness-only reasons never occur here because no planner is being timed.
TRUNCATING_REASONS = ("timeout",)
RESET_OPTION_KEYS = ("world", "section", "route_length", "segment_length", "route_sampling", "obs_hz",
                     "control_hz")
# "segment": the section's own route (or a random stretch of it); "map": a fresh random route across
# the whole section per reset, the sampler RIDER's collection uses (rider_bench.privileged_routes).
ROUTE_SAMPLING = ("segment", "map")
MAP_ROUTE_LENGTH_M = 50.0  # "map" without segment_length: RIDER's full-budget collection route length


def observation_space(image_mode: str = "rgbd") -> spaces.Dict:
    """The env's observation space; planners rebuilding a trained policy call this too."""
    if image_mode not in IMAGE_MODES:
        raise ValueError(f"image_mode must be one of {IMAGE_MODES}, got {image_mode!r}")
    rows, cols = CAMERA_SHAPE
    keys: dict[str, spaces.Space] = {}
    if image_mode == "rgbd":
        keys["image"] = spaces.Box(0, 255, (rows, cols, 4), np.uint8)
    else:
        keys["rgb"] = spaces.Box(0, 255, (rows, cols, 3), np.uint8)
        keys["depth"] = spaces.Box(0.0, np.inf, (rows, cols), np.float32)
    keys["elevation"] = spaces.Box(-ELEVATION_LIMIT_M, ELEVATION_LIMIT_M, ELEVATION_SHAPE, np.float32)
    keys["state"] = spaces.Box(-STATE_LIMIT, STATE_LIMIT, (STATE_DIM,), np.float32)
    keys["goal"] = spaces.Box(-GOAL_LIMIT_M, GOAL_LIMIT_M, (4,), np.float32)
    return spaces.Dict(keys)


def encode_observation(obs: Observation, image_mode: str = "rgbd") -> dict[str, np.ndarray]:
    """One sensor frame as the env's Dict observation (fresh arrays, never views of `obs`)."""
    out: dict[str, np.ndarray] = {}
    depth = np.nan_to_num(np.asarray(obs.depth, dtype=np.float32), nan=DEPTH_RANGE_M, posinf=DEPTH_RANGE_M)
    rgb = np.asarray(obs.rgb, dtype=np.uint8)
    if image_mode == "rgbd":
        depth_u8 = np.round(np.clip(depth / DEPTH_RANGE_M, 0.0, 1.0) * 255.0).astype(np.uint8)
        out["image"] = np.concatenate([rgb, depth_u8[..., None]], axis=-1)
    else:
        out["rgb"] = rgb.copy()
        out["depth"] = np.maximum(depth, 0.0)
    elevation = np.nan_to_num(np.asarray(obs.elevation, dtype=np.float32))
    out["elevation"] = np.clip(elevation, -ELEVATION_LIMIT_M, ELEVATION_LIMIT_M)
    state = np.nan_to_num(obs.state.vector().astype(np.float32))
    out["state"] = np.clip(state, -STATE_LIMIT, STATE_LIMIT)
    goal = np.concatenate([obs.waypoint, obs.goal]).astype(np.float32)
    out["goal"] = np.clip(np.nan_to_num(goal), -GOAL_LIMIT_M, GOAL_LIMIT_M)
    return out


def copy_observation(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {k: v.copy() for k, v in obs.items()}


@dataclass(frozen=True)
class ActionScaling:
    """Maps a normalised action in [-1, 1]^2 to a velocity command within the task's limits."""

    max_speed: float
    max_omega: float
    v_range: tuple[float, float] = (-1.0, 1.0)  # fractions of max_speed that a[0] = -1 and +1 give

    def command(self, action: np.ndarray) -> Action:
        a = np.clip(np.asarray(action, dtype=float).reshape(-1)[:2], -1.0, 1.0)
        lo, hi = self.v_range
        v = (lo + (a[0] + 1.0) * 0.5 * (hi - lo)) * self.max_speed
        return Action(v=float(v), omega=float(a[1] * self.max_omega))


def _load_world(world: str | World, section: str, route_length: float | None) -> World:
    if isinstance(world, World):
        return world.stretch(0.0, route_length) if route_length is not None else world
    from rider_bench.worlds.generate import load_world

    return load_world(world, section=section, route_length=route_length)


class RiderNavEnv(gym.Env):
    """Goal-directed navigation on a rider-bench route, one control period per step.

    Args:
        world: world name ("urban", "marsh"), a spec path, or a ready :class:`World`.
        section: "train" or "eval" section of the world spec.
        route_length: cut the route after this many metres (``World.truncated``).
        segment_length: metres of route per episode. With ``route_sampling="segment"``, if set,
            each reset drives a random ~this-metre stretch of the route (``World.random_stretch``:
            a start anywhere along it, facing along it); unset, the whole route.
            With ``"map"``, the scale of each random route (goal 0.6-1.15 x this away in a
            straight line; ``MAP_ROUTE_LENGTH_M`` when unset).
        route_sampling: "segment" (default: the section's own route, as above) or "map": each
            reset drives a fresh random route across the whole section
            (:class:`rider_bench.privileged_routes.RouteSampler`, RIDER's collection sampler: a
            start on free ground anywhere, the privileged A* path to the goal). Training only:
            the routes come from ground truth.
        obs_hz, control_hz: rates (default: those of `config`).
        config: the episode configuration (failures, limits, time limit).
        reward_weights: (lambda_1, lambda_2, lambda_3) of eq. (2); default the final stage.
        image_mode: "rgbd" (one 4-channel image) or "separate" (rgb and depth keys).
        v_range: fractions of max speed that action -1 and +1 map to.
        goal_bonus, failure_penalty: optional terminal rewards (not in the paper; default 0).
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        world: str | World = "urban",
        section: str = "train",
        route_length: float | None = None,
        segment_length: float | None = None,
        route_sampling: str = "segment",
        obs_hz: float | None = None,
        control_hz: float | None = None,
        config: EpisodeConfig | None = None,
        reward_weights: tuple[float, float, float] = FINAL_WEIGHTS,
        image_mode: str = "rgbd",
        v_range: tuple[float, float] = (-1.0, 1.0),
        goal_bonus: float = 0.0,
        failure_penalty: float = 0.0,
    ) -> None:
        super().__init__()
        _check_route_sampling(route_sampling)
        self.observation_space = observation_space(image_mode)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.image_mode = image_mode
        self.reward_weights = tuple(float(w) for w in reward_weights)
        self.v_range = (float(v_range[0]), float(v_range[1]))
        self.goal_bonus = float(goal_bonus)
        self.failure_penalty = float(failure_penalty)
        self._base_config = config if config is not None else EpisodeConfig()
        self._settings: dict[str, Any] = {
            "world": world, "section": section, "route_length": route_length,
            "segment_length": segment_length, "route_sampling": route_sampling,
            "obs_hz": obs_hz, "control_hz": control_hz,
        }
        self._world: World | None = None  # loaded lazily, reloaded when a reset option changes it
        self._episode: Any = None
        self._episode_for_world: tuple[World, EpisodeConfig] | None = None  # what the episode was built for
        self._task: Task | None = None
        self._last_obs: dict[str, np.ndarray] | None = None
        self._prev_remaining = 0.0
        self._scaling: ActionScaling | None = None
        self._sampler: Any = None  # RouteSampler for "map", built once per world and route length

    # -- configuration -------------------------------------------------------------------------
    @property
    def config(self) -> EpisodeConfig:
        s = self._settings
        cfg = self._base_config
        if s["obs_hz"] is not None:
            cfg = replace(cfg, obs_hz=float(s["obs_hz"]))
        if s["control_hz"] is not None:
            cfg = replace(cfg, control_hz=float(s["control_hz"]))
        return cfg

    @property
    def task(self) -> Task | None:
        return self._task

    @property
    def world(self) -> World:
        if self._world is None:
            s = self._settings
            self._world = _load_world(s["world"], s["section"], s["route_length"])
        return self._world

    def _apply_options(self, options: dict[str, Any] | None) -> None:
        if not options:
            return
        unknown = sorted(set(options) - set(RESET_OPTION_KEYS))
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; known: {list(RESET_OPTION_KEYS)}")
        if "route_sampling" in options:
            _check_route_sampling(options["route_sampling"])
        world_keys = ("world", "section", "route_length")
        if any(k in options and options[k] != self._settings[k] for k in world_keys):
            self._world = None
        self._settings.update(options)

    # -- gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._apply_options(options)
        base = self.world
        episode = self._episode_for(base)
        trial_seed = int(self.np_random.integers(0, 2**31 - 1))
        # The scene (terrain, obstacles) is the same for every route, so the episode's PyBullet
        # world is kept and only the route it reads at reset is swapped.
        episode.world = self._route_world(base)
        task, first = episode.reset(seed=trial_seed)
        start = episode.privileged()
        self._task = task
        self._scaling = ActionScaling(task.max_speed, task.max_omega, self.v_range)
        self._last_obs = encode_observation(first, self.image_mode)
        self._prev_remaining = float(start.route_remaining)
        info = {"trial_seed": trial_seed, "route_length": float(episode.world.route_length),
                "route_remaining": self._prev_remaining}
        return copy_observation(self._last_obs), info

    def _route_world(self, base: World) -> World:
        """`base` with this episode's route, drawn from the env's generator (after the trial seed)."""
        length = self._settings["segment_length"]
        if self._settings["route_sampling"] == "map":
            return self._sampler_for(base, MAP_ROUTE_LENGTH_M if length is None else float(length)).sample(
                self.np_random)
        return base if length is None else base.random_stretch(float(length), self.np_random)

    def _sampler_for(self, world: World, route_length: float) -> Any:
        """The route sampler for `world`, built once (its planning grid takes about a second)."""
        from rider_bench.privileged_routes import RouteSampler

        s = self._sampler
        if s is None or s.world is not world or s.route_length != route_length:
            self._sampler = RouteSampler(world, route_length, self.np_random)
        return self._sampler

    def _episode_for(self, world: World) -> Any:
        """The episode for `world`, built once (building a PyBullet scene takes seconds)."""
        from rider_bench.sim.episode import Episode

        built = self._episode_for_world
        if self._episode is None or built is None or built[0] is not world or built[1] != self.config:
            self.close()
            self._episode = Episode(world, self.config)
            self._episode_for_world = (world, self.config)
        return self._episode

    def step(self, action: np.ndarray):
        if self._episode is None or self._scaling is None or self._last_obs is None:
            raise RuntimeError("call reset() before step()")
        outcome = self._episode.step(self._scaling.command(action))
        if outcome.obs is not None:
            self._last_obs = encode_observation(outcome.obs, self.image_mode)
        priv = outcome.privileged
        remaining = float(priv.route_remaining)
        terms = reward_terms(self._prev_remaining, remaining, float(priv.heading_error),
                             np.asarray(priv.obstacle_distances, dtype=float))
        self._prev_remaining = remaining
        reward = terms.total(self.reward_weights)  # type: ignore[arg-type]
        terminated = truncated = False
        reason = outcome.reason if outcome.done else None
        if outcome.done:
            if reason in TRUNCATING_REASONS:
                truncated = True
            else:
                terminated = True
                reward += self.goal_bonus if reason == "goal" else -self.failure_penalty
        info = {
            "reason": reason,
            "is_success": reason == "goal",
            "route_remaining": remaining,
            "r_goal": terms.goal, "r_align": terms.align, "r_obs": terms.obstacle,
            "new_frame": outcome.obs is not None,
        }
        return copy_observation(self._last_obs), float(reward), terminated, truncated, info

    def close(self) -> None:
        if self._episode is not None:
            self._episode.close()
            self._episode = None


def _check_route_sampling(value: str) -> None:
    if value not in ROUTE_SAMPLING:
        raise ValueError(f"route_sampling must be one of {ROUTE_SAMPLING}, got {value!r}")


ENV_IDS = {"RiderBench/Urban-v0": "urban", "RiderBench/Marsh-v0": "marsh"}


def register_envs() -> None:
    """Register the two worlds with Gymnasium (idempotent)."""
    for env_id, world in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="rider_bench.gym_env:RiderNavEnv",
                         kwargs={"world": world, "section": "train"})


register_envs()
