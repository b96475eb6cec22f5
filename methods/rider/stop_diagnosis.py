"""Why the planner stops: drive the shipped RIDER on an eval route for 25 s, then score constant
commands from its stopped frames in its own model (imagined 2-s return, and P(fail) after 8
model steps; the return split into eq. (2)'s terms, the failure penalty and the critic's value
at the end, which rider-select adds), beside the actor's own mean command and the distance to
the waypoint it was heading for. If the model rates driving on above stopping
while the actor stops, the actor, not the world model, is what stands still.

    python -m rider_bench.methods.rider.stop_diagnosis --world urban [--select]
"""

from __future__ import annotations

import argparse

import torch

from rider_bench.rewards import FINAL_WEIGHTS

from .diagnostics import episode_latents, failure_probability
from .features import goal_features
from .rehearsal import held_command_returns

# (normalised v, normalised omega): v = -1 is standing still, 0 is half speed, 1 full speed
COMMANDS = {"stop": (-1.0, 0.0), "0.75 m/s straight": (-0.5, 0.0), "1.5 m/s straight": (0.0, 0.0),
            "3 m/s straight": (1.0, 0.0), "1.5 m/s turning left": (0.0, 0.5),
            "1.5 m/s turning right": (0.0, -0.5)}
STOPPED_SPEED = 0.05  # m/s


def drive(world_name: str, seconds: float, checkpoint: str | None, select: bool = False,
          section: str = "eval", planner_class=None, variant: int = 0):
    """One episode of the planner (`rider`, `rider-select` with `select`, or `planner_class`, a
    RiderPlanner subclass) on the route of the section's world `variant` (0: its own; then the
    generated ones, as `rider-bench run --variants`) at the training rates -> (planner, record)."""
    from rider_bench.sim.episode import Episode
    from rider_bench.trial import EpisodeConfig
    from rider_bench.worlds.variants import load_variant

    from .data import record_episode
    from .planner import RiderPlanner
    from .selection import RiderSelectPlanner

    planner = (planner_class or (RiderSelectPlanner if select else RiderPlanner))(checkpoint)
    cfg = planner.cfg

    class AsCollectionPolicy:
        name = "rider"

        def reset(self, task) -> None:
            planner.reset(task, 0)

        def act(self, obs):
            return planner.act(obs)

    episode = Episode(load_variant(world_name, section, variant),
                      EpisodeConfig(obs_hz=cfg.model_hz, control_hz=cfg.collect_control_hz,
                                    max_speed=cfg.max_speed, max_omega=cfg.max_omega), seed=0)
    try:
        return planner, record_episode(episode, AsCollectionPolicy(), cfg, 1, int(seconds * cfg.model_hz),
                                       FINAL_WEIGHTS)
    finally:
        episode.close()


def score_stopped_frames(planner, rec, last: int = 20) -> dict:
    """`score_frames` on the last `last` frames where the robot stood still (after the first 20)."""
    stopped = [t for t in range(rec.length) if rec.arrays["speed"][t] < STOPPED_SPEED and t > 20][-last:]
    return score_frames(planner, rec, stopped)


@torch.no_grad()
def score_frames(planner, rec, stopped: list[int]) -> dict:
    """Each of COMMANDS held from each frame in `stopped`, in the planner's own model."""
    nets, cfg = planner.nets, planner.cfg
    episode = {"frames": rec.length, "reason": rec.reason, "progress_m": rec.progress,
               "stopped_frames": len(stopped)}
    if not stopped:  # it never stood still: nothing to score (the networks reject an empty batch)
        return {**episode, "waypoint_distance_m": float("nan"), "commands": {}, "actor_mean_normalised": None}
    z = episode_latents(nets, rec)[stopped]
    waypoints = torch.as_tensor(rec.arrays["waypoint"][stopped]).float()
    scores = {}
    for name, command in COMMANDS.items():
        held = torch.tensor([command])
        parts: dict[str, torch.Tensor] = {}
        with_critic = held_command_returns(nets.model, nets.actor, z, waypoints, held.expand(len(z), 2),
                                           torch.full((len(z),), cfg.horizon), FINAL_WEIGHTS, cfg,
                                           critic=nets.critic, breakdown=parts)
        returns = with_critic - parts["critic"]  # the 2-s return alone; rider-select adds the critic
        zk = z  # all frames at once: P(fail) after 8 model steps of the command
        for _ in range(8):
            zk = nets.model.dynamics(zk, held.expand(len(zk), 2)).mean
        p_fail = failure_probability(nets.model, zk, cfg)
        # the TTC head's time to collision of the command from the stopped frames (what the arc
        # danger reads in rehearsals, 0 below arc_danger_time = a predicted contact)
        ttc = nets.model.time_to_collision(z, held.expand(len(z), 2)) * cfg.ttc_cap
        scores[name] = {"return": float(returns.mean()), "p_fail_after_8": float(p_fail.mean()),
                        "ttc_s": float(ttc.mean()),
                        "terms": {k: round(float(v.mean()), 3) for k, v in parts.items()}}
    actor = nets.actor.mode(z, goal_features(waypoints, cfg.goal_feature_range))
    return {**episode, "waypoint_distance_m": float(waypoints.norm(dim=-1).mean()), "commands": scores,
            "actor_mean_normalised": actor.mean(0).tolist()}


def main(argv: list[str] | None = None) -> None:
    import json

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="urban")
    parser.add_argument("--seconds", type=float, default=25.0)
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--section", default="eval", choices=["train", "eval"])
    parser.add_argument("--select", action="store_true", help="drive rider-select instead of rider")
    parser.add_argument("--variant", type=int, default=0, help="the section's world (0: its own route)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    planner, rec = drive(args.world, args.seconds, args.checkpoint, args.select, args.section,
                         variant=args.variant)
    print(json.dumps(score_stopped_frames(planner, rec), indent=2))


if __name__ == "__main__":
    main()
