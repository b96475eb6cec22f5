"""Labelled frames cast without physics: approaches to obstacles across the whole train map.

Issue 13 asks for a large labelled set rendered over the train section, biased toward approaches
to obstacles, to pretrain T_u's trunk and heads. The physics episodes end at contact, and the
near-miss controller reacts 0.2-3 m out, so frames within half a metre of an obstacle are rare in
the replay; there the shipped checkpoint's clearance head reads 0.5-1.5 m too far (docs/rider.md,
"Close range"). The sensors are analytic (`rider_bench.sim.sensors`) and can be cast at any pose,
so each sequence here drives a unicycle kinematically at 7.5 Hz (the model rate) toward a point
beside an obstacle and casts camera, LiDAR and the fused elevation map at every pose, as an
episode's would be; it stops at a random gap from the body (down to touching) and turns in place
there for a few frames, so close frames come at many bearings.

Labels are the ones physics episodes carry that depend on the pose alone (the wedge clearance and
its 24 sweeps, eq. (2)'s r_obs from the footprint, the probe commands' times to collision, the
speed). Motion, the taken command's time to collision and the continuation label need what physics
does next, so they are masked or left out (`losses.frame_head_losses`): these frames teach T_u and
the heads to read a frame, never D_v's dynamics. Ground truth, training only, like every label.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from rider_bench.errors import UserError
from rider_bench.geometry import to_robot
from rider_bench.planner import Observation
from rider_bench.sim.danger import BODY_CLEARANCE, footprint_distances
from rider_bench.sim.obstacles import ObstacleSet
from rider_bench.sim.robot import BASE_HEIGHT
from rider_bench.sim.sensors import ElevationMapper, SensorSuite, TrueState, rotation_matrix
from rider_bench.sim.terrain import TerrainGrid
from rider_bench.worlds.world import World

from .config import RiderConfig
from .data import FRAME_KEYS, POSE_KEY, danger_labels, probe_labels, steer_beside
from .features import frame_arrays
from .losses import SequenceBatch

# Keys a rendered frame carries (the label keys `losses.frame_head_losses` reads), and its true
# pose (x, y, yaw), never fed to a network (as `data.POSE_KEY` in physics episodes).
RENDERED_KEYS = FRAME_KEYS + ("clearance", "sweeps", "obstacle", "speed", "probe_action", "probe_ttc",
                              POSE_KEY)
START_GAP = (3.0, 9.0)  # metres from the body to the target obstacle where a sequence starts
AIM_OFFSET = 2.0  # the aim point lies up to this far beside the obstacle's nearest point, either side
STOP_GAP = (0.0, 1.5)  # the gap from the body at which the approach stops (0: touching)
TURN_FRAMES = (0, 8)  # frames turned in place at the stop
MAX_FRAMES = 60  # frames of one sequence at most (8 s at 7.5 Hz)
EMPTY_LIMIT = 50  # sequences in a row without a free start before a world is given up on


@dataclass
class RenderedSet:
    """Rendered frames, stacked: arrays with a leading frame axis N (`RENDERED_KEYS`)."""

    arrays: dict[str, np.ndarray]

    @property
    def frames(self) -> int:
        return int(self.arrays["state"].shape[0]) if self.arrays else 0

    def sample(self, n: int, rng: np.random.Generator) -> SequenceBatch:
        """`n` frames drawn uniformly, as a batch of `n` one-frame windows."""
        idx = rng.integers(0, self.frames, size=n)
        t = {k: torch.from_numpy(np.ascontiguousarray(v[idx][:, None])) for k, v in self.arrays.items()
             if k != POSE_KEY}
        for k in t:
            if k not in ("rgb", "known"):
                t[k] = t[k].to(torch.float32)
        zeros = torch.zeros(n, 1)
        return SequenceBatch(rgb=t["rgb"], depth=t["depth"], elevation=t["elevation"], known=t["known"],
                             state=t["state"], waypoint=t["waypoint"], action=torch.zeros(n, 1, 2),
                             motion=torch.zeros(n, 1, 3), motion_mask=zeros, clearance=t["clearance"],
                             obstacle=t["obstacle"], failure=zeros, contact=zeros, ttc=torch.ones(n, 1),
                             speed=t["speed"], probe_action=t["probe_action"], probe_ttc=t["probe_ttc"],
                             sweeps=t["sweeps"])

    def save(self, path) -> None:
        np.savez(path, **self.arrays)

    @classmethod
    def load(cls, path) -> RenderedSet:
        with np.load(path) as f:
            return cls({k: f[k] for k in f.files})

    @classmethod
    def of(cls, sequences: list[dict[str, np.ndarray]]) -> RenderedSet:
        keep = [s for s in sequences if s]
        return cls({k: np.concatenate([s[k] for s in keep]) for k in RENDERED_KEYS} if keep else {})


def _ground_attitude(terrain: TerrainGrid, x: float, y: float, yaw: float) -> tuple[float, float]:
    """(roll, pitch) of a body resting on the ground normal at (x, y), heading `yaw`."""
    n = terrain.flat_normals[int(terrain.flat_index(np.array([x]), np.array([y]))[0])]
    c, s = np.cos(yaw), np.sin(yaw)
    along = -(n[0] * c + n[1] * s) / n[2]  # height gained per metre forward
    left = -(-n[0] * s + n[1] * c) / n[2]  # per metre to the left
    return float(np.arctan(left)), float(-np.arctan(along))  # nose up is negative pitch (about +y)


class ApproachRenderer:
    """Casts approach sequences on one world; one `SensorSuite`, its map cleared per sequence."""

    def __init__(self, world: World, cfg: RiderConfig, rng: np.random.Generator) -> None:
        self.world = world
        self.cfg = cfg
        self.rng = rng
        self.terrain = TerrainGrid(world)
        self.obstacles = ObstacleSet(world.obstacles, self.terrain)
        self.sensors = SensorSuite(self.terrain, self.obstacles, rng)
        self.targets = np.flatnonzero(self.obstacles.height > BODY_CLEARANCE)  # taller than the body clears
        self.dt = 1.0 / cfg.model_hz
        x0, x1, y0, y1 = world.extent
        self.bounds = (x0 + 2.0, x1 - 2.0, y0 + 2.0, y1 - 2.0)

    def _start(self) -> tuple[int, float, float, float] | None:
        """(target obstacle, x, y, yaw) on free dry ground facing roughly toward it, or None."""
        rng, obs = self.rng, self.obstacles
        target = int(rng.choice(self.targets))
        bearing = float(rng.uniform(-np.pi, np.pi))
        reach = float(obs.radius[target] + rng.uniform(*START_GAP) + 0.75)
        x, y = obs.x[target] + reach * np.cos(bearing), obs.y[target] + reach * np.sin(bearing)
        x0, x1, y0, y1 = self.bounds
        if not (x0 < x < x1 and y0 < y < y1):
            return None
        if self.terrain.water[self.terrain.class_index(np.array([x]), np.array([y]))[0]]:
            return None
        yaw = float(np.arctan2(obs.y[target] - y, obs.x[target] - x) + rng.normal(0.0, 0.4))
        gaps = footprint_distances(self.obstacles, x, y, yaw)
        if gaps.size and gaps.min() < 0.5:
            return None
        return target, x, y, yaw

    def sequence(self) -> dict[str, np.ndarray]:
        """One approach's frames, stacked (empty when no free start was found in 20 draws)."""
        rng, cfg, obs = self.rng, self.cfg, self.obstacles
        for _ in range(20):
            start = self._start()
            if start is not None:
                break
        else:
            return {}
        target, x, y, yaw = start
        self.sensors.mapper = ElevationMapper(self.sensors.cfg.elevation_memory_s)
        speed = float(rng.uniform(0.2, 1.0) * cfg.max_speed)
        offset = float(rng.uniform(-AIM_OFFSET, AIM_OFFSET))
        stop_gap = float(rng.uniform(*STOP_GAP))
        turns_left = int(rng.integers(TURN_FRAMES[0], TURN_FRAMES[1] + 1))
        turn = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 1.0) * cfg.max_omega)
        # A waypoint past the obstacle along the first heading, as a route through it would give.
        waypoint = np.array([x, y]) + 15.0 * np.array([np.cos(yaw), np.sin(yaw)])
        frames: dict[str, list] = {k: [] for k in RENDERED_KEYS}
        stopped = False
        for i in range(MAX_FRAMES):
            gaps = footprint_distances(obs, x, y, yaw)
            gap = float(gaps.min()) if gaps.size else np.inf
            if gap <= 0.0 or (stopped and turns_left <= 0):
                break
            stopped = stopped or gap <= stop_gap
            if stopped:
                v, omega = 0.0, turn
                turns_left -= 1
            else:
                v, omega = steer_beside(obs, target, x, y, yaw, offset, speed, cfg.max_omega)
            self.record(frames, i * self.dt, x, y, yaw, v, omega, gaps, waypoint)
            x, y = x + v * np.cos(yaw) * self.dt, y + v * np.sin(yaw) * self.dt
            yaw = float(yaw + omega * self.dt)
        return {k: np.stack(v) for k, v in frames.items()} if frames["state"] else {}

    def record(self, frames: dict[str, list], time: float, x: float, y: float, yaw: float, v: float,
                omega: float, gaps: np.ndarray, waypoint: np.ndarray) -> None:
        roll, pitch = _ground_attitude(self.terrain, x, y, yaw)
        z = float(self.terrain.height(np.array([x]), np.array([y]))[0]) + BASE_HEIGHT
        rot = rotation_matrix(roll, pitch, yaw)
        state = TrueState(position=np.array([x, y, z]), rpy=np.array([roll, pitch, yaw]), rot=rot,
                          linear_velocity=rot @ np.array([v, 0.0, 0.0]),
                          angular_velocity=rot @ np.array([0.0, 0.0, omega]))
        s = self.sensors
        rgb, depth = s.rgbd(state)
        lidar = s.lidar_scan(state, time)
        elevation, known = s.elevation(state, time, BASE_HEIGHT)
        robot = s.robot_state(state, np.zeros(3))
        obs = Observation(time=time, rgb=rgb, depth=depth, lidar=lidar, elevation=elevation,
                          elevation_known=known, state=robot, waypoint=to_robot(waypoint, x, y, yaw),
                          goal=np.zeros(2))
        f = frame_arrays(obs)
        for key in FRAME_KEYS:
            frames[key].append(getattr(f, key))
        pose = np.array([x, y, yaw])
        frames[POSE_KEY].append(pose.astype(np.float32))
        clearance, sweeps, r_obs = danger_labels(self.obstacles, pose, gaps, self.cfg)
        frames["clearance"].append(clearance)
        frames["sweeps"].append(sweeps)
        frames["obstacle"].append(np.float32(r_obs))
        frames["speed"].append(np.float32(abs(v)))
        probes, probe_ttc = probe_labels(self.obstacles, pose, self.cfg, self.rng)
        frames["probe_action"].append(probes)
        frames["probe_ttc"].append(probe_ttc)


