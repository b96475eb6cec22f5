"""The analysis commands through the real CLI and a real store (no simulator: rows by hand)."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from rider_bench.cli import app
from rider_bench.store import Store, TrialKey, TrialProvenance
from rider_bench.trial import TrialResult

runner = CliRunner()


def _result(reason: str, distance: float, time: float) -> TrialResult:
    return TrialResult("success" if reason == "goal" else "failure", reason, distance, time,
                       np.array([[0.0, 0.0], [distance, 1.0]]), n_acts=int(time * 15),
                       n_frames=int(time * 15), act_ms_frame=[3.0, 4.0, 5.0])


@pytest.fixture
def db(tmp_path) -> Path:
    path = tmp_path / "r.sqlite"
    provenance = TrialProvenance("test", "host", "2026-12-13T13:00:00Z", 0, "x:Y", "{}", "{}")
    with Store(path) as store:
        for i in range(5):
            outcomes = (("rider", "goal" if i else "collision"), ("tral", "goal" if i == 0 else "stuck"))
            for planner, reason in outcomes:
                key = TrialKey("urban", "eval", planner, "c", "", i, i, 15.0, 15.0, 450.0)
                store.add(key, _result(reason, 560.0 + i, 270.0 + i), provenance)
        store.add(TrialKey("urban", "eval", "rider", "c", "", 0, 0, 8.0, 45.0, 450.0), _result("stuck", 1, 1),
                  provenance)
    return path


def test_table_markdown_with_paper_and_files(db, tmp_path):
    out = tmp_path / "tables"
    result = runner.invoke(app, ["table", "--db", str(db), "--world", "urban", "--format", "md", "--paper",
                                 "--out", str(out), "--compare", "rider"])
    assert result.exit_code == 0, result.output
    # rider: successes 561..564 -> mean 562.5, sample std of 1,2,3,4 offsets = 1.29.
    assert "| RIDER | 1 | 1 | 562.50 (±1.29) | 569.23 (±11.79) | 272.50 (±1.29) | 273.21 (±7.67) | ref |" \
        in result.output
    assert "| TRAL | 4 | 4 | 560.00† |" in result.output
    assert "1 trials at other rates set aside" in result.output
    assert sorted(p.name for p in out.iterdir()) == ["table_I_urban.csv", "table_I_urban.md",
                                                     "table_I_urban.tex"]
    csv = pd.read_csv(out / "table_I_urban.csv").set_index("planner")
    assert csv.loc["tral", "fisher_p"] == pytest.approx(0.20634920634920634)


def test_table_rich_prints_both_paper_tables(db, tmp_path):
    result = runner.invoke(app, ["table", "--db", str(db), "--paper", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "Table I" in result.output and "Table II" in result.output and "414.02" in result.output


def test_table_planners_keeps_only_the_named_rows(db):
    result = runner.invoke(app, ["table", "--db", str(db), "--world", "urban", "--format", "md", "--paper",
                                 "--planners", "rider"])
    assert result.exit_code == 0, result.output
    assert "| RIDER | 1 | 1 | 562.50 (±1.29) |" in result.output
    # neither the measured TRAL row nor the paper's rows of unnamed methods are shown
    assert "TRAL" not in result.output and "MPPI" not in result.output


def test_table_planners_keeps_the_paper_row_of_a_named_method_without_trials(db):
    result = runner.invoke(app, ["table", "--db", str(db), "--world", "urban", "--format", "md", "--paper",
                                 "--planners", "mppi-g"])
    assert result.exit_code == 0, result.output
    assert "| MPPI-G | not run |" in result.output and "RIDER" not in result.output


@pytest.mark.parametrize(("args", "message"), [
    (["table", "--db", "MISSING"], "no results database"),
    (["table", "--planners", "rider,nobody"], "--planners: no stored trials of nobody (stored: rider, tral)"),
    (["table", "--planners", " , "], "--planners is empty"),
    (["table", "--world", "nowhere"], "no eval trials of world 'nowhere'"),
    (["table", "--format", "html"], "unknown --format 'html'"),
    (["table", "--compare", "ecgm"], "--compare 'ecgm'"),
    (["table", "--obs-hz", "0"], "--obs-hz must be a positive number"),
    (["plot", "training", "--log", "MISSING.csv"], "training log MISSING.csv not found"),
    (["plot", "trajectories", "--world", "atlantis"], "unknown world 'atlantis'"),
])
def test_user_mistakes_exit_2_with_one_line(db, tmp_path, args, message):
    args = [a.replace("MISSING", str(tmp_path / "missing")) for a in args]
    if "--db" not in args and args[0] == "table":
        args += ["--db", str(db)]
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    assert message.replace("MISSING", str(tmp_path / "missing")) in result.output
    assert "Traceback" not in result.output


def test_help_of_every_analysis_command():
    for args in (["table"], ["plot", "trajectories"], ["plot", "training"], ["study", "obs-rate"]):
        result = runner.invoke(app, [*args, "--help"])
        assert result.exit_code == 0 and "--" in result.output
