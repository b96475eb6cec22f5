"""The `rider-bench` command line.

Every user mistake (unknown name, bad number, missing file) ends as one line on stderr,
``error: ...``, and exit code 2; never a traceback. Heavy imports happen inside commands
so that `--help` and error paths stay fast.
"""

from __future__ import annotations

import json
import math
import sys
import tomllib
from enum import StrEnum
from pathlib import Path

import typer
from typer.core import TyperGroup

try:  # typer vendors click from 0.2x on; older versions use click itself
    from typer._click import exceptions as click_exceptions
except ImportError:  # pragma: no cover
    from click import exceptions as click_exceptions

from rider_bench.errors import UserError
from rider_bench.registry import PlannerLoadError
from rider_bench.store import DEFAULT_DB
from rider_bench.suggest import with_suggestion


def _user_error_types() -> tuple[type[BaseException], ...]:
    types: list[type[BaseException]] = [UserError, PlannerLoadError, tomllib.TOMLDecodeError]
    try:
        from rider_bench.worlds.generate import WorldSpecError

        types.append(WorldSpecError)
    except Exception:  # the world generator may not import; its errors then cannot occur
        pass
    return tuple(types)


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


class OneLineErrors(TyperGroup):
    """Turns usage errors and user errors into `error: <one line>` and exit code 2."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        try:
            code = super().main(args=args, prog_name=prog_name, complete_var=complete_var,
                                standalone_mode=False, **extra)
        except click_exceptions.NoArgsIsHelpError as exc:
            typer.echo(exc.format_message())  # the help text itself
            sys.exit(0)
        except click_exceptions.ClickException as exc:
            self._fail(with_suggestion(exc.format_message()), exc.exit_code)
        except typer.Abort:
            typer.echo("error: aborted", err=True)
            sys.exit(1)
        except typer.Exit as exc:
            sys.exit(exc.exit_code)
        except KeyboardInterrupt:
            typer.echo("error: interrupted; finished trials are stored, the same command resumes", err=True)
            sys.exit(130)
        except Exception as exc:
            if isinstance(exc, _user_error_types()):
                self._fail(str(exc))
            raise
        sys.exit(code if isinstance(code, int) else 0)

    @staticmethod
    def _fail(message: str, code: int = 2) -> None:
        typer.echo(f"error: {_one_line(message)}", err=True)
        sys.exit(code)


app = typer.Typer(
    cls=OneLineErrors,
    help="rider-bench: RIDER and its baselines in PyBullet worlds. Run trials, store them, print tables.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


class Executor(StrEnum):
    local = "local"
    ray = "ray"
    inline = "inline"


class Section(StrEnum):
    train = "train"
    eval = "eval"


def _positive(value: float | None, option: str) -> float | None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise typer.BadParameter(f"{option} must be a positive number, got {value}")
    return value


def _positive_cb(option: str):
    return lambda v: _positive(v, option)


def _prepare_db(db: Path) -> Path:
    """The default store's folder is made on demand; a user-named one must already exist."""
    if db == DEFAULT_DB:
        db.parent.mkdir(parents=True, exist_ok=True)
    return db


def _short_path(path: str | None) -> str:
    """A path relative to the current directory when it lies below it."""
    if path is None:
        return "-"
    try:
        return str(Path(path).resolve().relative_to(Path.cwd()))
    except ValueError:
        return path


def _split_names(text: str | None) -> list[str]:
    return [n.strip() for n in (text or "").split(",") if n.strip()]


def _console():
    from rich.console import Console

    return Console()


def _cores() -> int:
    from rider_bench.executors import machine_cores

    return machine_cores()


