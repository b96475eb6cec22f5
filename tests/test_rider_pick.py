"""The widened pick across runs (`methods/rider/pick.py`): finalists by their run's stage trials,
the kept one by all of its trials, its file written with where it came from, bad input one line."""

from __future__ import annotations

import json

import pytest
from test_rider import SMALL

from rider_bench.errors import UserError
from rider_bench.methods.rider import pick as pick_module
from rider_bench.methods.rider.checkpoint import RiderNetworks, load_checkpoint, save_checkpoint
from rider_bench.methods.rider.trainer import candidate_folder
from rider_bench.methods.rider.validation import CandidateScore


def _runs(tmp_path, counts, stage_done=True, stage_worlds=6):
    """Finished runs with `counts[i]` candidate files each, made by that run's stage (tiny networks;
    the scores come from a table)."""
    runs = []
    for i, count in enumerate(counts):
        run = tmp_path / f"seed{i}" / "rider.pt"
        nets = RiderNetworks.create(SMALL)
        counts_meta = {"seed": i, "episodes": 10, "model_updates": 20, "behavior_updates": 5}
        scored = [{"candidate": k, "goals": 0, "trials": stage_worlds * 2, "mean_distance": 0.0}
                  for k in range(count)]  # a stage on the section's first `stage_worlds` x 2 seeds
        nets.meta = {**counts_meta,
                     **({"final_candidates": count, "validation": scored} if stage_done else {})}
        save_checkpoint(nets, run)
        for k in range(count):
            nets.meta = {**counts_meta, "candidate": k, "candidate_of": counts_meta}
            save_checkpoint(nets, candidate_folder(run) / f"candidate_{k}.pt")
        runs.append(run)
    return runs


def _scored_by(table, calls):
    """A score_candidate that reads goals and distance from `table[(run name, file name, variants)]`."""
    def score(index, checkpoint, world, section, variants, trials, db, max_time=None, progress=True):
        calls.append((checkpoint.parent.parent.name, checkpoint.name, variants, trials, section))
        assert db.parent == checkpoint.parent  # each run's own store, so its stage trials are reused
        goals, distance = table[(checkpoint.parent.parent.name, checkpoint.name, variants)]
        return CandidateScore(index, goals, variants * trials, distance)
    return score


def test_finalists_come_from_the_stage_and_the_wide_score_keeps_one(tmp_path, monkeypatch):
    runs = _runs(tmp_path, [2, 2])
    table = {("seed0", "candidate_0.pt", 6): (8, 400.0), ("seed0", "candidate_1.pt", 6): (2, 100.0),
             ("seed1", "candidate_0.pt", 6): (6, 350.0), ("seed1", "candidate_1.pt", 6): (6, 360.0),
             # widened: the stage's best falls behind
             ("seed0", "candidate_0.pt", 12): (10, 380.0), ("seed1", "candidate_0.pt", 12): (14, 390.0),
             ("seed1", "candidate_1.pt", 12): (14, 385.0)}
    calls: list = []
    monkeypatch.setattr(pick_module, "score_candidate", _scored_by(table, calls))
    kept, everyone = pick_module.pick(runs, finalists=3, variants=12, progress=False)
    assert (kept.run, kept.number) == (runs[1], 0)  # 14 goals, 390 m beats 385 m
    widened = {(run, name) for run, name, variants, _, _ in calls if variants == 12}
    assert widened == {("seed0", "candidate_0.pt"), ("seed1", "candidate_0.pt"), ("seed1", "candidate_1.pt")}
    assert {(trials, section) for *_, trials, section in calls} == {(2, "train")}  # the stage's seeds
    assert len(everyone) == 4 and [c.wide is None for c in everyone] == [False, True, False, False]

    report = pick_module.write_pick(kept, tmp_path / "picked.pt", 12, everyone)
    meta = load_checkpoint(tmp_path / "picked.pt").meta
    assert meta["picked_from"] == str(kept.file) and meta["pick_goals"] == 14
    assert "candidate_of" not in meta and "candidate" not in meta
    written = json.loads(report.read_text())
    assert written["kept"]["candidate"] == 0 and written["kept"]["run"] == str(runs[1])
    assert [c["candidate"] for c in written["candidates"]] == [0, 1, 0, 1]
    assert written["candidates"][1]["wide"] is None and written["kept"]["wide"]["goals"] == 14


def test_a_tie_goes_to_the_earlier_run(tmp_path, monkeypatch):
    runs = _runs(tmp_path, [1, 1])
    table = {(f"seed{i}", "candidate_0.pt", v): (5, 300.0) for i in (0, 1) for v in (6, 24)}
    monkeypatch.setattr(pick_module, "score_candidate", _scored_by(table, []))
    assert pick_module.pick(runs, finalists=2, progress=False)[0].run == runs[0]
    assert pick_module.pick(runs[::-1], finalists=2, progress=False)[0].run == runs[1]


def test_bad_runs_and_options_are_one_line_user_errors(tmp_path, capsys):
    with pytest.raises(UserError, match="not found"):
        pick_module.pick([tmp_path / "nothing" / "rider.pt"], progress=False)
    unstaged = _runs(tmp_path / "a", [2], stage_done=False)
    with pytest.raises(UserError, match="no finished candidate stage"):
        pick_module.pick(unstaged, progress=False)
    runs = _runs(tmp_path / "b", [2])
    with pytest.raises(UserError, match="must be more than the stage's 6 worlds"):
        pick_module.pick(runs, variants=6, progress=False)
    newer = _runs(tmp_path / "c", [3], stage_worlds=12)  # a stage of 3 candidates on 12 worlds
    with pytest.raises(UserError, match="different numbers of worlds"):
        pick_module.pick([runs[0], newer[0]], progress=False)
    with pytest.raises(UserError, match="must be more than the stage's 12 worlds"):
        pick_module.pick(newer, variants=12, progress=False)
    with pytest.raises(UserError, match="at least 1"):
        pick_module.pick(runs, finalists=0, progress=False)
    stale = load_checkpoint(candidate_folder(runs[0]) / "candidate_1.pt")
    stale.meta = {**stale.meta, "candidate_of": {**stale.meta["candidate_of"], "episodes": 99}}
    save_checkpoint(stale, candidate_folder(runs[0]) / "candidate_1.pt")
    with pytest.raises(UserError, match="was not made by"):
        pick_module.pick(runs, progress=False)
    with pytest.raises(SystemExit) as info:
        pick_module.main(["--runs", str(unstaged[0]), "--out", str(tmp_path / "o.pt")])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "no finished candidate stage" in err and "\n" not in err
