"""What makes two trials the same trial: the key, the trial-seed rule and the world's digest.

The store keys every row by :class:`TrialKey` (its columns and their SQL types are derived from
the dataclass below), the runner plans keys with :func:`trial_seed` and :func:`world_hash`, and
`rider-bench worlds --json` prints the same digest, so a stored row can be matched to the world
that made it.
"""

from __future__ import annotations

import hashlib
from dataclasses import MISSING, dataclass, fields
from typing import TYPE_CHECKING

import numpy as np

from rider_bench.robot_model import LEGACY_ROBOT_MODEL

if TYPE_CHECKING:
    from rider_bench.worlds.world import World


@dataclass(frozen=True)
class TrialKey:
    """What makes two trials the same trial. `seed` is the trial's own (derived) seed."""

    world: str
    section: str
    planner: str
    config_hash: str
    checkpoint_sha: str
    trial_index: int
    seed: int
    obs_hz: float
    control_hz: float
    route_length: float  # metres of route actually driven (after --route-length truncation)
    world_hash: str = ""  # World.digest() of the world driven ("" in rows migrated from schema 1)
    # Which generated world of the section (worlds/variants.py): 0 is the section's own world, the
    # paper protocol's, so its keys are the keys of rows stored before variants (schema 5).
    variant: int = 0
    # Which simulated robot drove it (robot_model.py): a change to the base's dynamics is a new
    # trial. The default is what rows stored before schema 6 were driven by.
    robot_model: str = LEGACY_ROBOT_MODEL


_SQL_TYPES = {"str": "TEXT", "int": "INTEGER", "float": "REAL"}


def _column_type(field) -> str:
    sql = f"{_SQL_TYPES[field.type]} NOT NULL"
    if field.default is not MISSING:
        sql += f" DEFAULT {field.default!r}"  # repr quotes strings as SQL does ('')
    return sql


KEY_COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(TrialKey))
KEY_TYPES: dict[str, str] = {f.name: _column_type(f) for f in fields(TrialKey)}


def trial_seed(run_seed: int, trial_index: int) -> int:
    """The seed of one trial: a function of (run seed, trial index) only, so worker count,
    planner order and executor never change it; every planner meets the same trial seeds."""
    return int(np.random.SeedSequence([run_seed, trial_index]).generate_state(1)[0])


def world_hash(world: World) -> str:
    """The key's world digest: World.digest() (a regenerated or re-cut world is a new key)."""
    return world.digest()


def legacy_world_hash(world: World) -> str:
    """The world_hash rows stored before schema 4 carry (other bytes than World.digest()).
    Only the store's migration reads it, to re-key rows whose world still generates these bytes."""
    digest = hashlib.sha256()
    for array in (world.heights, world.terrain, world.route):
        digest.update(np.ascontiguousarray(array).tobytes())
    digest.update(repr((world.name, world.section, world.seed, world.resolution, world.origin, world.classes,
                        world.obstacles, world.start_yaw)).encode())
    return digest.hexdigest()[:16]
