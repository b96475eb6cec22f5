"""The analysis commands of the CLI: ``table``, ``plot trajectories``, ``plot training`` and
``study obs-rate``. ``register(app)`` adds them to the main Typer app (rider_bench.cli).

User mistakes raise ``UserError`` (one line); the main CLI prints it and exits with code 2.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from rider_bench.errors import UserError
from rider_bench.suggest import unknown

if TYPE_CHECKING:  # pandas loads only when a command runs, so `rider-bench --help` stays quick
    import pandas as pd

DEFAULT_FIGURES = Path("results/figures")
DEFAULT_TRAINING_LOG = Path("results/training/rider_log.csv")


def _console():
    from rich.console import Console

    # Piped output gets room for the wide tables instead of rich's 80-column default.
    return Console() if sys.stdout.isatty() else Console(width=200)


def _default_db() -> Path:
    from rider_bench.store import DEFAULT_DB

    return DEFAULT_DB


def _read_trials(db: Path, section: str, allow_missing: bool = False) -> pd.DataFrame:
    """Every stored trial of one section; an empty frame where the DB is missing and that is fine."""
    import pandas as pd

    from rider_bench.store import ALL_COLUMNS, Store

    if not db.is_file():
        if allow_missing:
            return pd.DataFrame(columns=list(ALL_COLUMNS))
        raise UserError(f"no results database at {db} (run `rider-bench run` first, or pass --db)")
    with Store(db) as store:
        return store.trials(section=section)


def _stored_world_name(trials: pd.DataFrame, world: str) -> str:
    """The store's name for ``world``: names as given; a spec path by the name in its spec."""
    if world in set(trials["world"].astype(str)) or not world.endswith(".toml"):
        return world
    from rider_bench.worlds.generate import WorldSpecError, load_spec

    try:
        return load_spec(world).name
    except WorldSpecError as exc:
        raise UserError(str(exc)) from None
    except OSError as exc:
        raise UserError(f"cannot read world spec {world}: {exc.strerror}") from None


def _chosen_planners(option: str | None, trials: pd.DataFrame, also: Iterable[str] = ()) -> list[str] | None:
    """The --planners list, each name checked against the stored trials' planners (and `also`)."""
    if option is None:
        return None
    chosen = [p.strip() for p in option.split(",") if p.strip()]
    if not chosen:
        raise UserError("--planners is empty")
    known = set(trials["planner"].astype(str)) | set(also)
    missing = [p for p in chosen if p not in known]
    if missing:
        raise UserError(f"--planners: no stored trials of {', '.join(missing)} "
                        f"(stored: {', '.join(sorted(known)) or 'none'})")
    return chosen


def _only(trials: pd.DataFrame, chosen: list[str] | None) -> pd.DataFrame:
    return trials if chosen is None else trials[trials["planner"].astype(str).isin(chosen)]


def _check_positive(name: str, value: float | None) -> None:
    if value is not None and not value > 0:
        raise UserError(f"{name} must be a positive number (got {value})")


