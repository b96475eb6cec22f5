"""Who drives each collection episode, and the collector that runs on the other core.

`full` training collects in a second process (`background_collection`): the trainer fits on
one core while this process drives the simulator on the other, writing each episode to
`<run dir>/episodes/NNNNNN.npz`. The trainer reads new files every round, and a resumed run
reloads them all, so the replay survives an interruption. Actor episodes load the newest
checkpoint the trainer wrote.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import torch

from .config import RiderConfig

SEED_SCHEDULE = ("expert", "expert", "near_miss", "waypoint")  # before the actor has been trained
ACTOR_SCHEDULE = ("actor", "expert", "actor", "near_miss", "actor", "waypoint")  # afterwards: half actor
EPISODE_GLOB = "[0-9]*.npz"  # episode files, numbered in the order they were written


def policy_for_episode(index: int, actor_ready: bool) -> str:
    """The controller of collection episode `index`: the seed mix until the actor has learned in
    a model that has seen enough data, then half actor and half seed controllers, so the model
    keeps seeing obstacles approached and passed."""
    schedule = ACTOR_SCHEDULE if actor_ready else SEED_SCHEDULE
    return schedule[index % len(schedule)]


def make_policies(collector, world, rng: np.random.Generator) -> dict:
    from .data import NearMissPolicy, NoisyExpertPolicy, NoisyWaypointPolicy

    return {"expert": NoisyExpertPolicy(world, rng), "waypoint": NoisyWaypointPolicy(rng),
            "near_miss": NearMissPolicy(collector.episode.obstacles, rng)}


def save_episode(folder: Path, index: int, rec) -> None:
    """One episode as an .npz of its arrays plus its summary (written to a temp name, then
    renamed, so the trainer never reads half a file)."""
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / f".{index:06d}.tmp.npz"
    meta = {"reason": rec.reason, "reward": rec.reward, "progress": rec.progress, "policy": rec.policy}
    np.savez(tmp, meta=np.array(json.dumps(meta)), **rec.arrays)
    os.replace(tmp, folder / f"{index:06d}.npz")


def saved_episodes(folder: Path) -> list[Path]:
    """The episode files a run wrote to `folder`, in the order it wrote them."""
    return sorted(folder.glob(EPISODE_GLOB))


def load_episode(path: Path):
    from .data import EpisodeRecord

    with np.load(path) as data:
        meta = json.loads(str(data["meta"]))
        arrays = {k: data[k] for k in data.files if k != "meta"}
    return EpisodeRecord(arrays=arrays, reason=meta["reason"], reward=float(meta["reward"]),
                         progress=float(meta["progress"]), policy=meta["policy"])


class EpisodeFolder:
    """The trainer's side: episodes not read yet, in order."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.seen: set[str] = set()

    def poll(self) -> list:
        if not self.folder.is_dir():
            return []
        new = [p for p in saved_episodes(self.folder) if p.name not in self.seen]
        out = []
        for path in new:
            self.seen.add(path.name)
            out.append(load_episode(path))
        return out


def collector_main(world_name: str, section: str, cfg_dict: dict, route_length: float, episode_seconds: float,
                   folder: str, checkpoint: str, seed: int, parent_pid: int) -> None:
    """The background collector's loop: runs until the trainer writes `<folder>/STOP` or exits."""
    from rider_bench.worlds.generate import load_world

    from .checkpoint import load_checkpoint
    from .data import Collector
    from .trainer import ActorPolicy

    torch.set_num_threads(1)
    out = Path(folder)
    cfg = RiderConfig.from_dict(cfg_dict)
    index = len(saved_episodes(out)) if out.is_dir() else 0
    rng = np.random.default_rng([seed, index])
    world = load_world(world_name, section=section)
    collector = Collector(world, cfg, route_length, rng)
    policies = make_policies(collector, world, rng)
    gen = torch.Generator().manual_seed(seed + index)
    max_frames = int(episode_seconds * cfg.model_hz)
    ckpt_path, ckpt_mtime, actor = Path(checkpoint), 0.0, None
    try:
        while not (out / "STOP").exists() and _alive(parent_pid):
            ready, weights = False, (0.1, 0.7, 0.2)
            if ckpt_path.is_file() and ckpt_path.stat().st_mtime != ckpt_mtime:
                try:
                    nets = load_checkpoint(ckpt_path)
                    ckpt_mtime = ckpt_path.stat().st_mtime
                    actor = ActorPolicy(nets, gen) if nets.meta.get("actor_ready") else None
                except Exception:  # a checkpoint being rewritten: try again next episode
                    pass
            if actor is not None:
                ready = True
                weights = tuple(actor.nets.meta.get("final_weights", weights))
            name = policy_for_episode(index, ready)
            rec = collector.collect(actor if name == "actor" else policies[name], max_frames, weights)
            if rec.length >= 2:
                save_episode(out, index, rec)
                index += 1
    finally:
        collector.close()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
        return True
    except OSError:
        return False


def start_background(world_name: str, section: str, cfg: RiderConfig, route_length: float,
                     episode_seconds: float, folder: Path, checkpoint: Path, seed: int):
    """Start the collector process (spawned: no torch or PyBullet state is forked)."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    proc = ctx.Process(target=collector_main, daemon=True,
                       args=(world_name, section, cfg.to_dict(), route_length, episode_seconds, str(folder),
                             str(checkpoint), seed, os.getpid()))
    proc.start()
    return proc


def stop_background(proc, folder: Path, timeout: float = 60.0) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "STOP").touch()
    proc.join(timeout)
    if proc.is_alive():
        proc.terminate()
    time.sleep(0.1)
