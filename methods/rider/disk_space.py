"""Refuse to start a training run that would fill the disk.

A full run writes about 9 GB beside its checkpoint (session 27's seed-2 run, 22 Dec: its episode
folder 6.7 GB and the rendered frames 1.8 GB), and a disk that fills mid-run stops it at the
next write (session 27: the run stopped at 65 of 76 min of rounds and had to be resumed). Checked
once at the start; a resumed run counts what it has already written.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from rider_bench.errors import UserError

GB = 1e9


def written_bytes(paths: list[Path]) -> int:
    """Bytes in these files and folders (those that exist)."""
    total = 0
    for path in paths:
        if path.is_file():
            total += path.stat().st_size
        elif path.is_dir():
            total += sum(f.stat().st_size for f in path.rglob("*") if f.is_file())
    return total


def check_free_disk(need_gb: float, where: Path, written: list[Path], free_bytes=None) -> None:
    """UserError (one line) when the disk holding `where` (an existing folder) has less free space
    than `need_gb` GB less what `written` already holds.
    `free_bytes` (tests) replaces the disk's own figure."""
    if need_gb <= 0:
        return
    still = need_gb * GB - written_bytes(written)
    free = shutil.disk_usage(where).free if free_bytes is None else free_bytes
    if free < still:
        raise UserError(f"not enough free disk at {where}: this run writes about {need_gb:.0f} GB beside "
                        f"its checkpoint ({still / GB:.1f} GB still to write), {free / GB:.1f} GB free; "
                        "free some space or pass --out on a larger disk")
