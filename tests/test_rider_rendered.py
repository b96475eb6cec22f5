"""Frames cast without physics (methods/rider/rendered.py): approaches, labels, the frame loss,
and the trainer's use of them."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from rider_bench.methods.rider.config import RiderConfig
from rider_bench.methods.rider.losses import frame_head_losses
from rider_bench.methods.rider.rendered import RENDERED_KEYS, ApproachRenderer, RenderedSet, render_frames
from rider_bench.methods.rider.world_model import WorldModel
from rider_bench.sim.danger import footprint_distances, wedge_clearance
from rider_bench.worlds.testing import flat_world
from rider_bench.worlds.world import Obstacle

SMALL = RiderConfig(latent_dim=8, embed_dim=32, gru_hidden=32, head_hidden=32, actor_hidden=32,
                    critic_hidden=32, state_hidden=16)


def wall_world():
    """Concrete with one wall 6 m long across the route at x = 12 m."""
    wall = Obstacle("wall", "box", 12.0, 0.0, 0.0, (0.4, 6.0, 2.0), (0.6, 0.6, 0.6))
    return flat_world(route_length=24.0, obstacles=(wall,), width=24.0)


@pytest.fixture(scope="module")
def approaches():
    renderer = ApproachRenderer(wall_world(), RiderConfig(), np.random.default_rng(0))
    return renderer, [renderer.sequence() for _ in range(12)]


def test_an_approach_closes_on_the_wall_and_stops_short_of_touching_it(approaches):
    renderer, sequences = approaches
    sequences = [s for s in sequences if s]
    assert len(sequences) >= 8  # free starts are found on open ground
    for seq in sequences:
        gaps = [footprint_distances(renderer.obstacles, *map(float, pose)).min() for pose in seq["pose"]]
        assert gaps[-1] < gaps[0] and min(gaps) > 0.0  # nearer at the end, never inside the wall
        assert set(seq) == set(RENDERED_KEYS) and all(len(v) == len(seq["pose"]) for v in seq.values())
    closest = min(float(footprint_distances(renderer.obstacles, *map(float, p)).min())
                  for s in sequences for p in s["pose"])
    assert closest < 0.5  # the close range physics episodes rarely record


def test_rendered_labels_are_the_true_labels_at_the_frames_pose(approaches):
    renderer, sequences = approaches
    seq = next(s for s in sequences if s)
    for i in (0, len(seq["pose"]) // 2, len(seq["pose"]) - 1):
        x, y, yaw = map(float, seq["pose"][i])
        np.testing.assert_allclose(seq["clearance"][i], wedge_clearance(renderer.obstacles, x, y, yaw),
                                   atol=1e-5)
    # The camera sees the wall: the last frame (nearest the wall) has depth returns under 3 m.
    assert (seq["depth"][-1] < 3.0).any()
    assert seq["known"][-1].any()  # the LiDAR's map holds cells by then


def test_a_rendered_batch_is_one_frame_windows_and_saves_and_loads(approaches, tmp_path):
    _, sequences = approaches
    rendered = RenderedSet.of(sequences)
    batch = rendered.sample(5, np.random.default_rng(1))
    assert batch.shape == (5, 1) and batch.motion_mask.sum() == 0  # no motion is taught
    rendered.save(tmp_path / "r.npz")
    again = RenderedSet.load(tmp_path / "r.npz")
    assert again.frames == rendered.frames
    np.testing.assert_array_equal(again.arrays["clearance"], rendered.arrays["clearance"])


def test_the_frame_loss_fits_the_heads_and_never_reaches_the_dynamics(approaches):
    _, sequences = approaches
    rendered = RenderedSet.of(sequences)
    torch.manual_seed(0)
    model = WorldModel(SMALL)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    rng = np.random.default_rng(0)
    fixed = rendered.sample(32, rng)
    with torch.no_grad():
        first = float(frame_head_losses(model, fixed, SMALL)["frame_clearance"])
    for _ in range(60):
        losses = frame_head_losses(model, rendered.sample(32, rng), SMALL)
        opt.zero_grad()
        losses["total"].backward()
        assert all(p.grad is None or not p.grad.any() for p in model.dynamics.parameters())
        opt.step()
    with torch.no_grad():
        assert float(frame_head_losses(model, fixed, SMALL)["frame_clearance"]) < 0.5 * first


def test_render_frames_reaches_its_count_on_a_world_with_obstacles():
    rendered = render_frames(wall_world(), RiderConfig(), 40, seed=3)
    assert rendered.frames >= 40
    assert np.isfinite(rendered.arrays["probe_ttc"]).all() and (rendered.arrays["probe_ttc"] <= 1.0).all()


@pytest.mark.slow
def test_quick_training_renders_pretrains_and_mixes_and_a_resume_reloads_the_frames(tmp_path, monkeypatch):
    from rider_bench.methods.rider import rendered as rendered_module
    from rider_bench.methods.rider import trainer
    from rider_bench.methods.rider.checkpoint import load_checkpoint

    settings = {"rendered_frames": 30, "rendered_pretrain_updates": 3, "rendered_batch": 8}
    ckpt = trainer.train(world=wall_world(), budget="quick", out=tmp_path / "r.pt", progress=False,
                         settings=settings)
    nets = load_checkpoint(ckpt)
    assert nets.meta["rendered_frames"] >= 30 and nets.cfg.rendered_frames == 30
    assert trainer.rendered_path(tmp_path / "r.pt").is_file()

    def no_render(*args, **kwargs):
        raise AssertionError("a resumed run rendered its frames again")

    monkeypatch.setattr(rendered_module.ApproachRenderer, "sequence", no_render)
    nets.meta = {**nets.meta, "wall_minutes": 0.0}  # not spent: it fits again, with the saved frames
    from rider_bench.methods.rider.checkpoint import save_checkpoint
    save_checkpoint(nets, tmp_path / "r.pt")
    trainer.train(world=wall_world(), budget="quick", out=tmp_path / "r.pt", progress=False,
                  resume=tmp_path / "r.pt")
