"""The paper's metrics from stored trials: FR, DT and TT, with the failure breakdown and rates.

Input is a DataFrame with the columns of ``Store.trials()`` (one row per trial). FR counts
every failure reason; DT and TT are mean and standard deviation over the successful runs
only, as the paper defines them. The standard deviation is the sample one (ddof=1): it is
undefined for a single success, which ``summarize`` marks with ``one_run`` instead of
printing the paper's (±0.00).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from rider_bench.paper_values import planner_sort_key
from rider_bench.trial import FAILURE, REASONS

FAILURE_REASONS = tuple(r for r in REASONS if r != "goal")

# Columns of `summarize`'s result besides the group keys and the `fail_<reason>` counts.
SUMMARY_COLUMNS = (
    "n",
    "failures",
    "successes",
    "fr",
    "dt_mean",
    "dt_std",
    "tt_mean",
    "tt_std",
    "one_run",
    "achieved_control_hz",
    "act_ms_frame_p50",
    "act_ms_none_p50",
    "realtime_hz",
)


def is_failure(df: pd.DataFrame) -> pd.Series:
    """Boolean per trial: True where the trial failed (any reason but reaching the goal)."""
    if "outcome" in df.columns:
        return df["outcome"].astype(str) == FAILURE
    return df["reason"].astype(str) != "goal"


def realtime_hz(df: pd.DataFrame) -> pd.Series:
    """Per trial, the highest control rate at which 95 % of act() calls of each kind (with a
    frame, without one) would finish within one control period: 1000 / the larger p95 in ms.

    A control loop cannot bank time: one slow call misses its period however cheap the others
    are. (A mean of the two medians hid the replans of a planner that replans on every third
    call, MPPI at 45 Hz.) Where a trial had no act(None) calls only act(obs) counts; rows
    stored without p95s fall back to the medians.
    """
    frame_ms = _column(df, "act_ms_frame_p95").fillna(_column(df, "act_ms_frame_p50"))
    none_ms = _column(df, "act_ms_none_p95").fillna(_column(df, "act_ms_none_p50"))
    worst_ms = pd.concat([frame_ms, none_ms], axis=1).max(axis=1, skipna=True)
    return 1000.0 / worst_ms.where(worst_ms > 0)


def _column(df: pd.DataFrame, name: str) -> pd.Series:
    return df[name].astype(float) if name in df.columns else pd.Series(np.nan, index=df.index)


def _summarize_group(group: pd.DataFrame) -> dict[str, float | int | bool]:
    failed = is_failure(group)
    succeeded = group[~failed]
    n_success = len(succeeded)
    row: dict[str, float | int | bool] = {
        "n": len(group),
        "failures": int(failed.sum()),
        "successes": n_success,
        "fr": float(failed.mean()) if len(group) else float("nan"),
        # Means over successful runs only; '-' (NaN) where none succeeded.
        "dt_mean": float(succeeded["distance"].mean()) if n_success else float("nan"),
        "dt_std": float(succeeded["distance"].std(ddof=1)) if n_success > 1 else float("nan"),
        "tt_mean": float(succeeded["time"].mean()) if n_success else float("nan"),
        "tt_std": float(succeeded["time"].std(ddof=1)) if n_success > 1 else float("nan"),
        "one_run": n_success == 1,
        "achieved_control_hz": float(group["achieved_control_hz"].astype(float).mean()),
        "act_ms_frame_p50": float(group["act_ms_frame_p50"].astype(float).median()),
        "act_ms_none_p50": float(group["act_ms_none_p50"].astype(float).median()),
        "realtime_hz": float(realtime_hz(group).median()),
    }
    reasons = group.loc[failed, "reason"].astype(str).value_counts()
    for reason in FAILURE_REASONS:
        row[f"fail_{reason}"] = int(reasons.get(reason, 0))
    # A reason outside the known list still counts, under its own column.
    for reason, count in reasons.items():
        if reason not in FAILURE_REASONS:
            row[f"fail_{reason}"] = int(count)
    return row


def summarize(df: pd.DataFrame, by: tuple[str, ...] = ("world", "planner")) -> pd.DataFrame:
    """One row per group (default: world and planner) with the paper's metrics.

    Columns: the ``by`` keys, then ``SUMMARY_COLUMNS`` (n, failures, successes, fr, DT and TT
    mean/std over successes, one_run, achieved control rate, median act() milliseconds with
    and without a frame, and the real-time-capable control rate), then ``fail_<reason>``
    counts for every failure reason. Rows are sorted with the paper's methods first.
    """
    keys = list(by)
    if df.empty:
        return pd.DataFrame(columns=[*keys, *SUMMARY_COLUMNS, *(f"fail_{r}" for r in FAILURE_REASONS)])
    rows = []
    for values, group in df.groupby(keys, sort=False, dropna=False):
        values = values if isinstance(values, tuple) else (values,)
        rows.append({**dict(zip(keys, values, strict=True)), **_summarize_group(group)})
    out = pd.DataFrame(rows)
    out = out.fillna({c: 0 for c in out.columns if c.startswith("fail_")})
    sort_cols = [k for k in keys if k != "planner"]
    out["_order"] = out["planner"].map(planner_sort_key) if "planner" in out else 0
    out = out.sort_values([*sort_cols, "_order"], kind="stable").drop(columns="_order")
    return out.reset_index(drop=True)


def failure_breakdown(row: pd.Series) -> dict[str, int]:
    """{reason: count} of one summary row's failures, only reasons that occurred."""
    return {
        col.removeprefix("fail_"): int(row[col])
        for col in row.index
        if col.startswith("fail_") and int(row[col]) > 0
    }


