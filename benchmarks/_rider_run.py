"""What the offline RIDER benchmarks share: a checkpoint and the episodes of the run that wrote it."""

from __future__ import annotations

from pathlib import Path

import torch

from rider_bench.methods.rider.checkpoint import RiderNetworks, load_checkpoint
from rider_bench.methods.rider.collection import saved_episodes
from rider_bench.methods.rider.trainer import episode_folder


def checkpoint_and_episodes(checkpoint: Path, episodes_dir: Path | None) -> tuple[RiderNetworks, list[Path]]:
    """-> (the networks, the run's episode files: `episodes_dir`, else the folder the run that wrote
    `checkpoint` collected into); exits with one line when there are none."""
    torch.set_num_threads(1)
    episodes_dir = episodes_dir or episode_folder(checkpoint)
    paths = saved_episodes(episodes_dir)
    if not paths:
        raise SystemExit(f"error: no episodes in {episodes_dir} (written by `rider-bench train rider`)")
    return load_checkpoint(checkpoint), paths
