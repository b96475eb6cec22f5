"""Experience for RIDER: collection with the simulator, and the replay buffer of sequences.

Collection drives `rider_bench.sim.episode.Episode` on random routes across the whole urban
`train` section (`routes.py`), recording every frame's sensor arrays, the (clamped, normalised) command that
followed it, and privileged labels for the heads (ground truth, used for training only).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Protocol

import numpy as np
import torch

from rider_bench.planner import Action, Observation, Task
from rider_bench.rewards import reward_terms
from rider_bench.sim.danger import (
    footprint_distances,
    sectors_of_sweeps,
    sweep_angles,
    sweep_clearance,
    time_to_collision,
)
from rider_bench.trial import EpisodeConfig
from rider_bench.worlds.world import World

from .behavior import normalise_action, scale_action
from .config import RiderConfig
from .features import frame_arrays
from .heads import FRONT_SECTORS, N_SECTORS, OBSTACLE_REWARD_FLOOR
from .losses import SequenceBatch

FAILURE_STATES = ("collision", "flip", "water")  # reasons that make the state itself a failure
DANGER_CLEARANCE = 2.0  # metres of footprint sweep ahead under which a frame counts as an approach
FRAME_KEYS = ("rgb", "depth", "elevation", "known", "state", "waypoint")
LABEL_KEYS = ("action", "motion", "motion_mask", "clearance", "obstacle", "failure", "contact", "ttc",
              "speed", "probe_action", "probe_ttc")
# Labels that episodes recorded before them lack; a batch carries one only when all its windows have it.
OPTIONAL_LABEL_KEYS = ("sweeps",)  # (T, 24) footprint sweep clearances, metres (`sweep_head`)
# Recorded beside the labels, never fed to a network: (T, 3) the true pose (x, y, yaw) of each
# frame, so offline studies can relabel a frame (benchmarks/rider_sweep_head_fit.py --d-min-body).
POSE_KEY = "pose"


@dataclass
class EpisodeRecord:
    """One collected episode: arrays with a leading time axis T, plus a summary."""

    arrays: dict[str, np.ndarray]
    reason: str  # how it ended (a trial.REASONS entry, or "cut" when the step budget ran out)
    reward: float  # eq. (2) summed over the episode, with the weights current at collection
    progress: float  # metres of route progress
    policy: str  # "seed" or "actor"

    @property
    def length(self) -> int:
        return int(self.arrays["action"].shape[0]) if self.arrays else 0

    @cached_property
    def danger_frames(self) -> np.ndarray:
        """Frames with an obstacle within DANGER_CLEARANCE of the footprint ahead (the three
        front sectors): what the replay over-samples. Chosen by what the frame shows, not by how
        the episode ended, so the continuation head's P(fail | state) is not inflated."""
        if not self.arrays:
            return np.zeros(0, dtype=np.int64)
        front = self.arrays["clearance"][:, FRONT_SECTORS].min(axis=1)
        return np.flatnonzero(front < DANGER_CLEARANCE)


class CollectionPolicy(Protocol):
    name: str

    def reset(self, task: Task) -> None: ...

    def act(self, obs: Observation) -> Action: ...


class NoisyWaypointPolicy:
    """The seed controller: steer at the next waypoint at a per-episode cruise speed, with
    Ornstein-Uhlenbeck noise on both commands so the model sees varied actions and some
    near-misses and collisions."""

    name = "seed"

    def __init__(self, rng: np.random.Generator, noise: float = 0.5) -> None:
        self.rng = rng
        self.noise = noise
        self._ou = np.zeros(2)
        self._cruise = 2.0
        self._task: Task | None = None

    def reset(self, task: Task) -> None:
        self._task = task
        self._ou = np.zeros(2)
        self._cruise = float(self.rng.uniform(0.8, 1.0) * task.max_speed)

    def act(self, obs: Observation) -> Action:
        assert self._task is not None
        bearing = float(np.arctan2(obs.waypoint[1], obs.waypoint[0]))
        self._ou = 0.85 * self._ou + self.noise * np.sqrt(1 - 0.85**2) * self.rng.standard_normal(2)
        v = self._cruise * max(np.cos(bearing), 0.2) + self._ou[0] * self._task.max_speed * 0.5
        omega = 1.5 * bearing + self._ou[1] * self._task.max_omega
        return Action(float(np.clip(v, 0.0, self._task.max_speed)),
                      float(np.clip(omega, -self._task.max_omega, self._task.max_omega)))


