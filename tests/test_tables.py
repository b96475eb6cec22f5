"""Tables I and II: cells, paper values, intervals, the Fisher column and the written files."""

import io

import numpy as np
import pandas as pd
import pytest
from trial_rows import paper_like_urban, trial_row, trials_frame

from rider_bench.stats import bootstrap_mean_interval, fisher_failures_p, wilson_interval
from rider_bench.tables import (
    build_table,
    format_mean_std,
    latex_cell,
    render_latex,
    render_markdown,
    tables_for,
    write_table_files,
)


def _row(table, method: str) -> dict[str, str]:
    for row in table.rows:
        if row[0] == method:
            return dict(zip(table.columns, row, strict=True))
    raise AssertionError(f"{method} not in {table.rows}")


def test_cell_formats():
    assert format_mean_std(569.0, 8.40635, 4) == "569.00 (±8.41)"
    assert format_mean_std(581.87, float("nan"), 1) == "581.87†"
    assert format_mean_std(float("nan"), float("nan"), 0) == "-"


def test_table_in_the_paper_form():
    table = build_table(paper_like_urban(), "urban")
    assert table.columns == ["Method", "FR (/5)", "DT (m)", "TT (s)"]
    assert table.title.startswith("Table I")
    assert [r[0] for r in table.rows] == ["MPPI-S", "TRAL", "RIDER"]
    assert _row(table, "RIDER") == {"Method": "RIDER", "FR (/5)": "1", "DT (m)": "569.00 (±8.41)",
                                    "TT (s)": "273.25 (±5.38)"}
    assert _row(table, "MPPI-S")["DT (m)"] == "581.87†"
    assert _row(table, "TRAL")["TT (s)"] == "-"
    assert any("one successful run" in n for n in table.notes)


def test_failure_breakdown_below_the_table():
    table = build_table(paper_like_urban(), "urban")
    assert table.breakdown_columns == ["Method", "N", "failures", "collision", "stuck", "flip", "timeout",
                                       "control Hz"]
    tral = dict(zip(table.breakdown_columns, table.breakdown_rows[1], strict=True))
    assert tral["Method"] == "TRAL" and tral["collision"] == "3" and tral["flip"] == "2"


def test_paper_values_beside_the_measured_ones():
    table = build_table(paper_like_urban(), "urban", paper=True)
    rider = _row(table, "RIDER")
    assert rider["FR paper"] == "1" and rider["DT paper"] == "569.23 (±11.79)"
    assert rider["TT paper"] == "273.21 (±7.67)"
    assert _row(table, "TRAL")["DT paper"] == "552.98†"  # one paper success: (±0.00) in the paper
    assert _row(table, "ECGM")["FR (/5)"] == "not run"  # listed from the paper even without trials
    marsh = build_table(paper_like_urban(), "marsh", paper=True)
    assert _row(marsh, "MPPI-G")["FR paper"] == "5" and _row(marsh, "MPPI-G")["DT paper"] == "-"
    assert _row(marsh, "RIDER")["TT paper"] == "199.97 (±5.80)"


def test_uneven_trial_counts_print_k_over_n():
    rows = [trial_row("rider", trial_index=i) for i in range(3)] + [trial_row("tral", "stuck")]
    table = build_table(trials_frame(rows), "urban")
    assert table.columns[1] == "FR"
    assert _row(table, "RIDER")["FR"] == "0/3" and _row(table, "TRAL")["FR"] == "1/1"


def _twelve_trials() -> pd.DataFrame:
    rng = np.random.default_rng(3)
    rows = []
    for i in range(12):
        ok = i >= 3  # 3 of 12 fail
        rows.append(trial_row("rider", "goal" if ok else "collision", 560 + rng.normal() * 10,
                              270 + rng.normal() * 5, trial_index=i))
        rows.append(trial_row("tral", "goal" if i >= 9 else "stuck", 550 + i, 300 + i, trial_index=i))
    return trials_frame(rows)


