"""Running trials: plan the keys, skip what the store has, execute the rest, store each result.

Executors:
  * ``local``: a pool of `workers` processes (spawn start method, one PyBullet client each,
    one thread each). The parent alone writes the store, one transaction per finished trial.
    A worker that dies mid-trial is replaced and the trial retried once, then recorded as
    ``worker_crash``; a trial past its wall-clock limit has its worker killed (``planner_timeout``).
  * ``ray``: every trial is a Ray task on `ray_address` (or on a local instance started here).
    Same keys, same seeds, same results as ``local``.
  * ``inline``: in this process, no isolation (debugging only).

Inside a worker an act() call that hangs is interrupted by SIGALRM (``planner_timeout``).
"""

from __future__ import annotations

import importlib
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import traceback
from collections import Counter, deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

import rider_bench
from rider_bench.errors import UserError
from rider_bench.registry import (
    PlannerLoadError,
    checkpoint_sha,
    config_hash,
    config_json,
    load_planner,
    resolve,
)
from rider_bench.store import DEFAULT_DB, Store, TrialKey, TrialProvenance
from rider_bench.trial import FAILURE, EpisodeConfig, TrialResult
from rider_bench.worlds.world import World

if TYPE_CHECKING:  # pandas only in the parent, so that spawned workers start fast
    import pandas as pd

EXECUTORS = ("local", "ray", "inline")
SECTIONS = ("train", "eval")
DEFAULT_TRIAL_FUNCTION = "rider_bench.sim.episode:run_trial"
BOOT_TIMEOUT_S = 180.0  # a worker that has not started its trial by then is treated as dead


# -- what travels to a worker and back ------------------------------------------------------------
@dataclass(frozen=True)
class TrialSpec:
    key: TrialKey
    planner: str  # registered name or module:Class, as load_planner takes it
    checkpoint: str | None
    config: EpisodeConfig
    run_seed: int
    sys_path: tuple[str, ...] = ()  # the parent's import path, so module:Class plugins resolve on Ray
    trial_function: str = DEFAULT_TRIAL_FUNCTION  # "module:function" with run_trial's signature


@dataclass
class TrialOutcome:
    key: TrialKey
    result: TrialResult
    host: str
    started_at: str


@dataclass
class RunSummary:
    world: str
    section: str
    db: Path
    planners: list[str]
    planned: int
    skipped: int
    results: list[tuple[TrialKey, TrialResult]] = field(default_factory=list)
    errors: list[tuple[TrialKey, str]] = field(default_factory=list)  # harness failures, not stored
    wall_time: float = 0.0
    executor: str = "local"
    workers: int = 1
    rows: pd.DataFrame | None = None  # stored rows of every planned key (run now or before)

    @property
    def ran(self) -> int:
        return len(self.results)

    def outcome_counts(self) -> Counter:
        return Counter(result.reason for _, result in self.results)


# -- seeds and keys ---------------------------------------------------------------------------------
def trial_seed(run_seed: int, trial_index: int) -> int:
    """The seed of one trial: a function of (run seed, trial index) only, so worker count,
    planner order and executor never change it; every planner meets the same trial seeds."""
    return int(np.random.SeedSequence([run_seed, trial_index]).generate_state(1)[0])


def code_version() -> str:
    version = rider_bench.__version__
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=Path(rider_bench.__file__).parent,
            capture_output=True, text=True, timeout=5,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        sha = ""
    return f"{version}+g{sha}" if sha else version


@dataclass(frozen=True)
class _PlannerIdentity:
    name: str
    label: str
    target: str
    config_hash: str
    checkpoint_sha: str
    config_json: str


def _identify(name: str, checkpoint: str | None) -> _PlannerIdentity:
    """Build the planner once in the parent: validates it and gives the key's hashes."""
    ref = resolve(name)
    planner = load_planner(name, checkpoint)
    try:
        return _PlannerIdentity(name, ref.label, ref.target, config_hash(planner), checkpoint_sha(planner),
                                config_json(planner))
    finally:
        _close_quietly(planner)


def _close_quietly(planner: object) -> None:
    close = getattr(planner, "close", None)
    if callable(close):
        try:
            close()
        except Exception:
            pass


