"""The widened pick across runs (`methods/rider/pick.py`): finalists by their run's stage trials,
the kept one by all of its trials, its file written with where it came from, bad input one line."""

from __future__ import annotations

import pytest
from test_rider import SMALL

from rider_bench.errors import UserError
from rider_bench.methods.rider import pick as pick_module
from rider_bench.methods.rider.checkpoint import RiderNetworks, load_checkpoint, save_checkpoint
from rider_bench.methods.rider.trainer import candidate_folder
from rider_bench.methods.rider.validation import CandidateScore


def _runs(tmp_path, counts):
    """Runs with `counts[i]` candidate files each (tiny networks; the scores come from a table)."""
    runs = []
    for i, count in enumerate(counts):
        run = tmp_path / f"seed{i}" / "rider.pt"
        for k in range(count):
            save_checkpoint(RiderNetworks.create(SMALL), candidate_folder(run) / f"candidate_{k}.pt")
        runs.append(run)
    return runs


def _scored_by(table, calls):
    """A score_candidate that reads goals and distance from `table[(run name, file name, variants)]`."""
    def score(index, checkpoint, world, section, variants, trials, db, max_time=None, progress=True):
        calls.append((checkpoint.parent.parent.name, checkpoint.name, variants))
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
    assert (kept.file.parent.parent.name, kept.file.name) == ("seed1", "candidate_0.pt")  # 14 goals, 390 m
    widened = {(run, name) for run, name, variants in calls if variants == 12}
    assert widened == {("seed0", "candidate_0.pt"), ("seed1", "candidate_0.pt"), ("seed1", "candidate_1.pt")}
    assert len(everyone) == 4 and [c.wide is None for c in everyone] == [False, True, False, False]

    report = pick_module.write_pick(kept, tmp_path / "picked.pt", 12, everyone)
    meta = load_checkpoint(tmp_path / "picked.pt").meta
    assert meta["picked_from"] == str(kept.file) and meta["pick_goals"] == 14 and "candidate_of" not in meta
    assert report.is_file() and '"kept"' in report.read_text()


def test_a_run_without_candidates_and_too_few_worlds_are_user_errors(tmp_path, capsys):
    with pytest.raises(UserError, match="no candidates beside"):
        pick_module.pick([tmp_path / "nothing" / "rider.pt"], progress=False)
    runs = _runs(tmp_path, [1])
    with pytest.raises(UserError, match="at least the stage's 6 worlds"):
        pick_module.pick(runs, variants=4, progress=False)
    with pytest.raises(SystemExit) as info:
        pick_module.main(["--runs", str(tmp_path / "nothing" / "rider.pt"), "--out", str(tmp_path / "o.pt")])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: no candidates") and "\n" not in err
