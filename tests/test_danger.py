"""Danger labels (RIDER's training targets) against hand-built scenes with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from rider_bench.sim.danger import (
    HALF_LENGTH,
    HALF_WIDTH,
    footprint_distances,
    time_to_collision,
    wedge_clearance,
)
from rider_bench.sim.obstacles import ObstacleSet
from rider_bench.worlds.world import Obstacle


class FlatGround:
    def height(self, x, y):
        return np.zeros_like(np.asarray(x, dtype=float))


def scene(*obstacles: Obstacle) -> ObstacleSet:
    return ObstacleSet(tuple(obstacles), FlatGround())


def box(x: float, y: float, sx: float, sy: float, yaw: float = 0.0, kind: str = "wall") -> Obstacle:
    return Obstacle(kind=kind, shape="box", x=x, y=y, yaw=yaw, size=(sx, sy, 1.5), color=(0.5, 0.5, 0.5))


def test_wall_across_the_path_reads_blocked_in_the_front_sector():
    # A wall 3 m ahead of the centre, 8 m wide, 0.3 m thick: the bumper is 3 - 0.15 - 0.75 from it.
    clearance = wedge_clearance(scene(box(3.0, 0.0, 0.3, 8.0)), 0.0, 0.0, 0.0, cap=5.0)
    assert clearance[0] == pytest.approx(3.0 - 0.15 - HALF_LENGTH, abs=0.02)
    assert clearance[4] == 5.0  # nothing behind


def test_a_car_off_the_nose_but_inside_the_body_width_blocks_the_front():
    """The nearest-point label put this car in the front-left sector and read the front as free;
    the footprint sweep sees that driving straight on hits it."""
    car = box(3.0, 0.9, 4.5, 1.8, kind="car")  # right edge at y = 0, inside the body's half-width
    clearance = wedge_clearance(scene(car), 0.0, 0.0, 0.0, cap=5.0)
    assert clearance[0] < 3.0 - 2.25 - HALF_LENGTH + 0.05


def test_sectors_rotate_with_the_robot():
    obstacles = scene(box(0.0, 3.0, 8.0, 0.3))  # a wall to the world's +y
    facing_x = wedge_clearance(obstacles, 0.0, 0.0, 0.0)
    facing_y = wedge_clearance(obstacles, 0.0, 0.0, np.pi / 2)
    assert facing_x[2] == pytest.approx(3.0 - 0.15 - HALF_WIDTH, abs=0.02)  # left sector
    assert facing_y[0] == pytest.approx(3.0 - 0.15 - HALF_LENGTH, abs=0.02)  # now the front


def test_footprint_distance_is_measured_from_the_body_not_the_centre():
    pole = Obstacle(kind="lamp", shape="cylinder", x=0.0, y=2.0, yaw=0.0, size=(0.1, 0.1, 4.0),
                    color=(0.3, 0.3, 0.3))
    gaps = footprint_distances(scene(pole), 0.0, 0.0, 0.0)
    assert gaps == pytest.approx([2.0 - 0.1 - HALF_WIDTH], abs=0.01)


def test_time_to_collision_of_a_parked_car_two_metres_ahead_is_distance_over_speed():
    car = box(HALF_LENGTH + 2.0 + 2.25, 0.0, 4.5, 1.8, kind="car")  # 2 m from the bumper
    for v in (1.0, 2.0):
        ttc = time_to_collision(scene(car), 0.0, 0.0, 0.0, v, 0.0, horizon=3.0)
        assert ttc == pytest.approx(2.0 / v, abs=0.11)
    assert time_to_collision(scene(car), 0.0, 0.0, 0.0, 0.0, 0.0, horizon=3.0) == 3.0  # standing still
    # Turning away on a tight arc misses it.
    assert time_to_collision(scene(car), 0.0, 0.0, 0.0, 1.0, 1.5, horizon=3.0) == 3.0


def test_probe_commands_cover_the_action_box_and_read_a_parked_car_along_their_own_arcs():
    """RIDER's probe labels (methods/rider/data.probe_labels): random commands at a frame's pose,
    each labelled with its own arc's time to collision, so the TTC head sees commands the
    collection policy did not take."""

    import torch

    from rider_bench.methods.rider.behavior import scale_action
    from rider_bench.methods.rider.config import RiderConfig
    from rider_bench.methods.rider.data import probe_labels

    cfg = RiderConfig(ttc_probes=1000)
    car = box(HALF_LENGTH + 2.0 + 2.25, 0.0, 4.5, 1.8, kind="car")  # 2 m from the bumper
    probes, ttc = probe_labels(scene(car), np.zeros(3), cfg, np.random.default_rng(0))
    assert probes.shape == (1000, 2) and ttc.shape == (1000,)
    assert probes.min() < -0.9 and probes.max() > 0.9  # the whole normalised box
    vw = scale_action(torch.from_numpy(probes), cfg.max_speed, cfg.max_omega, cfg.reverse_fraction).numpy()
    straight = (np.abs(vw[:, 1]) < 0.05) & (vw[:, 0] > 1.0)
    assert straight.sum() >= 3
    assert ttc[straight] * cfg.ttc_cap == pytest.approx(2.0 / vw[straight, 0], abs=0.11)
    slow = vw[:, 0] < 2.0 / cfg.ttc_cap - 0.1  # cannot reach the car within the cap
    assert slow.any() and np.all(ttc[slow] == 1.0)


def test_each_sector_is_the_nearest_of_its_three_sweeps_and_a_sweep_reads_its_own_direction():
    """The 24 sweep labels (RIDER's sweep head) and the 8 sectors they are minima of."""

    from rider_bench.methods.rider.config import RiderConfig
    from rider_bench.methods.rider.data import danger_labels
    from rider_bench.sim.danger import SWEEPS, sectors_of_sweeps, sweep_angles, sweep_clearance

    wall = scene(box(3.0, 0.0, 0.3, 8.0))  # its face 3 - 0.15 - 0.75 = 2.1 m past the bumper
    sweeps = sweep_clearance(wall, 0.0, 0.0, 0.0, sweep_angles(), cap=5.0)
    assert sweeps.shape == (SWEEPS,)
    assert sweeps[0] == pytest.approx(2.1, abs=0.02)  # straight at it
    assert sweeps[2] == pytest.approx(2.1 / np.cos(np.radians(30)), abs=0.05)  # 30 degrees: farther along
    assert sweeps[12] == 5.0  # behind: free
    assert np.allclose(sectors_of_sweeps(sweeps), wedge_clearance(wall, 0.0, 0.0, 0.0, cap=5.0))
    clearance, recorded, _ = danger_labels(wall, np.zeros(3), np.zeros(0), RiderConfig())
    assert np.allclose(recorded, sweeps) and np.allclose(clearance, sectors_of_sweeps(sweeps))


def test_the_close_range_study_names_the_obstacle_nearest_the_body_not_the_nearest_centre():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "rider_close_range_by_kind.py"
    spec = importlib.util.spec_from_file_location("rider_close_range_by_kind", path)
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    # A long wall 0.3 m off the left side, its centre 3.7 m away behind the robot, and a lamp post
    # whose centre is nearer (1.6 m ahead) but 0.75 m from the bumper: the wall is nearest the body.
    lamp = Obstacle(kind="lamp", shape="cylinder", x=1.6, y=0.0, yaw=0.0, size=(0.1, 0.1, 4.0),
                    color=(0.5, 0.5, 0.5))
    wall = box(-3.5, HALF_WIDTH + 0.3 + 0.1, 8.0, 0.2)
    pose = np.array([0.0, 0.0, 0.0])
    assert np.hypot(wall.x, wall.y) > np.hypot(lamp.x, lamp.y)
    assert study.nearest_kind(scene(lamp, wall), pose) == "wall"
    assert study.nearest_kind(scene(lamp), pose) == "lamp"
    assert study.nearest_kind(scene(), pose) == "none within 3 m"
