"""Why RIDER does what it does: measurements of a trained checkpoint's world model.

On freshly collected episodes (never trained on) it reports
* head quality on T_u's latents: R^2 against a constant predictor (latent collapse shows as R^2 ~ 0);
* open-loop model error over the horizon: D_v rolled k = 1..H steps from an encoded frame with
  the recorded commands, heads read on the imagined latent, compared with the true labels at k;
* the imagined return of the actor's mean policy against constant commands, in its own model;
* collision foresight, on episodes that drive into obstacles without reacting: D_v rolled
  open-loop along the commands actually taken from 4, 5 and 6 frames before contact, and the
  failure probability it gives at the contact frame; and at the frames before contact, whether
  its own imagined return ranks braking or swerving above driving on.

    python -m rider_bench.methods.rider.diagnostics [--world urban] [--section eval] [--episodes 3]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from rider_bench.planner import CAMERA_SHAPE
from rider_bench.rewards import FINAL_WEIGHTS
from rider_bench.sim.sensors import SensorConfig

from .checkpoint import RiderNetworks, load_checkpoint
from .config import RiderConfig
from .data import Collector, EpisodeRecord, NearMissPolicy, NoisyExpertPolicy
from .features import encoder_inputs
from .heads import FRONT_SECTORS, OBSTACLE_REWARD_FLOOR
from .planner import DEFAULT_CHECKPOINT
from .rehearsal import arc_danger, calibrated_continuation, held_command_returns, survival


def r_squared(pred: np.ndarray, target: np.ndarray) -> float:
    """1 - MSE / variance of the target (0 = a constant predictor, 1 = perfect)."""
    var = float(np.var(target))
    return float("nan") if var < 1e-12 else 1.0 - float(np.mean((pred - target) ** 2)) / var


@torch.no_grad()
def episode_latents(nets: RiderNetworks, rec: EpisodeRecord) -> torch.Tensor:
    """(T, q) T_u's posterior means of every frame of an episode (as rehearsals and execution
    read them)."""
    cfg = nets.cfg
    a = rec.arrays
    image, grid, state = encoder_inputs(a["rgb"], a["depth"], a["elevation"], a["known"], a["state"],
                                        cfg.depth_range, cfg.elevation_scale)
    return nets.model.encode(image, grid, state).mean


@torch.no_grad()
def model_report(nets: RiderNetworks, episodes: list[EpisodeRecord]) -> dict:
    cfg, model = nets.cfg, nets.model
    cap = cfg.clearance_cap
    head_pred: dict[str, list] = {k: [] for k in ("clearance", "obstacle", "speed", "motion", "probe_ttc")}
    head_true: dict[str, list] = {k: [] for k in head_pred}
    horizon_err: dict[int, dict[str, list]] = {k: {"clearance": [], "motion": [], "latent": []}
                                               for k in range(1, cfg.horizon + 1)}
    for rec in episodes:
        if rec.length < 2:
            continue
        a = rec.arrays
        z = episode_latents(nets, rec)
        out = model.state_heads(z)
        action = torch.as_tensor(a["action"])
        clear_true = np.minimum(a["clearance"], cap) / cap
        head_pred["clearance"].append(out.clearance.numpy())
        head_true["clearance"].append(clear_true)
        head_pred["obstacle"].append(out.obstacle.numpy())
        head_true["obstacle"].append(np.maximum(a["obstacle"], OBSTACLE_REWARD_FLOOR))
        head_pred["speed"].append(out.speed.numpy() * cfg.max_speed)
        head_true["speed"].append(a["speed"])
        mask = a["motion_mask"] > 0
        head_pred["motion"].append(model.heads.motion_step(z, action).numpy()[mask])
        head_true["motion"].append(a["motion"][mask])
        if a.get("probe_action") is not None and a["probe_action"].shape[1] > 0:
            # time to collision of random commands, the ones no collection policy chose (seconds)
            probes = torch.as_tensor(a["probe_action"])
            z_k = z.unsqueeze(1).expand(-1, probes.shape[1], -1)
            predicted = model.heads.time_to_collision(z_k, probes).numpy().ravel()
            head_pred["probe_ttc"].append(predicted * cfg.ttc_cap)
            head_true["probe_ttc"].append(a["probe_ttc"].ravel() * cfg.ttc_cap)
        # Open loop from every 4th frame: z~_{t+k} = D_v^k(z_t, a_t..a_{t+k-1}) (means).
        for t in range(0, rec.length - 1, 4):
            zk = z[t:t + 1]
            for k in range(1, cfg.horizon + 1):
                if t + k >= rec.length:
                    break
                motion_pred = model.heads.motion_step(zk, action[t + k - 1:t + k]).numpy()
                zk = model.dynamics(zk, action[t + k - 1:t + k]).mean
                h = model.state_heads(zk)
                err = horizon_err[k]
                err["clearance"].append(float(np.mean((h.clearance.numpy()[0] - clear_true[t + k]) ** 2)))
                if a["motion_mask"][t + k - 1] > 0:
                    err["motion"].append(float(np.mean((motion_pred[0] - a["motion"][t + k - 1]) ** 2)))
                err["latent"].append(float((zk[0] - z[t + k]).norm() / z.std(0).norm().clamp_min(1e-6)))
    heads = {}
    if head_pred["clearance"]:
        front = FRONT_SECTORS
        heads["front_clearance"] = r_squared(np.concatenate(head_pred["clearance"])[:, front],
                                             np.concatenate(head_true["clearance"])[:, front])
    for k in head_pred:
        if head_pred[k]:
            heads[k] = r_squared(np.concatenate(head_pred[k]), np.concatenate(head_true[k]))
    clear_true_all = head_true["clearance"]
    clear_var = float(np.var(np.concatenate(clear_true_all))) if clear_true_all else float("nan")
    horizon = {k: {name: float(np.mean(v)) if v else float("nan") for name, v in errs.items()}
               for k, errs in horizon_err.items()}
    latents = [episode_latents(nets, r) for r in episodes if r.length >= 2]
    latent_std = float(torch.cat(latents).std(0).mean()) if latents else float("nan")
    return {"frames": int(sum(r.length for r in episodes)), "head_r2": heads,
            "clearance_variance": clear_var, "open_loop_mse_by_step": horizon, "latent_std": latent_std}


CLOSE_RANGE_BINS = ((0.0, 0.3), (0.3, 1.0), (1.0, 2.0), (2.0, float("inf")))  # true front clearance, m


def _rows_above_horizon(cfg: SensorConfig = SensorConfig()) -> int:
    """Image rows that look above the horizon (the camera is pitched down): the only rows in
    which a near depth is an obstacle and not the ground in front of the bumper. Linear in the
    angle (14 rows, as the pinhole model gives too) and for a level robot; an obstacle lower than
    the camera (0.35 m) never reaches these rows, so it counts as not seen."""
    half = cfg.camera_vfov_deg / 2
    return int(CAMERA_SHAPE[0] * (half - cfg.camera_pitch_deg) / cfg.camera_vfov_deg)


def nearest_depth_above_horizon(depth: np.ndarray) -> np.ndarray:
    """(T, H, W) depth images -> (T,) the nearest depth at or above the horizon."""
    return depth[:, :_rows_above_horizon()].reshape(len(depth), -1).min(1)


def front_clearance_label(clearance: np.ndarray, cap: float = np.inf) -> np.ndarray:
    """(N, 8) sector clearance labels (m) -> (N,) the nearest of the three front sectors, capped at
    `cap` (the head's range) where it is compared with the head."""
    return np.minimum(clearance[:, FRONT_SECTORS], cap).min(1)


@torch.no_grad()
def front_clearance_head(model, z: torch.Tensor, cap: float) -> np.ndarray:
    """(N, q) latents -> (N,) the clearance head's front clearance (m), as `front_clearance_label`."""
    return front_clearance_of(model.state_heads(z), cap)


def front_clearance_of(heads, cap: float) -> np.ndarray:
    """`front_clearance_head` from state heads already evaluated (N,)."""
    return (heads.clearance[:, FRONT_SECTORS] * cap).min(1).values.numpy()


@torch.no_grad()
def front_clearance_read(nets: RiderNetworks, rec: EpisodeRecord) -> tuple[np.ndarray, np.ndarray]:
    """(true, read) front clearance (m, the nearest of the three front sectors) of every frame of
    a recorded episode: the label, and the clearance head on the episode's posterior latents."""
    cap = nets.cfg.clearance_cap
    read = front_clearance_head(nets.model, episode_latents(nets, rec), cap)
    return front_clearance_label(rec.arrays["clearance"], cap), read


def eval_episodes(world, cfg: RiderConfig, episodes: int, crashes: int, max_frames: int,
                  rng: np.random.Generator) -> tuple[list[EpisodeRecord], list[EpisodeRecord]]:
    """The diagnostics' episodes on `world`: the noisy expert's drives, then the near-miss
    controller's runs at obstacles without reacting (the crashes)."""
    collector = Collector(world, cfg, 60.0, rng)
    policy = NoisyExpertPolicy(world, rng)
    drives = [collector.collect(policy, max_frames, FINAL_WEIGHTS) for _ in range(episodes)]
    rammer = NearMissPolicy(collector.episode.obstacles, rng, reactions=("none",))
    runs = [collector.collect(rammer, max_frames, FINAL_WEIGHTS) for _ in range(crashes)]
    collector.close()
    return drives, runs


def close_range_report(nets: RiderNetworks, episodes: list[EpisodeRecord]) -> list[dict]:
    """`close_range_bins` of the heads' front clearance (the nearest of the three front sectors)
    over every frame of `episodes`."""
    true, pred, depth_min = [], [], []
    for rec in episodes:
        if rec.length < 1:
            continue
        label, read = front_clearance_read(nets, rec)
        true.append(label)
        pred.append(read)
        depth_min.append(nearest_depth_above_horizon(rec.arrays["depth"]))
    if not true:
        return []
    return close_range_bins(np.concatenate(true), np.concatenate(pred), np.concatenate(depth_min))


def close_range_line(row: dict) -> str:
    return (f"front clearance {row['true_from_m']:.1f}-{row['true_to_m']:.1f} m, camera {row['camera']}: "
            f"{row['frames']} frames, median error {row['median_abs_error_m']:.2f} m, "
            f"read >= 1 m too far {100 * row['misread']:.0f} %")


def close_range_bins(true: np.ndarray, pred: np.ndarray, depth_min: np.ndarray, misread_margin: float = 1.0,
                     camera_near: float = 1.0) -> list[dict]:
    """Front clearance read against the truth (both (N,) metres), binned by the true value and
    split by whether the camera sees anything within `camera_near` metres (`depth_min`, the
    frame's `nearest_depth_above_horizon`): an obstacle beside the front corner is out of the
    camera's view and only the elevation grid holds it. `misread` is the share of frames read
    `misread_margin` m or more farther than they are."""
    seen = depth_min < camera_near
    rows = []
    for lo, hi in CLOSE_RANGE_BINS:
        for camera, sel in (("sees", seen), ("does not see", ~seen)):
            m = (true >= lo) & (true < hi) & sel
            err = pred[m] - true[m]
            rows.append({"true_from_m": lo, "true_to_m": hi, "camera": camera, "frames": int(m.sum()),
                         "median_abs_error_m": float(np.median(np.abs(err))) if m.any() else float("nan"),
                         "misread": float(np.mean(err >= misread_margin)) if m.any() else float("nan")})
    return rows


@torch.no_grad()
def policy_comparison(nets: RiderNetworks, episodes: list[EpisodeRecord],
                      weights: tuple[float, float, float] = FINAL_WEIGHTS) -> dict[str, float]:
    """Discounted imagined return over H steps (D_v means) from every frame, for the actor's mean
    policy and for constant commands: whether the actor is optimal in its own model."""
    cfg, model = nets.cfg, nets.model
    z0 = torch.cat([episode_latents(nets, r) for r in episodes if r.length >= 2])
    wp0 = torch.cat([torch.as_tensor(r.arrays["waypoint"]) for r in episodes if r.length >= 2])
    policies = {"actor_mean": None, "forward": [1.0, 0.0], "half": [0.2, 0.0], "stop": [-0.6, 0.0],
                "reverse": [-1.0, 0.0]}
    out = {}
    for name, command in policies.items():
        # Without the continuation discount: this comparison predates it and its figures are quoted.
        held = torch.tensor([command or [0.0, 0.0]]).expand(len(z0), 2)
        holds = torch.full((len(z0),), 0 if command is None else cfg.horizon)
        out[name] = float(held_command_returns(model, nets.actor, z0, wp0, held, holds, weights, cfg,
                                               continuation_discount=False).mean())
    return out


def failure_probability(model, z: torch.Tensor, cfg) -> torch.Tensor:
    """Calibrated P(contact within cfg.failure_horizon steps) from the continuation head (the
    head is fitted with failures up-weighted, which multiplies its odds; undone as in rehearsals)."""
    return 1.0 - calibrated_continuation(model.state_heads(z).continuation_logit, cfg)


COMMANDS = {"drive_on": None, "brake": [-1.0, 0.0], "swerve_left": [0.0, 1.0], "swerve_right": [0.0, -1.0]}


@torch.no_grad()
def collision_foresight(nets: RiderNetworks, crashes: list[EpisodeRecord],
                        weights: tuple[float, float, float] = FINAL_WEIGHTS) -> dict:
    """On episodes that end in contact: open-loop P(fail) at the contact frame from k = 4, 5, 6
    frames before it, and the imagined return of braking / swerving against driving on (the
    command actually taken, held) from each of the 6 frames before contact."""
    cfg, model = nets.cfg, nets.model
    hits: dict[int, list[float]] = {k: [] for k in (1, 2, 4, 5, 6, 8)}
    # as rehearsals read it: the continuation head times the arc danger of the last step's command
    hits_rehearsal: dict[int, list[float]] = {k: [] for k in hits}
    ranked_safer, returns = [], {name: [] for name in COMMANDS}
    for rec in crashes:
        if rec.reason != "collision" or rec.length < 10:
            continue
        z = episode_latents(nets, rec)
        action = torch.as_tensor(rec.arrays["action"])
        last = rec.length - 1
        for k in hits:
            zk = z[last - k:last - k + 1]
            for t in range(last - k, last):
                z_before, zk = zk, model.dynamics(zk, action[t:t + 1]).mean
            heads = model.state_heads(zk)
            hits[k].append(float(1.0 - calibrated_continuation(heads.continuation_logit, cfg)[0]))
            danger = arc_danger(model, z_before, action[last - 1:last], cfg)
            hits_rehearsal[k].append(float(1.0 - survival(heads, cfg, danger)[0]))
        for t in range(max(last - 6, 0), last):
            wp = torch.as_tensor(rec.arrays["waypoint"][t:t + 1])
            value = command_returns(nets, z[t:t + 1], wp, action[t:t + 1], weights)
            for name, v in value.items():
                returns[name].append(v)
            safest_other = max(value["brake"], value["swerve_left"], value["swerve_right"])
            ranked_safer.append(safest_other > value["drive_on"])
    n = len(hits[4])
    over_half = {k: np.array(v) > 0.5 for k, v in hits_rehearsal.items()}
    return {"collisions": n,
            "p_fail_at_contact_from_k_before": {k: float(np.mean(v)) if v else float("nan")
                                                for k, v in hits.items()},
            "share_p_fail_over_half_from_k_before": {k: float(np.mean(np.array(v) > 0.5))
                                                     if v else float("nan")
                                                     for k, v in hits.items()},
            "share_p_fail_over_half_from_4_to_6_before": float(np.mean(
                np.array(hits[4] + hits[5] + hits[6]) > 0.5)) if n else float("nan"),
            "share_rehearsal_p_fail_over_half_from_k_before": {
                k: float(v.mean()) if v.size else float("nan") for k, v in over_half.items()},
            "share_rehearsal_p_fail_over_half_from_4_to_6_before": float(np.concatenate(
                [over_half[4], over_half[5], over_half[6]]).mean()) if n else float("nan"),
            "pre_contact_frames": len(ranked_safer),
            "share_brake_or_swerve_ranked_above_driving_on": float(np.mean(ranked_safer)) if ranked_safer
            else float("nan"),
            "mean_imagined_return_before_contact": {k: float(np.mean(v)) if v else float("nan")
                                                    for k, v in returns.items()}}


def imagined_return(nets: RiderNetworks, z: torch.Tensor, wp: torch.Tensor, action: torch.Tensor,
                    weights: tuple[float, float, float]) -> float:
    """Discounted H-step return of holding `action` from one frame, with the continuation as the
    discount (as in rehearsals: a predicted contact ends the return after its penalty)."""
    holds = torch.full((1,), nets.cfg.horizon)
    return float(held_command_returns(nets.model, nets.actor, z, wp, action, holds, weights, nets.cfg)[0])


def command_returns(nets: RiderNetworks, z: torch.Tensor, wp: torch.Tensor, taken: torch.Tensor,
                    weights: tuple[float, float, float]) -> dict[str, float]:
    """`imagined_return` of each of `COMMANDS` from one frame; "drive_on" is `taken` (1, 2), the
    command the planner gave there."""
    return {name: imagined_return(nets, z, wp, taken if command is None else torch.tensor([command]), weights)
            for name, command in COMMANDS.items()}


def log_by_thirds(log_csv: Path, minutes: float | None = None) -> list[dict]:
    """The actor's own episodes of a training log, grouped into thirds of the run's wall minutes:
    count, collisions per 25 s of driving, route progress per episode, how they ended."""
    import pandas as pd

    log = pd.read_csv(log_csv)
    model_hz = RiderConfig().model_hz  # the log's frames are model steps
    end = float(minutes or log["wall_minutes"].max())
    actor = log[log["policy"] == "actor"]
    rows = []
    for k in range(3):
        lo, hi = k * end / 3, (k + 1) * end / 3
        part = actor[(actor["wall_minutes"] > lo) & (actor["wall_minutes"] <= hi)]
        seconds = float(part["frames"].sum()) / model_hz
        collisions = int((part["reason"] == "collision").sum())
        rows.append({"minutes": f"{lo:.0f}-{hi:.0f}", "episodes": len(part),
                     "collisions_per_25s": collisions / (seconds / 25.0) if seconds else float("nan"),
                     "collision_share": collisions / len(part) if len(part) else float("nan"),
                     "route_progress_m": float(part["route_progress"].mean()) if len(part) else float("nan"),
                     "ends": part["reason"].value_counts().to_dict()})
    return rows


def main(argv: list[str] | None = None) -> None:
    from rider_bench.worlds.generate import load_world

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default=str(DEFAULT_CHECKPOINT))
    parser.add_argument("--world", default="urban")
    parser.add_argument("--section", default="eval")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=25.0)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--crashes", type=int, default=12, help="episodes driven into obstacles")
    parser.add_argument("--out", default=None)
    parser.add_argument("--log", default=None, help="only summarise this training log by thirds, and exit")
    args = parser.parse_args(argv)
    if args.log:
        for row in log_by_thirds(Path(args.log)):
            print(json.dumps(row))
        return
    torch.set_num_threads(1)
    nets = load_checkpoint(args.checkpoint)
    rng = np.random.default_rng(args.seed)
    world = load_world(args.world, section=args.section)
    episodes, crashes = eval_episodes(world, nets.cfg, args.episodes, args.crashes,
                                      int(args.seconds * nets.cfg.model_hz), rng)
    report = {"checkpoint": args.checkpoint, "world": args.world, "section": args.section,
              "episodes": [{"frames": e.length, "reason": e.reason} for e in episodes],
              "training": nets.meta, **model_report(nets, episodes),
              "imagined_return_by_policy": policy_comparison(nets, episodes),
              "close_range": close_range_report(nets, episodes + crashes),
              "collision_foresight": collision_foresight(nets, crashes)}
    out = Path(args.out or f"results/training/rider_diagnostics_{args.world}_{args.section}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2))
    print(json.dumps({k: report[k] for k in ("frames", "head_r2", "latent_std", "imagined_return_by_policy",
                                             "collision_foresight")}, indent=2))
    steps = report["open_loop_mse_by_step"]
    for k in (1, 2, 4, 8, nets.cfg.horizon):
        if k in steps:
            print(f"open loop k={k:2d}: clearance mse {steps[k]['clearance']:.4f} "
                  f"(variance {report['clearance_variance']:.4f}), motion mse {steps[k]['motion']:.4f}, "
                  f"latent error {steps[k]['latent']:.2f}")
    for row in report["close_range"]:
        print(close_range_line(row))
    print(f"-> {out}")


if __name__ == "__main__":
    main()