class NoisyExpertPolicy:
    """The privileged expert (A* on the true map + pursuit, `rider_bench.methods.expert`) with
    Ornstein-Uhlenbeck noise on its commands: seed data that drives around small obstacles, so
    the model sees close passes that end well as well as the seed controller's collisions.
    Used for collection only; RIDER never sees the expert's map."""

    name = "expert"

    def __init__(self, world: World, rng: np.random.Generator, noise: float = 0.25) -> None:
        from rider_bench.methods.expert import ExpertPlanner

        self.world = world  # the expert plans on this world's true map
        self.expert = ExpertPlanner()
        self.rng = rng
        self.noise = noise
        self._ou = np.zeros(2)
        self._task: Task | None = None

    def reset(self, task: Task) -> None:
        self._task = task
        self._ou = np.zeros(2)
        self.expert.reset_with_world(task, self.world)

    def act(self, obs: Observation) -> Action:
        assert self._task is not None
        base = self.expert.act(obs)
        self._ou = 0.85 * self._ou + self.noise * np.sqrt(1 - 0.85**2) * self.rng.standard_normal(2)
        v = base.v + self._ou[0] * self._task.max_speed * 0.5
        omega = base.omega + self._ou[1] * self._task.max_omega
        return Action(float(np.clip(v, -0.5, self._task.max_speed)),
                      float(np.clip(omega, -self._task.max_omega, self._task.max_omega)))


class NearMissPolicy:
    """Drives at an obstacle near the route and, at a random gap from the bumper, brakes, swerves
    or (one time in four) does not react, then picks the next obstacle ahead: approaches that end
    well and ones that end in contact, the data D_v needs to foresee a collision. With
    `aim_offset` > 0 each approach aims up to that far beside the obstacle (uniform, either
    side; the aim point is taken afresh each step, so close in the robot curves round to the
    obstacle's side), so the front corner or the flank meets it, out of the camera's view.
    Privileged (reads the true obstacles, like the expert); collection only."""

    name = "near_miss"

    REACTIONS = ("brake", "swerve_left", "swerve_right", "none")

    def __init__(self, obstacles, rng: np.random.Generator, reactions: tuple[str, ...] = REACTIONS,
                 aim_offset: float = 0.0) -> None:
        self.obstacles = obstacles  # rider_bench.sim.obstacles.ObstacleSet of the episode's world
        self.rng = rng
        self.reactions = reactions
        self.aim_offset = aim_offset
        self.follow = NoisyWaypointPolicy(rng, noise=0.3)
        self._task: Task | None = None

    def reset(self, task: Task) -> None:
        self._task = task
        self.follow.reset(task)
        x, y = task.start_pose[:2]
        idx = self.obstacles.near(float(x), float(y), 18.0)
        self._target = int(self.rng.choice(idx)) if idx.size else -1
        self._new_approach()

    def _new_approach(self) -> None:
        assert self._task is not None
        self._trigger = float(self.rng.uniform(0.2, 3.0))  # metres from the body to the obstacle
        self._reaction = str(self.rng.choice(list(self.reactions)))
        self._speed = float(self.rng.uniform(0.5, 1.0) * self._task.max_speed)
        self._offset = float(self.rng.uniform(-self.aim_offset, self.aim_offset)) if self.aim_offset else 0.0
        self._react_until: float | None = None

    def _next_target(self, x: float, y: float, yaw: float) -> int:
        """An obstacle 4-15 m away within 60 degrees of the heading, for the next approach."""
        idx = self.obstacles.near(x, y, 15.0)
        if idx.size == 0:
            return -1
        near = self.obstacles.nearest_points(x, y, idx)
        dist = np.hypot(near[:, 0] - x, near[:, 1] - y)
        bearing = (np.arctan2(near[:, 1] - y, near[:, 0] - x) - yaw + np.pi) % (2 * np.pi) - np.pi
        ok = idx[(dist >= 4.0) & (np.abs(bearing) < np.radians(60))]
        return int(self.rng.choice(ok)) if ok.size else -1

    def act(self, obs: Observation) -> Action:
        task = self._task
        assert task is not None
        x, y = float(obs.state.position[0]), float(obs.state.position[1])
        yaw = float(obs.state.orientation[2])
        if self._target < 0:
            if int(obs.time * 2) % 4 == 0:  # look for an obstacle to approach every 2 s
                self._target = self._next_target(x, y, yaw)
            return self.follow.act(obs)
        idx = np.array([self._target])
        gap = float(self.obstacles.surface_distances(x, y, idx)[0]) - 0.75
        if self._react_until is None and gap <= self._trigger and self._reaction != "none":
            self._react_until = obs.time + float(self.rng.uniform(1.0, 2.5))
        if self._react_until is not None:
            if obs.time > self._react_until:  # reacted: on to another obstacle, or the route
                self._target = self._next_target(x, y, yaw)
                self._new_approach()
                return self.follow.act(obs)
            if self._reaction == "brake":
                return Action(0.0, float(self.rng.normal(0.0, 0.2)))
            turn = task.max_omega if self._reaction == "swerve_left" else -task.max_omega
            return Action(0.5 * self._speed, turn)
        return Action(*steer_beside(self.obstacles, self._target, x, y, yaw, self._offset, self._speed,
                                    task.max_omega))


