"""Which start map tells a hit from a free command on real frames: the clearance head's 8 sectors
(read by bearing or as points), T_u's own per-cell obstacle scores, or a fixed height rule.

`rider_map_oracle.py` measures the map geometries on the simulator's true clearances; this
measures what a rehearsal would actually read, on recorded frames of unseen urban eval episodes
(as `diagnostics` collects them: noisy-expert drives and near-miss runs that hold their course
into an obstacle). For every frame, the command it took and its 4 probe commands, each held for
one horizon (2 s) with exact unicycle motion: the map's contact against the frame's true time
to collision (a hit: under 2 s).

Maps (each built from the frame alone, held fixed in its frame for the horizon):
  head, bearing     the checkpoint's clearance head, `swept_map = "bearing"`
  head, points      the same 8 clearances, `swept_map = "points"` (free_space.PointMap.from_sectors)
  label, bearing    the frame's true clearance labels, read by bearing (the geometry's own limit)
  label, points     the same, as points
  label, sweeps     the frame's 24 true footprint sweeps as points (`swept_map = "sweeps"`' geometry)
  head, sweeps      the checkpoint's sweep head (checkpoints with sweep_head), as points
  cells (T_u)       T_u's LocalClearance cell scores (the learned 3x3 scorer the clearance read-outs
                    come from; checkpoints with grid_local_clearance), every cell centre weighted by
                    its score (PointMap.from_cells)
  cells (rule)      known grid cells over 0.3 m tall, weight 1: a fixed reading of the robot's own
                    elevation map, for reference

Run: .venv/bin/python benchmarks/rider_map_readings.py [--checkpoint methods/checkpoints/rider.pt]
         [--episodes 3] [--crashes 10] [--seconds 25] [--margin 0.25]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rider_map_oracle import fine_map_stops, held_point_stops, held_stops  # noqa: E402

from rider_bench.methods.rider.behavior import scale_action  # noqa: E402
from rider_bench.methods.rider.checkpoint import load_checkpoint  # noqa: E402
from rider_bench.methods.rider.diagnostics import eval_episodes  # noqa: E402
from rider_bench.methods.rider.encoder import TALL_CELL  # noqa: E402
from rider_bench.methods.rider.features import encoder_inputs  # noqa: E402
from rider_bench.methods.rider.free_space import PointMap  # noqa: E402
from rider_bench.methods.rider.rehearsal import SweptClearance  # noqa: E402
from rider_bench.worlds.generate import load_world  # noqa: E402


def commands_of(rec, cfg) -> tuple[torch.Tensor, torch.Tensor]:
    """-> ((T, 5, 2) normalised commands: the taken one and the probes, (T, 5) true TTC in s)."""
    a = rec.arrays
    actions = torch.cat([torch.as_tensor(a["action"])[:, None], torch.as_tensor(a["probe_action"])], 1)
    ttc = torch.cat([torch.as_tensor(a["ttc"])[:, None], torch.as_tensor(a["probe_ttc"])], 1) * cfg.ttc_cap
    return actions.float(), ttc.float()


def stops_of(map_kind: str, frame: dict, commands: torch.Tensor, cfg) -> list[bool]:
    """Whether `map_kind`'s map of one frame stops each of its (K, 2) (v, omega) commands."""
    k = len(commands)
    if map_kind.endswith("sweeps"):
        sweeps = frame["head_sweeps" if map_kind.startswith("head") else "label_sweeps"]
        return fine_map_stops(sweeps * cfg.clearance_cap, cfg, commands)
    if map_kind.endswith("bearing") or map_kind.endswith("points"):
        free = frame["head" if map_kind.startswith("head") else "label"][None].repeat(k, 1)
        local = dataclasses.replace(cfg, swept_map=map_kind.split(", ")[1])
        swept = SweptClearance(free, local)
        return held_stops(swept.advance, local, commands)
    score = frame["cells_tu" if "T_u" in map_kind else "cells_rule"]
    return held_point_stops(PointMap.from_cells(score[None].expand(k, -1, -1)), cfg, commands)


