"""`rider-bench check`: every built-in passes, every faulty planner fails with its own reason, fast.

Each check spawns a child process that drives the planner for 2 simulated seconds at two rates.
"""

from __future__ import annotations

import numpy as np
import pytest
from faulty_planners import CRASH_MARKER_ENV
from typer.testing import CliRunner

from rider_bench.check import check_planner
from rider_bench.check_steps import FAIL, PASS, SKIP, STEPS, CheckSettings, action_problem
from rider_bench.cli import app
from rider_bench.planner import Action, Task
from rider_bench.registry import list_planners

# pursuit is checked through the CLI below; every other built-in here.
BUILTINS = sorted(i.name for i in list_planners() if i.origin == "built-in" and i.name != "pursuit")
QUICK = CheckSettings(reset_timeout_s=4.0)  # the default 10 s, shortened for the planner that hangs
TASK = Task("t", "eval", waypoints=np.array([[10.0, 0.0]]), start_pose=np.zeros(3))

# Each faulty planner: the check that must fail and a fragment of its reason.
FAULTY = {
    "RaiseInReset": ("reset(task, seed)", "RuntimeError: boom in reset"),
    "RaiseInAct": ("act(frame)", "ValueError: boom in act"),
    "NaNAction": ("act(frame)", "v=nan"),
    "InfAction": ("act(frame)", "omega=inf"),
    "HugeAction": ("act(frame)", "outside the task's limit ±3"),
    "HangInAct": ("act(frame)", "did not finish within 3 s"),
    "HangIgnoringAlarm": ("reset(task, seed)", "did not finish within 4 s"),
    "ExitInAct": ("act(frame)", "exited (code 3)"),
    "CrashOnce": ("act(frame)", "killed by SIGKILL"),
    "SlowStandStill": ("drive obs 15 / control 15 Hz", "did not move"),
}


def test_every_step_is_reported_once_in_order():
    report = check_planner("faulty_planners:RaiseInAct", settings=QUICK)
    assert [r.check for r in report.results] == [s.name for s in STEPS]


@pytest.mark.slow
@pytest.mark.parametrize("name", BUILTINS)
def test_every_builtin_planner_passes(name):
    report = check_planner(name)
    failed = [f"{r.check}: {r.detail}" for r in report.results if r.status != PASS]
    assert report.passed and not failed, failed
    assert report.seconds < 90


@pytest.mark.slow
@pytest.mark.parametrize("cls", sorted(FAULTY))
def test_every_faulty_planner_fails_with_its_reason(cls, tmp_path, monkeypatch):
    monkeypatch.setenv(CRASH_MARKER_ENV, str(tmp_path / "crashed-once"))  # CrashOnce: kill on first act
    report = check_planner(f"faulty_planners:{cls}", settings=QUICK)
    step, fragment = FAULTY[cls]
    failed = [r for r in report.results if r.status == FAIL]
    assert not report.passed
    assert failed[0].check == step and fragment in failed[0].detail, failed
    # Everything that needs the failed step is skipped, not run on a broken planner.
    assert all(r.status == SKIP for r in report.results if r.check == "drive obs 8 / control 45 Hz")
    assert report.seconds < 30


@pytest.mark.parametrize("action, fragment", [
    ((1.0, 0.0), "tuple"),
    (Action("fast", 0.0), "not a real number"),
    (Action(True, 0.0), "not a real number"),
    (Action(1.0, float("nan")), "omega=nan"),
    (Action(-3.5, 0.0), "outside the task's limit ±3"),
])
def test_action_problems_name_the_field(action, fragment):
    assert fragment in action_problem(action, TASK)


def test_a_usable_action_has_no_problem():
    assert action_problem(Action(np.float32(2.5), -2), TASK) is None


runner = CliRunner()


def test_cli_check_exit_codes():
    unknown = runner.invoke(app, ["check", "pursuitt"])
    assert unknown.exit_code == 2 and "did you mean 'pursuit'?" in unknown.stderr
    assert "Traceback" not in unknown.output
    bad = runner.invoke(app, ["check", "faulty_planners:NaNAction"])
    assert bad.exit_code == 1, bad.output
    assert "FAIL  act(frame)" in bad.stdout and "FAILED" in bad.stdout
    good = runner.invoke(app, ["check", "pursuit"])
    assert good.exit_code == 0, good.output
    assert good.stdout.count("PASS  ") == len(STEPS) and "all checks passed" in good.stdout
