"""Does T_u's front-clearance reading generalise to the eval map at close range, and what helps?

A proxy for T_u's part of training, cheap enough to compare remedies: T_u's architecture
(`encoder.TraversabilityEncoder`) plus a clearance head on its posterior mean, fitted from
scratch by supervised regression on the frames of a training run's replay (every `--stride`-th
frame of `results/scratch/rider_clean_episodes/`, written by `rider-bench train rider`), and
measured on frames of the urban *eval* section that no run trains on: front-clearance R^2 and
`diagnostics.close_range_report`'s bins (is an obstacle within 0.3 m read as 1 m or more
farther than it is, split by whether the camera sees anything within 1 m). The shipped
checkpoint misreads obstacles beside the front corner on eval (docs/rider.md, the crash trace);
this measures whether the proxy shows the same and which input treatment removes it:

Readers, nothing fitted (`--on-replay`: measured on every 4th replay episode instead):
  shipped           the shipped checkpoint's T_u and clearance head (or --checkpoint's), for reference
  rule-ahead        a fixed rule: the nearest known grid cell over 0.3 m whose centre is ahead of
                    the robot's centre, its nearest point's distance to the footprint
  rule-sectors      the same per sector by the cell's bearing (encoder.grid_sector_distances)
  shipped-min-rule  the minimum of the shipped reading and rule-sectors
Fitted variants:
  baseline   the inputs as training gives them
  dropout    the camera image zeroed for 30 % of the frames of each batch (the elevation grid
             must carry what the camera cannot see)
  grid-only  the camera image always zeroed (what the elevation grid alone can tell)
  augment    the image shifted by up to 4 pixels and its brightness scaled by 0.8-1.2
  coord      RiderConfig.grid_coordinates: the elevation grid with three constant channels
             beside its two, each cell's x and y in the robot frame and its distance to the
             footprint (CoordConv, Liu et al. 2018; encoder.footprint_coordinates)
  sectors    RiderConfig.grid_sector_distances: beside the learned features, per sector the
             footprint distance of the nearest tall known grid cell (encoder.grid_sector_distances)
  local      not T_u: a small stride-1 convolution over the grid alone scores each cell as
             obstacle or not, and each sector's clearance is the fixed geometric read-out of
             those scores (the nearest scored cell's footprint distance); fitted end to end on
             the same labels. Position-equivariant by construction, where T_u's flatten and
             fully connected layers learn each place in the grid separately
  local-fused RiderConfig.grid_local_clearance: T_u with that scorer's 8 read-outs among its
             fused features and the scorer's own loss beside the head's; the head reads z

With `--extra` a variant also fits on urban *train* episodes of approaches that pass beside
obstacles (`--collect-side N` writes them): whether that coverage, which the shipped run's
head-on near-miss controller did not give, closes the gap. With `--rendered N` it also fits on N
frames cast without physics on the urban train map (methods/rider/rendered.py; rendered once,
kept in the output folder): whether the rendered set the trainer can pretrain on does.
`--replay` names the physics episodes fitted on (a `--budget full` run's `<out>_episodes/`).

Run (one variant a process, one thread each; the frame sets are collected once):
  .venv/bin/python benchmarks/rider_encoder_generalisation.py --collect-eval 30 [--collect-side 300]
  .venv/bin/python benchmarks/rider_encoder_generalisation.py --variant baseline [--updates 4000] [--extra]
  .venv/bin/python benchmarks/rider_encoder_generalisation.py --variant local-fused \
      --replay results/scratch/s22/full/rider_episodes [--rendered 20000]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rider_bench.methods.rider.collection import load_episode, save_episode, saved_episodes  # noqa: E402
from rider_bench.methods.rider.config import RiderConfig  # noqa: E402
from rider_bench.methods.rider.diagnostics import (  # noqa: E402
    close_range_bins,
    close_range_line,
    nearest_depth_above_horizon,
    r_squared,
)
from rider_bench.methods.rider.encoder import (  # noqa: E402
    TALL_CELL,
    LocalClearance,
    TraversabilityEncoder,
    grid_sector_distances,
)  # noqa: E402
from rider_bench.methods.rider.features import encoder_inputs  # noqa: E402
from rider_bench.methods.rider.heads import FRONT_SECTORS as FRONT  # noqa: E402
from rider_bench.planner import ELEVATION_RESOLUTION  # noqa: E402
from rider_bench.sim.danger import HALF_LENGTH, HALF_WIDTH  # noqa: E402

REPLAY = Path("results/scratch/rider_clean_episodes")
EVAL_SET = Path("results/scratch/encoder_eval_frames")
SIDE_SET = Path("results/scratch/encoder_side_approaches")  # urban train, `--collect-side`
READERS = ("shipped", "rule-ahead", "rule-sectors", "shipped-min-rule")  # nothing fitted
FITTED = ("baseline", "dropout", "grid-only", "augment", "coord", "sectors", "local", "local-fused")
VARIANTS = READERS + FITTED


def collect_side_approaches(episodes: int, seed: int) -> None:
    """Urban *train* frames of near-miss approaches that aim up to 1.2 m beside the obstacle
    (`NearMissPolicy(aim_offset=1.2)`, every reaction), 15 s each: the coverage the shipped run's
    near-miss controller (head-on only) did not give; for `--extra`."""
    from rider_bench.methods.rider.data import Collector, NearMissPolicy
    from rider_bench.rewards import FINAL_WEIGHTS
    from rider_bench.worlds.generate import load_world

    cfg = RiderConfig()
    rng = np.random.default_rng(seed + 100)
    collector = Collector(load_world("urban", section="train"), cfg, 60.0, rng)
    policy = NearMissPolicy(collector.episode.obstacles, rng, aim_offset=1.2)
    try:
        for i in range(episodes):
            rec = collector.collect(policy, int(15 * cfg.model_hz), FINAL_WEIGHTS)
            save_episode(SIDE_SET, i, rec)
            if i % 10 == 0:
                print(f"side-approach episode {i}: {rec.length} frames, {rec.reason}", flush=True)
    finally:
        collector.close()


def collect_eval(episodes: int, seed: int) -> None:
    """Urban eval frames: a third each noisy expert, near-miss approaches (brake, swerve or none)
    and rammers (drive at an obstacle, never react), 15 s each; the approaches aim up to 1.2 m
    beside the obstacle, so some pass it at the front corner, out of the camera's view. Then the
    shipped checkpoint's drive on the eval route (seed 0, training rates) until it fails."""
    from rider_bench.methods.rider.data import Collector, NearMissPolicy, NoisyExpertPolicy
    from rider_bench.methods.rider.stop_diagnosis import drive
    from rider_bench.rewards import FINAL_WEIGHTS
    from rider_bench.worlds.generate import load_world

    cfg = RiderConfig()
    rng = np.random.default_rng(seed)
    collector = Collector(load_world("urban", section="eval"), cfg, 60.0, rng)
    obstacles = collector.episode.obstacles
    policies = [NoisyExpertPolicy(collector.world, rng), NearMissPolicy(obstacles, rng, aim_offset=1.2),
                NearMissPolicy(obstacles, rng, reactions=("none",), aim_offset=1.2)]
    try:
        for i in range(episodes):
            rec = collector.collect(policies[i % 3], int(15 * cfg.model_hz), FINAL_WEIGHTS)
            save_episode(EVAL_SET, i, rec)
            print(f"eval episode {i}: {rec.length} frames, {rec.reason}", flush=True)
    finally:
        collector.close()
    # The shipped checkpoint's own drive on the eval route until it fails (the traced crash).
    _, rec = drive("urban", 160.0, None, False)
    save_episode(EVAL_SET, episodes, rec)
    print(f"eval episode {episodes}: the shipped rider, {rec.length} frames, {rec.reason}", flush=True)