def test_intervals_from_ten_trials_match_the_stats_functions():
    df = _twelve_trials()
    table = build_table(df, "urban", seed=5)
    assert table.columns[-3:] == ["FR 95% CI", "DT 95% CI", "TT 95% CI"]
    low, high = wilson_interval(3, 12)
    assert _row(table, "RIDER")["FR 95% CI"] == f"[{low:.2f}, {high:.2f}]"
    ok = df[(df["planner"] == "rider") & (df["reason"] == "goal")]
    rng = np.random.default_rng(5)  # the table resamples in row order: TRAL first
    tral_ok = df[(df["planner"] == "tral") & (df["reason"] == "goal")]
    bootstrap_mean_interval(tral_ok["distance"].to_numpy(), rng)
    bootstrap_mean_interval(tral_ok["time"].to_numpy(), rng)
    dt = bootstrap_mean_interval(ok["distance"].to_numpy(), rng)
    numbers = table.numbers.set_index("planner")
    assert numbers.loc["rider", "dt_ci_low"] == pytest.approx(dt[0])
    assert numbers.loc["rider", "dt_ci_high"] == pytest.approx(dt[1])
    assert numbers.loc["rider", "fr_ci_low"] == pytest.approx(low)


def test_no_intervals_below_ten_trials():
    assert "FR 95% CI" not in build_table(paper_like_urban(), "urban").columns


def test_compare_adds_fisher_p_values():
    table = build_table(_twelve_trials(), "urban", compare="rider")
    assert table.columns[-1] == "p vs RIDER"
    assert _row(table, "RIDER")["p vs RIDER"] == "ref"
    want = fisher_failures_p(9, 12, 3, 12)
    assert _row(table, "TRAL")["p vs RIDER"] == f"{want:.3f}"
    with pytest.raises(ValueError, match="no trials of it"):
        build_table(_twelve_trials(), "urban", compare="ecgm")


def test_files_written_in_three_formats(tmp_path):
    tables = tables_for(paper_like_urban(), paper=True)
    assert [t.world for t in tables] == ["urban", "marsh"]
    written = [p.name for t in tables for p in write_table_files(t, tmp_path)]
    assert written == ["table_I_urban.md", "table_I_urban.tex", "table_I_urban.csv",
                       "table_II_marsh.md", "table_II_marsh.tex", "table_II_marsh.csv"]
    csv = pd.read_csv(io.StringIO((tmp_path / "table_I_urban.csv").read_text())).set_index("planner")
    assert csv.loc["rider", "dt_mean"] == pytest.approx(569.0)
    assert csv.loc["rider", "paper_tt_mean"] == pytest.approx(273.21)
    assert csv.loc["mppi-s", "failures"] == 4
    md = (tmp_path / "table_I_urban.md").read_text()
    assert "| RIDER | 1 | 1 | 569.00 (±8.41) |" in md and "Failure breakdown" in md


def test_latex_escapes_and_symbols():
    assert latex_cell("569.00 (±8.41)") == r"569.00 ($\pm$8.41)"
    assert latex_cell("581.87†") == r"581.87$^\dagger$"
    assert latex_cell("-") == "--"
    assert latex_cell("my_planner 5%") == r"my\_planner 5\%"
    tex = render_latex(build_table(paper_like_urban(), "urban"))
    assert r"\begin{tabular}" in tex and r"\toprule" in tex and "RIDER & 1 &" in tex


def test_other_world_gets_its_own_stem_and_no_paper_rows():
    df = trials_frame([trial_row("pursuit", world="specs/my_world.toml")])
    (table,) = tables_for(df, paper=False)
    assert table.file_stem == "table_my_world"
    assert not table.title.startswith("Table") and "my_world" not in table.file_stem.split("_")[:1]
    assert render_markdown(table).startswith(f"### {table.title}")