def steer_beside(obstacles, target: int, x: float, y: float, yaw: float, offset: float, speed: float,
                 max_omega: float) -> tuple[float, float]:
    """(v, omega) toward a point `offset` metres beside obstacle `target`'s nearest point
    (perpendicular to the line towards it; taken afresh each step, so close in the robot curves
    round to that side), slowing where the point lies off the nose. The near-miss controller's
    approach and the rendered approaches' (rendered.py)."""
    tx, ty = obstacles.nearest_points(x, y, np.array([target]))[0]
    if offset:
        along = np.arctan2(ty - y, tx - x)
        tx, ty = tx - offset * np.sin(along), ty + offset * np.cos(along)
    bearing = float(np.arctan2(ty - y, tx - x) - yaw)
    bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
    omega = float(np.clip(2.0 * bearing, -max_omega, max_omega))
    return float(speed * max(np.cos(bearing), 0.3)), omega


def _relative_motion(pose0: np.ndarray, pose1: np.ndarray) -> np.ndarray:
    """(dx, dy, dyaw) of pose1 in the frame of pose0 (poses are x, y, yaw)."""
    d = pose1[:2] - pose0[:2]
    c, s = np.cos(pose0[2]), np.sin(pose0[2])
    dyaw = (pose1[2] - pose0[2] + np.pi) % (2 * np.pi) - np.pi
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], dyaw], dtype=np.float32)


class Collector:
    """Drives episodes on random routes across one world section, reusing one simulator.

    Building the PyBullet scene is the slow part of a short episode (seconds), and only the
    route differs between episodes, so one `Episode` is kept and its world's route swapped
    before each `reset` (terrain and obstacles, which the scene is built from, are unchanged).
    """

    def __init__(self, world: World, cfg: RiderConfig, route_length: float, rng: np.random.Generator,
                 whole_map: bool = True) -> None:
        from rider_bench.sim.episode import Episode

        from .routes import RouteSampler

        self.world = world
        self.cfg = cfg
        self.route_length = route_length
        self.rng = rng
        self.config = EpisodeConfig(obs_hz=cfg.model_hz, control_hz=cfg.collect_control_hz,
                                    max_speed=cfg.max_speed, max_omega=cfg.max_omega)
        self.episode = Episode(world, self.config, seed=0)
        self.routes = RouteSampler(world, route_length, rng, whole_map=whole_map)

    def collect(self, policy: CollectionPolicy, max_frames: int,
                weights: tuple[float, float, float]) -> EpisodeRecord:
        self.episode.world = self.routes.sample()
        return record_episode(self.episode, policy, self.cfg, int(self.rng.integers(2**31 - 1)), max_frames,
                              weights)

    def close(self) -> None:
        self.episode.close()