class ClearanceProxy(nn.Module):
    def __init__(self, cfg: RiderConfig) -> None:
        super().__init__()
        self.encoder = TraversabilityEncoder(cfg)
        self.head = nn.Sequential(nn.Linear(cfg.latent_dim, cfg.head_hidden), nn.ELU(),
                                  nn.Linear(cfg.head_hidden, 8))

    def forward(self, image, grid, state, with_local: bool = False):
        """(N, 8) clearance / cap; with `with_local`, also the encoder's scorer read-outs (or None)."""
        z, local = self.encoder(image, grid, state, with_local=True)
        pred = torch.sigmoid(self.head(z.mean))
        return (pred, local) if with_local else pred


class LocalOnly(nn.Module):
    """The `local` variant: `encoder.LocalClearance` alone, its read-out the prediction."""

    def __init__(self, cfg: RiderConfig) -> None:
        super().__init__()
        self.local = LocalClearance(cfg.clearance_cap)

    def forward(self, image, grid, state):
        return self.local(grid)


def load_frames(paths: list[Path], stride: int) -> dict[str, np.ndarray]:
    keys = ("rgb", "depth", "elevation", "known", "state", "clearance")
    parts: dict[str, list] = {k: [] for k in keys}
    for path in paths:
        rec = load_episode(path)
        for k in keys:
            parts[k].append(rec.arrays[k][::stride])
    return {k: np.concatenate(v) for k, v in parts.items()}