@dataclass
class Selection:
    """The trials one table is computed from, and notes on what was set aside and why."""

    trials: pd.DataFrame
    notes: list[str] = field(default_factory=list)


def select_protocol(
    df: pd.DataFrame,
    world: str,
    section: str = "eval",
    obs_hz: float = 15.0,
    control_hz: float = 15.0,
    route_length: float | None = None,
    variants: int = 1,
) -> Selection:
    """The trials of one world and setting, so a table never mixes runs of different kinds.

    Keeps one section, one pair of rates and the world's first ``variants`` generated variants
    (1: variant 0, the section's own world, the paper's protocol). Without ``route_length`` it
    keeps the longest stored route of each variant (the full one; shortened quick runs are set
    aside). Where one planner has trials from more than one config or checkpoint, it keeps the
    most recently started one (across variants), and on each variant the latest world. Every
    set-aside group is named in the notes.
    """
    notes: list[str] = []
    sel = df[(df["world"].astype(str) == world) & (df["section"].astype(str) == section)]
    rate_match = np.isclose(sel["obs_hz"].astype(float), obs_hz) & np.isclose(
        sel["control_hz"].astype(float), control_hz
    )
    if (~rate_match).any():
        notes.append(
            f"{int((~rate_match).sum())} trials at other rates set aside "
            f"(this table: obs {obs_hz:g} Hz, control {control_hz:g} Hz)"
        )
    sel = sel[rate_match]
    sel = _select_variants(sel, variants, notes)
    if variants == 1:
        sel = _select_route_length(sel, route_length, notes)
        sel = _select_latest_config(sel, notes)
        return Selection(sel.reset_index(drop=True), notes)
    # Variants differ in route length and world digest: choose those per variant, the planner's
    # config and checkpoint across them, so that pooled rows never mix two checkpoints.
    sel = _per_variant(sel, lambda part, sub: _select_route_length(part, route_length, sub), notes)
    sel = _select_latest_config(sel, notes, ("config_hash", "checkpoint_sha", "robot_model"))
    sel = _per_variant(sel, lambda part, sub: _select_latest_config(part, sub, ("world_hash",)), notes)
    return Selection(sel.reset_index(drop=True), notes)


def variant_of(df: pd.DataFrame) -> pd.Series:
    """Each row's variant (rows without the column, stored before schema 5, are variant 0)."""
    if "variant" not in df.columns:
        return pd.Series(0, index=df.index, dtype=int)
    return pd.to_numeric(df["variant"], errors="coerce").fillna(0).astype(int)


def _select_variants(sel: pd.DataFrame, variants: int, notes: list[str]) -> pd.DataFrame:
    keep = variant_of(sel) < variants
    if (~keep).any():
        others = sorted(set(variant_of(sel[~keep])))
        shown = "variant 0, the section's own world" if variants == 1 else f"variants 0-{variants - 1}"
        notes.append(f"{int((~keep).sum())} trials on generated variants {', '.join(map(str, others))} "
                     f"set aside (this table: {shown})")
    return sel[keep]


def _per_variant(sel: pd.DataFrame, choose, notes: list[str]) -> pd.DataFrame:
    """``choose(part, notes)`` on each variant's rows; its notes are prefixed with the variant."""
    if sel.empty:
        return sel
    parts = []
    for variant, part in sel.groupby(variant_of(sel), sort=True):
        sub: list[str] = []
        parts.append(choose(part, sub))
        notes += [f"variant {variant}: {note}" for note in sub]
    return pd.concat(parts)


def _select_route_length(sel: pd.DataFrame, route_length: float | None, notes: list[str]) -> pd.DataFrame:
    if sel.empty or "route_length" not in sel.columns:
        return sel
    lengths = sel["route_length"].astype(float)
    if route_length is not None:
        keep = np.isclose(lengths, route_length)
    elif lengths.isna().any():  # a missing length means the run used the whole route
        keep = lengths.isna()
    else:
        keep = np.isclose(lengths, lengths.max())
    if (~keep).any():
        shown = "the full route" if route_length is None else f"route length {route_length:g} m"
        notes.append(f"{int((~keep).sum())} trials on other route lengths set aside (this table: {shown})")
    return sel[keep]


def _select_latest_config(sel: pd.DataFrame, notes: list[str],
                          columns: tuple[str, ...] = ("config_hash", "checkpoint_sha", "world_hash",
                                                      "robot_model")
                          ) -> pd.DataFrame:
    # world_hash, robot_model: only where the store records them (a regenerated world or another
    # simulated robot must not mix with the old).
    identity = [c for c in columns if c in sel.columns]
    if sel.empty or not identity:
        return sel
    kept = []
    for planner, trials in sel.groupby("planner", sort=False):
        versions = trials.fillna({c: "" for c in identity}).groupby(identity, sort=False)
        if versions.ngroups == 1:
            kept.append(trials)
            continue
        started = versions["started_at"].max() if "started_at" in trials else versions.size()
        latest = started.idxmax()
        latest = latest if isinstance(latest, tuple) else (latest,)
        mask = np.ones(len(trials), dtype=bool)
        for col, value in zip(identity, latest, strict=True):
            mask &= trials[col].fillna("").to_numpy() == value
        notes.append(
            f"{planner}: {int((~mask).sum())} trials from an older config, checkpoint, world or robot "
            "set aside"
        )
        kept.append(trials[mask])
    return pd.concat(kept) if kept else sel