# -- run --------------------------------------------------------------------------------------------
@app.command()
def run(
    world: str = typer.Option(..., "--world", help="World name (urban, marsh) or a path to a .toml spec; "
                              "several, comma-separated (urban,marsh), run as one pool of trials."),
    section: Section = typer.Option(Section.eval, "--section", help="World section to run on."),
    variants: int = typer.Option(1, "--variants", min=1, help="Run the trials on each of the section's "
                                 "first K generated worlds; variant 0 is the section's own "
                                 "(docs/worlds.md)."),
    planners: str | None = typer.Option(None, "--planners",
                                        help="Comma-separated planner names (default: the paper's five)."),
    planner: list[str] | None = typer.Option(None, "--planner",
                                             help="An unregistered planner as module:Class (repeatable)."),
    trials: int = typer.Option(5, "--trials", min=1, help="Trials per planner, world and variant "
                               "(the paper: 5)."),
    seed: int = typer.Option(0, "--seed", min=0, help="Run seed; trial seeds derive from it and the index."),
    obs_hz: float = typer.Option(15.0, "--obs-hz", callback=_positive_cb("--obs-hz"),
                                 help="Sensor frame rate (Hz)."),
    control_hz: float = typer.Option(15.0, "--control-hz", callback=_positive_cb("--control-hz"),
                                     help="Planner call rate (Hz)."),
    workers: int | None = typer.Option(None, "--workers", min=1, show_default=False,
                                       help="Worker processes or Ray tasks in flight (default: one per "
                                       f"core, {_cores()} here, at most the trials to run)."),
    db: Path = typer.Option(DEFAULT_DB, "--db", help="SQLite results store."),
    route_length: float | None = typer.Option(None, "--route-length", callback=_positive_cb("--route-length"),
                                              help="Keep only the first M metres of the route."),
    force: bool = typer.Option(False, "--force", help="Rerun trials already stored (replaces them)."),
    executor: Executor = typer.Option(Executor.local, "--executor", help="local process pool, or ray."),
    ray_address: str | None = typer.Option(None, "--ray-address", help="Address of a running Ray cluster."),
    act_timeout: float = typer.Option(2.0, "--act-timeout", callback=_positive_cb("--act-timeout"),
                                      help="Wall-clock limit of one act() call (s)."),
    trial_timeout: float = typer.Option(1800.0, "--trial-timeout", callback=_positive_cb("--trial-timeout"),
                                        help="Wall-clock limit of one trial (s)."),
    checkpoint: str | None = typer.Option(None, "--checkpoint", help="Weights for the (single) planner."),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show the progress bar."),
) -> None:
    """Run trials of planners on a world section; every finished trial goes into the store."""
    from rider_bench.console import ProgressView, summary_table
    from rider_bench.registry import DEFAULT_PLANNERS
    from rider_bench.runner import RunRequest, run_trials
    from rider_bench.trial import EpisodeConfig

    names = _split_names(planners) + list(planner or [])
    if not names:
        names = list(DEFAULT_PLANNERS)
    if checkpoint is not None and len(names) != 1:
        raise UserError("--checkpoint needs exactly one planner")
    config = EpisodeConfig(obs_hz=obs_hz, control_hz=control_hz, act_timeout_s=act_timeout,
                           trial_timeout_s=trial_timeout)
    worlds = _split_names(world)
    if not worlds:
        raise UserError("--world is empty")
    request = RunRequest(tuple(worlds), names, trials=trials, seed=seed, section=section.value, config=config,
                         workers=workers, db=_prepare_db(db), route_length=route_length, force=force,
                         executor=executor.value, ray_address=ray_address, checkpoint=checkpoint,
                         variants=variants)
    with ProgressView(enabled=progress) as view:
        summary = run_trials(request, view)
    from rider_bench.failure_notes import error_lines

    console = _console()
    console.print(summary_table(summary))
    for line in error_lines(summary.rows, summary.planners, console.width):  # the bug, without SQLite
        console.print(line, markup=False, highlight=False, soft_wrap=True)
    console.print(f"results: {summary.db}   (tables: rider-bench table --db {summary.db})")
    if summary.errors:
        for key, message in summary.errors:
            where = f" on {key.world}" + (f" variant {key.variant}" if key.variant else "") \
                if len(summary.worlds) > 1 or summary.variants > 1 else ""
            typer.echo(f"harness error in {key.planner} trial {key.trial_index}{where}: {message}", err=True)
        raise typer.Exit(1)


# -- planners / worlds / show ---------------------------------------------------------------------
@app.command("planners")
def planners_cmd(as_json: bool = typer.Option(False, "--json", help="Print JSON, not a table.")) -> None:
    """List registered planners: origin, checkpoint and whether it is present (nothing is built)."""
    from dataclasses import asdict

    from rich.table import Table

    from rider_bench.registry import is_available, list_planners

    infos = list_planners()
    if as_json:
        typer.echo(json.dumps([asdict(i) | {"available": is_available(i)} for i in infos], indent=2))
        return
    table = Table(title="planners (entry-point group rider_bench.planners)")
    for column in ("name", "paper", "origin", "checkpoint", "present", "status"):  # targets: --json
        table.add_column(column, overflow="fold")
    for i in infos:
        present = "-" if i.checkpoint_present is None else ("yes" if i.checkpoint_present else "no")
        status = "; ".join(i.notes) if i.notes else "ok"
        paper = "yes" if i.paper else ""
        table.add_row(i.name, paper, i.origin, _short_path(i.checkpoint), present, status)
    _console().print(table)


