"""One trial in PyBullet: the physics/sensor/failure loop behind every benchmark number.

Timing: physics runs at `physics_hz` (240). Each `step()` covers one control period; the
physics steps it takes are scheduled by accumulated time, so 240/45 Hz stays exact to
within one physics step. Failures (collision, flip, water) are checked after every
physics step; progress-based ones (goal, stuck, timeout) at every control tick.
"""

from __future__ import annotations

import math
import time as wallclock
from dataclasses import dataclass

import numpy as np
import pybullet as p

from rider_bench.geometry import to_robot
from rider_bench.planner import Action, Observation, Planner, Task
from rider_bench.sim.failure_cause import ROBOT_CAUSES, collision_cause, ground_cause
from rider_bench.sim.obstacles import ObstacleSet
from rider_bench.sim.robot import BASE_HEIGHT, Robot
from rider_bench.sim.route import RouteTracker
from rider_bench.sim.scene import Scene, build_scene
from rider_bench.sim.sensors import SensorConfig, SensorSuite, TrueState, rotation_matrix
from rider_bench.sim.terrain import TerrainGrid
from rider_bench.sim.tyres import TyreParams
from rider_bench.trial import FAILURE, SUCCESS, EpisodeConfig, TrialResult
from rider_bench.worlds.world import World

PRIVILEGED_RANGE = 10.0  # metres: obstacles reported in Privileged
SECTORS = 8
SETTLE_S = 0.3  # physics seconds the robot settles on its wheels before t = 0


@dataclass
class Privileged:
    """Ground truth for rewards and training labels; never given to benchmark planners."""

    pose: np.ndarray  # (3,) x, y, yaw
    speed: float  # m/s, ground-plane speed
    route_remaining: float  # metres along the route from the robot's projection
    waypoint_index: int
    heading_error: float  # rad, heading vs direction to the next waypoint, in [-pi, pi]
    obstacle_distances: np.ndarray  # surface distances (robot centre to footprint) within 10 m
    # (8,) nearest obstacle per 45-degree sector; sector k is centred on k*45 deg ccw from forward
    sector_clearance: np.ndarray
    collision: bool


@dataclass
class StepOutcome:
    obs: Observation | None  # a frame only on control ticks where one is due at obs_hz
    done: bool
    reason: str | None  # one of trial.REASONS when done
    privileged: Privileged


