"""RIDER's point map (`swept_map = "points"`): the obstacle points that 8 footprint clearances
imply, against hand-built scenes with known answers."""

from __future__ import annotations

import math

import numpy as np
import torch
from test_danger import box, scene

from rider_bench.methods.rider.config import RiderConfig
from rider_bench.methods.rider.free_space import PointMap, edge_travel, fine_sweep_directions, sweep_depth
from rider_bench.methods.rider.rehearsal import SweptClearance
from rider_bench.sim.danger import HALF_LENGTH, HALF_WIDTH, time_to_collision, wedge_clearance

CAP = 5.0


def arc_contact(clearance: np.ndarray, v: float, omega: float, swept_map: str, seconds: float = 2.0) -> float:
    """The largest contact the start map gives along a held (v, omega) arc (exact unicycle steps)."""
    cfg = RiderConfig(swept_contact_margin=0.25, swept_map=swept_map)
    swept = SweptClearance(torch.as_tensor(clearance, dtype=torch.float32)[None] / CAP, cfg)
    dt = 1.0 / cfg.model_hz
    if abs(omega) < 1e-9:
        step = torch.tensor([[v * dt, 0.0, 0.0]])
    else:
        r = v / omega
        step = torch.tensor([[r * math.sin(omega * dt), r * (1 - math.cos(omega * dt)), omega * dt]])
    return max(float(swept.advance(step)[0]) for _ in range(int(seconds * cfg.model_hz)))


def test_a_point_is_inside_a_sweep_only_up_to_its_length():
    forward = fine_sweep_directions()[0:1]  # the front sector's centre direction (1, 0)
    assert torch.allclose(forward, torch.tensor([[1.0, 0.0]]), atol=1e-6)
    ahead = torch.tensor([[[HALF_LENGTH + 1.0, 0.0]]])  # 1 m ahead of the bumper
    assert float(sweep_depth(ahead, forward, torch.tensor([[1.5]]))[0, 0, 0]) > 0.4
    assert float(sweep_depth(ahead, forward, torch.tensor([[0.5]]))[0, 0, 0]) < 0
    beside = torch.tensor([[[1.0, HALF_WIDTH + 0.3]]])  # off to the side: no forward sweep reaches it
    assert float(sweep_depth(beside, forward, torch.tensor([[4.0]]))[0, 0, 0]) < 0


def test_a_clear_frame_puts_no_obstacle_anywhere_and_a_wall_puts_it_in_front():
    clear = PointMap.from_sectors(torch.full((1, 8), CAP), CAP)
    assert float(clear.weight.sum()) == 0.0
    wall = wedge_clearance(scene(box(3.0, 0.0, 0.3, 8.0)), 0.0, 0.0, 0.0, cap=CAP)  # 2.1 m past the bumper
    points = PointMap.from_sectors(torch.as_tensor(wall, dtype=torch.float32)[None], CAP)
    kept = points.points[0][points.weight[0] > 0]
    assert len(kept) > 0
    assert bool((kept[:, 0] > 0.0).all())  # nothing behind the robot
    ahead = kept[kept[:, 1].abs() < HALF_WIDTH]  # in the body's path: at the wall's face
    assert len(ahead) > 0 and torch.allclose(ahead[:, 0], torch.tensor(3.0 - 0.15), atol=0.05)


def car_ahead(gap: float, y: float):
    """A parked car `gap` m past the bumper, its centre `y` m to the side."""
    return scene(box(HALF_LENGTH + gap + 2.25, y, 4.5, 1.8, kind="car"))


def test_a_slow_turn_into_a_car_ahead_is_a_contact_in_the_points_map_not_in_the_bearing_map():
    """The travel's bearing leaves the front sector before it has travelled the front sector's
    free distance, so the bearing map reads the next sector's (free) value; the points map puts
    the car where the front sweeps stopped."""
    car = car_ahead(1.4, -0.9)
    clearance = wedge_clearance(car, 0.0, 0.0, 0.0, cap=CAP)
    assert time_to_collision(car, 0.0, 0.0, 0.0, 0.75, -0.5, horizon=2.0) < 2.0  # it does hit
    assert arc_contact(clearance, 0.75, -0.5, "points") >= 0.5
    assert arc_contact(clearance, 0.75, -0.5, "bearing") < 0.5


