"""The last frames before a RIDER checkpoint hits something: what it commanded, and what its heads
read of that command and of the space ahead against the simulator's truth.

docs/rider.md ("Measured: eighteen refits") quotes these traces. It drives the checkpoint on the
section's route at the training rates (`stop_diagnosis.drive`, seed 0) and prints, for each of
the last `--frames` frames: speed, command (v, omega), the time to collision along that command's
arc (true, and the TTC head's), the nearest front-sector clearance (true wedge label, and the
clearance head's) and r_obs (true, and the obstacle head's); then the model's imagined 2-s
return of the command taken and of braking / swerving held from there (`diagnostics.command_returns`,
as `collision_foresight` scores them).

With --ensemble it drives `rider-ensemble` instead and prints, per frame, each member's
imagined return (`ensemble.member_returns`) and which member drove.

Run: .venv/bin/python benchmarks/rider_crash_trace.py [--checkpoint methods/checkpoints/rider.pt]
         [--section train] [--seconds 200] [--frames 12] [--ensemble]
"""

from __future__ import annotations

import argparse

import torch

from rider_bench.methods.rider.behavior import scale_action
from rider_bench.methods.rider.diagnostics import (
    command_returns,
    episode_latents,
    front_clearance_label,
    front_clearance_of,
)
from rider_bench.methods.rider.ensemble import RiderEnsemblePlanner, member_returns
from rider_bench.methods.rider.stop_diagnosis import drive
from rider_bench.rewards import FINAL_WEIGHTS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default="methods/checkpoints/rider.pt")
    parser.add_argument("--world", default="urban")
    parser.add_argument("--section", default="train", choices=["train", "eval"])
    parser.add_argument("--seconds", type=float, default=200.0)
    parser.add_argument("--frames", type=int, default=12)
    parser.add_argument("--variant", type=int, default=0, help="the section's world (0: its own route)")
    parser.add_argument("--ensemble", action="store_true",
                        help="drive rider-ensemble; print its members' scores")
    args = parser.parse_args()
    torch.set_num_threads(1)
    planner, rec = drive(args.world, args.seconds, args.checkpoint, False, args.section,
                         RiderEnsemblePlanner if args.ensemble else None, variant=args.variant)
    cfg, nets = planner.cfg, planner.nets
    print(f"{rec.reason} after {rec.progress:.1f} m of route progress, {rec.length} frames")
    z = episode_latents(nets, rec)
    action = torch.as_tensor(rec.arrays["action"])
    with torch.no_grad():
        ttc = nets.model.time_to_collision(z, action) * cfg.ttc_cap
        heads = nets.model.state_heads(z)
    front_pred = front_clearance_of(heads, cfg.clearance_cap)  # the heads read once
    front_true = front_clearance_label(rec.arrays["clearance"])
    for t in range(max(0, rec.length - args.frames), rec.length):
        v, w = scale_action(action[t], cfg.max_speed, cfg.max_omega, cfg.reverse_fraction).tolist()
        print(f"t-{rec.length - 1 - t:<2d} speed {rec.arrays['speed'][t]:.2f} m/s, command {v:.2f} m/s "
              f"{w:+.2f} rad/s | TTC true {rec.arrays['ttc'][t] * cfg.ttc_cap:.2f} s, "
              f"head {float(ttc[t]):.2f} | "
              f"front clearance true {float(front_true[t]):.2f} m, head {float(front_pred[t]):.2f} | "
              f"r_obs true {rec.arrays['obstacle'][t]:.2f}, head {float(heads.obstacle[t]):.2f}")
    waypoint = torch.as_tensor(rec.arrays["waypoint"]).float()
    for t in range(max(0, rec.length - args.frames), rec.length):
        value = command_returns(nets, z[t:t + 1], waypoint[t:t + 1], action[t:t + 1], FINAL_WEIGHTS)
        scores = ", ".join(f"{name} {v:+.1f}" for name, v in value.items())
        print(f"t-{rec.length - 1 - t:<2d} imagined 2-s return held: {scores}")
    if args.ensemble:
        members = nets.members()
        # each frame's member scores, as the planner ranked them there: the member that drove is
        # their argmax
        scores = [member_returns(nets.model, members, z[t:t + 1], waypoint[t:t + 1], cfg)
                  for t in range(rec.length)]
        for t in range(max(0, rec.length - args.frames), rec.length):
            values = ", ".join(f"{v:+.1f}" for v in scores[t].tolist())
            best = int(scores[t].argmax())
            print(f"t-{rec.length - 1 - t:<2d} members' imagined returns {values} -> member {best}")
        # over the whole drive: how often each member drove, and the spread of their scores
        chosen = torch.tensor([int(s.argmax()) for s in scores])
        spread = torch.tensor([float(s.max() - s.min()) for s in scores])
        shares = torch.bincount(chosen, minlength=len(members)).float() / rec.length
        print("members' share of frames driven " + ", ".join(f"{s:.0%}" for s in shares.tolist())
              + f"; best-minus-worst score median {float(spread.median()):.2f}")

if __name__ == "__main__":
    main()