class Episode:
    """One robot in one world. `reset()` may be called again to start over (same client)."""

    def __init__(self, world: World, config: EpisodeConfig = EpisodeConfig(), seed: int = 0,
                 sensors: SensorConfig = SensorConfig(), render: bool = True,
                 tyres: TyreParams = TyreParams()) -> None:
        """`render=False` runs physics and failure checks only: no sensor frames (obs is always None).
        For benchmarks and privileged data collection; benchmark trials always render. `tyres`
        other than the defaults are for studies of the robot (benchmarks/robot_turn_response.py);
        trials use the defaults, which the robot model's name stands for (rider_bench/robot_model.py)."""
        self.render = render
        self.world = world
        self.config = config
        self.seed = seed
        self.sensor_config = sensors
        self.tyres = tyres
        self.client = p.connect(p.DIRECT)
        self.terrain = TerrainGrid(world)
        self.obstacles = ObstacleSet(world.obstacles, self.terrain)
        self.scene: Scene = build_scene(self.client, world, self.obstacles, config.physics_hz)
        self.friction = [c.friction for c in world.classes]
        self.rolling = [c.rolling_resistance for c in world.classes]
        self.deep_water = [c.deep_water for c in world.classes]
        self.robot: Robot | None = None
        self._task: Task | None = None
        self._closed = False

    # ----------------------------------------------------------------- public API
    @property
    def task(self) -> Task:
        if self._task is None:
            raise RuntimeError("call reset() first")
        return self._task

    def reset(self, seed: int | None = None) -> tuple[Task, Observation | None]:
        if seed is not None:
            self.seed = seed
        cfg = self.config
        self.rng = np.random.default_rng(self.seed)
        jitter_rng, sensor_rng = self.rng.spawn(2)
        x0, y0 = (float(v) for v in self.world.route[0])
        j = cfg.start_jitter
        x = x0 + float(jitter_rng.uniform(-j, j))
        y = y0 + float(jitter_rng.uniform(-j, j))
        yaw = float(self.world.start_yaw) + float(jitter_rng.uniform(-0.2 * j, 0.2 * j))
        z = self.terrain.local_max_height(x, y, 1.0) + BASE_HEIGHT + 0.05
        if self.robot is not None:
            p.removeBody(self.robot.body, physicsClientId=self.client)
        self.robot = Robot(self.client, x, y, z, yaw, self.terrain, self.friction, self.rolling,
                           self.scene.ground, tyres=self.tyres)
        for _ in range(int(SETTLE_S * cfg.physics_hz)):
            p.stepSimulation(physicsClientId=self.client)
            self._apply_traction()  # no failure checks before t = 0
        self.sensors = SensorSuite(self.terrain, self.obstacles, sensor_rng, self.sensor_config)
        self.route = RouteTracker(self.world.route)
        self._task = Task(world=self.world.name, section=self.world.section,
                          waypoints=np.array(self.world.route, dtype=np.float64),
                          start_pose=np.array([x, y, yaw]),
                          max_speed=cfg.max_speed, max_omega=cfg.max_omega, control_hz=cfg.control_hz,
                          obs_hz=cfg.obs_hz, goal_tolerance=cfg.goal_tolerance, ground_truth=self.world)
        self.max_time = cfg.resolved_max_time(self.world.route_length)
        self.physics_dt = 1.0 / cfg.physics_hz
        self.physics_steps = 0
        self.ticks = 0
        self.time = 0.0
        self.done = False
        self.reason: str | None = None
        self.error: str | None = None
        self.collided = False
        self.cause: dict | None = None  # what the robot hit, set by the collision check
        self.n_frames = 0
        self.n_clamped = 0
        self.distance = 0.0
        self.wall_start = wallclock.perf_counter()
        self.wall_time = 0.0
        state = self.true_state()
        self.prev_velocity = state.linear_velocity.copy()
        self.acceleration = np.zeros(3)
        self.last_xy = state.position[:2].copy()
        self.path: list[tuple[float, float]] = [(float(state.position[0]), float(state.position[1]))]
        self.next_path_time = cfg.path_period
        self.history: list[tuple[float, float, float]] = [(0.0, self.last_xy[0], self.last_xy[1])]
        self.route.update(float(state.position[0]), float(state.position[1]))
        self.next_obs_time = 0.0
        obs = self._observe(state) if self.render else None
        return self._task, obs

    def step(self, action: Action) -> StepOutcome:
        if self._task is None or self.robot is None:
            raise RuntimeError("call reset() first")
        if self.done:
            raise RuntimeError("episode is over; call reset()")
        cfg = self.config
        v, omega = float(action.v), float(action.omega)
        cv = min(max(v, -cfg.max_speed), cfg.max_speed)
        co = min(max(omega, -cfg.max_omega), cfg.max_omega)
        if cv != v or co != omega:
            self.n_clamped += 1
        self.robot.command(cv, co)
        self.ticks += 1
        target = self.ticks / cfg.control_hz
        while (self.physics_steps + 1) * self.physics_dt <= target + 1e-9:
            self.physics_steps += 1
            p.stepSimulation(physicsClientId=self.client)
            if self._physics_tick_failure():
                break
        self.time = self.physics_steps * self.physics_dt
        state = self.true_state()
        self._account_motion(state)
        if not self.done:
            self._control_tick_checks(state)
        obs = None
        if self.render and not self.done and self.time + 1e-9 >= self.next_obs_time:
            obs = self._observe(state)
        if self.done:
            self._finish_path(state)
        return StepOutcome(obs=obs, done=self.done, reason=self.reason, privileged=self._privileged(state))

    def abort(self, reason: str, error: str | None = None) -> None:
        """End the trial from outside (run_trial: planner_error / planner_timeout)."""
        if not self.done:
            self._end(reason)
            self.error = error
            if self.robot is not None:
                self._finish_path(self.true_state())

    def result(self) -> TrialResult:
        if self._task is None:
            raise RuntimeError("call reset() first")
        state = self.true_state()
        gx, gy = self._task.goal
        reason = self.reason or "timeout"
        cause = None
        if reason in ROBOT_CAUSES:
            cause = self.cause or ground_cause(self.terrain, reason, float(state.position[0]),
                                               float(state.position[1]))
        return TrialResult(
            outcome=SUCCESS if reason == "goal" else FAILURE, reason=reason, distance=float(self.distance),
            time=float(self.time), path=np.array(self.path, dtype=np.float64).reshape(-1, 2),
            n_acts=self.ticks,
            n_frames=self.n_frames, n_clamped=self.n_clamped,
            wall_time=self.wall_time or (wallclock.perf_counter() - self.wall_start), error=self.error,
            final_goal_distance=float(math.hypot(gx - state.position[0], gy - state.position[1])),
            cause=cause)

    def privileged(self) -> Privileged:
        return self._privileged(self.true_state())

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            p.disconnect(physicsClientId=self.client)

    def __enter__(self) -> Episode:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ----------------------------------------------------------------- internals
    def _apply_traction(self) -> None:
        body, client = self.robot.body, self.client
        pos, q = p.getBasePositionAndOrientation(body, physicsClientId=client)
        lin, ang = p.getBaseVelocity(body, physicsClientId=client)
        self.robot.apply_traction(p.getContactPoints(bodyA=body, physicsClientId=client), pos, q, lin, ang)

    def _physics_tick_failure(self) -> bool:
        """Collision, flip and water after one physics step; then the tyre forces for the next."""
        body, client = self.robot.body, self.client
        contacts = p.getContactPoints(bodyA=body, physicsClientId=client)
        obstacle_bodies = self.scene.obstacle_bodies
        for contact in contacts:
            if contact[2] in obstacle_bodies:
                self.collided = True
                self.cause = collision_cause(self.obstacles, obstacle_bodies[contact[2]], contact[6][:2])
                self._end("collision")
                return True
        pos, q = p.getBasePositionAndOrientation(body, physicsClientId=client)
        qx, qy, qz, qw = q
        # Body z axis in world: its z component is cos(tilt); roll/pitch from the standard formulas.
        roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
        pitch = math.asin(max(-1.0, min(1.0, 2.0 * (qw * qy - qz * qx))))
        limit = math.radians(self.config.flip_angle_deg)
        # Falling off the edge of the world's heightfield also counts as a flip.
        if abs(roll) > limit or abs(pitch) > limit or pos[2] < self.terrain.min_height - 2.0:
            self._end("flip")
            return True
        if self.deep_water[self.terrain.class_at_point(pos[0], pos[1])]:
            self._end("water")
            return True
        lin, ang = p.getBaseVelocity(body, physicsClientId=client)
        self.robot.apply_traction(contacts, pos, q, lin, ang)
        return False

    def _control_tick_checks(self, state: TrueState) -> None:
        cfg = self.config
        x, y = float(state.position[0]), float(state.position[1])
        self.route.update(x, y)
        gx, gy = self._task.goal
        if math.hypot(gx - x, gy - y) <= cfg.goal_tolerance:
            self._end("goal")
            return
        self.history.append((self.time, x, y))
        while len(self.history) > 1 and self.history[1][0] <= self.time - cfg.stuck_window:
            self.history.pop(0)
        t0, x0, y0 = self.history[0]
        if self.time - t0 >= cfg.stuck_window - 1e-9 and math.hypot(x - x0, y - y0) < cfg.stuck_distance:
            self._end("stuck")
            return
        if self.time >= self.max_time - 1e-9:
            self._end("timeout")

    def _end(self, reason: str) -> None:
        self.done = True
        self.reason = reason
        self.wall_time = wallclock.perf_counter() - self.wall_start

    def _account_motion(self, state: TrueState) -> None:
        xy = state.position[:2]
        self.distance += float(np.hypot(*(xy - self.last_xy)))
        self.last_xy = xy.copy()
        dt = 1.0 / self.config.control_hz
        self.acceleration = (state.linear_velocity - self.prev_velocity) / dt
        self.prev_velocity = state.linear_velocity.copy()
        while self.time + 1e-9 >= self.next_path_time:
            self.path.append((float(xy[0]), float(xy[1])))
            self.next_path_time += self.config.path_period

    def _finish_path(self, state: TrueState) -> None:
        last = (float(state.position[0]), float(state.position[1]))
        if self.path[-1] != last:
            self.path.append(last)

    def true_state(self) -> TrueState:
        """The robot's true pose and velocity now (simulator truth: analysis and labels, never a planner)."""
        pos, q = p.getBasePositionAndOrientation(self.robot.body, physicsClientId=self.client)
        lin, ang = p.getBaseVelocity(self.robot.body, physicsClientId=self.client)
        rpy = np.array(p.getEulerFromQuaternion(q))
        return TrueState(position=np.array(pos), rpy=rpy, rot=rotation_matrix(*rpy),
                         linear_velocity=np.array(lin), angular_velocity=np.array(ang))

    def _observe(self, state: TrueState) -> Observation:
        self.n_frames += 1
        self.next_obs_time += 1.0 / self.config.obs_hz
        s = self.sensors
        rgb, depth = s.rgbd(state)
        lidar = s.lidar_scan(state, self.time)
        elev, known = s.elevation(state, self.time, BASE_HEIGHT)
        rs = s.robot_state(state, self.acceleration)
        x, y, yaw = float(rs.position[0]), float(rs.position[1]), float(rs.orientation[2])
        waypoint = self._task.waypoints[self.route.waypoint_index]
        arrays = [rgb, depth, lidar, elev, known]
        for a in arrays:
            a.setflags(write=False)
        return Observation(time=self.time, rgb=rgb, depth=depth, lidar=lidar, elevation=elev,
                           elevation_known=known, state=rs, waypoint=to_robot(waypoint, x, y, yaw),
                           goal=to_robot(self._task.goal, x, y, yaw))

    def _privileged(self, state: TrueState) -> Privileged:
        x, y, yaw = float(state.position[0]), float(state.position[1]), float(state.rpy[2])
        idx = self.obstacles.near(x, y, PRIVILEGED_RANGE)
        dist = self.obstacles.surface_distances(x, y, idx)
        keep = dist <= PRIVILEGED_RANGE
        idx, dist = idx[keep], dist[keep]
        clearance = np.full(SECTORS, PRIVILEGED_RANGE)
        if idx.size:
            near = self.obstacles.nearest_points(x, y, idx)
            bearing = np.arctan2(near[:, 1] - y, near[:, 0] - x) - yaw
            width = 2 * np.pi / SECTORS
            sector = np.floor(((bearing + width / 2) % (2 * np.pi)) / width).astype(int) % SECTORS
            np.minimum.at(clearance, sector, dist)
        return Privileged(
            pose=np.array([x, y, yaw]), speed=float(np.hypot(*state.linear_velocity[:2])),
            route_remaining=self.route.remaining, waypoint_index=self.route.waypoint_index,
            heading_error=self.route.heading_error(x, y, yaw), obstacle_distances=dist,
            sector_clearance=clearance, collision=self.collided)