def load_or_render(path: Path, world: World, cfg: RiderConfig, frames: int, seed: int,
                   progress=None) -> RenderedSet:
    """The frames saved at `path` when they are at least `frames`, else `frames` cast anew on
    `world` and saved there (a resumed run, or a benchmark run again, reloads them)."""
    if path.is_file():
        rendered = RenderedSet.load(path)
        if rendered.frames >= frames:
            return rendered
    rendered = render_frames(world, cfg, frames, seed, progress=progress)
    path.parent.mkdir(parents=True, exist_ok=True)
    rendered.save(path)
    return rendered


def render_frames(world: World, cfg: RiderConfig, frames: int, seed: int, progress=None) -> RenderedSet:
    """At least `frames` rendered frames on `world` (`progress(n)` after each sequence of n)."""
    renderer = ApproachRenderer(world, cfg, np.random.default_rng(seed))
    records, total, empty = [], 0, 0
    while total < frames:
        seq = renderer.sequence()
        n = len(seq["state"]) if seq else 0
        empty = 0 if n else empty + 1
        if empty >= EMPTY_LIMIT:
            raise UserError(f"world {world.name}: no free start beside an obstacle in {EMPTY_LIMIT} tries; "
                            "nothing to render")
        records.append(seq)
        total += n
        if progress is not None:
            progress(n)
    return RenderedSet.of(records)

