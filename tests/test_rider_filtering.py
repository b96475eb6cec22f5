"""rider-filter: z as a belief that D_v predicts and each frame corrects
(methods/rider/filtering.py)."""

from __future__ import annotations

from types import SimpleNamespace

import torch
from test_rider_selection import CFG

from rider_bench.methods.rider.filtering import RiderFilterPlanner, fuse
from rider_bench.methods.rider.latent import Gaussian
from rider_bench.methods.rider.planner import RiderPlanner

FRAME_DT = 1.0 / 15.0  # the protocol's frames: two per model step at 7.5 Hz


class DriftingModel:
    """A known D_v: every model step adds 1 to each coordinate of z, with std 0.5; the robot does not move."""

    def dynamics(self, z, action):
        return Gaussian(z + 1.0, torch.full_like(z, 0.5))

    def displacement(self, z, action):
        return torch.zeros(*z.shape[:-1], 3)


def on_toy_model(planner_cls):
    planner = planner_cls()
    planner.nets = SimpleNamespace(model=DriftingModel(), cfg=CFG, ensemble=False)
    planner.cfg, planner._model_dt = CFG, 1.0 / CFG.model_hz
    planner.reset(None, 0)
    return planner


def posterior(value: float, std: float = 0.5) -> Gaussian:
    return Gaussian(torch.full((1, 4), value), torch.full((1, 4), std))


def test_fuse_is_the_precision_weighted_product():
    equal = fuse(posterior(0.0), posterior(4.0))
    assert torch.allclose(equal.mean, torch.full((1, 4), 2.0))
    assert torch.allclose(equal.std, torch.full((1, 4), 0.5 / 2**0.5))
    sharp = fuse(posterior(0.0, std=1.0), posterior(4.0, std=0.1))  # precision 1 against 100
    assert torch.allclose(sharp.mean, torch.full((1, 4), 400.0 / 101.0))


def test_the_paper_execution_takes_each_frame_as_it_comes():
    planner = on_toy_model(RiderPlanner)
    for value in (0.0, 4.0, 10.0):
        planner._on_frame(posterior(value), FRAME_DT)
    assert torch.equal(planner._z, torch.full((1, 4), 10.0))


def test_the_filter_starts_from_the_first_frame_and_moves_half_way_at_the_next():
    planner = on_toy_model(RiderFilterPlanner)
    planner._on_frame(posterior(0.0), FRAME_DT)
    assert torch.equal(planner._z, torch.zeros(1, 4))
    planner._on_frame(posterior(4.0), FRAME_DT)  # half a model step later: no D_v step is due
    assert torch.allclose(planner._z, torch.full((1, 4), 2.0))


def test_when_a_model_step_is_due_the_filter_fuses_the_frame_with_d_v_s_prediction():
    planner = on_toy_model(RiderFilterPlanner)
    planner._on_frame(posterior(0.0), 2 * FRAME_DT)
    planner._on_frame(posterior(3.0), 2 * FRAME_DT)  # one model period later: D_v predicts 0 + 1
    assert torch.allclose(planner._z, torch.full((1, 4), 2.0))  # (1 + 3) / 2, both stds 0.5
    assert torch.allclose(planner._belief_std, torch.full((1, 4), 0.5 / 2**0.5))


def test_a_confident_frame_overrules_the_prediction():
    planner = on_toy_model(RiderFilterPlanner)
    planner._on_frame(posterior(0.0), 2 * FRAME_DT)
    planner._on_frame(posterior(3.0, std=0.01), 2 * FRAME_DT)
    assert torch.allclose(planner._z, torch.full((1, 4), 3.0), atol=1e-3)


def test_between_frames_the_belief_is_d_v_s_and_a_reset_forgets_it():
    planner = on_toy_model(RiderFilterPlanner)
    planner._on_frame(posterior(0.0), FRAME_DT)
    planner._pending = planner._model_dt
    planner._advance()
    assert torch.allclose(planner._z, torch.ones(1, 4))
    assert torch.allclose(planner._belief_std, torch.full((1, 4), 0.5))
    planner.reset(None, 1)
    planner._on_frame(posterior(7.0), FRAME_DT)
    assert torch.equal(planner._z, torch.full((1, 4), 7.0))


def test_at_two_frames_a_model_step_the_frame_between_steps_moves_the_belief_a_third_of_the_way():
    planner = on_toy_model(RiderFilterPlanner)
    # the first frame, one between steps, one with a D_v step (0 + 1, fused with 0)
    for value in (0.0, 0.0, 0.0):
        planner._on_frame(posterior(value), FRAME_DT)
    assert torch.allclose(planner._z, torch.full((1, 4), 0.5))
    assert torch.allclose(planner._belief_std, torch.full((1, 4), 0.5 / 2**0.5))
    planner._on_frame(posterior(3.5), FRAME_DT)  # no step due: the belief (std 0.354) against the frame (0.5)
    assert torch.allclose(planner._z, torch.full((1, 4), 0.5 + (3.5 - 0.5) / 3))
