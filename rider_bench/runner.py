"""Running trials: plan the keys, skip what the store has, execute the rest, store each result.

A run is a :class:`RunRequest`: planners x trials on one or more worlds, each on its first
`variants` generated variants, all in one pool, longest expected trial first (rider_bench.schedule).
The parent alone writes the store, one transaction per finished trial. Where trials run is the
executor's business (rider_bench.executors: local process pool, Ray, inline); what happens inside
one trial is rider_bench.trial_worker's; what the terminal shows is rider_bench.console's (a
RunObserver the caller passes in); what makes a trial the same trial is rider_bench.identity's.
"""

from __future__ import annotations

import math
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import rider_bench
from rider_bench.errors import UserError
from rider_bench.executors import EXECUTORS, ExecutorOptions, default_workers
from rider_bench.identity import KEY_COLUMNS, TrialKey, trial_seed, world_hash
from rider_bench.registry import checkpoint_sha, config_hash, config_json, load_planner, resolve
from rider_bench.robot_model import ROBOT_MODEL
from rider_bench.schedule import ExpectedDurations, longest_first
from rider_bench.store import DEFAULT_DB, Store, TrialProvenance
from rider_bench.suggest import unknown
from rider_bench.trial import EpisodeConfig, TrialResult
from rider_bench.trial_worker import DEFAULT_TRIAL_FUNCTION, TrialOutcome, TrialSpec, close_quietly
from rider_bench.worlds.world import World

if TYPE_CHECKING:  # pandas only in the parent, so that spawned workers start fast
    import pandas as pd

SECTIONS = ("train", "eval")


@dataclass
class RunSummary:
    world: str  # the world's name; "urban, marsh" for a run over several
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
    worlds: list[str] = field(default_factory=list)  # the worlds' names, in the order asked
    variants: int = 1  # generated variants of each world (1: the section's own world only)

    @property
    def ran(self) -> int:
        return len(self.results)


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
        close_quietly(planner)



def plan_trials(world: World, section: str, planners: list[_PlannerIdentity], trials: int, seed: int,
                config: EpisodeConfig, checkpoint: str | None = None,
                trial_function: str = DEFAULT_TRIAL_FUNCTION, variant: int = 0) -> list[TrialSpec]:
    """Every trial of one world (variant `variant` of its section), trial-major. The trial seeds
    are the same on every variant: what differs between variants is the world."""
    route_length = round(world.route_length, 3)
    fingerprint = world_hash(world)
    extra_path = tuple(p for p in sys.path if p)
    specs = []
    for index in range(trials):
        s = trial_seed(seed, index)
        for ident in planners:
            key = TrialKey(world.name, section, ident.label, ident.config_hash, ident.checkpoint_sha,
                           index, s, float(config.obs_hz), float(config.control_hz), route_length,
                           fingerprint, variant, ROBOT_MODEL)
            specs.append(TrialSpec(key, ident.name, checkpoint, config, seed, extra_path, trial_function))
    return specs



# -- the run ----------------------------------------------------------------------------------------
def _load_world(world: str | World, section: str, route_length: float | None, variant: int = 0) -> World:
    if isinstance(world, World):
        return world.stretch(0.0, route_length) if route_length is not None else world
    from rider_bench.worlds.variants import load_variant

    return load_variant(world, section, variant, route_length=route_length)


def _load_worlds(request: RunRequest) -> list[tuple[World, int]]:
    """(world, variant) of every world the run drives, in the order asked, variants in turn."""
    loaded: list[tuple[World, int]] = []
    seen: dict[str, str] = {}
    for asked in request.world_list():
        for variant in range(request.variants):
            world = _load_world(asked, request.section, request.route_length, variant)
            digest = world_hash(world)
            if digest in seen:  # "urban" and worlds/urban.toml are the same world
                raise UserError(f"--world names one world twice ({seen[digest]} and {_shown(asked)})")
            seen[digest] = _shown(asked)
            loaded.append((world, variant))
    return loaded


def _shown(world: str | World) -> str:
    return world.name if isinstance(world, World) else str(world)


