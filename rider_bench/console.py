"""What a run draws on the terminal: the live progress bar and the summary table.

The runner only runs; the CLI (and the studies) pass a ProgressView in and print the table.
"""

from __future__ import annotations

from collections import Counter
from typing import TYPE_CHECKING

from rider_bench.identity import TrialKey
from rider_bench.trial_worker import TrialSpec

if TYPE_CHECKING:
    import pandas as pd
    from rich.table import Table

    from rider_bench.runner import RunSummary


class ProgressView:
    """A rich progress bar of one run: trials done, what is running now, and outcomes so far.

    The runner calls it (a RunObserver): planned() once the keys are known, then started() and
    finished() per trial. Use as a context manager; one view can follow several runs in turn."""

    def __init__(self, enabled: bool = True) -> None:
        self.enabled = enabled
        self.total, self.skipped, self.world = 0, 0, ""
        self.mixed = False  # several worlds or variants: each running trial names its world
        self.outcomes: Counter = Counter()
        self.running: dict[TrialKey, str] = {}
        self._progress = None
        self._task = None

    def __enter__(self) -> ProgressView:
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop()

    def planned(self, world: str, total: int, skipped: int, mixed: bool = False) -> None:
        self._stop()  # the bar of an earlier run stays on screen as it ended
        self.world, self.total, self.skipped, self.mixed = world, total, skipped, mixed
        self.outcomes, self.running = Counter(), {}
        if self.enabled:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            self._progress = Progress(
                TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                TimeElapsedColumn(), TextColumn("{task.fields[running]}"),
                TextColumn("{task.fields[outcomes]}"), transient=False,
            )
            self._progress.start()
            self._task = self._progress.add_task(self.world, total=self.total, completed=self.skipped,
                                                 running="", outcomes=self._outcome_text())

    def _stop(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None

    def _outcome_text(self) -> str:
        parts = [f"{reason} {n}" for reason, n in sorted(self.outcomes.items())]
        if self.skipped:
            parts.append(f"stored {self.skipped}")
        return " · ".join(parts)

    def _refresh(self, advance: int = 0) -> None:
        if self._progress is None:
            return
        running = ", ".join(sorted(self.running.values()))
        self._progress.update(self._task, advance=advance, running=f"[cyan]{running}",
                              outcomes=self._outcome_text())

    def started(self, spec: TrialSpec) -> None:
        key = spec.key
        label = f"{key.planner}#{key.trial_index + 1}"
        if self.mixed:
            label += f" {key.world}" + (f"/v{key.variant}" if key.variant else "")
        self.running[key] = label
        self._refresh()

    def finished(self, spec: TrialSpec, reason: str) -> None:
        self.running.pop(spec.key, None)
        self.outcomes[reason] += 1
        self._refresh(advance=1)


class PipedStatus:
    """A plain status line every `every_minutes` when output goes to a file, not a terminal.

    A rich bar draws nothing until it stops when its console is not a terminal, so a two-hour
    training started with `nohup ... > train.log` would print nothing for two hours; with this
    the log shows where it is. On a terminal it prints nothing (the bar shows it)."""

    def __init__(self, console, label: str, every_minutes: float = 5.0) -> None:
        self.console, self.label, self.every = console, label, every_minutes
        self.next_minute = 0.0

    def __call__(self, minutes: float, status: str) -> None:
        if self.console.is_terminal or minutes < self.next_minute:
            return
        self.console.print(f"{self.label} {minutes:.1f} min: {status}", markup=False, highlight=False)
        self.console.file.flush()
        self.next_minute = (minutes // self.every + 1) * self.every


def summary_table(summary: RunSummary) -> Table:
    """A rich Table of the run: per planner (and world, for a run over several), trials, outcomes
    and DT/TT over successes; a world's variants count together."""
    import pandas as pd
    from rich.table import Table

    variants = f", {summary.variants} variants each" if summary.variants > 1 else ""
    title = (f"{summary.world} / {summary.section}{variants}: {summary.ran} run, {summary.skipped} already "
             f"stored ({summary.wall_time:.1f} s, executor {summary.executor}, {summary.workers} worker(s))")
    table = Table(title=title)
    several = len(summary.worlds) > 1
    columns = ("planner", "trials", "success", "failures", "DT (m)", "TT (s)", "act p50 (ms)")
    for column in (("world",) if several else ()) + columns:
        # fold, not ellipsis: a planner name or a reason is never cut, however narrow the output
        table.add_column(column, justify="left" if column in ("world", "planner", "failures") else "right",
                         overflow="fold")
    rows = summary.rows if summary.rows is not None else pd.DataFrame()
    for world in summary.worlds if several else [None]:
        for planner in summary.planners:
            _add_planner_row(table, rows, planner, world)
    return table


def _add_planner_row(table: Table, rows: pd.DataFrame, planner: str, world: str | None) -> None:
    """One planner's row (of one world when `world` is given: the table then has a world column)."""
    import pandas as pd

    lead = [world] if world is not None else []
    part = rows[rows["planner"] == planner] if not rows.empty else rows
    if world is not None and not part.empty:
        part = part[part["world"] == world]
    if part.empty:
        table.add_row(*lead, planner, "0", "-", "-", "-", "-", "-")
        return
    ok = part[part["outcome"] == "success"]
    failures = Counter(part.loc[part["outcome"] != "success", "reason"])
    fail_text = ", ".join(f"{r} {n}" for r, n in sorted(failures.items())) or "-"
    dt = f"{ok['distance'].mean():.1f}" if len(ok) else "-"
    tt = f"{ok['time'].mean():.1f}" if len(ok) else "-"
    act = part["act_ms_frame_p50"].median()
    table.add_row(*lead, planner, str(len(part)), str(len(ok)), fail_text, dt, tt,
                  f"{act:.2f}" if pd.notna(act) else "-")
