"""Finding and building planners: entry points of the group `rider_bench.planners`, or `module:Class`.

Nothing else is ever imported: a planner loads only from an installed distribution's entry
point (the built-ins are registered the same way, in this project's pyproject.toml) or from a
`module:Class` the user typed. A planner whose module fails to import is reported as
unavailable, never as a crash.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import os
import sys
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path

from rider_bench.errors import UserError
from rider_bench.paper_values import PAPER_PLANNERS
from rider_bench.planner import Planner, PlannerInfo
from rider_bench.suggest import unknown

ENTRY_POINT_GROUP = "rider_bench.planners"
BUILTIN_DIST = "rider-bench"
# The paper's five methods, in the paper's table order: the default of `rider-bench run`.
DEFAULT_PLANNERS: tuple[str, ...] = PAPER_PLANNERS


class PlannerLoadError(Exception):
    """A planner that cannot be found, imported or built. The message is one line."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))


@dataclass(frozen=True)
class PlannerRef:
    """A planner name resolved to what to import, without importing it."""

    label: str  # the name trials are stored under: entry-point name, or "module:Class"
    target: str  # "module:Class"
    origin: str  # "built-in", "plugin <dist>", "module <module>"


def registered(group: str) -> dict[str, EntryPoint]:
    """The entry points of `group` by name (planners here; trainers in rider_bench.training)."""
    found: dict[str, EntryPoint] = {}
    for ep in entry_points(group=group):
        found.setdefault(ep.name, ep)  # the first distribution on sys.path wins a name clash
    return found


def _entry_points() -> dict[str, EntryPoint]:
    return registered(ENTRY_POINT_GROUP)


def _origin(ep: EntryPoint) -> str:
    dist = ep.dist.name if ep.dist is not None else "unknown"
    return "built-in" if dist == BUILTIN_DIST else f"plugin {dist}"


# Built-in names that were renamed: a stale command line gets the new name, not a guess.
RENAMED_PLANNERS = {
    "rider-sampled": "it is `rider` since 22 Dec 2026 (eq. (4)'s draw); the actor's mean is `rider-mean`",
}


def is_target(name: str) -> bool:
    """True for an explicit `module:Class` (as opposed to a registered name)."""
    return ":" in name


def resolve(name_or_target: str) -> PlannerRef:
    name = name_or_target.strip()
    if is_target(name):
        module, _, attr = name.partition(":")
        if not module or not attr:
            raise PlannerLoadError(f"bad planner target '{name}' (expected module:Class)")
        return PlannerRef(label=name, target=name, origin=f"module {module}")
    eps = _entry_points()
    if name not in eps and name in RENAMED_PLANNERS:
        raise PlannerLoadError(f"planner '{name}' was renamed: {RENAMED_PLANNERS[name]}")
    if name not in eps:
        raise PlannerLoadError(unknown("planner", name, sorted(eps), more="or give module:Class"))
    ep = eps[name]
    return PlannerRef(label=name, target=ep.value, origin=_origin(ep))


def _import_module(module: str):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        # Like `python -m`, let a user-named module be found in the current directory.
        cwd = os.getcwd()
        top = module.split(".")[0]
        if exc.name == top and cwd not in sys.path:
            sys.path.append(cwd)
            return importlib.import_module(module)
        raise


def load_class(ref: PlannerRef) -> type:
    """Import the planner's class; any failure becomes a one-line PlannerLoadError."""
    module_name, _, attr = ref.target.partition(":")
    try:
        obj = _import_module(module_name)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except Exception as exc:  # an unimportable plugin must not crash the suite
        raise PlannerLoadError(f"planner '{ref.label}' is unavailable: {type(exc).__name__}: {exc}") from None
    if not isinstance(obj, type):
        raise PlannerLoadError(f"planner '{ref.label}': {ref.target} is not a class")
    return obj


def load_planner(name_or_target: str, checkpoint: str | None = None) -> Planner:
    """Build a planner by registered name or `module:Class` (with `checkpoint=` when given)."""
    ref = resolve(name_or_target)
    cls = load_class(ref)
    if checkpoint is not None and not Path(checkpoint).exists():
        raise PlannerLoadError(f"checkpoint {checkpoint} for planner '{ref.label}' does not exist")
    try:
        planner = cls() if checkpoint is None else cls(checkpoint=Path(checkpoint))
    except (UserError, PlannerLoadError) as exc:
        raise PlannerLoadError(f"planner '{ref.label}': {exc}") from None
    except Exception as exc:
        reason = f"{type(exc).__name__}: {exc}"
        raise PlannerLoadError(f"planner '{ref.label}' failed to start: {reason}") from None
    for member in ("reset", "act"):
        if not callable(getattr(planner, member, None)):
            raise PlannerLoadError(f"planner '{ref.label}' has no {member}() method (see Planner)")
    return planner


def default_checkpoint_of(cls: type) -> Path | None:
    value = getattr(cls, "default_checkpoint", None)
    return Path(value) if value is not None else None


def list_planners() -> list[PlannerInfo]:
    """Every registered planner, with its checkpoint's presence. Imports classes, builds nothing."""
    infos = []
    for name, ep in sorted(_entry_points().items()):
        ref = PlannerRef(label=name, target=ep.value, origin=_origin(ep))
        info = PlannerInfo(name=name, origin=ref.origin, target=ref.target,
                           paper=name in PAPER_PLANNERS)
        try:
            checkpoint = default_checkpoint_of(load_class(ref))
        except PlannerLoadError as exc:
            reason = str(exc).split("is unavailable: ", 1)[-1]
            info.notes.append(f"unavailable ({reason})")
            infos.append(info)
            continue
        if checkpoint is not None:
            info.checkpoint = str(checkpoint)
            info.checkpoint_present = checkpoint.exists()
        infos.append(info)
    return infos


def is_available(info: PlannerInfo) -> bool:
    return not any(note.startswith("unavailable") for note in info.notes)


# -- identity of a built planner (goes into the trial key) --------------------------------------
def planner_config(planner: Planner) -> dict:
    config = getattr(planner, "config", None)
    if not callable(config):
        return {}
    try:
        value = config()
    except Exception as exc:
        raise PlannerLoadError(f"planner config() failed: {type(exc).__name__}: {exc}") from None
    return value if isinstance(value, dict) else {"config": value}


def config_json(planner: Planner) -> str:
    return json.dumps(planner_config(planner), sort_keys=True, default=str)


def config_hash(planner: Planner) -> str:
    return hashlib.sha256(config_json(planner).encode()).hexdigest()[:16]


def checkpoint_file(planner: Planner) -> Path | None:
    method = getattr(planner, "checkpoint_path", None)
    if callable(method):
        path = method()
        return Path(path) if path is not None else None
    return default_checkpoint_of(type(planner))


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    for file in files:
        with open(file, "rb") as handle:
            for block in iter(lambda h=handle: h.read(1 << 20), b""):
                digest.update(block)
    return digest.hexdigest()


def checkpoint_sha(planner: Planner) -> str:
    """sha256 (16 hex) of the weights the planner loaded; "none" for planners without weights."""
    path = checkpoint_file(planner)
    if path is None or not path.exists():
        return "none"
    return file_sha256(path)[:16]