def world_hash(world: World) -> str:
    """sha256 (16 hex) of everything a trial sees of the world: a regenerated world is a new key."""
    import hashlib

    digest = hashlib.sha256()
    for array in (world.heights, world.terrain, world.route):
        digest.update(np.ascontiguousarray(array).tobytes())
    digest.update(repr((world.name, world.section, world.seed, world.resolution, world.origin, world.classes,
                        world.obstacles, world.start_yaw)).encode())
    return digest.hexdigest()[:16]


def plan_trials(world: World, section: str, planners: list[_PlannerIdentity], trials: int, seed: int,
                config: EpisodeConfig, checkpoint: str | None = None,
                trial_function: str = DEFAULT_TRIAL_FUNCTION) -> list[TrialSpec]:
    """Every trial of the run, trial-major so that an interrupted run is balanced across planners."""
    route_length = round(world.route_length, 3)
    fingerprint = world_hash(world)
    extra_path = tuple(p for p in sys.path if p)
    specs = []
    for index in range(trials):
        s = trial_seed(seed, index)
        for ident in planners:
            key = TrialKey(world.name, section, ident.label, ident.config_hash, ident.checkpoint_sha,
                           index, s, float(config.obs_hz), float(config.control_hz), route_length,
                           fingerprint)
            specs.append(TrialSpec(key, ident.name, checkpoint, config, seed, extra_path, trial_function))
    return specs


# -- inside a worker ------------------------------------------------------------------------------
class _DeadlinePassed(BaseException):
    """Raised by SIGALRM inside a hung planner call. A BaseException, so that the episode's
    `except Exception` (which turns planner exceptions into planner_error) lets it through."""


class _Deadline:
    """Wraps a planner: each reset()/act() call gets a wall-clock limit enforced with SIGALRM."""

    def __init__(self, planner: object, act_limit_s: float, trial_limit_s: float) -> None:
        self._planner = planner
        self._act_limit = act_limit_s
        # A reset may plan a route or load weights: it gets more room, within the trial's limit.
        self._reset_limit = min(trial_limit_s, max(120.0, 10.0 * act_limit_s))
        self._usable = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()

    def __getattr__(self, name: str):
        return getattr(self._planner, name)

    @contextmanager
    def _limit(self, what: str, seconds: float) -> Iterator[None]:
        if not self._usable:
            yield
            return

        def on_alarm(signum: int, frame: object) -> None:
            raise _DeadlinePassed(f"{what} ran past its {seconds:g} s wall-clock limit")

        previous = signal.signal(signal.SIGALRM, on_alarm)
        # A small margin: a call that returns late is caught by the episode's own timing (which
        # keeps the partial path); the alarm is for calls that never return.
        signal.setitimer(signal.ITIMER_REAL, seconds + 0.1)
        try:
            yield
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGALRM, previous)

    def reset(self, task, seed):
        with self._limit("reset()", self._reset_limit):
            return self._planner.reset(task, seed)

    def act(self, obs):
        with self._limit("act()", self._act_limit):
            return self._planner.act(obs)


def failure_result(reason: str, error: str, wall_time: float = float("nan")) -> TrialResult:
    """A trial that ended without an episode result (killed, crashed, timed out in a hang)."""
    return TrialResult(outcome=FAILURE, reason=reason, distance=float("nan"), time=float("nan"),
                       path=np.zeros((0, 2)), wall_time=wall_time, error=error)


def _import_function(target: str) -> Callable:
    module, _, name = target.partition(":")
    return getattr(importlib.import_module(module), name)


def execute_trial(spec: TrialSpec, world: World) -> TrialOutcome:
    """Run one trial here and now. Planner faults become results; harness faults raise."""
    for entry in spec.sys_path:
        if entry not in sys.path:
            sys.path.append(entry)
    started_at = datetime.now(UTC).isoformat(timespec="seconds")
    t0 = time.perf_counter()
    run_trial = _import_function(spec.trial_function)
    try:
        planner = load_planner(spec.planner, spec.checkpoint)
    except PlannerLoadError as exc:
        result = failure_result("planner_error", str(exc), time.perf_counter() - t0)
    else:
        if "torch" in sys.modules:  # one thread per worker: workers share the cores
            sys.modules["torch"].set_num_threads(1)
        guarded = _Deadline(planner, spec.config.act_timeout_s, spec.config.trial_timeout_s)
        try:
            result = run_trial(world, guarded, spec.config, spec.key.seed)
        except _DeadlinePassed as exc:
            result = failure_result("planner_timeout", str(exc), time.perf_counter() - t0)
        finally:
            _close_quietly(planner)
    return TrialOutcome(spec.key, result, socket.gethostname(), started_at)