def table_command(
    world: str | None = typer.Option(None, "--world", "-w", help="urban, marsh or a spec path; default: "
                                     "every stored world (urban and marsh always with --paper)."),
    db: Path = typer.Option(None, "--db", help="Results database [default: results/rider_bench.sqlite]."),
    fmt: str = typer.Option("rich", "--format", "-f", help="rich (terminal), md, latex or csv."),
    paper: bool = typer.Option(False, "--paper", help="Put the paper's published values beside yours."),
    out: Path | None = typer.Option(None, "--out", help="Also write the .md, .tex and .csv files into this "
                                    "folder (without it nothing is written), e.g. results/tables."),
    compare: str | None = typer.Option(None, "--compare", help="Add Fisher's exact p-value of each planner's "
                                       "failures vs this planner (e.g. rider)."),
    section: str = typer.Option("eval", "--section", help="World section the trials ran on."),
    obs_hz: float = typer.Option(15.0, "--obs-hz", help="Only trials at this observation rate."),
    control_hz: float = typer.Option(15.0, "--control-hz", help="Only trials at this control rate."),
    route_length: float | None = typer.Option(None, "--route-length", help="Only trials on a route cut to "
                                              "this many metres [default: the full route]."),
    seed: int = typer.Option(0, "--seed", help="Seed of the bootstrap resampling (N >= 10)."),
    variants: int | None = typer.Option(None, "--variants", min=1, show_default=False,
                                        help="The extended table instead: trials on each world's first K "
                                        "generated variants, per world and pooled, with 95% intervals "
                                        "(file table_extended.*)."),
    planners: str | None = typer.Option(None, "--planners", "-p", help="Comma-separated planners to show "
                                        "[default: every stored one]."),
) -> None:
    """Tables I (urban) and II (marsh) in the paper's form: FR, DT and TT per method.

    With --variants K: one table of every world's first K variants, per world and pooled."""
    from rider_bench.tables import FORMATS, print_rich, render, tables_for, write_table_files

    if fmt not in FORMATS:
        raise UserError(unknown("--format", fmt, FORMATS))
    if variants is not None and paper:
        raise UserError("--paper puts the paper's values beside its protocol (variant 0, tables I and II); "
                        "leave it out with --variants")
    _check_positive("--obs-hz", obs_hz)
    _check_positive("--control-hz", control_hz)
    _check_positive("--route-length", route_length)
    db = db if db is not None else _default_db()
    trials = _read_trials(db, section, allow_missing=paper)
    if trials.empty and not paper:
        raise UserError(f"no {section} trials stored in {db} (run `rider-bench run` first)")
    worlds = None
    if world is not None:
        name = _stored_world_name(trials, world)
        from rider_bench.paper_values import PAPER_TABLES

        stored = set(trials["world"].astype(str))
        if name not in stored and not (paper and name in PAPER_TABLES):
            known = ", ".join(sorted(stored)) or "none"
            raise UserError(f"no {section} trials of world '{world}' in {db} (stored worlds: {known})")
        worlds = [name]
    from rider_bench.paper_values import PAPER_PLANNERS

    chosen = _chosen_planners(planners, trials, also=PAPER_PLANNERS if paper else ())
    trials = _only(trials, chosen)
    try:
        if variants is not None:
            from rider_bench.suite_table import build_suite_table

            tables = [build_suite_table(trials, variants, worlds, section=section, compare=compare, seed=seed,
                                        obs_hz=obs_hz, control_hz=control_hz, route_length=route_length)]
        else:
            tables = tables_for(trials, worlds, section=section, paper=paper, compare=compare, seed=seed,
                                obs_hz=obs_hz, control_hz=control_hz, route_length=route_length,
                                planners=chosen)
    except ValueError as exc:  # e.g. --compare names a planner without trials
        raise UserError(str(exc)) from None
    console = _console()
    written: list[Path] = []
    for table in tables:
        if fmt == "rich":
            print_rich(table, console)
        else:
            typer.echo(render(table, fmt))
        if out is not None:  # printing a table never changes files; writing them is asked for
            written += write_table_files(table, out)
    if written:
        typer.echo(f"wrote {', '.join(str(p) for p in written)}", err=True)


def plot_trajectories_command(
    world: str = typer.Option(..., "--world", "-w", help="urban, marsh or a spec path."),
    db: Path = typer.Option(None, "--db", help="Results database [default: results/rider_bench.sqlite]."),
    out: Path | None = typer.Option(None, "--out", help="PNG path [default: "
                                    "results/figures/trajectories_<world>.png]."),
    section: str = typer.Option("eval", "--section", help="World section the trials ran on."),
    obs_hz: float = typer.Option(15.0, "--obs-hz", help="Only trials at this observation rate."),
    control_hz: float = typer.Option(15.0, "--control-hz", help="Only trials at this control rate."),
    route_length: float | None = typer.Option(None, "--route-length", help="Only trials on a route cut to "
                                              "this many metres [default: the full route]."),
    planners: str | None = typer.Option(None, "--planners", "-p", help="Comma-separated planners to draw "
                                        "[default: every stored one]."),
) -> None:
    """Every planner's stored paths on the world's map; a marker per failure reason, labelled by cause."""
    from rider_bench.metrics import select_protocol
    from rider_bench.plots import plot_trajectories
    from rider_bench.tables import safe_stem
    from rider_bench.worlds.generate import WorldSpecError, load_world

    _check_positive("--obs-hz", obs_hz)
    _check_positive("--control-hz", control_hz)
    _check_positive("--route-length", route_length)
    db = db if db is not None else _default_db()
    try:
        the_world = load_world(world, section)
    except WorldSpecError as exc:
        raise UserError(str(exc)) from None
    trials = _read_trials(db, section)
    trials = _only(trials, _chosen_planners(planners, trials))
    selection = select_protocol(trials, the_world.name, section, obs_hz, control_hz, route_length)
    if selection.trials.empty:
        raise UserError(f"no {section} trials of world '{world}' at obs {obs_hz:g} / control "
                        f"{control_hz:g} Hz in {db}")
    out = out if out is not None else DEFAULT_FIGURES / f"trajectories_{safe_stem(the_world.name)}.png"
    path = plot_trajectories(the_world, selection.trials, out)
    for note in selection.notes:
        typer.echo(f"note: {note}", err=True)
    typer.echo(f"wrote {path}")