def record_episode(episode, policy: CollectionPolicy, cfg: RiderConfig, seed: int, max_frames: int,
                   weights: tuple[float, float, float]) -> EpisodeRecord:
    """Drive one episode and record it. Frames come from each step's outcome, so every frame
    has its privileged labels (the reset frame, which has none, only chooses the first action).
    The policy chooses at frames; on ticks without a frame the last command is held."""
    dt_units = np.array([cfg.max_speed, cfg.max_speed, cfg.max_omega]) / cfg.model_hz
    frames: dict[str, list] = {k: [] for k in FRAME_KEYS + LABEL_KEYS + OPTIONAL_LABEL_KEYS + (POSE_KEY,)}
    poses: list[np.ndarray] = []
    reward_sum, reason = 0.0, "cut"
    task, obs = episode.reset(seed=seed)
    policy.reset(task)
    prev_remaining: float | None = None
    start_remaining: float | None = None
    last_remaining = 0.0
    probe_rng = np.random.default_rng(seed + 1)
    action = policy.act(obs)
    while len(frames["state"]) < max_frames:
        v = float(np.clip(action.v, -cfg.reverse_fraction * cfg.max_speed, cfg.max_speed))
        w = float(np.clip(action.omega, -cfg.max_omega, cfg.max_omega))
        if frames["state"]:
            frames["action"][-1] = normalise_action(v, w, cfg.max_speed, cfg.max_omega,
                                                    cfg.reverse_fraction).numpy()
            frames["ttc"][-1] = np.float32(time_to_collision(episode.obstacles, *poses[-1], v, w,
                                                             cfg.ttc_cap) / cfg.ttc_cap)
        out = episode.step(Action(v, w))
        priv = out.privileged
        remaining = float(priv.route_remaining)
        gaps = footprint_distances(episode.obstacles, *(float(v) for v in priv.pose))
        if prev_remaining is not None:
            terms = reward_terms(prev_remaining, remaining, float(priv.heading_error), gaps, cfg.d_min_body)
            reward_sum += terms.total(weights)
        if start_remaining is None:
            start_remaining = remaining
        prev_remaining = last_remaining = remaining
        if out.obs is not None:
            _append_frame(frames, out.obs, priv, danger_labels(episode.obstacles, priv.pose, gaps, cfg))
            poses.append(np.asarray(priv.pose, dtype=np.float64))
            frames[POSE_KEY].append(poses[-1].astype(np.float32))
            probes, probe_ttc = probe_labels(episode.obstacles, poses[-1], cfg, probe_rng)
            frames["probe_action"].append(probes)
            frames["probe_ttc"].append(probe_ttc)
        if out.done:
            reason = str(out.reason)
            break
        if out.obs is not None:
            action = policy.act(out.obs)
    n = len(frames["state"])
    motion = np.zeros((n, 3), dtype=np.float32)
    mask = np.zeros(n, dtype=np.float32)
    for t in range(n - 1):
        motion[t] = _relative_motion(poses[t], poses[t + 1]) / dt_units
        mask[t] = 1.0
    frames["motion"] = list(motion)
    frames["motion_mask"] = list(mask)
    if reason in FAILURE_STATES and n:
        # The label is "fails within the next N model steps", not only the contact frame: with
        # the last frame alone D_v never learned what driving at an obstacle leads to (P(fail)
        # > 0.5 in 3 % of collisions from 4 frames before contact).
        frames["failure"][-cfg.failure_horizon:] = [np.float32(1.0)] * min(n, cfg.failure_horizon)
        frames["contact"][-1] = np.float32(1.0)
    arrays = {k: np.stack(v) for k, v in frames.items()} if n else {}
    progress = (start_remaining or 0.0) - last_remaining
    return EpisodeRecord(arrays=arrays, reason=reason, reward=reward_sum, progress=progress,
                         policy=policy.name)


def danger_labels(obstacles, pose: np.ndarray, gaps: np.ndarray,
                  cfg: RiderConfig) -> tuple[np.ndarray, np.ndarray, float]:
    """(wedge clearance (8,), the 24 sweeps it is the sector minimum of, r_obs label from the
    footprint gaps) at the robot's true pose (x, y, yaw) among the true `obstacles`."""
    x, y, yaw = (float(v) for v in pose)
    sweeps = sweep_clearance(obstacles, x, y, yaw, sweep_angles(), cfg.clearance_cap)
    r_obs = reward_terms(0.0, 0.0, 0.0, gaps, cfg.d_min_body).obstacle
    return (sectors_of_sweeps(sweeps).astype(np.float32), sweeps.astype(np.float32),
            max(r_obs, OBSTACLE_REWARD_FLOOR))