def treat(image: torch.Tensor, variant: str, gen: torch.Generator) -> torch.Tensor:
    """The variant's input treatment of a training batch's (N, 4, H, W) image."""
    if variant == "grid-only":
        return torch.zeros_like(image)
    if variant == "dropout":
        keep = (torch.rand(image.shape[0], generator=gen) >= 0.3).to(image.dtype)
        return image * keep[:, None, None, None]
    if variant == "augment":
        n, _, h, w = image.shape
        padded = nn.functional.pad(image, (4, 4, 4, 4), mode="replicate")
        dx, dy = torch.randint(0, 9, (2,), generator=gen).tolist()
        shifted = padded[:, :, dy:dy + h, dx:dx + w].clone()
        gain = 0.8 + 0.4 * torch.rand(n, 1, 1, 1, generator=gen)
        shifted[:, :3] = (shifted[:, :3] * gain).clamp(0.0, 1.0)
        return shifted
    return image


class FixedReading(nn.Module):
    """The readings that need no fitting (the `READERS`), as (N, 8) clearance / cap."""

    def __init__(self, reader: str, cfg: RiderConfig, checkpoint: Path | None = None) -> None:
        super().__init__()
        from rider_bench.methods.rider.checkpoint import load_checkpoint
        from rider_bench.methods.rider.encoder import footprint_coordinates, sector_of_cells
        from rider_bench.methods.rider.planner import DEFAULT_CHECKPOINT

        self.reader, self.cfg = reader, cfg
        self.nets = load_checkpoint(checkpoint or DEFAULT_CHECKPOINT)
        self.gap = footprint_coordinates()[2] * 8.0
        self.in_sector = sector_of_cells()
        # The cells' nearest points' distance to the footprint (not their centres'), for rule-ahead.
        half = ELEVATION_RESOLUTION / 2
        coords = footprint_coordinates() * 8.0
        self.near_gap = torch.hypot((coords[0].abs() - half - HALF_LENGTH).clamp_min(0),
                                    (coords[1].abs() - half - HALF_WIDTH).clamp_min(0))
        self.ahead = coords[0] > 0

    def forward(self, image, grid, state):
        cap, tall = self.cfg.clearance_cap, TALL_CELL / self.cfg.elevation_scale
        model = self.nets.model
        def shipped():
            return model.state_heads(model.encode(image, grid, state).mean).clearance

        def rule():
            return grid_sector_distances(grid, self.gap, self.in_sector, cap, tall)

        if self.reader == "shipped":
            return shipped()
        if self.reader == "rule-sectors":
            return rule()
        if self.reader == "shipped-min-rule":
            return torch.minimum(shipped(), rule())
        # rule-ahead: one number, the nearest tall known cell ahead of the centre, in every sector
        obstacle = (grid[:, 0] > tall) & (grid[:, 1] > 0) & self.ahead
        nearest = torch.where(obstacle, self.near_gap, torch.full_like(self.near_gap, cap)).flatten(1).min(1)
        return (nearest.values.clamp(max=cap) / cap)[:, None].expand(-1, 8)