def plot_training_command(
    log: Path = typer.Option(DEFAULT_TRAINING_LOG, "--log", help="Training log CSV (from RIDER's trainer)."),
    out: Path = typer.Option(DEFAULT_FIGURES / "fig3_training.png", "--out", help="PNG path."),
) -> None:
    """The paper's Fig. 3: episode reward, critic's predicted reward, critic, KL and actor losses."""
    from rider_bench.plots import plot_training

    typer.echo(f"wrote {plot_training(log, out)}")


def obs_rate_command(
    world: str = typer.Option(..., "--world", "-w", help="urban, marsh or a spec path."),
    planners: str | None = typer.Option(None, "--planners", "-p", help="Comma-separated planners "
                                        "[default: the paper's five]."),
    trials: int = typer.Option(5, "--trials", "-n", help="Trials per planner and setting."),
    seed: int = typer.Option(0, "--seed", help="Run seed (each trial derives its own)."),
    section: str = typer.Option("eval", "--section", help="World section to run on."),
    route_length: float | None = typer.Option(None, "--route-length", help="Keep only the first M metres "
                                              "of the route."),
    workers: int | None = typer.Option(None, "--workers", "-j", min=1, show_default=False,
                                       help="Local worker processes (default: one per core, at most the "
                                       "trials to run)."),
    db: Path = typer.Option(None, "--db", help="Results database [default: results/rider_bench.sqlite]."),
    out: Path | None = typer.Option(None, "--out", help="Also write obs_rate_<world>.md and .csv into this "
                                    "folder (without it nothing is written), e.g. results/tables."),
    figures: Path | None = typer.Option(None, "--figures", help="Also draw the study's bar chart into this "
                                        "folder, e.g. results/figures."),
    force: bool = typer.Option(False, "--force", help="Rerun trials already stored."),
    executor: str = typer.Option("local", "--executor", help="local or ray."),
    ray_address: str | None = typer.Option(None, "--ray-address", help="Address of an existing Ray cluster."),
    act_timeout: float = typer.Option(2.0, "--act-timeout", min=1e-3,
                                      help="Wall-clock limit of one act() call (s); as `run`, so the "
                                      "15 Hz rows of a protocol run are reused."),
) -> None:
    """Every planner at obs 15 / control 15 Hz and at obs 8 / control 45 Hz (the paper's rate claim)."""
    from rider_bench.study import run_obs_rate_study
    from rider_bench.tables import print_rich
    from rider_bench.trial import EpisodeConfig

    chosen = [p.strip() for p in planners.split(",") if p.strip()] if planners else None
    if planners is not None and not chosen:
        raise UserError("--planners is empty")
    study = run_obs_rate_study(world, chosen, trials=trials, seed=seed, section=section,
                               route_length=route_length, workers=workers,
                               db=db if db is not None else _default_db(), out=out, figures=figures,
                               force=force, executor=executor, ray_address=ray_address, progress=True,
                               base_config=EpisodeConfig(act_timeout_s=act_timeout))
    print_rich(study.table, _console())
    if study.files:
        typer.echo(f"wrote {', '.join(str(p) for p in study.files)}")


def register(app: typer.Typer) -> None:
    """Adds ``table``, ``plot trajectories|training`` and ``study obs-rate`` to ``app``."""
    app.command("table")(table_command)
    plot_app = typer.Typer(help="Figures (PNG) from stored trials and training logs.", no_args_is_help=True)
    plot_app.command("trajectories")(plot_trajectories_command)
    plot_app.command("training")(plot_training_command)
    app.add_typer(plot_app, name="plot")
    study_app = typer.Typer(help="Studies that go past the paper's protocol.", no_args_is_help=True)
    study_app.command("obs-rate")(obs_rate_command)
    app.add_typer(study_app, name="study")
