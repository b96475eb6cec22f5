"""Sensor arrays: documented shapes, and what they show of an obstacle in front."""

from __future__ import annotations

import numpy as np
import pytest

from rider_bench.planner import CAMERA_SHAPE, ELEVATION_SHAPE, LIDAR_SHAPE, STATE_DIM, Action, Observation
from rider_bench.sim import kernels
from rider_bench.sim.episode import Episode
from rider_bench.sim.obstacles import ObstacleSet
from rider_bench.sim.sensors import SensorConfig, lidar_rays
from rider_bench.sim.terrain import TerrainGrid
from rider_bench.trial import EpisodeConfig
from rider_bench.worlds.testing import flat_world
from rider_bench.worlds.world import Obstacle

CFG = EpisodeConfig(start_jitter=0.0)


def first_frame(world) -> tuple[Observation, Episode]:
    ep = Episode(world, CFG, seed=0)
    _, obs = ep.reset()
    return obs, ep


def box_ahead(x: float, height: float = 1.5) -> Obstacle:
    return Obstacle("car", "box", x, 0.0, 0.0, (1.0, 3.0, height), (0.8, 0.1, 0.1))


def test_observation_shapes_and_types():
    obs, ep = first_frame(flat_world(10.0))
    ep.close()
    assert obs.rgb.shape == CAMERA_SHAPE + (3,) and obs.rgb.dtype == np.uint8
    assert obs.depth.shape == CAMERA_SHAPE and obs.depth.dtype == np.float32
    assert obs.lidar.shape == LIDAR_SHAPE and obs.lidar.dtype == np.float32
    assert obs.elevation.shape == ELEVATION_SHAPE and obs.elevation_known.dtype == bool
    assert obs.state.vector().shape == (STATE_DIM,)
    assert obs.waypoint.shape == (2,) and obs.goal.shape == (2,)
    assert not obs.rgb.flags.writeable
    assert np.all(np.isfinite(obs.depth)) and np.all(np.isfinite(obs.lidar))
    # Flat ground: the lower image half sees ground closer than the range limit, the top sees sky.
    assert obs.depth[-1].max() < 3.0
    assert np.all(obs.depth[0] == pytest.approx(SensorConfig().camera_range, abs=1e-3))
    # Goal 10 m ahead along +x, robot at the start facing +x.
    assert obs.goal == pytest.approx([10.0, 0.0], abs=0.2)