def run_trial(world: World, planner: Planner, config: EpisodeConfig = EpisodeConfig(),
              seed: int = 0) -> TrialResult:
    """Run one planner through one world. Never raises because of the planner."""
    wall0 = wallclock.perf_counter()
    act_frame: list[float] = []
    act_none: list[float] = []
    with Episode(world, config, seed) as ep:
        task, obs = ep.reset()
        try:
            planner.reset(task, seed)
        except Exception as exc:  # a planner must never crash the benchmark
            ep.abort("planner_error", f"reset: {type(exc).__name__}: {exc}")
        while not ep.done:
            if wallclock.perf_counter() - wall0 > config.trial_timeout_s:
                ep.abort("planner_timeout", f"trial exceeded {config.trial_timeout_s:.0f} s wall clock")
                break
            t0 = wallclock.perf_counter()
            try:
                action = planner.act(obs)
                if not isinstance(action, Action):
                    action = Action(*action)  # tolerate (v, omega) tuples
                finite = action.is_finite()
            except Exception as exc:
                ep.abort("planner_error", f"{type(exc).__name__}: {exc}")
                break
            ms = (wallclock.perf_counter() - t0) * 1e3
            (act_frame if obs is not None else act_none).append(ms)
            if not finite:
                ep.abort("planner_error", f"non-finite action v={action.v} omega={action.omega}")
                break
            if ms > config.act_timeout_s * 1e3:
                ep.abort("planner_timeout", f"act() took {ms / 1e3:.2f} s (limit {config.act_timeout_s} s)")
                break
            obs = ep.step(action).obs
        result = ep.result()
    result.act_ms_frame = act_frame
    result.act_ms_none = act_none
    result.wall_time = wallclock.perf_counter() - wall0
    return result
