"""Refit RIDER's actor (and critic) offline on a checkpoint's frozen world model, then measure it.

The docs/rider.md figures on the actor (the entropy weight, the final behaviour fit, the stronger
anti-saturation penalty) come from this script. It needs the episodes of the run that wrote the
checkpoint (by default its run's folder, `trainer.episode_folder`: `results/scratch/rider_episodes/`
for the shipped one; not in git).

Run: .venv/bin/python benchmarks/rider_actor_refit.py [--checkpoint methods/checkpoints/rider.pt]
         [--fresh] [--updates 300] [--set actor_entropy=3e-3 ...] [--save OUT.pt]
         [--trials 4 --world urban --section train] [--seed 0] [--last-episodes K] [--average-from N]

It prints, before and after the refit, on 20 replay episodes (drawn from the same folder): the
actor's mean speed command
(mean, median, share under 0.5 m/s), its pre-tanh speed mean and std, and the discounted
imagined return of its mean policy and of constant commands in its own model
(`diagnostics.policy_comparison`); with --trials, the refitted actor then drives that many trials
of the section's route (seeds as `rider-bench run --seed 0` gives them), one line each.
Examples (16 Dec):
  --checkpoint <85-min checkpoint: git show 945c7cd:methods/checkpoints/rider.pt> --fresh --updates 200
      --set actor_entropy=3e-3   (and =3e-4): the entropy comparison of docs/rider.md item 3
  --updates 300 --trials 4 --world urban --section train: the final fit of item 4
  --updates 300 --set actor_mean_penalty=3e-2 --trials 4 --world urban --section train
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _rider_run import checkpoint_and_episodes  # noqa: E402

from rider_bench.methods.rider.checkpoint import RiderNetworks, save_checkpoint  # noqa: E402
from rider_bench.methods.rider.collection import load_episode  # noqa: E402
from rider_bench.methods.rider.config import get_budget  # noqa: E402
from rider_bench.methods.rider.data import ReplayBuffer  # noqa: E402
from rider_bench.methods.rider.diagnostics import episode_latents, policy_comparison  # noqa: E402
from rider_bench.methods.rider.features import goal_features  # noqa: E402
from rider_bench.methods.rider.trainer import Learner  # noqa: E402
from rider_bench.rewards import FINAL_WEIGHTS  # noqa: E402


def parse_overrides(pairs: list[str]) -> dict:
    out = {}
    for pair in pairs:
        key, _, value = pair.partition("=")
        out[key] = json.loads(value)
    return out


@torch.no_grad()
def actor_report(nets: RiderNetworks, episodes: list) -> dict:
    cfg = nets.cfg
    z = torch.cat([episode_latents(nets, r) for r in episodes])
    goal = goal_features(torch.cat([torch.as_tensor(r.arrays["waypoint"]).float() for r in episodes]),
                         cfg.goal_feature_range)
    mean, log_std = nets.actor(z, goal)
    speed = (torch.tanh(mean[:, 0]) + 1) / 2 * cfg.max_speed
    return {"speed_mean": round(float(speed.mean()), 3), "speed_median": round(float(speed.median()), 3),
            "share_under_0.5": round(float((speed < 0.5).float().mean()), 3),
            "pre_tanh_speed_mean": round(float(mean[:, 0].mean()), 2),
            "pre_tanh_speed_std": round(float(log_std[:, 0].exp().mean()), 3),
            **{k: round(v, 2) for k, v in policy_comparison(nets, episodes).items()}}


def drive_trials(checkpoint: Path, world_name: str, section: str, trials: int) -> None:
    from rider_bench.identity import trial_seed
    from rider_bench.methods.rider.planner import RiderPlanner
    from rider_bench.sim.episode import run_trial
    from rider_bench.worlds.generate import load_world

    world = load_world(world_name, section=section)
    for index in range(trials):
        result = run_trial(world, RiderPlanner(checkpoint), seed=trial_seed(0, index))
        print(f"trial {index}: {result.reason} after {result.distance:.1f} m driven, {result.time:.1f} s,"
              f" {result.final_goal_distance:.1f} m from the goal"
              f" {json.dumps(result.cause) if result.cause else ''}")


def fit_with_weight_average(learner: Learner, buffer: ReplayBuffer, rng: np.random.Generator, updates: int,
                            average_from: int, every: int = 10) -> None:
    """`updates` behaviour updates; after update `average_from`, the actor's weights are averaged
    over a snapshot after every `every` more updates (equal weights, torch.optim.swa_utils; the
    first snapshot at average_from + every), and the average becomes the actor. The critic is left
    as fitted."""
    from torch.optim.swa_utils import AveragedModel

    plan = get_budget("full")
    learner.fit_behavior(buffer, plan, FINAL_WEIGHTS, rng, updates=average_from)
    average = AveragedModel(learner.nets.actor)
    done = average_from
    while done < updates:
        step = min(every, updates - done)
        learner.fit_behavior(buffer, plan, FINAL_WEIGHTS, rng, updates=step)
        average.update_parameters(learner.nets.actor)
        done += step
    learner.nets.actor.load_state_dict(average.module.state_dict())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=Path("methods/checkpoints/rider.pt"))
    parser.add_argument("--episodes-dir", type=Path, default=None,
                        help="default: the episode folder of the run that wrote --checkpoint")
    parser.add_argument("--fresh", action="store_true", help="start from a new actor and critic")
    parser.add_argument("--updates", type=int, default=300)
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="a RiderConfig field for the refit (JSON value)")
    parser.add_argument("--save", type=Path, default=None)
    parser.add_argument("--trials", type=int, default=0)
    parser.add_argument("--seed", type=int, default=0,
                        help="the refit's seed: which replay episodes it draws, and its rehearsals' noise")
    parser.add_argument("--last-episodes", type=int, default=0,
                        help="draw the 250 replay episodes from the run's newest K only (0: from all); "
                             "the trainer's final stages see its buffer, the newest 200,000 frames")
    parser.add_argument("--average-from", type=int, default=0,
                        help="after this many updates, the actor's weights averaged (torch's SWA "
                             "AveragedModel) over a snapshot after every 10 more updates to the end "
                             "(0: off)")
    parser.add_argument("--world", default="urban")
    parser.add_argument("--section", default="train")
    args = parser.parse_args()
    nets, paths = checkpoint_and_episodes(args.checkpoint, args.episodes_dir)
    if args.last_episodes > 0:
        paths = paths[-args.last_episodes:]
    nets.cfg = dataclasses.replace(nets.cfg, **parse_overrides(args.overrides))
    if args.fresh:
        fresh = RiderNetworks.create(nets.cfg, 5)
        nets.actor, nets.critic = fresh.actor, fresh.critic
    rng = np.random.default_rng(args.seed)  # the 250 replay episodes drawn, and the probe
    buffer = ReplayBuffer(10**7)
    for i in sorted(rng.choice(len(paths), min(250, len(paths)), replace=False)):
        buffer.add(load_episode(paths[i]))
    probe = [load_episode(paths[i]) for i in rng.choice(len(paths), min(20, len(paths)), replace=False)]
    print(json.dumps({"before": actor_report(nets, probe)}))
    learner = Learner(nets, torch.Generator().manual_seed(args.seed))
    if args.average_from <= 0:
        learner.fit_behavior(buffer, get_budget("full"), FINAL_WEIGHTS, rng, updates=args.updates)
    else:
        fit_with_weight_average(learner, buffer, rng, args.updates, args.average_from)
    print(json.dumps({f"after {args.updates} updates": actor_report(nets, probe)}))
    if args.save or args.trials:
        out = args.save or Path("results/scratch/rider_actor_refit.pt")
        save_checkpoint(nets, out)
        print(f"saved {out}")
        if args.trials:
            drive_trials(out, args.world, args.section, args.trials)


if __name__ == "__main__":
    main()
