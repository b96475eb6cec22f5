"""TRAL / ECGM: the offset model under synthetic slip, checkpoints, and a tiny real training run."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rider_bench.errors import UserError
from rider_bench.methods.lfd.ecgm import OFFSET_NAMES, ECGMPlanner, OffsetSamples, fit_offset_model
from rider_bench.methods.lfd.expected import EXPECTED_GROUPS, EXPECTED_NAMES
from rider_bench.methods.lfd.features import FEATURE_NAMES, MODALITIES, N_FEATURES, FeatureExtractor
from rider_bench.methods.lfd.model import LinearBehaviour, load_checkpoint, save_checkpoint
from rider_bench.methods.lfd.sparse_regression import Standardizer
from rider_bench.methods.lfd.tral import TRALPlanner
from rider_bench.planner import (
    CAMERA_SHAPE,
    ELEVATION_SHAPE,
    LIDAR_SHAPE,
    Action,
    Observation,
    RobotState,
    Task,
)

MUD = np.array([102, 76, 46], dtype=np.uint8)
CONCRETE = np.array([140, 140, 140], dtype=np.uint8)


def _obs(t: float, v: float, omega: float, mud: bool, rng: np.random.Generator) -> Observation:
    rgb = np.broadcast_to(MUD if mud else CONCRETE, CAMERA_SHAPE + (3,)).astype(np.int16)
    rgb = np.clip(rgb + rng.integers(-8, 9, size=rgb.shape), 0, 255).astype(np.uint8)
    state = RobotState(position=np.zeros(3), orientation=np.zeros(3), linear_velocity=np.array([v, 0.0, 0.0]),
                       angular_velocity=np.array([0.0, 0.0, omega]), linear_acceleration=np.zeros(3))
    return Observation(time=t, rgb=rgb, depth=np.full(CAMERA_SHAPE, 30.0, np.float32),
                       lidar=np.full(LIDAR_SHAPE, 30.0, np.float32),
                       elevation=np.zeros(ELEVATION_SHAPE, np.float32),
                       elevation_known=np.ones(ELEVATION_SHAPE, bool), state=state,
                       waypoint=np.array([10.0, 0.0]), goal=np.array([50.0, 0.0]))


def _constant_model(names, groups, modalities, bias) -> LinearBehaviour:
    f = len(names)
    return LinearBehaviour(names=tuple(names), groups=np.asarray(groups), modalities=tuple(modalities),
                           scaler=Standardizer(np.zeros(f), np.ones(f)), weights=np.zeros((f, 2)),
                           bias=np.asarray(bias, dtype=float), modality_weights=np.zeros(len(modalities)))


def _slip_rollout(planner: ECGMPlanner, task: Task, frames: int = 300, seed: int = 0) -> OffsetSamples:
    """A kinematic robot that executes only 55% of the command on mud (blocks of 40 frames)."""
    rng = np.random.default_rng(seed)
    samples = OffsetSamples()
    planner.recording = samples
    planner.reset(task, seed)
    v = omega = 0.0
    for k in range(frames):
        mud = (k // 40) % 2 == 1
        action = planner.act(_obs(k / 15.0, v, omega, mud, rng))
        keep = 0.55 if mud else 1.0
        v, omega = keep * action.v, keep * action.omega
    planner.recording = None
    return samples


def test_ecgm_offset_model_reduces_tracking_error_under_slip():
    task = Task(world="synthetic", section="test", waypoints=np.array([[50.0, 0.0]]), start_pose=np.zeros(3))
    expected = _constant_model(EXPECTED_NAMES, EXPECTED_GROUPS, MODALITIES, [1.5, 0.4])
    planner = ECGMPlanner(expected=expected, offset=None)
    errors = []
    for r in range(3):
        samples = _slip_rollout(planner, task, seed=r)
        errors.append(samples.tracking_error())
        planner.offset = fit_offset_model(samples)
    errors.append(_slip_rollout(planner, task, seed=9).tracking_error())
    errors = np.array(errors)
    # Without an offset the mud frames lose 45%: mean error ~0.3 m/s and ~0.09 rad/s.
    assert errors[0, 0] > 0.25 and errors[0, 1] > 0.07
    # Two refits later the executed velocity tracks the expected one much better.
    assert errors[-1, 0] < 0.35 * errors[0, 0]
    assert errors[-1, 1] < 0.35 * errors[0, 1]
    # The offset leans on what reveals mud: colour and the slip history, not the (constant) goal.
    shares = dict(zip(planner.offset.modalities, planner.offset.modality_weights, strict=True))
    assert shares["colour"] + shares["history"] + shares["expected"] > 0.5


def test_checkpoint_round_trip_and_one_line_errors(tmp_path: Path):
    model = _constant_model(EXPECTED_NAMES, EXPECTED_GROUPS, MODALITIES, [1.0, 0.0])
    path = save_checkpoint(tmp_path / "tral.npz", "tral", {"expected": model}, {"world": "urban"})
    planner = TRALPlanner(checkpoint=path)
    assert planner.checkpoint_path() == path
    assert planner.meta["world"] == "urban"
    task = Task(world="synthetic", section="test", waypoints=np.array([[50.0, 0.0]]), start_pose=np.zeros(3))
    planner.reset(task, 0)
    act = planner.act(_obs(0.0, 0.0, 0.0, False, np.random.default_rng(0)))
    assert act == Action(1.0, 0.0)
    assert planner.act(None) == act  # holds its command between frames

    with pytest.raises(UserError, match=r"missing\.npz is missing; make it with `rider-bench train tral"):
        TRALPlanner(checkpoint=tmp_path / "missing.npz")
    bad = tmp_path / "corrupt.npz"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(UserError, match="corrupt.npz is corrupt"):
        TRALPlanner(checkpoint=bad)
    with pytest.raises(UserError, match="format 1 kind 'tral'"):
        ECGMPlanner(checkpoint=path)  # a TRAL file given to ECGM
    short = _constant_model(EXPECTED_NAMES[:-1], EXPECTED_GROUPS[:-1], MODALITIES, [1.0, 0.0])
    save_checkpoint(tmp_path / "short.npz", "tral", {"expected": short}, {})
    with pytest.raises(UserError, match=f"expects {len(EXPECTED_NAMES)}"):
        load_checkpoint(tmp_path / "short.npz", "tral", ("expected",), {"expected": EXPECTED_NAMES})
    for err in (UserError("x"),):
        assert "\n" not in str(err)


def test_offset_feature_names_extend_the_frame_features():
    assert OFFSET_NAMES[:N_FEATURES] == FEATURE_NAMES
    fx = FeatureExtractor()
    x = fx.features(_obs(0.0, 1.0, 0.0, True, np.random.default_rng(0)), Action(2.0, 0.0))
    assert x.shape == (N_FEATURES,)
    assert x[FEATURE_NAMES.index("slip_ratio_v_1s")] == pytest.approx(0.5)
    assert x[FEATURE_NAMES.index("ground_mean_r")] > x[FEATURE_NAMES.index("ground_mean_b")]  # brown mud


@pytest.fixture(scope="module")
def quick_checkpoints(tmp_path_factory):
    """One tiny real training run of each (10 m of urban train demos, one ECGM rollout round)."""
    from rider_bench.methods.lfd import ecgm, tral

    out = tmp_path_factory.mktemp("lfd")
    tral_path = tral.train(world="urban", section="train", budget="quick", out=out / "tral.npz",
                           progress=False)
    ecgm_path = ecgm.train(world="urban", section="train", budget="quick", out=out / "ecgm.npz",
                           progress=False)
    return out, tral_path, ecgm_path


@pytest.mark.slow
def test_quick_training_gives_checkpoints_that_complete_a_short_trial(quick_checkpoints):
    from rider_bench.sim.episode import run_trial
    from rider_bench.trial import REASONS, EpisodeConfig
    from rider_bench.worlds.testing import flat_world

    out, tral_path, ecgm_path = quick_checkpoints
    with np.load(out / "urban_train_quick_demos.npz", allow_pickle=False) as demos:
        assert demos["features"].shape[1] == N_FEATURES
        assert len(demos["features"]) == len(demos["actions"]) > 50
        assert tuple(demos["feature_names"]) == FEATURE_NAMES
        assert np.all(np.isfinite(demos["features"]))
        assert demos["actions"][:, 0].max() > 0.5  # the expert drove

    world = flat_world(route_length=6.0)
    config = EpisodeConfig(max_time=20.0)
    for planner in (TRALPlanner(checkpoint=tral_path), ECGMPlanner(checkpoint=ecgm_path)):
        assert planner.checkpoint_path() == (tral_path if planner.name == "tral" else ecgm_path)
        result = run_trial(world, planner, config, seed=0)
        assert result.reason in REASONS
        assert result.reason not in ("planner_error", "planner_timeout"), result.error
        assert result.n_frames > 10
    ecgm_planner = ECGMPlanner(checkpoint=ecgm_path)
    assert ecgm_planner.meta["rounds"] == 1
    assert ecgm_planner.offset.weights.shape == (len(OFFSET_NAMES), 2)


def test_route_features_follow_the_route_polyline():
    route = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 20.0]])
    task = Task(world="synthetic", section="test", waypoints=route, start_pose=np.zeros(3))
    fx = FeatureExtractor()
    fx.reset(15.0, task)
    rng = np.random.default_rng(0)
    base = _obs(0.0, 1.0, 0.0, False, rng)

    # Robot 1 m left of the first leg, facing along it, 4 m before the corner.
    state = replace(base.state, position=np.array([16.0, 1.0, 0.0]))
    x = fx.features(replace(base, state=state), Action(1.0, 0.0))
    f = dict(zip(FEATURE_NAMES, x, strict=True))
    assert f["route_cross_track"] == pytest.approx(1.0)
    assert f["route_bearing_3m"] == pytest.approx(np.arctan2(-1.0, 3.0))
    assert f["route_bearing_6m"] > 0.0  # the route turns left 4 m ahead
    assert f["route_turn_ahead"] == pytest.approx(np.pi / 2)
    assert f["route_heading_error"] == pytest.approx(0.0)


@pytest.mark.slow
def test_expert_keeps_its_footprint_off_a_trench_beside_its_route():
    """Ground too steep to drive is kept clear of like an obstacle: a plan along a trench's lip
    once had the wheels over it (docs/worlds.md, "Generated variants the privileged expert finishes")."""
    from rider_bench.methods.expert import ExpertPlanner
    from rider_bench.worlds.testing import flat_world

    def trench(x, y):  # 1 m deep, its near lip 0.6 m left of the straight route
        return np.where((np.abs(y - 1.6) < 1.0) & (x > 3.0) & (x < 9.0), -1.0, 0.0)

    world = flat_world(route_length=12.0, heights=trench)
    expert = ExpertPlanner()
    expert.reset_with_world(Task(world="flat", section="test", waypoints=world.route, start_pose=np.zeros(3)),
                            world)
    grid_y, grid_x = np.gradient(world.heights.astype(np.float64), world.resolution)
    steep = np.hypot(grid_x, grid_y) > expert.cfg.path.max_slope
    iy, ix = np.nonzero(steep)
    cells = np.c_[world.origin[0] + (ix + 0.5) * world.resolution,
                  world.origin[1] + (iy + 0.5) * world.resolution]
    gap = np.min(np.linalg.norm(expert.path[:, None, :] - cells[None, :, :], axis=2), axis=1)
    assert gap.min() >= expert.cfg.path.half_width + expert.cfg.path.margin - world.resolution
    assert expert.path[:, 1].min() < -0.3  # it moved over, away from the lip, to keep that
    assert np.linalg.norm(expert.path[-1] - world.route[-1]) < 0.5


def test_expert_plans_around_a_pole_and_reaches_the_goal():
    from rider_bench.methods.expert import ExpertPlanner
    from rider_bench.sim.episode import run_trial
    from rider_bench.trial import EpisodeConfig
    from rider_bench.worlds.testing import flat_world
    from rider_bench.worlds.world import Obstacle

    pole = Obstacle(kind="lamp", shape="cylinder", x=6.0, y=0.0, yaw=0.0, size=(0.12, 0.12, 4.0),
                    color=(0.3, 0.3, 0.3))
    world = flat_world(route_length=12.0, obstacles=(pole,))
    expert = ExpertPlanner()
    task = Task(world="flat", section="test", waypoints=world.route, start_pose=np.zeros(3))
    expert.reset_with_world(task, world)
    clearance = np.hypot(expert.path[:, 0] - pole.x, expert.path[:, 1] - pole.y) - pole.size[0]
    assert clearance.min() >= expert.cfg.path.half_width + expert.cfg.path.margin - 0.05
    assert np.linalg.norm(expert.path[-1] - world.route[-1]) < 0.5

    class _FlatWorldExpert(ExpertPlanner):  # the flat test world is not a named world: hand it over
        def reset(self, task, seed):
            self.reset_with_world(task, world)

    result = run_trial(world, _FlatWorldExpert(), EpisodeConfig(max_time=40.0), seed=0)
    assert result.reason == "goal", (result.reason, result.error)
