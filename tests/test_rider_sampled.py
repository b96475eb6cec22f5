"""rider-sampled: the actor's action drawn once per model period and held (methods/rider/sampled.py)."""

from __future__ import annotations

import torch

from rider_bench.methods.rider.planner import RiderPlanner
from rider_bench.methods.rider.sampled import RiderSampledPlanner


def draws(planner: RiderSampledPlanner, seed: int, steps: int) -> list[torch.Tensor]:
    """The normalised actions over `steps` control periods at a fixed latent (no task: the control
    period is the model period's half, as at the protocol's 15 Hz against 7.5 Hz)."""
    planner.reset(None, seed)
    planner._z = torch.zeros(1, planner.cfg.latent_dim)
    planner._waypoint = torch.tensor([[5.0, 0.0]])
    planner._control_dt = lambda: planner._model_dt / 2
    return [planner._normalised_action(None).clone() for _ in range(steps)]


def test_one_draw_is_held_for_a_model_period_and_the_trial_seed_fixes_the_draws():
    planner = RiderSampledPlanner()
    first = draws(planner, seed=3, steps=6)
    for k in (0, 2, 4):  # two control periods a draw
        assert torch.equal(first[k], first[k + 1])
    assert not torch.equal(first[0], first[2]) and not torch.equal(first[2], first[4])
    again = draws(planner, seed=3, steps=6)
    assert all(torch.equal(a, b) for a, b in zip(first, again, strict=True))
    other = draws(planner, seed=4, steps=6)
    assert not torch.equal(first[0], other[0])


def test_the_draws_spread_around_the_mean_the_rider_planner_runs():
    planner = RiderSampledPlanner()
    samples = torch.cat(draws(planner, seed=0, steps=400)[::2])
    mean = RiderPlanner._normalised_action(planner, None)  # the actor's mean at the same latent
    assert samples.std(dim=0).min() > 0.0 and (samples.abs() <= 1.0).all()
    # tanh of the pre-tanh mean: the draws' median lies near it
    assert torch.allclose(samples.median(dim=0).values, mean[0], atol=0.25)