MAPS = ("head, bearing", "head, points", "head, sweeps", "label, bearing", "label, points", "label, sweeps",
        "cells (T_u)", "cells (rule)")


@torch.no_grad()
def frames_of(nets, rec) -> list[dict]:
    cfg, a = nets.cfg, rec.arrays
    image, grid, state = encoder_inputs(a["rgb"], a["depth"], a["elevation"], a["known"], a["state"],
                                        cfg.depth_range, cfg.elevation_scale)
    z = nets.model.encode(image, grid, state).mean
    head = nets.model.reward_heads(z, with_clearance=True).clearance
    head_sweeps = nets.model.sweep_clearance(z)
    local = nets.model.encoder.local
    if local is not None:
        tu = local.cell_scores(nets.model.encoder.grid_input(grid))[:, 0]
    else:
        tu = torch.zeros_like(grid[:, 0])
    rule = ((grid[:, 0] > TALL_CELL / cfg.elevation_scale) & (grid[:, 1] > 0)).float()
    label = torch.as_tensor(a["clearance"]).float()  # metres; the head reads fractions of the cap
    sweeps = torch.as_tensor(a["sweeps"]).float() / cfg.clearance_cap
    return [{"head": head[t], "label": label[t] / cfg.clearance_cap, "cells_tu": tu[t], "cells_rule": rule[t],
             "label_sweeps": sweeps[t], "head_sweeps": None if head_sweeps is None else head_sweeps[t],
             "front": float(label[t, [0, 1, 7]].min())} for t in range(len(z))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=Path("methods/checkpoints/rider.pt"))
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--crashes", type=int, default=10)
    parser.add_argument("--seconds", type=float, default=25.0)
    parser.add_argument("--margin", type=float, default=0.25)
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    if not args.checkpoint.is_file():
        parser.error(f"no checkpoint at {args.checkpoint}")
    torch.set_num_threads(1)
    nets = load_checkpoint(args.checkpoint)
    cfg = dataclasses.replace(nets.cfg, swept_contact_margin=args.margin)
    rng = np.random.default_rng(args.seed)
    drives, crashes = eval_episodes(load_world("urban", section="eval"), cfg, args.episodes, args.crashes,
                                    int(args.seconds * cfg.model_hz), rng)
    recs = drives + crashes
    horizon_s = cfg.horizon / cfg.model_hz
    maps = [m for m in MAPS if nets.cfg.sweep_head or m != "head, sweeps"]
    counts = {m: {"hit": 0, "missed": 0, "free": 0, "stopped": 0, "near_free": 0, "near_stopped": 0}
              for m in maps}
    n_frames = 0
    for rec in recs:
        actions, ttc = commands_of(rec, cfg)
        for t, frame in enumerate(frames_of(nets, rec)):
            n_frames += 1
            commands = scale_action(actions[t], cfg.max_speed, cfg.max_omega, cfg.reverse_fraction)
            hits = (ttc[t] < horizon_s - 1e-6).tolist()
            near = frame["front"] < 2.0
            for m in maps:
                for hit, stop in zip(hits, stops_of(m, frame, commands, cfg), strict=True):
                    c = counts[m]
                    if hit:
                        c["hit"] += 1
                        c["missed"] += not stop
                    else:
                        c["free"] += 1
                        c["stopped"] += stop
                        c["near_free"] += near
                        c["near_stopped"] += near and stop
    print(f"{args.checkpoint}: {n_frames} urban eval frames of {len(recs)} episodes, 5 commands each, "
          f"horizon {horizon_s:.1f} s, margin {args.margin} m")
    for m, c in counts.items():
        pct = lambda a, b, c=c: f"{100 * c[a] / max(c[b], 1):.0f} %"  # noqa: E731
        print(f"{m:15s}: hits missed {c['missed']}/{c['hit']} ({pct('missed', 'hit')}); free commands "
              f"stopped {c['stopped']}/{c['free']} ({pct('stopped', 'free')}), with an obstacle within 2 m "
              f"of the front {c['near_stopped']}/{c['near_free']} ({pct('near_stopped', 'near_free')})")


if __name__ == "__main__":
    main()