def test_camera_lidar_and_elevation_react_to_an_obstacle_in_front():
    clear, ep = first_frame(flat_world(10.0))
    ep.close()
    blocked, ep = first_frame(flat_world(10.0, obstacles=(box_ahead(4.0),)))
    ep.close()
    rows, cols = CAMERA_SHAPE
    centre = blocked.depth[rows // 2 - 4: rows // 2, cols // 2 - 2: cols // 2 + 2]
    face = 4.0 - 0.5 - 0.75  # box face minus the camera's forward offset from the base centre
    assert np.median(centre) == pytest.approx(face, abs=0.15)
    assert clear.depth[rows // 2 - 4: rows // 2, cols // 2 - 2: cols // 2 + 2].min() > face + 0.5
    # The box is red; the clear view of the same pixels is grey ground or sky.
    red = blocked.rgb[rows // 2 - 4: rows // 2, cols // 2 - 2: cols // 2 + 2].astype(int)
    assert np.all(red[..., 0] > red[..., 1] + 40)
    # LiDAR beam 0 points forward; its upper rings hit the box face 3.5 - 0.2 m away.
    forward = blocked.lidar[8:, 0]
    assert np.median(forward) == pytest.approx(4.0 - 0.5 - 0.2, abs=0.1)
    assert clear.lidar[8:, 0].min() > 10.0
    # Elevation grid: cells over the box are known and about its height above the ground.
    i = int(round(3.75 / 0.5 + (ELEVATION_SHAPE[0] - 1) / 2))
    j = (ELEVATION_SHAPE[1] - 1) // 2
    assert blocked.elevation_known[i, j]
    assert blocked.elevation[i, j] == pytest.approx(1.5, abs=0.25)
    known = clear.elevation_known
    assert known.sum() > 50 and np.abs(clear.elevation[known]).max() < 0.15


def test_elevation_memory_fills_the_blind_ring_as_the_robot_drives():
    with Episode(flat_world(20.0), CFG, seed=0) as ep:
        _, first = ep.reset()
        last = first
        for _ in range(30):
            out = ep.step(Action(2.0, 0.0))
            last = out.obs or last
    centre = (slice(14, 18), slice(14, 18))
    assert first.elevation_known[centre].sum() == 0  # the LiDAR's lowest ring hits ~2.9 m out
    assert last.time == pytest.approx(2.0)
    assert last.elevation_known[centre].sum() >= 12


def test_compiled_and_numpy_ray_casts_agree():
    if not kernels.AVAILABLE:
        pytest.skip("numba not installed: only the numpy path exists")
    world = flat_world(20.0, heights=lambda x, y: 0.4 * np.sin(x / 2.0) * np.cos(y / 3.0),
                       obstacles=(box_ahead(6.0), Obstacle("lamp", "cylinder", 3.0, 2.0, 0.0,
                                                           (0.15, 0.15, 4.0), (0.2, 0.2, 0.2))))
    terrain = TerrainGrid(world)
    obstacles = ObstacleSet(world.obstacles, terrain)
    dirs = lidar_rays(SensorConfig())
    origin = np.array([0.0, 0.0, 1.0])
    fast_t = terrain.raymarch(origin, dirs, 20.0)
    fast_o = obstacles.cast(origin, dirs, 20.0)
    terrain.use_kernels = obstacles.use_kernels = False
    slow_t = terrain.raymarch(origin, dirs, 20.0)
    slow_o = obstacles.cast(origin, dirs, 20.0)
    np.testing.assert_array_equal(fast_o.obstacle, slow_o.obstacle)
    hit = np.isfinite(fast_o.distance)
    assert hit.sum() > 20
    np.testing.assert_allclose(fast_o.distance[hit], slow_o.distance[hit], atol=1e-6)
    # Terrain: bilinear (compiled) vs nearest-cell (numpy) ground differ by under a cell's slope.
    both = np.isfinite(fast_t) & np.isfinite(slow_t)
    assert both.sum() > 0.8 * np.isfinite(slow_t).sum()
    assert np.median(np.abs(fast_t[both] - slow_t[both])) < 0.3


def test_sensor_noise_follows_the_trial_seed():
    a, ea = first_frame(flat_world(10.0))
    b, eb = first_frame(flat_world(10.0))
    ea.close()
    eb.close()
    np.testing.assert_array_equal(a.lidar, b.lidar)
    ep = Episode(flat_world(10.0), CFG, seed=1)
    _, c = ep.reset()
    ep.close()
    assert not np.array_equal(a.lidar, c.lidar)
    assert np.abs(a.lidar - c.lidar).max() < 0.3  # noise, not a different scene


def test_chase_view_renders_the_robot_for_videos():
    from rider_bench.sim.video import chase_image

    with Episode(flat_world(10.0), CFG, seed=0) as ep:
        ep.reset()
        img = chase_image(ep, width=64, height=48)
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8
    assert img.std() > 10  # the robot and the ground, not a blank frame


def test_numpy_fallback_runs_the_same_episode(monkeypatch):
    """Without numba every sensor and the tyre model fall back to numpy / plain Python."""
    world = flat_world(10.0, obstacles=(box_ahead(4.0),))
    with Episode(world, CFG, seed=0) as ep:
        _, compiled = ep.reset()
        for _ in range(5):
            ep.step(Action(1.0, 0.0))
        compiled_x = ep.privileged().pose[0]
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    with Episode(world, CFG, seed=0) as ep:
        _, fallback = ep.reset()
        for _ in range(5):
            ep.step(Action(1.0, 0.0))
        fallback_x = ep.privileged().pose[0]
    assert fallback.rgb.shape == compiled.rgb.shape
    assert np.median(np.abs(fallback.depth - compiled.depth)) < 0.1
    np.testing.assert_allclose(fallback.lidar, compiled.lidar, atol=0.3)
    assert fallback_x == pytest.approx(compiled_x, abs=0.02)