@app.command("worlds")
def worlds_cmd(as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table.")) -> None:
    """List the named worlds: eval route length and obstacle counts by kind."""
    from rich.table import Table

    from rider_bench.worlds.generate import list_worlds

    rows = list_worlds()
    if as_json:
        typer.echo(json.dumps(rows, indent=2, default=str))
        return
    table = Table(title="worlds")
    table.add_column("name")
    table.add_column("route (m)", justify="right")
    table.add_column("obstacles")
    for row in rows:
        counts = row.get("obstacles") or row.get("obstacle_counts") or {}
        if isinstance(counts, dict):
            text = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
        else:
            text = str(counts)
        length = row.get("route_length_m")
        table.add_row(str(row.get("name")), f"{length:.0f}" if isinstance(length, int | float) else "-", text)
    _console().print(table)


@app.command()
def show(
    world: str = typer.Option(..., "--world", help="World name or .toml spec path."),
    section: Section = typer.Option(Section.eval, "--section"),
    out: Path | None = typer.Option(None, "--out", help="PNG path (default results/figures/map_W_S.png)."),
    route_length: float | None = typer.Option(None, "--route-length",
                                              callback=_positive_cb("--route-length")),
) -> None:
    """Draw the top-down map of a world section (terrain, elevation, obstacles, water, route) to a PNG."""
    from rider_bench.worlds.generate import load_world
    from rider_bench.worlds.maps import save_world_map

    the_world = load_world(world, section.value, route_length=route_length)
    path = out or Path("results/figures") / f"map_{the_world.name}_{section.value}.png"
    if not path.parent.is_dir():
        if out is not None:
            raise UserError(f"--out directory {path.parent} does not exist")
        path.parent.mkdir(parents=True, exist_ok=True)
    save_world_map(the_world, path)
    typer.echo(f"wrote {path}")


# -- latency ----------------------------------------------------------------------------------------
@app.command()
def latency(
    planners: str = typer.Option("pursuit", "--planners", help="Comma-separated planners to time."),
    world: str = typer.Option("urban", "--world", help="World whose route start gives the frames."),
    frames: int = typer.Option(40, "--frames", min=5, help="Sensor frames to time each planner on."),
    none_per_frame: int = typer.Option(2, "--none-per-frame", min=0,
                                       help="act(None) calls after each frame (2 = 45 Hz control at 15 Hz)."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table."),
    checkpoint: str | None = typer.Option(None, "--checkpoint", help="Weights for the (single) planner."),
) -> None:
    """Measure act() rate with and without a sensor frame, one thread, on real observations."""
    from rider_bench.latency import latency_table, measure_latency
    from rider_bench.registry import resolve

    names = _split_names(planners)
    if not names:
        raise UserError("--planners is empty")
    if checkpoint is not None and len(names) != 1:
        raise UserError("--checkpoint needs exactly one planner")
    if checkpoint is not None and not Path(checkpoint).is_file():
        raise UserError(f"checkpoint not found: {checkpoint}")
    for name in names:
        resolve(name)  # unknown names fail here, before the frames are recorded
    results = measure_latency(names, world=world, n_frames=frames, none_per_frame=none_per_frame,
                              checkpoint=checkpoint)
    if as_json:
        typer.echo(json.dumps([r.to_dict() for r in results], indent=2))
    else:
        _console().print(latency_table(results))


# -- check ----------------------------------------------------------------------------------------
@app.command()
def check(
    planner: str = typer.Argument(..., help="A registered planner (built-in or plugin) or module:Class."),
    checkpoint: str | None = typer.Option(None, "--checkpoint", help="Build it with these weights."),
    seconds: float = typer.Option(2.0, "--seconds", callback=_positive_cb("--seconds"),
                                  help="Simulated seconds of each drive on the flat test world."),
    act_timeout: float = typer.Option(2.0, "--act-timeout", callback=_positive_cb("--act-timeout"),
                                      help="Wall-clock limit of one act() call (s), as in `run`."),
    reset_timeout: float = typer.Option(10.0, "--reset-timeout", callback=_positive_cb("--reset-timeout"),
                                        help="Wall-clock limit of reset() on the test world (s)."),
) -> None:
    """Check a planner against the protocol before benchmarking it: one PASS/FAIL line per check.

    Exit code 0 when every check passes, 1 when one fails, 2 for a usage mistake."""
    from rider_bench.check import check_planner, result_line
    from rider_bench.check_steps import CheckSettings
    from rider_bench.registry import resolve

    ref = resolve(planner)  # an unknown name is a usage mistake (exit 2), not a failed check
    settings = CheckSettings(sim_seconds=seconds, act_timeout_s=act_timeout, reset_timeout_s=reset_timeout)
    typer.echo(f"checking planner {ref.label} ({ref.origin}); the planner runs in a child process")
    report = check_planner(planner, checkpoint, settings, on_result=lambda r: typer.echo(result_line(r)))
    typer.echo(report.summary_line())
    raise typer.Exit(0 if report.passed else 1)


# -- demos / train ----------------------------------------------------------------------------------
@app.command()
def demos(
    world: str = typer.Option("urban", "--world"),
    episodes: int = typer.Option(10, "--episodes", min=1, help="Expert episodes to record."),
    out: Path | None = typer.Option(None, "--out", help="Output .npz (default: the expert's default path)."),
    seed: int = typer.Option(0, "--seed", min=0),
    section: Section = typer.Option(Section.train, "--section"),
    progress: bool = typer.Option(True, "--progress/--no-progress"),
) -> None:
    """Record expert demonstrations (for TRAL and ECGM) to an .npz file."""
    from rider_bench.methods.lfd.demos import record_demos

    path = record_demos(world=world, episodes=episodes, out=out, seed=seed, section=section.value,
                        progress=progress)
    typer.echo(f"wrote {path}")


@app.command()
def train(
    method: str = typer.Argument(..., help="A registered trainer (entry-point group rider_bench.trainers): "
                                 "tral, ecgm, rider, sb3 built in, or a plugin's."),
    world: str = typer.Option("urban", "--world"),
    section: Section = typer.Option(Section.train, "--section"),
    budget: str | None = typer.Option(None, "--budget", show_default=False,
                                      help="One of the trainer's budgets (built-ins: quick for tests, "
                                      "full for the shipped weights, the default)."),
    out: Path | None = typer.Option(None, "--out", help="Checkpoint path (default: the shipped path; "
                                    "with --resume, the resumed checkpoint)."),
    seed: int = typer.Option(0, "--seed", min=0),
    progress: bool = typer.Option(True, "--progress/--no-progress"),
    resume: Path | None = typer.Option(None, "--resume", help="Continue the interrupted run that wrote "
                                       "this checkpoint (minutes, episodes and replay carry on; rider)."),
    reset_actor: bool = typer.Option(False, "--reset-actor", help="With --resume: start the actor "
                                     "afresh, keeping the world model and critic."),
    setting: list[str] = typer.Option([], "--set", metavar="NAME=VALUE", help="Change one of the "
                                      "trainer's settings for this run (rider: a RiderConfig field, "
                                      "e.g. --set ttc_band_balanced=true); repeatable."),
) -> None:
    """Train a learning method and write its checkpoint."""
    from rider_bench.training import chosen_budget, config_settings, find_trainer, resume_settings

    trainer = find_trainer(method)
    chosen = chosen_budget(method, trainer, budget)
    if out is not None and not out.parent.is_dir():
        raise UserError(f"--out directory {out.parent} does not exist")
    extra = {**resume_settings(method, trainer, resume, reset_actor),
             **config_settings(method, trainer, setting)}
    path = trainer.train(world=world, section=section.value, budget=chosen, out=out, seed=seed,
                         progress=progress, **extra)
    typer.echo(f"wrote {path}")


# -- analysis commands (table, plot, study) live in cli_analysis ------------------------------------
def _register_analysis() -> None:
    try:
        from rider_bench import cli_analysis
    except ImportError as exc:
        reason = f"{type(exc).__name__}: {exc}"

        @app.command("table", context_settings={"ignore_unknown_options": True, "allow_extra_args": True})
        def table_unavailable() -> None:
            """(unavailable) Tables I and II."""
            raise UserError(f"analysis commands are unavailable: {reason}")

        return
    cli_analysis.register(app)


_register_analysis()


def main() -> None:
    """Entry point of the `rider-bench` script."""
    typer.main.get_command(app)()


if __name__ == "__main__":
    main()