def test_a_tight_turn_past_a_car_beside_the_path_is_free_in_the_points_map_not_in_the_bearing_map():
    car = car_ahead(0.8, 2.4)  # ahead-left, its near edge outside the body's width
    clearance = wedge_clearance(car, 0.0, 0.0, 0.0, cap=CAP)
    assert time_to_collision(car, 0.0, 0.0, 0.0, 0.75, 1.0, horizon=2.0) == 2.0  # truly free
    assert arc_contact(clearance, 0.75, 1.0, "points") < 0.5
    assert arc_contact(clearance, 0.75, 1.0, "bearing") >= 0.5
    for swept_map in ("bearing", "points"):  # and straight on into a car in the path, both stop
        blocked = wedge_clearance(car_ahead(1.4, 0.0), 0.0, 0.0, 0.0, cap=CAP)
        assert arc_contact(blocked, 1.5, 0.0, swept_map) >= 0.5


def test_a_scored_cell_ahead_stops_driving_on_and_not_turning_away():
    score = torch.zeros(1, 32, 32)
    score[0, 20, 15] = 1.0  # row 20: x = 2.25 m; column 15: y = -0.25 m
    cells = PointMap.from_cells(score)
    on = torch.tensor([[2.25 - 0.25 - HALF_LENGTH + 0.05, 0.0, 0.0]])  # the bumper at the cell's edge
    assert float(cells.contact(on, 0.25)[0]) == 1.0
    away = torch.tensor([[0.0, 2.0, math.pi / 2]])  # moved 2 m to the left
    assert float(cells.contact(away, 0.25)[0]) == 0.0


def test_standing_or_turning_on_the_spot_moves_the_corners_only_as_far_as_the_turn():
    assert float(edge_travel(torch.zeros(1, 3))[0]) == 0.0
    turned = float(edge_travel(torch.tensor([[0.0, 0.0, 0.5]]))[0])
    assert abs(turned - 0.5 * math.hypot(HALF_LENGTH, HALF_WIDTH)) < 1e-6
    boxed_in = torch.full((1, 8), 0.1)  # obstacles 0.1 m from every side: standing is no contact
    cfg = RiderConfig(swept_contact_margin=0.25, swept_map="points")
    assert float(SweptClearance(boxed_in / CAP, cfg).advance(torch.zeros(1, 3))[0]) == 0.0


def test_the_contact_has_a_finite_gradient_where_the_footprint_touches_a_point():
    """Rehearsals backpropagate through the contact (the "dynamics" estimator); a distance of
    exactly 0 (touching, or not yet moved) must not give a NaN gradient."""
    score = torch.zeros(1, 32, 32)
    score[0, 20, 15] = 1.0
    cells = PointMap.from_cells(score)
    for start in ([[2.25 - HALF_LENGTH, -0.25, 0.0]], [[0.0, 0.0, 0.0]]):
        pose = torch.tensor(start, requires_grad=True)
        (cells.contact(pose, 0.25) + edge_travel(pose)).sum().backward()
        assert bool(torch.isfinite(pose.grad).all())


def test_the_map_oracle_script_compares_the_three_readings_on_the_true_labels():
    """benchmarks/rider_map_oracle.py, on a sparse set of poses: one line per map reading, each
    with the same hits and free commands counted (the truth does not depend on the reading)."""
    import re
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "benchmarks" / "rider_map_oracle.py"
    out = subprocess.run([sys.executable, str(script), "--spacing", "25", "--margin", "0.25"],
                         capture_output=True, text=True, timeout=300, check=True).stdout
    rows = re.findall(r"margin 0.25 m, (\w+) *: hits missed (\d+)/(\d+) .*stopped (\d+)/(\d+)", out)
    assert [r[0] for r in rows] == ["bearing", "points", "sweeps"]
    assert len({(r[2], r[4]) for r in rows}) == 1 and int(rows[0][2]) + int(rows[0][4]) > 0