def probe_labels(obstacles, pose: np.ndarray, cfg: RiderConfig,
                 rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """`cfg.ttc_probes` random normalised commands (K, 2), uniform over the action box, and the
    time to collision (K,) of each one's constant arc from `pose` on the true obstacles, / cap:
    what the TTC head learns for commands the collection policy did not take."""
    probes = rng.uniform(-1.0, 1.0, size=(cfg.ttc_probes, 2)).astype(np.float32)
    commands = scale_action(torch.from_numpy(probes), cfg.max_speed, cfg.max_omega, cfg.reverse_fraction)
    ttc = [time_to_collision(obstacles, *(float(p) for p in pose), float(v), float(w), cfg.ttc_cap)
           for v, w in commands.tolist()]
    return probes, np.asarray(ttc, dtype=np.float32) / cfg.ttc_cap


def _append_frame(frames: dict[str, list], obs: Observation, priv, labels) -> None:
    f = frame_arrays(obs)
    for key in FRAME_KEYS:
        frames[key].append(getattr(f, key))
    frames["action"].append(np.zeros(2, dtype=np.float32))  # filled in when the next command is chosen
    frames["ttc"].append(np.float32(1.0))  # likewise (time to collision along that command / cap)
    clearance, sweeps, r_obs = labels
    frames["clearance"].append(clearance.reshape(N_SECTORS))
    frames["sweeps"].append(sweeps)
    frames["obstacle"].append(np.float32(r_obs))
    frames["failure"].append(np.float32(0.0))
    frames["contact"].append(np.float32(0.0))
    frames["speed"].append(np.float32(priv.speed))


@dataclass
class ReplayBuffer:
    """Episodes kept in memory, oldest dropped past `capacity` steps; samples windows of L steps."""

    capacity: int
    episodes: list[EpisodeRecord] = field(default_factory=list)

    @property
    def steps(self) -> int:
        return sum(e.length for e in self.episodes)

    def add(self, episode: EpisodeRecord) -> None:
        if episode.length < 2:
            return
        self.episodes.append(episode)
        while self.steps > self.capacity and len(self.episodes) > 1:
            self.episodes.pop(0)

    def sample(self, batch: int, length: int, rng: np.random.Generator,
               failure_fraction: float = 0.0, danger_fraction: float = 0.4) -> SequenceBatch:
        """`batch` windows of `length` frames. About `danger_fraction` cover an approach to an
        obstacle (`EpisodeRecord.danger_frames`): on routes across the whole map 84 % of frames see
        nothing within the 5 m clearance cap ahead and under 5 % have an obstacle within 2 m.
        `failure_fraction` > 0 also picks windows that end on a failure; off by default, since
        choosing windows by their outcome inflates the continuation head's failure odds by the
        over-sampling ratio (measured: the first actor stood still, its mean imagined rollout
        predicting a failure about one step in ten)."""
        picks = self.pick_windows(batch, length, rng, failure_fraction, danger_fraction)
        optional = tuple(k for k in OPTIONAL_LABEL_KEYS if all(k in ep.arrays for ep, _ in picks))
        stacked = {k: np.stack([ep.arrays[k][s:s + length] for ep, s in picks])
                   for k in FRAME_KEYS + LABEL_KEYS + optional}
        tensors = {k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in stacked.items()}
        for k in ("depth", "elevation", "state", "waypoint") + LABEL_KEYS + optional:
            tensors[k] = tensors[k].to(torch.float32)
        return SequenceBatch(**tensors)

    def pick_windows(self, batch: int, length: int, rng: np.random.Generator, failure_fraction: float = 0.0,
                     danger_fraction: float = 0.4) -> list[tuple[EpisodeRecord, int]]:
        """(episode, first frame) of each window `sample` draws (the same draws)."""
        usable = [e for e in self.episodes if e.length >= length]
        if not usable:
            raise ValueError(f"no episode of {length}+ steps in the replay buffer")
        lengths = np.array([e.length for e in usable], dtype=float)
        failed = [e for e in usable if e.arrays["failure"][-1] > 0]
        dangers = np.array([e.danger_frames.size for e in usable], dtype=float)
        picks: list[tuple[EpisodeRecord, int]] = []
        for _ in range(batch):
            draw = rng.random()
            if failed and draw < failure_fraction:
                ep = failed[int(rng.integers(len(failed)))]
                start = ep.length - length
            elif dangers.sum() > 0 and draw < failure_fraction + danger_fraction:
                ep = usable[int(rng.choice(len(usable), p=dangers / dangers.sum()))]
                end = int(rng.choice(ep.danger_frames)) + int(rng.integers(0, 4))
                start = int(np.clip(end - length + 1, 0, ep.length - length))
            else:
                ep = usable[int(rng.choice(len(usable), p=lengths / lengths.sum()))]
                start = int(rng.integers(0, ep.length - length + 1))
            picks.append((ep, start))
        return picks
