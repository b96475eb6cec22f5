"""summarize() and select_protocol() against values computed by hand."""

import math

import pandas as pd
import pytest
from trial_rows import paper_like_urban, trial_row, trials_frame

from rider_bench.metrics import failure_breakdown, realtime_hz, select_protocol, summarize


def _by_planner(summary: pd.DataFrame) -> dict[str, pd.Series]:
    return {row["planner"]: row for _, row in summary.iterrows()}


def test_means_and_sample_std_over_successful_runs_only():
    rider = _by_planner(summarize(paper_like_urban()))["rider"]
    assert (rider["n"], rider["failures"], rider["successes"]) == (5, 1, 4)
    assert rider["fr"] == pytest.approx(0.2)
    # DT of successes 560, 570, 580, 566: mean 569, squared deviations 81+1+121+9 = 212 over 3.
    assert rider["dt_mean"] == pytest.approx(569.0)
    assert rider["dt_std"] == pytest.approx(math.sqrt(212 / 3))
    # TT 270, 280, 275, 268: mean 273.25, squared deviations sum 86.75 over 3.
    assert rider["tt_mean"] == pytest.approx(273.25)
    assert rider["tt_std"] == pytest.approx(math.sqrt(86.75 / 3))
    assert not rider["one_run"]


def test_one_success_has_a_mean_and_no_std():
    mppi = _by_planner(summarize(paper_like_urban()))["mppi-s"]
    assert mppi["successes"] == 1 and mppi["one_run"]
    assert mppi["dt_mean"] == pytest.approx(581.87)
    assert mppi["tt_mean"] == pytest.approx(329.24)
    assert math.isnan(mppi["dt_std"]) and math.isnan(mppi["tt_std"])


def test_no_success_has_no_means_and_a_full_breakdown():
    tral = _by_planner(summarize(paper_like_urban()))["tral"]
    assert tral["failures"] == 5 and tral["fr"] == 1.0
    assert math.isnan(tral["dt_mean"]) and math.isnan(tral["tt_mean"])
    assert failure_breakdown(tral) == {"collision": 3, "flip": 2}


def test_breakdown_counts_each_reason():
    mppi = _by_planner(summarize(paper_like_urban()))["mppi-s"]
    assert failure_breakdown(mppi) == {"collision": 1, "stuck": 2, "timeout": 1}


def test_rows_follow_the_paper_order_then_others():
    df = pd.concat([paper_like_urban(), trials_frame([trial_row("pursuit"), trial_row("aaa")])])
    assert list(summarize(df)["planner"]) == ["mppi-s", "tral", "rider", "aaa", "pursuit"]


def test_group_keys_can_include_the_rates():
    df = trials_frame([trial_row("rider", obs_hz=15, control_hz=15),
                       trial_row("rider", "stuck", obs_hz=8, control_hz=45)])
    summary = summarize(df, by=("planner", "obs_hz", "control_hz"))
    assert len(summary) == 2
    fast = summary[summary["control_hz"] == 45].iloc[0]
    assert fast["failures"] == 1 and fast["achieved_control_hz"] == pytest.approx(45.0)


def test_realtime_rate_is_bounded_by_the_slowest_kind_of_call():
    # Frames p95 10 ms, no-frame calls p95 1 ms: 19 in 20 calls of each kind fit a 10 ms period.
    row = trial_row("rider", time=10.0, obs_hz=8, control_hz=45, act_ms_frame_p50=6.0, act_ms_none_p50=0.5,
                    act_ms_frame_p95=10.0, act_ms_none_p95=1.0)
    assert realtime_hz(trials_frame([row])).iloc[0] == pytest.approx(100.0)
    # A planner that replans on some no-frame calls: their p95 is the replan, and it binds.
    replans = trial_row("mppi-g", time=10.0, obs_hz=8, control_hz=45, act_ms_frame_p50=3.0,
                        act_ms_none_p50=0.1,
                        act_ms_frame_p95=9.0, act_ms_none_p95=12.5)
    assert realtime_hz(trials_frame([replans])).iloc[0] == pytest.approx(80.0)
    # Without act(None) calls only the frame cost counts.
    assert realtime_hz(trials_frame([trial_row("x", act_ms_frame_p50=5.0)])).iloc[0] == pytest.approx(200.0)


def test_empty_frame_gives_an_empty_summary_with_columns():
    out = summarize(pd.DataFrame(columns=["world", "planner"]))
    assert out.empty and "dt_mean" in out.columns


def test_selection_keeps_one_setting_and_says_what_it_set_aside():
    rows = [trial_row("rider", trial_index=i) for i in range(3)]
    rows.append(trial_row("rider", obs_hz=8, control_hz=45))  # study run: other rates
    rows.append(trial_row("rider", route_length=30.0))  # a quick shortened run
    rows.append(trial_row("rider", world="marsh"))
    rows += [trial_row("mppi-s", config_hash="old", started_at="2026-12-13T10:00:00", trial_index=i)
             for i in range(2)]
    rows.append(trial_row("mppi-s", config_hash="new", started_at="2026-12-13T12:00:00"))
    selection = select_protocol(trials_frame(rows), "urban")
    counts = selection.trials.groupby("planner").size().to_dict()
    assert counts == {"rider": 3, "mppi-s": 1}
    assert set(selection.trials["config_hash"]) == {"cfg", "new"}
    notes = " ".join(selection.notes)
    assert "1 trials at other rates" in notes
    assert "1 trials on other route lengths" in notes
    assert "mppi-s: 2 trials from an older config" in notes


def test_trials_of_another_simulated_robot_are_set_aside():
    """A dynamics change is a new robot model (robot_model.py): a table reads the latest one
    only, and says so."""
    rows = [{**trial_row("mppi-s", trial_index=i, started_at="2026-12-13T10:00:00"),
             "robot_model": "warthog-1"} for i in range(3)]
    rows += [{**trial_row("mppi-s", trial_index=i, reason="collision", started_at="2026-12-14T10:00:00"),
              "robot_model": "warthog-2"} for i in range(2)]
    selection = select_protocol(trials_frame(rows), "urban")
    assert set(selection.trials["robot_model"]) == {"warthog-2"} and len(selection.trials) == 2
    notes = " ".join(selection.notes)
    assert "mppi-s: 3 trials from an older config, checkpoint, world or robot set aside" in notes


def test_selection_by_explicit_route_length_and_rates():
    rows = [trial_row("rider", route_length=30.0, obs_hz=8, control_hz=45), trial_row("rider")]
    selection = select_protocol(trials_frame(rows), "urban", obs_hz=8, control_hz=45, route_length=30.0)
    assert len(selection.trials) == 1 and selection.trials["route_length"].iloc[0] == 30.0