@dataclass(frozen=True)
class RunRequest:
    """One run: every planner's `trials` trials on each world section (what `rider-bench run` asks),
    on each of its first `variants` generated variants (worlds/variants.py), in one pool."""

    world: str | World | Sequence[str | World]  # world names or spec paths (or Worlds, for tests)
    planners: tuple[str, ...] | list[str]  # registered names or module:Class targets
    trials: int = 5  # per planner, world and variant
    seed: int = 0  # the run seed; each trial's seed derives from it and the trial index
    section: str = "eval"
    config: EpisodeConfig = EpisodeConfig()
    workers: int | None = None  # None: the machine's cores, at most the trials to run
    db: Path = DEFAULT_DB
    route_length: float | None = None  # keep the first metres of the route (World.stretch)
    force: bool = False  # rerun stored trials and replace them
    executor: str = "local"  # a name of rider_bench.executors.EXECUTORS
    ray_address: str | None = None
    checkpoint: str | None = None  # weights for the (single) planner
    trial_function: str = DEFAULT_TRIAL_FUNCTION  # "module:function" with run_trial's signature
    variants: int = 1  # the first K generated variants of each world (1: the section's own world)

    def world_list(self) -> list[str | World]:
        if isinstance(self.world, str | World):
            return [self.world]
        return list(self.world)

    def validate(self) -> None:
        """A one-line UserError for every bad field, before anything slow happens."""
        if self.trials <= 0:
            raise UserError(f"--trials must be at least 1 (got {self.trials})")
        if self.variants <= 0:
            raise UserError(f"--variants must be at least 1 (got {self.variants})")
        if not self.world_list():
            raise UserError("no world given")
        if self.variants > 1 and any(isinstance(w, World) for w in self.world_list()):
            raise UserError("--variants needs worlds by name or spec path (variants are generated "
                            "from the spec)")
        if self.seed < 0:
            raise UserError(f"--seed must be 0 or more (got {self.seed})")
        if self.section not in SECTIONS:
            raise UserError(unknown("section", self.section, SECTIONS))
        if self.workers is not None and self.workers <= 0:
            raise UserError(f"--workers must be at least 1 (got {self.workers})")
        if self.executor not in EXECUTORS:
            raise UserError(unknown("executor", self.executor, tuple(EXECUTORS)))
        length = self.route_length
        if length is not None and not (math.isfinite(length) and length > 0):
            raise UserError(f"--route-length must be a positive number of metres (got {length})")
        for name in ("obs_hz", "control_hz", "act_timeout_s", "trial_timeout_s"):
            value = getattr(self.config, name)
            if not (math.isfinite(value) and value > 0):
                option = "--" + name.removesuffix("_s").replace("_", "-")
                raise UserError(f"{option} must be a positive number (got {value})")
        if not self.planners:
            raise UserError("no planners given")
        if len(set(self.planners)) != len(self.planners):
            raise UserError(f"a planner is named twice in {','.join(self.planners)}")


class RunObserver(Protocol):
    """What follows a run as it goes (console.ProgressView draws it). `mixed`: the run spans
    several worlds or variants, so a trial's label should name its world."""

    def planned(self, world: str, total: int, skipped: int, mixed: bool = False) -> None: ...

    def started(self, spec: TrialSpec) -> None: ...

    def finished(self, spec: TrialSpec, reason: str) -> None: ...


class _Unobserved:
    def planned(self, world: str, total: int, skipped: int, mixed: bool = False) -> None:
        pass

    def started(self, spec: TrialSpec) -> None:
        pass

    def finished(self, spec: TrialSpec, reason: str) -> None:
        pass


def run_trials(request: RunRequest, observer: RunObserver | None = None) -> RunSummary:
    """Run the request's trials; store each as it finishes.

    Trials already in the store (same key) are skipped unless `request.force`. Raises UserError /
    PlannerLoadError / WorldSpecError for bad input before any trial starts; never raises
    because of a planner.
    """
    t0 = time.perf_counter()
    request.validate()
    watch = observer if observer is not None else _Unobserved()
    for name in request.planners:
        resolve(name)  # unknown names fail before the slow steps
    db = Path(request.db)
    if db == DEFAULT_DB:
        DEFAULT_DB.parent.mkdir(parents=True, exist_ok=True)  # only the default folder is made
    store = Store(db)  # a bad --db fails before the slow steps too
    try:
        # Built once here: a bad checkpoint fails fast, and the key gets the planner's hashes.
        identities = [_identify(name, request.checkpoint) for name in request.planners]
        worlds = _load_worlds(request)
        specs = [spec for world, variant in worlds
                 for spec in plan_trials(world, request.section, identities, request.trials, request.seed,
                                         request.config, request.checkpoint, request.trial_function, variant)]
        done = set() if request.force else store.stored_keys(s.key for s in specs)
        names = list(dict.fromkeys(world.name for world, _ in worlds))
        # One pool for every world: the longest expected trial first keeps every worker busy to the end.
        expected = ExpectedDurations(store.durations(names))
        todo = longest_first([s for s in specs if s.key not in done], expected)
        workers = request.workers if request.workers is not None else default_workers(len(todo))
        label = ", ".join(names)
        summary = RunSummary(label, request.section, db, [i.label for i in identities], len(specs),
                             len(specs) - len(todo), executor=request.executor, workers=workers,
                             worlds=names, variants=request.variants)
        by_name = {i.name: i for i in identities}
        version = code_version()
        config_text = _json(asdict(request.config))
        watch.planned(label, len(specs), summary.skipped, mixed=len(worlds) > 1)

        def report(spec: TrialSpec, outcome: TrialOutcome | None, error: str | None) -> None:
            if outcome is None:
                summary.errors.append((spec.key, error or "unknown error"))
                watch.finished(spec, "harness_error")
                return
            ident = by_name[spec.planner]
            provenance = TrialProvenance(version, outcome.host, outcome.started_at, spec.run_seed,
                                         ident.target, ident.config_json, config_text)
            store.add(spec.key, outcome.result, provenance)
            summary.results.append((spec.key, outcome.result))
            watch.finished(spec, outcome.result.reason)

        if todo:
            options = ExecutorOptions(workers=workers, ray_address=request.ray_address)
            by_digest = {world_hash(world): world for world, _ in worlds}
            EXECUTORS[request.executor](todo, by_digest, options, report, watch.started)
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
    worlds = {k.world for k in keys}
    world = next(iter(worlds)) if len(worlds) == 1 else None
    planners = sorted({k.planner for k in keys})
    frame = store.trials(world=world, section=specs[0].key.section, planners=planners)
    if frame.empty:
        return frame
    mask = [TrialKey(*row) in keys for row in frame[list(KEY_COLUMNS)].itertuples(index=False, name=None)]
    return frame[mask].reset_index(drop=True)


__all__ = ["RunObserver", "RunRequest", "RunSummary", "TrialOutcome", "TrialSpec", "plan_trials",
           "run_trials"]