def _worker_main(conn, world: World) -> None:
    """A local pool worker: receive specs, send ("started", key), then ("done", outcome)."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle; it stops us
    while True:
        try:
            spec = conn.recv()
        except (EOFError, OSError):
            return  # parent gone
        if spec is None:
            return
        try:
            conn.send(("started", spec.key))
            try:
                message = ("done", execute_trial(spec, world))
            except Exception as exc:
                message = ("error", f"{type(exc).__name__}: {exc} [{_where(exc)}]")
            conn.send(message)
        except (BrokenPipeError, OSError):
            return


def _where(exc: BaseException) -> str:
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return "?"
    last = frames[-1]
    return f"{Path(last.filename).name}:{last.lineno}"


def trial_wall_limit(config: EpisodeConfig) -> float:
    """The parent's backstop: the episode's own trial limit plus room for loading the planner."""
    return config.trial_timeout_s * 1.1 + 5.0


# -- executors --------------------------------------------------------------------------------------
Report = Callable[[TrialSpec, TrialOutcome | None, str | None], None]  # (spec, outcome, harness error)
Started = Callable[[TrialSpec], None]


@dataclass
class _Slot:
    process: object = None
    conn: object = None
    spec: TrialSpec | None = None
    sent_at: float = 0.0
    started_at: float | None = None


def _run_local(specs: list[TrialSpec], world: World, workers: int, report: Report, started: Started) -> None:
    import multiprocessing as mp
    from multiprocessing.connection import wait

    ctx = mp.get_context("spawn")
    os.environ.setdefault("OMP_NUM_THREADS", "1")  # inherited by spawned workers
    pending: deque[TrialSpec] = deque(specs)
    attempts: Counter = Counter()
    slots = [_Slot() for _ in range(max(1, min(workers, len(specs))))]

    def start(slot: _Slot) -> None:
        parent_end, child_end = ctx.Pipe()
        process = ctx.Process(target=_worker_main, args=(child_end, world), daemon=True)
        process.start()
        child_end.close()
        slot.process, slot.conn = process, parent_end

    def stop(slot: _Slot, kill: bool) -> None:
        if slot.process is None:
            return
        if kill:
            slot.process.kill()
        slot.process.join(timeout=10)
        slot.conn.close()
        slot.process = slot.conn = None

    boot_failures = 0

    def died(slot: _Slot) -> None:
        nonlocal boot_failures
        spec = slot.spec
        code = slot.process.exitcode if slot.process is not None else None
        booted = slot.started_at is not None
        stop(slot, kill=True)
        slot.spec = None
        if not booted:
            # The worker died before its trial began: not the planner's doing. Twice in a row is
            # a broken set-up (typically a script that calls run_trials without a main guard).
            boot_failures += 1
            if boot_failures >= 2:
                raise UserError(
                    f"worker processes die while starting (exit code {code}); a script that calls "
                    "run_trials with executor 'local' must do so under `if __name__ == '__main__':`"
                )
            pending.appendleft(spec)
            return
        attempts[spec.key] += 1
        if attempts[spec.key] < 2:
            pending.appendleft(spec)  # retry once, on a fresh worker
        else:
            report(spec, TrialOutcome(spec.key, failure_result(
                "worker_crash", f"worker process died twice on this trial (exit code {code})"),
                socket.gethostname(), datetime.now(UTC).isoformat(timespec="seconds")), None)

    try:
        while pending or any(s.spec is not None for s in slots):
            for slot in slots:
                if slot.spec is None and pending:
                    if slot.process is None or not slot.process.is_alive():
                        stop(slot, kill=True)
                        start(slot)
                    slot.spec = pending.popleft()
                    slot.sent_at, slot.started_at = time.monotonic(), None
                    slot.conn.send(slot.spec)
            busy = [s for s in slots if s.spec is not None]
            handles = [s.conn for s in busy] + [s.process.sentinel for s in busy]
            wait(handles, timeout=0.5)
            now = time.monotonic()
            for slot in busy:
                spec = slot.spec
                message = None
                try:
                    if slot.conn.poll():
                        message = slot.conn.recv()
                except (EOFError, OSError):
                    died(slot)
                    continue
                if message is not None:
                    kind, payload = message
                    if kind == "started":
                        slot.started_at = now
                        boot_failures = 0
                        started(spec)
                    else:
                        slot.spec = None
                        outcome, error = (payload, None) if kind == "done" else (None, payload)
                        report(spec, outcome, error)
                    continue
                if not slot.process.is_alive():
                    died(slot)
                elif slot.started_at is None and now - slot.sent_at > BOOT_TIMEOUT_S:
                    died(slot)
                elif slot.started_at is not None and now - slot.started_at > trial_wall_limit(spec.config):
                    stop(slot, kill=True)
                    slot.spec = None
                    limit = trial_wall_limit(spec.config)
                    report(spec, TrialOutcome(spec.key, failure_result(
                        "planner_timeout", f"trial ran past its {limit:g} s wall-clock limit; worker killed",
                        limit), socket.gethostname(), datetime.now(UTC).isoformat(timespec="seconds")), None)
    finally:
        for slot in slots:
            if slot.process is not None:
                try:
                    slot.conn.send(None)
                except (BrokenPipeError, OSError):
                    pass
                slot.process.join(timeout=2)
                if slot.process.is_alive():
                    slot.process.kill()
                stop(slot, kill=False)


def _ray_trial(spec: TrialSpec, world: World) -> TrialOutcome:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    return execute_trial(spec, world)


def _run_ray(specs: list[TrialSpec], world: World, workers: int, ray_address: str | None,
             report: Report, started: Started) -> None:
    try:
        import ray
        from ray.exceptions import RayTaskError, TaskCancelledError, WorkerCrashedError
    except ImportError:
        raise UserError("--executor ray needs Ray: pip install -e '.[ray]'") from None

    started_here = False
    if not ray.is_initialized():
        try:
            if ray_address:
                ray.init(address=ray_address, log_to_driver=False)
            else:
                ray.init(num_cpus=max(1, workers), include_dashboard=False, log_to_driver=False,
                         runtime_env={"env_vars": {"OMP_NUM_THREADS": "1"}})
        except (ConnectionError, ValueError, RuntimeError) as exc:
            raise UserError(f"cannot reach Ray at {ray_address or 'a new local instance'}: {exc}") from None
        started_here = True
    try:
        # Ray retries a task whose worker died once (max_retries=1), then raises WorkerCrashedError.
        remote = ray.remote(num_cpus=1, max_retries=1)(_ray_trial)
        world_ref = ray.put(world)
        capacity = max(1, workers, int(ray.cluster_resources().get("CPU", 1)))
        pending = deque(specs)
        in_flight: dict = {}
        while pending or in_flight:
            while pending and len(in_flight) < capacity:
                spec = pending.popleft()
                in_flight[remote.remote(spec, world_ref)] = (spec, time.monotonic())
                started(spec)
            done, _ = ray.wait(list(in_flight), num_returns=1, timeout=0.5)
            for ref in done:
                spec, _ = in_flight.pop(ref)
                stamp = datetime.now(UTC).isoformat(timespec="seconds")
                try:
                    report(spec, ray.get(ref), None)
                except WorkerCrashedError as exc:
                    report(spec, TrialOutcome(spec.key, failure_result(
                        "worker_crash", f"Ray worker died twice on this trial: {str(exc).splitlines()[0]}"),
                        socket.gethostname(), stamp), None)
                except TaskCancelledError:
                    pass  # reported when cancelled
                except RayTaskError as exc:
                    cause = exc.cause if getattr(exc, "cause", None) is not None else exc
                    report(spec, None, f"{type(cause).__name__}: {str(cause).splitlines()[0][:300]}")
            now = time.monotonic()
            for ref, (spec, submitted) in list(in_flight.items()):
                limit = trial_wall_limit(spec.config) + BOOT_TIMEOUT_S
                if now - submitted > limit:
                    ray.cancel(ref, force=True)
                    in_flight.pop(ref)
                    report(spec, TrialOutcome(spec.key, failure_result(
                        "planner_timeout", f"trial ran past its {limit:g} s wall-clock limit; task cancelled",
                        limit), socket.gethostname(), datetime.now(UTC).isoformat(timespec="seconds")), None)
    finally:
        if started_here:
            ray.shutdown()


def _run_inline(specs: list[TrialSpec], world: World, report: Report, started: Started) -> None:
    for spec in specs:
        started(spec)
        try:
            report(spec, execute_trial(spec, world), None)
        except Exception as exc:
            report(spec, None, f"{type(exc).__name__}: {exc} [{_where(exc)}]")


# -- the run ----------------------------------------------------------------------------------------
def _load_world(world: str | World, section: str, route_length: float | None) -> World:
    if isinstance(world, World):
        return world.truncated(route_length) if route_length is not None else world
    from rider_bench.worlds.generate import load_world

    return load_world(world, section, route_length=route_length)


def validate_run_args(trials: int, seed: int, section: str, config: EpisodeConfig, workers: int,
                      executor: str, route_length: float | None) -> None:
    if trials <= 0:
        raise UserError(f"--trials must be at least 1 (got {trials})")
    if seed < 0:
        raise UserError(f"--seed must be 0 or more (got {seed})")
    if section not in SECTIONS:
        raise UserError(f"unknown section '{section}' (known: {', '.join(SECTIONS)})")
    if workers <= 0:
        raise UserError(f"--workers must be at least 1 (got {workers})")
    if executor not in EXECUTORS:
        raise UserError(f"unknown executor '{executor}' (known: {', '.join(EXECUTORS)})")
    if route_length is not None and not (math.isfinite(route_length) and route_length > 0):
        raise UserError(f"--route-length must be a positive number of metres (got {route_length})")
    for name in ("obs_hz", "control_hz", "act_timeout_s", "trial_timeout_s"):
        value = getattr(config, name)
        if not (math.isfinite(value) and value > 0):
            option = "--" + name.removesuffix("_s").replace("_", "-")
            raise UserError(f"{option} must be a positive number (got {value})")


def run_trials(
    world: str | World,
    planners: list[str],
    trials: int = 5,
    seed: int = 0,
    section: str = "eval",
    config: EpisodeConfig = EpisodeConfig(),
    workers: int = 1,
    db: Path = DEFAULT_DB,
    route_length: float | None = None,
    force: bool = False,
    executor: str = "local",
    ray_address: str | None = None,
    progress: bool = True,
    checkpoint: str | None = None,
    trial_function: str = DEFAULT_TRIAL_FUNCTION,
) -> RunSummary:
    """Run `trials` trials of every planner on one world section; store each as it finishes.

    Trials already in the store (same key) are skipped unless `force`. `world` is a world name
    or spec path (or a World, for tests). Raises UserError / PlannerLoadError / WorldSpecError
    for bad input before any trial starts; never raises because of a planner.
    """
    t0 = time.perf_counter()
    validate_run_args(trials, seed, section, config, workers, executor, route_length)
    if not planners:
        raise UserError("no planners given")
    if len(set(planners)) != len(planners):
        raise UserError(f"a planner is named twice in {','.join(planners)}")
    for name in planners:
        resolve(name)  # unknown names fail before the slow steps
    store = Store(db)  # so does a bad --db
    try:
        identities = [_identify(name, checkpoint) for name in planners]  # a bad checkpoint fails fast
        the_world = _load_world(world, section, route_length)
        specs = plan_trials(the_world, section, identities, trials, seed, config, checkpoint, trial_function)
        done = set() if force else store.stored_keys(s.key for s in specs)
        todo = [s for s in specs if s.key not in done]
        summary = RunSummary(the_world.name, section, Path(db), [i.label for i in identities], len(specs),
                             len(specs) - len(todo), executor=executor, workers=workers)
        by_name = {i.name: i for i in identities}
        version = code_version()
        config_text = _json(asdict(config))

        with _ProgressView(len(specs), summary.skipped, the_world.name, enabled=progress) as view:

            def report(spec: TrialSpec, outcome: TrialOutcome | None, error: str | None) -> None:
                if outcome is None:
                    summary.errors.append((spec.key, error or "unknown error"))
                    view.finished(spec, "harness_error")
                    return
                ident = by_name[spec.planner]
                provenance = TrialProvenance(version, outcome.host, outcome.started_at, spec.run_seed,
                                             ident.target, ident.config_json, config_text)
                store.add(spec.key, outcome.result, provenance)
                summary.results.append((spec.key, outcome.result))
                view.finished(spec, outcome.result.reason)

            if todo:
                if executor == "local":
                    _run_local(todo, the_world, workers, report, view.started)
                elif executor == "ray":
                    _run_ray(todo, the_world, workers, ray_address, report, view.started)
                else:
                    _run_inline(todo, the_world, report, view.started)
        summary.rows = _rows_of(store, specs)
    finally:
        store.close()
    summary.wall_time = time.perf_counter() - t0
    return summary


def _json(value: object) -> str:
    import json

    return json.dumps(value, sort_keys=True, default=str)


def _rows_of(store: Store, specs: list[TrialSpec]) -> pd.DataFrame:
    keys = {s.key for s in specs}
    world, section = specs[0].key.world, specs[0].key.section
    frame = store.trials(world=world, section=section, planners=sorted({k.planner for k in keys}))
    if frame.empty:
        return frame
    from rider_bench.store import KEY_COLUMNS

    mask = [TrialKey(*row) in keys for row in frame[list(KEY_COLUMNS)].itertuples(index=False, name=None)]
    return frame[mask].reset_index(drop=True)


# -- progress ---------------------------------------------------------------------------------------
class _ProgressView:
    """A rich progress bar: trials done, what is running now, and outcomes so far."""

    def __init__(self, total: int, skipped: int, world: str, enabled: bool) -> None:
        self.enabled = enabled
        self.total, self.skipped, self.world = total, skipped, world
        self.outcomes: Counter = Counter()
        self.running: dict[TrialKey, str] = {}
        self._progress = None
        self._task = None

    def __enter__(self) -> _ProgressView:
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
        return self

    def __exit__(self, *exc: object) -> None:
        if self._progress is not None:
            self._progress.stop()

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
        self.running[spec.key] = f"{spec.key.planner}#{spec.key.trial_index + 1}"
        self._refresh()

    def finished(self, spec: TrialSpec, reason: str) -> None:
        self.running.pop(spec.key, None)
        self.outcomes[reason] += 1
        self._refresh(advance=1)


def summary_table(summary: RunSummary):
    """A rich Table of the run: per planner, trials, outcomes and DT/TT over successes."""
    import pandas as pd
    from rich.table import Table

    title = (f"{summary.world} / {summary.section}: {summary.ran} run, {summary.skipped} already stored "
             f"({summary.wall_time:.1f} s, executor {summary.executor}, {summary.workers} worker(s))")
    table = Table(title=title)
    for column in ("planner", "trials", "success", "failures", "DT (m)", "TT (s)", "act p50 (ms)"):
        table.add_column(column, justify="left" if column in ("planner", "failures") else "right")
    rows = summary.rows if summary.rows is not None else pd.DataFrame()
    for planner in summary.planners:
        part = rows[rows["planner"] == planner] if not rows.empty else rows
        if part.empty:
            table.add_row(planner, "0", "-", "-", "-", "-", "-")
            continue
        ok = part[part["outcome"] == "success"]
        failures = Counter(part.loc[part["outcome"] != "success", "reason"])
        fail_text = ", ".join(f"{r} {n}" for r, n in sorted(failures.items())) or "-"
        dt = f"{ok['distance'].mean():.1f}" if len(ok) else "-"
        tt = f"{ok['time'].mean():.1f}" if len(ok) else "-"
        act = part["act_ms_frame_p50"].median()
        table.add_row(planner, str(len(part)), str(len(ok)), fail_text, dt, tt,
                      f"{act:.2f}" if pd.notna(act) else "-")
    return table


__all__ = [
    "EXECUTORS", "RunSummary", "TrialOutcome", "TrialSpec", "execute_trial", "failure_result", "plan_trials",
    "run_trials", "summary_table", "trial_seed",
]
