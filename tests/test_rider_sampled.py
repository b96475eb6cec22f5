"""`rider`: the actor's action drawn once per model period and held, as eq. (4) writes it
(methods/rider/sampled.py); `rider-mean` runs the mean."""

from __future__ import annotations

import pytest
import torch

from rider_bench.methods.rider.behavior import Actor
from rider_bench.methods.rider.planner import RiderPlanner
from rider_bench.methods.rider.sampled import RiderSampledPlanner
from rider_bench.registry import PlannerLoadError, load_planner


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


class Fixed(Actor):
    """An actor whose every draw is one fixed pre-tanh command."""

    def __init__(self, cfg, command: float) -> None:
        super().__init__(cfg)
        self.command = command

    def sample(self, z, goal, generator):
        return torch.full((len(z), 2), self.command)


def test_with_several_members_each_draw_comes_from_one_member_picked_by_the_trial_seed():
    planner = RiderSampledPlanner()
    planner.nets.actor = Fixed(planner.cfg, 0.5)
    planner.nets.ensemble = [(Fixed(planner.cfg, -0.5), planner.nets.critic)]
    picked = [round(float(a[0, 0]), 4) for a in draws(planner, seed=1, steps=80)[::2]]
    assert set(picked) == {round(float(torch.tanh(torch.tensor(0.5))), 4),
                           round(float(torch.tanh(torch.tensor(-0.5))), 4)}
    assert picked == [round(float(a[0, 0]), 4) for a in draws(planner, seed=1, steps=80)[::2]]


def test_rider_is_the_draw_and_rider_mean_the_mean():
    assert isinstance(load_planner("rider"), RiderSampledPlanner)
    mean = load_planner("rider-mean")
    assert type(mean) is RiderPlanner and mean.name == "rider-mean"
    assert load_planner("rider").config()["execution"].startswith("sampled")


def test_the_retired_name_says_what_it_became():
    with pytest.raises(PlannerLoadError, match="renamed: it is `rider`"):
        load_planner("rider-sampled")