def measure_reader(reader: str, on_replay: bool, checkpoint: Path | None = None) -> dict:
    cfg = RiderConfig()
    paths = saved_episodes(REPLAY)[::4] if on_replay else saved_episodes(EVAL_SET)
    recs = [load_episode(p) for p in paths]
    return {"variant": reader, "frames": "replay, every 4th episode" if on_replay else "eval set",
            "eval_frames": int(sum(r.length for r in recs)),
            "checkpoint": str(checkpoint) if checkpoint else "shipped",
            "history": [measure(FixedReading(reader, cfg, checkpoint), recs, cfg)]}


def rendered_frames(frames: int, out: Path) -> dict[str, np.ndarray]:
    """`frames` rendered frames of the urban train map (seed 0), cached in `out`."""
    from rider_bench.methods.rider.rendered import load_or_render
    from rider_bench.worlds.generate import load_world

    return load_or_render(out / f"rendered_{frames}.npz", load_world("urban", section="train"), RiderConfig(),
                          frames, seed=0).arrays


def fit_and_measure(variant: str, updates: int, stride: int, batch: int, seed: int, extra: bool,
                    replay: Path = REPLAY, rendered: int = 0, out: Path = Path(".")) -> dict:
    cfg = RiderConfig()
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed)
    rng = np.random.default_rng(seed)
    t0 = time.time()
    train = load_frames(saved_episodes(replay) + (saved_episodes(SIDE_SET) if extra else []), stride)
    print(f"{len(train['state'])} replay frames loaded in {time.time() - t0:.0f} s", flush=True)
    if rendered:
        cast = rendered_frames(rendered, out)
        train = {k: np.concatenate([v, cast[k][:rendered].astype(v.dtype)]) for k, v in train.items()}
        print(f"+ {rendered} rendered frames ({time.time() - t0:.0f} s)", flush=True)
    target = np.minimum(train["clearance"], cfg.clearance_cap) / cfg.clearance_cap
    model = LocalOnly(cfg) if variant == "local" else ClearanceProxy(dataclasses.replace(
        cfg, grid_coordinates=variant == "coord", grid_sector_distances=variant == "sectors",
        grid_local_clearance=variant == "local-fused"))
    opt = torch.optim.Adam(model.parameters(), lr=cfg.model_lr)
    eval_recs = [load_episode(p) for p in saved_episodes(EVAL_SET)]
    history = []
    for step in range(1, updates + 1):
        idx = rng.integers(0, len(target), batch)
        image, grid, state = encoder_inputs(train["rgb"][idx], train["depth"][idx], train["elevation"][idx],
                                            train["known"][idx], train["state"][idx], cfg.depth_range,
                                            cfg.elevation_scale)
        image = treat(image, variant, gen)
        pred, local = model(image, grid, state, with_local=True) if isinstance(model, ClearanceProxy) else (
            model(image, grid, state), None)
        label = torch.as_tensor(target[idx], dtype=torch.float32)
        loss = (pred - label).pow(2).mean()
        if local is not None:  # local-fused: the scorer's own loss, as in world_model_losses
            loss = loss + (local - label).pow(2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step % 1000 == 0 or step == updates:
            row = {"update": step, "minutes": round((time.time() - t0) / 60, 1), "train_loss": loss.item(),
                   **measure(model, eval_recs, cfg, grid_only=variant == "grid-only")}
            history.append(row)
            shown = ("update", "minutes", "train_loss", "eval_front_r2")
            print(json.dumps({k: row[k] for k in shown}), flush=True)
    return {"variant": variant, "extra": extra, "rendered": rendered, "replay": str(replay),
            "updates": updates, "stride": stride, "batch": batch, "seed": seed,
            "replay_frames": int(len(target)), "eval_frames": int(sum(r.length for r in eval_recs)),
            "history": history}


@torch.no_grad()
def measure(model: nn.Module, recs: list, cfg: RiderConfig, grid_only: bool = False) -> dict:
    """Front-clearance R^2 (over the three front sectors) and the close-range bins (of their
    minimum) of `model`'s (N, 8) clearance / cap on `recs`; `grid_only`: the image zeroed, as
    that variant was fitted."""
    model.eval()
    pred, true, depth_min = [], [], []
    for rec in recs:
        a = rec.arrays
        image, grid, state = encoder_inputs(a["rgb"], a["depth"], a["elevation"], a["known"], a["state"],
                                            cfg.depth_range, cfg.elevation_scale)
        if grid_only:
            image = torch.zeros_like(image)
        pred.append(model(image, grid, state).numpy() * cfg.clearance_cap)
        true.append(np.minimum(a["clearance"], cfg.clearance_cap))
        depth_min.append(nearest_depth_above_horizon(a["depth"]))
    model.train()
    p, t = np.concatenate(pred)[:, FRONT], np.concatenate(true)[:, FRONT]
    return {"eval_front_r2": r_squared(p, t),
            "close_range": close_range_bins(t.min(1), p.min(1), np.concatenate(depth_min))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--collect-eval", type=int, default=0, metavar="EPISODES")
    parser.add_argument("--collect-side", type=int, default=0, metavar="EPISODES",
                        help="urban train episodes of approaches that pass beside obstacles")
    parser.add_argument("--extra", action="store_true", help="also fit on the --collect-side episodes")
    parser.add_argument("--replay", type=Path, default=REPLAY, help="the physics episodes fitted on")
    parser.add_argument("--rendered", type=int, default=0, metavar="FRAMES",
                        help="also fit on this many frames rendered without physics")
    parser.add_argument("--on-replay", action="store_true",
                        help="a reader (no fitting) measured on every 4th replay episode, not the eval set")
    parser.add_argument("--variant", choices=VARIANTS)
    parser.add_argument("--checkpoint", type=Path, default=None,
                        help="the readers' RIDER checkpoint (default: the shipped one)")
    parser.add_argument("--updates", type=int, default=4000)
    parser.add_argument("--stride", type=int, default=2, help="every n-th replay frame")
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="results/scratch/encoder_generalisation")
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.collect_eval:
        collect_eval(args.collect_eval, args.seed)
    if args.collect_side:
        collect_side_approaches(args.collect_side, args.seed)
    if args.variant:
        report = (measure_reader(args.variant, args.on_replay, args.checkpoint) if args.variant in READERS
                  else fit_and_measure(args.variant, args.updates, args.stride, args.batch, args.seed,
                                       args.extra, args.replay, args.rendered, Path(args.out)))
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        tag = (("_extra" if args.extra else "") + (f"_rendered{args.rendered}" if args.rendered else "")
               + ("_on_replay" if args.on_replay else "")
               + (f"_{args.checkpoint.stem}" if args.checkpoint else ""))
        path = out / f"{args.variant}{tag}_seed{args.seed}.json"
        path.write_text(json.dumps(report, indent=2))
        last = report["history"][-1]
        for row in last["close_range"]:
            print(close_range_line(row))
        print(f"-> {path}")


if __name__ == "__main__":
    main()
