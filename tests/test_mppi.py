"""MPPI-S / MPPI-G: model, cost map, seeding, the act(None) protocol, and behaviour in small worlds."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
import torch

from rider_bench.methods.mppi import MPPIG, MPPIS, SamplerSettings
from rider_bench.methods.mppi.cost_map import LETHAL_COST, build_cost_map, lethal_cells, map_lookup
from rider_bench.methods.mppi.model import SkidSteerModel
from rider_bench.methods.mppi.variants import MPPI_G, MPPI_S
from rider_bench.planner import ELEVATION_SHAPE, Action, Observation, Planner, RobotState, Task
from rider_bench.sim.episode import Episode
from rider_bench.trial import EpisodeConfig, TrialResult
from rider_bench.worlds.testing import flat_world
from rider_bench.worlds.world import Obstacle

DT = 1.0 / 15.0
FAR = np.array([20.0, 0.0])  # a waypoint beyond the map


def cell_of(x: float, y: float) -> tuple[int, int]:
    """Elevation cell holding robot-frame point (x, y)."""
    rows, cols = ELEVATION_SHAPE
    return int(math.floor(x / 0.5 + rows / 2)), int(math.floor(y / 0.5 + cols / 2))


def wall_grid(x: float = 4.0, half_width: float = 2.5, height: float = 1.5) -> tuple[np.ndarray, np.ndarray]:
    """Flat known ground with a wall one cell thick across the route at robot-frame `x`."""
    elevation = np.zeros(ELEVATION_SHAPE, dtype=np.float32)
    i, _ = cell_of(x, 0.0)
    _, j0 = cell_of(0.0, -half_width)
    _, j1 = cell_of(0.0, half_width)
    elevation[i, j0:j1] = height
    return elevation, np.ones(ELEVATION_SHAPE, dtype=bool)


def observation(elevation: np.ndarray, known: np.ndarray, waypoint=(20.0, 0.0), v: float = 0.0,
                ) -> Observation:
    state = RobotState(np.zeros(3), np.zeros(3), np.array([v, 0.0, 0.0]), np.zeros(3), np.zeros(3))
    blank = np.zeros(1, dtype=np.float32)
    target = np.asarray(waypoint, float)
    return Observation(time=0.0, rgb=blank, depth=blank, lidar=blank, elevation=elevation,
                       elevation_known=known, state=state, waypoint=target, goal=target)


def straight_task(length: float = 20.0) -> Task:
    return Task(world="synthetic", section="test", waypoints=np.array([[0.0, 0.0], [length, 0.0]]),
                start_pose=np.zeros(3))


# ---- model ----------------------------------------------------------------------------------
def test_model_velocity_lag_converges_to_the_command():
    model = SkidSteerModel(dt=DT)
    vel = torch.zeros(1, 2)
    command = torch.tensor([[2.0, -1.0]])
    first = model.velocity_step(vel, command)
    assert 0.0 < first[0, 0] < 2.0 and -1.0 < first[0, 1] < 0.0  # lags, does not jump
    for _ in range(60):
        vel = model.velocity_step(vel, command)
    assert torch.allclose(vel, command, atol=1e-3)


def test_model_pose_integral_matches_stepping_and_geometry():
    model = SkidSteerModel(dt=DT)
    # Constant v = 1 m/s, omega = 0.5 rad/s (already reached): a circle of radius 2 m.
    vel = torch.tensor([1.0, 0.5]).expand(1, 60, 2)
    x, y, yaw, _, _ = model.integrate_pose(torch.zeros(3), vel)
    assert yaw[0, -1].item() == pytest.approx(0.5 * 60 * DT, rel=1e-5)
    radius = torch.hypot(x[0], y[0] - 2.0)
    assert torch.allclose(radius, torch.full_like(radius, 2.0), atol=1e-3)
    # predict() composes the same pieces one period at a time.
    state = torch.tensor([0.0, 0.0, 0.0, 1.0, 0.5])
    for _ in range(60):
        state = model.predict(state, torch.tensor([1.0, 0.5]))
    assert state[0].item() == pytest.approx(x[0, -1].item(), abs=1e-4)
    assert state[1].item() == pytest.approx(y[0, -1].item(), abs=1e-4)


# ---- cost map -------------------------------------------------------------------------------
def test_lethal_cells_mark_the_top_of_steps_not_flat_or_unknown_ground():
    elevation, known = wall_grid()
    lethal = lethal_cells(elevation, known)
    i, j = cell_of(4.0, 0.0)
    assert lethal[i, j] and lethal.sum() == np.count_nonzero(elevation)  # the wall, and nothing more
    # A 10 cm kerb is drivable; an unknown cell is never lethal by itself.
    low = np.zeros(ELEVATION_SHAPE, dtype=np.float32)
    low[20, :] = 0.10
    assert not lethal_cells(low, known).any()
    hidden = known.copy()
    hidden[i, :] = False
    assert not lethal_cells(elevation, hidden).any()
    # A trench: the rim above the drop is lethal, so the robot does not drive in.
    trench = np.zeros(ELEVATION_SHAPE, dtype=np.float32)
    trench[20:23, :] = -0.6
    rim = lethal_cells(trench, known)
    assert rim[19, :].all() and rim[23, :].all() and not rim[21, :].any()


def body_cost(cost_map, x: float, y: float, yaw: float) -> float:
    t = torch.tensor
    return float(map_lookup(cost_map, t([x]), t([y]), t([yaw]))[0][0])


def test_footprint_collision_depends_on_heading_and_variant():
    elevation, known = wall_grid(x=4.0, half_width=3.0)  # wall face at x = 4.0 m
    greedy = build_cost_map(elevation, known, MPPI_G, FAR)
    safe = build_cost_map(elevation, known, MPPI_S, FAR)
    # Facing the wall, the body's front is 0.75 m ahead of its centre.
    assert body_cost(greedy, 3.5, 0.0, 0.0) >= LETHAL_COST  # 0.5 m from the face: the body overlaps it
    assert body_cost(greedy, 3.0, 0.0, 0.0) < 1.0  # 1.0 m: 0.25 m of air, a real collision does not count
    assert body_cost(safe, 3.0, 0.0, 0.0) >= LETHAL_COST  # MPPI-S inflates its footprint
    # At 0.95 m from the face the body is clear head-on (reach 0.75 m, 0.89 m with the circles' bulge)
    # and side-on (0.69 m, 0.86 m), but at 45 degrees its corner (1.02 m) touches the wall.
    assert body_cost(greedy, 3.05, 0.0, 0.0) < 1.0
    assert body_cost(greedy, 3.05, 0.0, math.pi / 2) < 1.0
    assert body_cost(greedy, 3.05, 0.0, math.pi / 4) >= LETHAL_COST
    # MPPI-S is repelled well beyond its inflated footprint; MPPI-G is not.
    assert body_cost(safe, 2.3, 0.0, 0.0) > 1.0
    assert body_cost(greedy, 2.3, 0.0, 0.0) == pytest.approx(0.0)
    # Off the map reads the border ring, not a wrapped-around cell.
    assert body_cost(safe, 30.0, 0.0, 0.0) == pytest.approx(MPPI_S.unknown_weight)


def test_roughness_costs_mppi_s_only():
    rng = np.random.default_rng(0)
    rough = rng.normal(0.0, 0.03, ELEVATION_SHAPE).astype(np.float32)
    known = np.ones(ELEVATION_SHAPE, dtype=bool)
    assert not lethal_cells(rough, known).any()
    assert body_cost(build_cost_map(rough, known, MPPI_S, FAR), 2.0, 0.0, 0.0) > 1.0
    assert body_cost(build_cost_map(rough, known, MPPI_G, FAR), 2.0, 0.0, 0.0) == pytest.approx(0.0)


# ---- planner --------------------------------------------------------------------------------
def test_planners_meet_the_protocol_and_share_the_sampler():
    s, g = MPPIS(), MPPIG()
    assert isinstance(s, Planner) and isinstance(g, Planner)
    assert (s.name, g.name) == ("mppi-s", "mppi-g")
    assert s.config()["sampler"] == g.config()["sampler"] == vars(SamplerSettings())
    assert s.config()["sampler"]["num_samples"] == 1024 and s.config()["sampler"]["horizon"] == 30
    assert s.config()["weights"] != g.config()["weights"]


def run_actions(planner, seed: int, frames: list) -> list[Action]:
    planner.reset(straight_task(), seed)
    return [planner.act(f) for f in frames]


def test_same_seed_same_actions_and_global_rng_untouched():
    elevation, known = wall_grid()
    frames = [observation(elevation, known), None, None, observation(elevation, known, v=0.5)]
    before = torch.random.get_rng_state()
    a = run_actions(MPPIS(), 3, frames)
    b = run_actions(MPPIS(), 3, frames)
    c = run_actions(MPPIS(), 4, frames)
    assert a == b
    assert a != c
    assert torch.equal(before, torch.random.get_rng_state())


def test_act_none_propagates_the_model_in_the_frame_of_the_last_observation():
    planner = MPPIG()
    planner.reset(straight_task(), 0)
    known = np.ones(ELEVATION_SHAPE, dtype=bool)
    flat = np.zeros(ELEVATION_SHAPE, dtype=np.float32)
    planner.act(observation(flat, known, v=2.0))
    actions = [planner.act(None) for _ in range(10)]
    assert all(a.is_finite() and a.v > 0.5 for a in actions)  # keeps driving toward the waypoint
    state = planner._state  # the model-predicted state in the last frame's local frame
    assert state[0].item() > 1.0 and abs(state[1].item()) < 0.5
    # A new frame resets the local frame to the robot's pose.
    planner.act(observation(flat, known, v=2.0))
    assert planner._state[0].item() < 0.3


def test_the_look_ahead_stays_two_seconds_at_45_hz_and_commands_hold_between_replans():
    from dataclasses import replace

    known = np.ones(ELEVATION_SHAPE, dtype=bool)
    flat = np.zeros(ELEVATION_SHAPE, dtype=np.float32)
    for control_hz, ticks in ((15.0, 1), (45.0, 3)):
        planner = MPPIG()
        planner.reset(replace(straight_task(), control_hz=control_hz, obs_hz=8.0), 0)
        assert planner.model.dt * planner.sampler.horizon == pytest.approx(2.0)
        actions = [planner.act(observation(flat, known, v=2.0))] + [planner.act(None) for _ in range(5)]
        replans = [i for i in range(1, 6) if actions[i] != actions[i - 1]]
        assert all(i % ticks == 0 for i in replans) and len(replans) >= 1
        if ticks > 1:
            assert actions[0] == actions[1] == actions[2]  # one command per plan step


def _planned_rollouts(cls, frame):
    planner = cls()
    planner.reset(straight_task(), 0)
    for _ in range(8):
        action = planner.act(frame)
    assert action.is_finite()
    velocities = planner._mppi.get_rollouts(torch.tensor([1.0, 0.0]))
    return planner, velocities


def test_wall_ahead_neither_plan_runs_into_it():
    elevation, known = wall_grid(x=3.0, half_width=2.0)  # wall face 3.0 m ahead, 4 m wide
    frame = observation(elevation, known, v=1.0)
    for cls in (MPPIS, MPPIG):
        planner, velocities = _planned_rollouts(cls, frame)
        x, y, yaw, _, _ = planner.model.integrate_pose(torch.zeros(3), velocities)
        # Every planned pose either stays short of the face (body half-length 0.75 m) or is beside the wall.
        beside = y.abs() > 2.0 + 0.69
        short = x < 3.0 - 0.75
        assert bool((beside | short).all()), cls.name


def test_on_open_ground_mppi_s_plans_slower_than_mppi_g():
    # With a wall ahead either may be the slower (G can brake where S swerves), so the variants'
    # character is compared where nothing is in the way.
    flat = np.zeros(ELEVATION_SHAPE, dtype=np.float32)
    frame = observation(flat, np.ones(ELEVATION_SHAPE, dtype=bool), v=1.0)
    planned_speed = {cls.name: float(_planned_rollouts(cls, frame)[1][..., 0].mean())
                     for cls in (MPPIS, MPPIG)}
    assert planned_speed["mppi-s"] < planned_speed["mppi-g"]


# ---- behaviour in small simulated worlds -------------------------------------------------------
WALL = Obstacle(kind="wall", shape="box", x=10.0, y=0.0, yaw=0.0, size=(0.4, 5.0, 1.5), color=(0.6, 0.3, 0.3))


@dataclass
class Drive:
    result: TrialResult
    min_clearance: float  # least ground-truth surface distance to any obstacle over the trial


def drive(cls, world, seed: int = 0) -> Drive:
    """One trial with the real settings, watching the ground-truth obstacle distances."""
    planner = cls()
    least = float("inf")
    with Episode(world, EpisodeConfig(), seed) as episode:
        task, obs = episode.reset()
        planner.reset(task, seed)
        while not episode.done:
            outcome = episode.step(planner.act(obs))
            obs = outcome.obs
            if outcome.privileged.obstacle_distances.size:
                least = min(least, float(outcome.privileged.obstacle_distances.min()))
        return Drive(episode.result(), least)


@pytest.fixture(scope="module")
def wall_drives() -> dict[str, Drive]:
    world = flat_world(route_length=20.0, obstacles=(WALL,))
    return {cls.name: drive(cls, world) for cls in (MPPIS, MPPIG)}


@pytest.fixture(scope="module")
def open_drives() -> dict[str, Drive]:
    world = flat_world(route_length=15.0)
    return {cls.name: drive(cls, world) for cls in (MPPIS, MPPIG)}


@pytest.mark.slow
def test_both_go_around_a_wall_across_the_route(wall_drives):
    for name, d in wall_drives.items():
        assert d.result.reason == "goal", (name, d.result.reason, d.result.final_goal_distance)
        assert d.result.n_clamped == 0, name  # the planner never asks for more than the limits
        # The route runs straight through the 5 m wall: the body (0.69 m half-width) had to pass its end.
        assert np.abs(d.result.path[:, 1]).max() > 2.5 + 0.69, name


@pytest.mark.slow
def test_mppi_s_keeps_a_larger_clearance_near_obstacles(wall_drives):
    s, g = wall_drives["mppi-s"], wall_drives["mppi-g"]
    assert s.min_clearance > g.min_clearance + 0.5, (s.min_clearance, g.min_clearance)
    assert g.min_clearance > 0.6  # and MPPI-G still did not touch it (half the body width is 0.69 m)


@pytest.mark.slow
def test_mppi_g_is_faster_than_mppi_s_on_an_open_field(open_drives):
    s, g = open_drives["mppi-s"], open_drives["mppi-g"]
    assert s.result.reason == g.result.reason == "goal"
    assert g.result.time < 0.8 * s.result.time, (g.result.time, s.result.time)
