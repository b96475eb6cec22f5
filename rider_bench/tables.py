"""Tables I (urban) and II (marsh) in the paper's form, from stored trials.

A table is built once (``build_table``) into plain strings and numbers, then rendered to
the terminal (rich), Markdown, LaTeX or CSV. Columns: Method, FR (/N), DT (m), TT (s) with
DT and TT as ``mean (±std)`` over successful runs, ``-`` where none succeeded and a dagger
where a mean rests on one run. Options add the paper's values beside the measured ones,
95 % intervals (when N >= 10) and a Fisher p-value against a named planner. Below each
table: the failure breakdown by reason.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from io import StringIO
from pathlib import Path

import numpy as np
import pandas as pd

from rider_bench.metrics import FAILURE_REASONS, failure_breakdown, is_failure, select_protocol, summarize
from rider_bench.paper_values import (
    PAPER_PLANNERS,
    PAPER_TABLES,
    PAPER_TRIALS,
    TABLE_CAPTIONS,
    TABLE_NUMBERS,
    PaperRow,
    display_name,
    planner_sort_key,
)

# scipy.stats (behind rider_bench.stats) takes a second or more to import: load it only when a
# table has intervals or a Fisher column.
MIN_TRIALS_FOR_INTERVALS = 10  # below this a table prints the paper's form only

DAGGER = "†"
FORMATS = ("rich", "md", "latex", "csv")


@dataclass
class Table:
    """One rendered-ready table: header and rows as strings, notes, breakdown, and numbers."""

    world: str
    title: str
    columns: list[str]
    rows: list[list[str]]
    breakdown_columns: list[str]
    breakdown_rows: list[list[str]]
    notes: list[str] = field(default_factory=list)
    numbers: pd.DataFrame = field(default_factory=pd.DataFrame)  # what the CSV holds
    stem: str | None = None  # file name without suffix; default from the world

    @property
    def file_stem(self) -> str:
        if self.stem:
            return self.stem
        safe = safe_stem(self.world)
        number = TABLE_NUMBERS.get(self.world)
        return f"table_{number}_{safe}" if number else f"table_{safe}"


def format_mean_std(mean: float, std: float, successes: int) -> str:
    """``mean (±std)``; a dagger and no std for one success; ``-`` for none."""
    if successes <= 0 or not math.isfinite(mean):
        return "-"
    if successes == 1 or not math.isfinite(std):
        return f"{mean:.2f}{DAGGER}"
    return f"{mean:.2f} (±{std:.2f})"


def format_interval(interval: tuple[float, float], digits: int = 2) -> str:
    low, high = interval
    if not (math.isfinite(low) and math.isfinite(high)):
        return "-"
    return f"[{low:.{digits}f}, {high:.{digits}f}]"


def format_p(p: float) -> str:
    if not math.isfinite(p):
        return "-"
    return f"{p:.3f}" if p >= 0.001 else f"{p:.1e}"


def _paper_cells(row: PaperRow | None) -> list[str]:
    if row is None:
        return ["", "", ""]
    cells = [str(row.failures)]
    for value in (row.dt, row.tt):
        if value is None:
            cells.append("-")
        elif row.successes == 1:
            cells.append(f"{value[0]:.2f}{DAGGER}")  # the paper prints (±0.00) here
        else:
            cells.append(f"{value[0]:.2f} (±{value[1]:.2f})")
    return cells


def _fr_header(ns: list[int]) -> tuple[str, bool]:
    """``FR (/N)`` when every planner ran N trials; else ``FR`` with ``k/N`` per row."""
    distinct = sorted(set(ns))
    if len(distinct) == 1:
        return f"FR (/{distinct[0]})", True
    return "FR", False


def build_table(
    trials: pd.DataFrame,
    world: str,
    section: str = "eval",
    paper: bool = False,
    compare: str | None = None,
    seed: int = 0,
    obs_hz: float = 15.0,
    control_hz: float = 15.0,
    route_length: float | None = None,
    planners: Sequence[str] | None = None,
) -> Table:
    """Table for one world from ``Store.trials()``-shaped rows.

    ``compare`` names a planner (registry name) that every other planner's failures are
    tested against with Fisher's exact test; it must have trials in this table. ``planners``
    keeps only those rows (the measured and, with ``paper``, the published ones).
    """
    if planners is not None:
        trials = trials[trials["planner"].astype(str).isin(planners)]
    selection = select_protocol(trials, world, section, obs_hz, control_hz, route_length)
    summary = summarize(selection.trials, by=("planner",)) if not selection.trials.empty else None
    measured = {} if summary is None else {r["planner"]: r for _, r in summary.iterrows()}
    paper_rows = PAPER_TABLES.get(world, {}) if paper else {}
    if planners is not None:
        paper_rows = {k: v for k, v in paper_rows.items() if k in planners}
    shown = sorted(set(measured) | set(paper_rows), key=planner_sort_key)

    if compare is not None and compare not in measured:
        known = ", ".join(sorted(measured)) or "none"
        raise ValueError(f"--compare {compare!r}: no trials of it in this table (planners: {known})")

    ns = [int(r["n"]) for r in measured.values()]
    fr_header, uniform_n = _fr_header(ns) if ns else (f"FR (/{PAPER_TRIALS})", True)
    intervals = any(n >= MIN_TRIALS_FOR_INTERVALS for n in ns)
    rng = np.random.default_rng(seed)

    columns = ["Method", fr_header, "DT (m)", "TT (s)"]
    if paper:
        columns = ["Method", fr_header, "FR paper", "DT (m)", "DT paper", "TT (s)", "TT paper"]
    if intervals:
        columns += ["FR 95% CI", "DT 95% CI", "TT 95% CI"]
    if compare is not None:
        columns.append(f"p vs {display_name(compare)}")

    rows: list[list[str]] = []
    numbers: list[dict[str, object]] = []
    any_dagger = False
    not_run: list[str] = []
    for planner in shown:
        m = measured.get(planner)
        record: dict[str, object] = {"world": world, "section": section, "method": display_name(planner),
                                     "planner": planner}
        if m is None:
            fr, dt, tt = "not run", "", ""
            not_run.append(display_name(planner))
        else:
            n, k, s = int(m["n"]), int(m["failures"]), int(m["successes"])
            fr = str(k) if uniform_n else f"{k}/{n}"
            dt = format_mean_std(m["dt_mean"], m["dt_std"], s)
            tt = format_mean_std(m["tt_mean"], m["tt_std"], s)
            any_dagger |= s == 1
            record.update({c: m[c] for c in ("n", "failures", "successes", "fr", "dt_mean", "dt_std",
                                             "tt_mean", "tt_std", "one_run")})
        paper_cells = _paper_cells(paper_rows.get(planner))
        any_dagger |= bool(paper_rows.get(planner) and paper_rows[planner].successes == 1)
        # Rows beyond the paper's five methods are marked, so nobody reads them as the paper's.
        label = display_name(planner) if planner in PAPER_PLANNERS else f"{display_name(planner)} (extra)"
        row = [label, fr, dt, tt]
        if paper:
            row = [label, fr, paper_cells[0], dt, paper_cells[1], tt, paper_cells[2]]
            p_row = paper_rows.get(planner)
            if p_row is not None:
                record["paper_failures"] = p_row.failures
                record["paper_n"] = PAPER_TRIALS
                record["paper_dt_mean"], record["paper_dt_std"] = p_row.dt or (np.nan, np.nan)
                record["paper_tt_mean"], record["paper_tt_std"] = p_row.tt or (np.nan, np.nan)
        if intervals:
            row += _interval_cells(m, selection.trials, planner, rng, record)
        if compare is not None:
            if m is None:
                row.append("")
            elif planner == compare:
                row.append("ref")
            else:
                ref = measured[compare]
                from rider_bench.stats import fisher_failures_p

                p = fisher_failures_p(int(m["failures"]), int(m["n"]), int(ref["failures"]), int(ref["n"]))
                record["fisher_p"] = p
                row.append(format_p(p))
        rows.append(row)
        numbers.append(record)

    notes = ["DT and TT: mean (±sample std, ddof=1) over successful runs; '-' where no run succeeded."]
    if any_dagger:
        notes.append(f"{DAGGER} the mean rests on one successful run (no std; the paper prints ±0.00).")
    if intervals:
        from rider_bench.stats import BOOTSTRAP_RESAMPLES

        notes.append(
            f"95% intervals for planners with N >= {MIN_TRIALS_FOR_INTERVALS}: Wilson on the failure rate; "
            f"BCa bootstrap on mean DT and TT ({BOOTSTRAP_RESAMPLES} resamples, seed {seed})."
        )
    if compare is not None:
        notes.append(
            f"p: two-sided Fisher's exact test of each planner's failures vs {display_name(compare)}."
        )
    if paper:
        notes.append(f"paper: the published values (N = {PAPER_TRIALS}).")
    if not_run:
        notes.append(f"not run: no stored trials for {', '.join(not_run)} in this setting.")
    notes += selection.notes

    breakdown_columns, breakdown_rows = _breakdown(summary)
    number = TABLE_NUMBERS.get(world)
    caption = TABLE_CAPTIONS.get(world, f"World {world}")
    where = [world, section] if number else [section]
    if not selection.trials.empty and "route_length" in selection.trials:
        where.append(f"route {selection.trials['route_length'].astype(float).max():.0f} m")
    if (obs_hz, control_hz) != (15.0, 15.0):
        where.append(f"obs {obs_hz:g} / control {control_hz:g} Hz")
    title = f"Table {number}: {caption} ({', '.join(where)})" if number else f"{caption} ({', '.join(where)})"
    return Table(world, title, columns, rows, breakdown_columns, breakdown_rows, notes, pd.DataFrame(numbers))


def _interval_cells(
    m: pd.Series | None,
    trials: pd.DataFrame,
    planner: str,
    rng: np.random.Generator,
    record: dict[str, object],
) -> list[str]:
    if m is None or int(m["n"]) < MIN_TRIALS_FOR_INTERVALS:
        return ["", "", ""]
    from rider_bench.stats import bootstrap_mean_interval, wilson_interval

    fr_ci = wilson_interval(int(m["failures"]), int(m["n"]))
    mine = trials[trials["planner"] == planner]
    ok = mine[~is_failure(mine)]
    dt_ci = bootstrap_mean_interval(ok["distance"].to_numpy(float), rng)
    tt_ci = bootstrap_mean_interval(ok["time"].to_numpy(float), rng)
    record.update({"fr_ci_low": fr_ci[0], "fr_ci_high": fr_ci[1], "dt_ci_low": dt_ci[0],
                   "dt_ci_high": dt_ci[1], "tt_ci_low": tt_ci[0], "tt_ci_high": tt_ci[1]})
    return [format_interval(fr_ci), format_interval(dt_ci), format_interval(tt_ci)]


def _breakdown(summary: pd.DataFrame | None) -> tuple[list[str], list[list[str]]]:
    """Method, N, failures, then one column per failure reason that occurred, and control Hz."""
    if summary is None or summary.empty:
        return [], []
    seen: set[str] = set()
    for _, row in summary.iterrows():
        seen |= set(failure_breakdown(row))
    reasons = sorted(seen, key=lambda r: (FAILURE_REASONS.index(r) if r in FAILURE_REASONS else 99, r))
    columns = ["Method", "N", "failures", *reasons, "control Hz"]
    rows = []
    for _, row in summary.iterrows():
        counts = failure_breakdown(row)
        rows.append([display_name(row["planner"]), str(int(row["n"])), str(int(row["failures"])),
                     *(str(counts.get(r, 0)) for r in reasons), f"{row['achieved_control_hz']:.1f}"])
    return columns, rows


def tables_for(
    trials: pd.DataFrame,
    worlds: list[str] | None = None,
    section: str = "eval",
    paper: bool = False,
    **options: object,
) -> list[Table]:
    """Tables for the named worlds, or for every world with stored trials (urban and marsh first).

    With ``paper`` the paper's two worlds are always shown, with or without trials.
    """
    if worlds is None:
        stored = set(trials.loc[trials["section"].astype(str) == section, "world"].astype(str)) \
            if not trials.empty else set()
        if paper:
            stored |= set(PAPER_TABLES)
        worlds = sorted(stored, key=lambda w: (TABLE_NUMBERS.get(w, "~"), w))
    compare = options.pop("compare", None)
    if compare is None:
        return [build_table(trials, w, section=section, paper=paper, **options) for w in worlds]  # type: ignore[arg-type]
    # --compare applies to every table that has trials of the named planner, and must apply to one.
    tables = []
    for w in worlds:
        try:
            tables.append(build_table(trials, w, section=section, paper=paper, compare=compare,  # type: ignore[arg-type]
                                      **options))
        except ValueError:
            table = build_table(trials, w, section=section, paper=paper, **options)  # type: ignore[arg-type]
            table.notes.append(f"no Fisher column: no trials of {compare} in this table.")
            tables.append(table)
    if not any(f"p vs {display_name(str(compare))}" in t.columns for t in tables):
        raise ValueError(f"--compare {compare!r}: no stored trials of it in these tables")
    return tables


# ----- renderers -------------------------------------------------------------------------------


def _markdown_grid(columns: list[str], rows: list[list[str]]) -> str:
    escape = [[cell.replace("|", "\\|") for cell in row] for row in rows]
    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join(["---"] * len(columns)) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in escape]
    return "\n".join(lines)


def render_markdown(table: Table) -> str:
    parts = [f"### {table.title}", "", _markdown_grid(table.columns, table.rows), ""]
    parts += [f"- {note}" for note in table.notes]
    if table.breakdown_rows:
        parts += ["", "Failure breakdown by reason:", "", _markdown_grid(table.breakdown_columns,
                                                                          table.breakdown_rows)]
    return "\n".join(parts) + "\n"


_LATEX_SPECIAL = {"&": r"\&", "%": r"\%", "#": r"\#", "_": r"\_", "$": r"\$", "{": r"\{", "}": r"\}"}


def latex_cell(text: str) -> str:
    if text == "-":
        return "--"
    out = "".join(_LATEX_SPECIAL.get(ch, ch) for ch in text)
    return out.replace("±", r"$\pm$").replace(DAGGER, r"$^\dagger$").replace(">=", r"$\geq$")


def _latex_tabular(columns: list[str], rows: list[list[str]]) -> list[str]:
    lines = [r"\begin{tabular}{l" + "r" * (len(columns) - 1) + "}", r"\toprule",
             " & ".join(latex_cell(c) for c in columns) + r" \\", r"\midrule"]
    lines += [" & ".join(latex_cell(c) for c in row) + r" \\" for row in rows]
    lines += [r"\bottomrule", r"\end{tabular}"]
    return lines


def render_latex(table: Table) -> str:
    label = table.file_stem.replace("_", "-")
    lines = [r"% needs \usepackage{booktabs}", r"\begin{table}[t]", r"\centering",
             r"\caption{" + latex_cell(table.title) + "}", r"\label{tab:" + label + "}"]
    lines += _latex_tabular(table.columns, table.rows)
    if table.breakdown_rows:
        lines += [r"\par\medskip", r"\footnotesize Failure breakdown by reason:\par\smallskip"]
        lines += _latex_tabular(table.breakdown_columns, table.breakdown_rows)
    lines += [r"\par\smallskip", r"\footnotesize"]
    lines += [latex_cell(note) + r"\\" for note in table.notes]
    lines.append(r"\end{table}")
    return "\n".join(lines) + "\n"


def render_csv(table: Table) -> str:
    """The numbers behind the table (not the formatted strings), one row per method."""
    buffer = StringIO()
    table.numbers.to_csv(buffer, index=False, float_format="%.6g")
    return buffer.getvalue()


def print_rich(table: Table, console: object | None = None) -> None:
    from rich.console import Console
    from rich.table import Table as RichTable

    console = console if console is not None else Console()
    grid = RichTable(title=table.title, title_justify="left")
    for i, col in enumerate(table.columns):
        grid.add_column(col, justify="left" if i == 0 else "right", overflow="fold")  # never cut a name
    for row in table.rows:
        grid.add_row(*row)
    console.print(grid)  # type: ignore[attr-defined]
    for note in table.notes:
        console.print(f"  {note}", style="dim", markup=False, highlight=False)  # type: ignore[attr-defined]
    if table.breakdown_rows:
        breakdown = RichTable(title="Failure breakdown by reason", title_justify="left")
        for i, col in enumerate(table.breakdown_columns):
            breakdown.add_column(col, justify="left" if i == 0 else "right", overflow="fold")
        for row in table.breakdown_rows:
            breakdown.add_row(*row)
        console.print(breakdown)  # type: ignore[attr-defined]
    console.print()  # type: ignore[attr-defined]


def render(table: Table, fmt: str) -> str:
    """The table as text in ``fmt`` (md, latex or csv)."""
    if fmt == "md":
        return render_markdown(table)
    if fmt == "latex":
        return render_latex(table)
    if fmt == "csv":
        return render_csv(table)
    raise ValueError(f"unknown table format {fmt!r} (known: {', '.join(FORMATS)})")


def safe_stem(world: str) -> str:
    """A file-name-safe form of a world name or spec path."""
    return re.sub(r"[^A-Za-z0-9_-]+", "_", Path(world).stem)


def write_table_files(
    table: Table, out_dir: Path, suffixes: tuple[str, ...] = ("md", "tex", "csv")
) -> list[Path]:
    """Writes ``<stem>.<suffix>`` (md, tex, csv) into ``out_dir``; returns the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    formats = {"md": "md", "tex": "latex", "csv": "csv"}
    for suffix, fmt in ((s, formats[s]) for s in suffixes):
        path = out_dir / f"{table.file_stem}.{suffix}"
        path.write_text(render(table, fmt), encoding="utf-8")
        written.append(path)
    return written


__all__ = [
    "FORMATS",
    "Table",
    "build_table",
    "format_mean_std",
    "print_rich",
    "render",
    "render_csv",
    "render_latex",
    "render_markdown",
    "tables_for",
    "write_table_files",
]
