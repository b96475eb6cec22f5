"""Generated eval worlds (worlds/variants.py) and their trials: the sequence, the keys (a variant is
a different trial; variant 0 is today's), resume across variants, and the schema-5 migration."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest
from pool_trials import TARGET
from trial_rows import write_old_store

from rider_bench.errors import UserError
from rider_bench.identity import TrialKey, trial_seed
from rider_bench.runner import RunRequest, run_trials
from rider_bench.store import ALL_COLUMNS, SCHEMA_VERSION, Store, TrialProvenance
from rider_bench.trial import TrialResult
from rider_bench.worlds.generate import load_spec, load_world
from rider_bench.worlds.variants import load_variant, variant_seeds
from rider_bench.worlds.world import World

PROVENANCE = TrialProvenance("t", "h", "2026-01-01", 0, "m:C", "{}", "{}")


def run(db, variants: int, trials: int = 2, world: str = "marsh", **extra):
    return run_trials(RunRequest(world, ["pursuit"], trials=trials, db=db, executor="inline",
                                 trial_function=TARGET, variants=variants, route_length=30.0, **extra))


def test_variant_0_is_the_sections_world_and_the_others_follow_its_seed():
    spec = load_spec("marsh")
    assert load_variant("marsh", "eval", 0) is load_world("marsh", "eval")
    seeds = variant_seeds("marsh", "eval", 3)
    assert seeds[0] == load_world("marsh", "eval").seed >= spec.sections["eval"].seed
    assert seeds == sorted(set(seeds))  # strictly increasing: eval seed, then its feasible successors
    digests = {load_variant("marsh", "eval", k).digest() for k in range(3)}
    assert len(digests) == 3
    train = spec.sections["train"].seed
    assert not set(seeds) & set(range(train, train + spec.route.max_attempts))  # never a training map


def test_a_variant_is_a_different_trial_with_the_same_seeds(tmp_path):
    summary = run(tmp_path / "r.sqlite", variants=2)
    keys = sorted((k for k, _ in summary.results), key=lambda k: (k.variant, k.trial_index))
    assert [k.variant for k in keys] == [0, 0, 1, 1]
    zero, one = keys[0], keys[2]
    assert zero.seed == one.seed == trial_seed(0, 0)  # what differs between variants is the world
    assert zero.world_hash != one.world_hash
    assert zero.world_hash == load_world("marsh", "eval", route_length=30.0).digest()
    assert one.world_hash == load_variant("marsh", "eval", 1, route_length=30.0).digest()
    # Each trial drove its own variant's world.
    assert all(r.error == f"world {k.world_hash}" for k, r in summary.results)


def test_variant_0_keys_are_the_keys_of_a_run_without_variants(tmp_path):
    with_variants = {k for k, _ in run(tmp_path / "a.sqlite", variants=1).results}
    with sqlite3.connect(tmp_path / "a.sqlite") as conn:
        assert conn.execute("SELECT DISTINCT variant FROM trials").fetchall() == [(0,)]
    world = load_world("marsh", "eval", route_length=30.0)
    assert {(k.world, k.trial_index, k.seed, k.route_length, k.world_hash) for k in with_variants} == \
        {("marsh", i, trial_seed(0, i), round(world.route_length, 3), world.digest()) for i in range(2)}


def test_resume_works_across_variants(tmp_path):
    db = tmp_path / "r.sqlite"
    first = run(db, variants=1)
    more = run(db, variants=3)
    assert (first.ran, more.skipped, more.ran) == (2, 2, 4)  # variant 0's trials are reused
    again = run(db, variants=2)
    assert (again.skipped, again.ran) == (4, 0)
    assert len(again.rows) == 4
    with Store(db) as store:
        assert store.count() == 6


def test_variants_need_worlds_from_a_spec(tmp_path):
    from rider_bench.worlds.testing import flat_world

    with pytest.raises(UserError, match="--variants needs worlds by name"):
        run_trials(RunRequest(flat_world(route_length=6.0), ["pursuit"], variants=2,
                              db=tmp_path / "r.sqlite"))
    with pytest.raises(UserError, match="--variants must be at least 1"):
        run(tmp_path / "r.sqlite", variants=0)
    with pytest.raises(UserError, match="names one world twice"):
        run(tmp_path / "r.sqlite", variants=1, world=("marsh", "marsh"))


def test_schema_4_store_gets_variant_0_and_keeps_its_rows(tmp_path):
    path = tmp_path / "v4.sqlite"
    v4_columns = [c for c in ALL_COLUMNS if c not in ("variant", "robot_model")]  # neither existed then
    key_columns = v4_columns[:11]
    old = TrialKey("marsh", "eval", "pursuit", "cfg", "", 0, 7, 15.0, 15.0, 30.0, "abc")
    values = dict(zip(key_columns, list(old.__dict__.values())[:11], strict=True))
    values |= {"outcome": "success", "reason": "goal", "distance": 5.0, "stored_at": "2026-01-01"}
    write_old_store(path, 4, v4_columns, key_columns, values)
    with Store(path) as store:
        assert store.integrity_check() == "ok"
        assert store.stored_keys([old]) == {old} and old.variant == 0  # the old row is variant 0
        other = TrialKey(**{**old.__dict__, "variant": 1})
        assert store.stored_keys([other]) == set()  # another variant is another trial
        result = TrialResult("failure", "collision", 1.0, 1.0, path=np.zeros((0, 2)))
        store.add(other, result, PROVENANCE)
        assert store.count() == 2
        assert store.trials()["variant"].tolist() == [0, 1]
    with sqlite3.connect(path) as conn:
        assert conn.execute("SELECT value FROM meta WHERE name = 'schema_version'").fetchone() == \
            (str(SCHEMA_VERSION),)


def test_world_instances_run_as_variant_0(tmp_path):
    from rider_bench.worlds.testing import flat_world

    world: World = flat_world(route_length=6.0)
    summary = run_trials(RunRequest(world, ["pursuit"], trials=1, db=tmp_path / "r.sqlite", executor="inline",
                                    trial_function=TARGET))
    assert [k.variant for k, _ in summary.results] == [0]


def test_variant_feasibility_drives_the_expert_and_reports_how_each_world_ended():
    """benchmarks/variant_feasibility.py's trial and line: a goal on an open flat world, and an
    ending with its place and kind where the route runs into a wall."""
    import sys
    from pathlib import Path

    from rider_bench.worlds.testing import flat_world

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        from variant_feasibility import drive_expert, line
    finally:
        sys.path.pop(0)
    r = drive_expert(flat_world(route_length=8.0))
    assert r["reason"] == "goal" and r["cause"] is None and 4.0 < r["distance_m"] < 12.0  # goal tolerance
    assert line("flat", r).startswith(f"flat: seed {r['seed']}, route 8 m: goal after ")
    failed = dict(r, reason="stuck", cause={"kind": "mud", "x": 1.25, "y": -2.0})
    assert line("w", failed).endswith("at (1.2, -2.0), mud")
