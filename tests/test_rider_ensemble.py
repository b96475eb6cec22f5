"""rider-ensemble: behaviour learners on one world model, chosen between by rehearsal
(methods/rider/ensemble.py), and checkpoints that carry them."""

from __future__ import annotations

import numpy as np
import torch
from test_rider_selection import CFG, WallAhead, zero_critic

from rider_bench.methods.rider.behavior import Actor, Critic
from rider_bench.methods.rider.checkpoint import RiderNetworks, load_checkpoint, save_checkpoint
from rider_bench.methods.rider.config import RiderConfig
from rider_bench.methods.rider.ensemble import RiderEnsemblePlanner, member_returns
from rider_bench.methods.rider.planner import RiderPlanner

SMALL = RiderConfig(latent_dim=16, image_channels=4, elevation_channels=4, embed_dim=64, state_hidden=16,
                    gru_hidden=32, head_hidden=32, actor_hidden=32, critic_hidden=32)


class Holds(Actor):
    """An actor whose mean is one fixed normalised command."""

    def __init__(self, cfg: RiderConfig, command: tuple[float, float]) -> None:
        super().__init__(cfg)
        self.command = torch.tensor([command])

    def mode(self, z, goal):
        return self.command.expand(len(z), -1)


def test_the_member_that_drives_on_wins_on_open_ground_and_the_one_that_stops_before_a_wall():
    members = [(Holds(CFG, (1.0, 0.0)), zero_critic), (Holds(CFG, (-1.0, 0.0)), zero_critic)]
    waypoint = torch.tensor([[30.0, 0.0]])
    open_ground = member_returns(WallAhead(CFG), members, torch.tensor([[100.0, 0, 0, 0]]), waypoint, CFG)
    wall = member_returns(WallAhead(CFG), members, torch.tensor([[2.0, 0, 0, 0]]), waypoint, CFG)
    assert open_ground.shape == (2,)
    assert open_ground[0] > open_ground[1]  # progress beats standing still
    assert wall[1] > wall[0]  # 2 m from a wall, driving on for 2 s is a predicted failure
    assert wall[0] < open_ground[0] - 10  # and costs the failure penalty


def test_each_member_is_scored_with_its_own_critic():
    stop = Holds(CFG, (-1.0, 0.0))
    members = [(stop, zero_critic), (stop, lambda z, g: torch.full(z.shape[:-1], 100.0))]
    scores = member_returns(WallAhead(CFG), members, torch.tensor([[100.0, 0, 0, 0]]),
                            torch.tensor([[30.0, 0.0]]), CFG)
    assert scores[1] - scores[0] == torch.tensor(100.0 * CFG.gamma ** CFG.horizon)


def test_a_checkpoint_keeps_its_members_and_one_without_them_saves_as_before(tmp_path):
    nets = RiderNetworks.create(SMALL, seed=0)
    single = save_checkpoint(nets, tmp_path / "one.pt")
    assert "ensemble" not in torch.load(single, weights_only=True)
    assert load_checkpoint(single).members()[0][0].state_dict().keys() == nets.actor.state_dict().keys()
    other = RiderNetworks.create(SMALL, seed=1)
    nets.ensemble = [(other.actor, other.critic)]
    loaded = load_checkpoint(save_checkpoint(nets, tmp_path / "two.pt"))
    assert len(loaded.members()) == 2
    for (a, c), (a2, c2) in zip(loaded.members(), [(nets.actor, nets.critic), (other.actor, other.critic)],
                                strict=True):
        assert all(torch.equal(a.state_dict()[k], a2.state_dict()[k]) for k in a2.state_dict())
        assert all(torch.equal(c.state_dict()[k], c2.state_dict()[k]) for k in c2.state_dict())


def test_the_planner_drives_with_the_best_rehearsed_member_and_with_one_member_is_rider(tmp_path):
    from rider_bench.sim.episode import run_trial
    from rider_bench.trial import EpisodeConfig
    from rider_bench.worlds.testing import flat_world

    nets = RiderNetworks.create(SMALL, seed=0)
    one = save_checkpoint(nets, tmp_path / "one.pt")
    world, config = flat_world(route_length=6.0), EpisodeConfig(max_time=2.0)
    alone = run_trial(world, RiderEnsemblePlanner(one), config, seed=0)
    rider = run_trial(world, RiderPlanner(one), config, seed=0)
    assert np.isclose(alone.distance, rider.distance) and np.isclose(alone.time, rider.time)

    other = RiderNetworks.create(SMALL, seed=1)
    nets.ensemble = [(other.actor, other.critic), (Actor(SMALL), Critic(SMALL))]
    planner = RiderEnsemblePlanner(save_checkpoint(nets, tmp_path / "three.pt"))
    result = run_trial(world, planner, config, seed=0)
    assert result.reason not in ("planner_error", "planner_timeout"), result.error
    assert planner.last_scores is not None and planner.last_scores.shape == (3,)
    assert planner._driving == int(torch.argmax(planner.last_scores))
    assert planner.config()["ensemble_members"] == 3


def test_rider_drives_the_mean_of_its_members_commands(tmp_path):
    planner = RiderPlanner(save_checkpoint(RiderNetworks.create(SMALL), tmp_path / "one.pt"))
    planner.nets.actor = Holds(SMALL, (1.0, 0.0))
    planner._z = torch.zeros(1, SMALL.latent_dim)
    assert torch.allclose(planner._normalised_action(None), torch.tensor([[1.0, 0.0]]))  # one actor
    planner.nets.ensemble = [(Holds(SMALL, (-1.0, 0.5)), Critic(SMALL))]
    assert torch.allclose(planner._normalised_action(None), torch.tensor([[0.0, 0.25]]))
