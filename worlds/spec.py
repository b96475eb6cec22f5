"""World specs: a TOML file read into validated, frozen dataclasses.

The schema *is* the dataclasses below: every field's type hint says what the TOML may hold,
a field without a default is required, and any key that is not a field is an error. A bad
spec raises :class:`WorldSpecError` whose message is one line naming the file and the dotted
path of the field, e.g. ``worlds/x.toml: obstacles.lamp.density: expected a number, got 'lots'``.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

Range = tuple[float, float]  # [min, max] drawn uniformly
Color = tuple[float, float, float]  # RGB in [0, 1]

LAYOUTS = ("urban", "marsh")
SHAPES = ("box", "cylinder")
# Where an obstacle kind is put; see worlds/obstacles.py for what each one does.
PLACEMENTS = ("block", "block_edge", "roadside", "scatter", "route", "route_crossing")
RELIEF_PROFILES = ("trench", "ridge")
# Cells of the fine grid a spec may ask for: 4 M is 1000 x 1000 m at 0.5 m, about 20 times the
# built-in worlds. The generator holds tens of float arrays of this size and PyBullet one more, so
# far larger specs would not fit in memory (200 km square at 0.5 m was a 1.16 TiB request).
MAX_GRID_CELLS = 4_000_000


class WorldSpecError(ValueError):
    """A world spec that cannot be used. Its message is one line naming the bad field."""


@dataclass(frozen=True)
class SectionSpec:
    """A part of the world family: same spec, own seed (train: where methods learn; eval: measured)."""

    seed: int


@dataclass(frozen=True)
class RouteSpec:
    length_m: float  # target polyline length of the waypoints
    spacing_m: Range = (15.0, 30.0)  # distance between successive waypoints
    leg_m: Range = (50.0, 110.0)  # distance between the A* via points that make the route wind
    coarse_resolution_m: float = 2.0  # cell size of the "satellite" map A* plans on
    coarse_margin_m: float = 3.0  # A* keeps at least this far from houses and water
    edge_margin_m: float = 12.0  # the route keeps this far from the map border
    robot_radius_m: float = 0.8  # free space on the fine grid is this far from anything blocked
    max_slope: float = 0.4  # rise over run between cells above which it is not drivable (0.2 m per 0.5 m)
    detour_window_m: float = 20.0  # each leg must be drivable within its box grown by this much
    goal_clearance_m: float = 3.0  # no obstacle within this of the start or the goal
    waypoint_clearance_m: float = 1.6  # no obstacle within this of any waypoint
    max_attempts: int = 12  # seeds tried (seed, seed+1, ...) before giving up


@dataclass(frozen=True)
class TerrainSpec:
    friction: float
    rolling_resistance: float
    color: Color
    deep_water: bool = False
    route_cost: float = 1.0  # A* cost per metre relative to the cheapest ground


@dataclass(frozen=True)
class GroundSpec:
    terrain: str  # class of open ground
    roughness_m: float = 0.02  # amplitude of small bumps
    roughness_wavelength_m: float = 1.5
    hill_amplitude_m: float = 0.0  # amplitude of large smooth undulation
    hill_wavelength_m: float = 40.0


@dataclass(frozen=True)
class PatchSpec:
    """Blobs of another terrain class laid over the open ground (mud, wet grass, gravel)."""

    terrain: str
    coverage: float  # fraction of the open ground it covers
    wavelength_m: float = 15.0  # typical patch size
    sink_m: float = 0.0  # patches sit this much lower (mud hollows)


@dataclass(frozen=True)
class RoadSpec:
    """A jittered street grid (urban layout)."""

    terrain: str = "concrete"
    spacing_m: Range = (45.0, 65.0)  # between parallel streets
    width_m: Range = (7.0, 10.0)
    curb_m: float = 0.1  # the road sits this much below the blocks
    park_fraction: float = 0.2  # blocks left without houses


@dataclass(frozen=True)
class WaterSpec:
    """Ponds: irregular deep-water bodies with a shallow margin (marsh layout)."""

    count: int
    radius_m: Range
    shallow_margin_m: Range = (2.0, 4.0)
    depth_m: float = 0.8
    deep_terrain: str = "deep_water"
    shallow_terrain: str = "shallow_water"


@dataclass(frozen=True)
class ReliefSpec:
    """Long narrow height features: trenches (depressions) and ridges (raised bands).

    ``per_100m`` of them cross the route; ``scatter`` more lie anywhere. Each has a crossable gap
    (ground level) ``gap_offset_m`` along it from the route crossing, and shallow tapered ends.
    """

    profile: str  # "trench" or "ridge"
    height_m: Range  # depth of a trench, height of a ridge
    length_m: Range
    width_m: Range
    per_100m: float = 0.0
    scatter: int = 0
    gap_m: Range = (3.5, 5.0)
    gap_offset_m: Range = (4.0, 12.0)


@dataclass(frozen=True)
class ObstacleSpec:
    shape: str  # "box" or "cylinder"
    placement: str  # one of PLACEMENTS
    height_m: Range
    color: Color
    radius_m: Range = (0.0, 0.0)  # cylinders
    length_m: Range = (0.0, 0.0)  # boxes: along their yaw
    width_m: Range = (0.0, 0.0)  # boxes: across
    density: float = 0.0  # scatter: per 1000 m^2; route / route_crossing: per 100 m of route
    spacing_m: Range = (10.0, 20.0)  # roadside / block / block_edge: between neighbours
    offset_m: Range = (0.0, 3.0)  # route: lateral distance from the route line; roadside: from the road
    # edge (negative: into the road); block / block_edge: setback from the block edge;
    # route_crossing: distance of the opening from where the route crosses
    line_m: Range = (20.0, 40.0)  # route_crossing: total length of the line of segments
    terrains: tuple[str, ...] = ()  # scatter: only on these classes (empty: open ground and patches)
    gap_m: Range = (3.0, 4.5)  # route_crossing / block_edge: width of the openings
    coarse: bool = False  # the satellite route map knows it
    kind: str = ""  # Obstacle.kind; empty: the table's name (lets two tables place one kind)


@dataclass(frozen=True)
class WorldSpec:
    name: str
    layout: str  # "urban" or "marsh": which layout generator lays out roads / water
    size_m: tuple[float, float]  # (x, y) extent
    resolution_m: float
    sections: dict[str, SectionSpec]
    route: RouteSpec
    terrain: dict[str, TerrainSpec]  # classes in TOML order; World.terrain indexes this order
    ground: GroundSpec
    patches: dict[str, PatchSpec] = field(default_factory=dict)
    roads: RoadSpec | None = None
    water: WaterSpec | None = None
    relief: dict[str, ReliefSpec] = field(default_factory=dict)
    obstacles: dict[str, ObstacleSpec] = field(default_factory=dict)
    source: str = ""  # the file it came from (not a TOML key)


# ---------------------------------------------------------------- parsing


def read_spec(path: Path) -> WorldSpec:
    """Read and validate a spec file."""
    where = str(path)
    try:
        with open(path, "rb") as f:
            raw = tomllib.load(f)
    except OSError as exc:
        raise WorldSpecError(f"{where}: cannot read: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise WorldSpecError(f"{where}: invalid TOML: {exc}") from None
    return spec_from_dict(raw, where)


def spec_from_dict(raw: dict[str, Any], where: str = "<spec>") -> WorldSpec:
    raw = dict(raw)
    if "source" in raw:
        raise WorldSpecError(f"{where}: source: unknown key")
    raw["source"] = where
    spec = _build(WorldSpec, raw, where, "")
    _check_semantics(spec, where)
    return spec


def _build(cls: type, table: Any, where: str, prefix: str) -> Any:
    if not isinstance(table, dict):
        raise WorldSpecError(f"{where}: {prefix.rstrip('.') or '<top>'}: expected a table, got {table!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in table:
        if key not in fields:
            known = ", ".join(fields)
            raise WorldSpecError(f"{where}: {prefix}{key}: unknown key (known: {known})")
    kwargs = {}
    for name, f in fields.items():
        if name not in table:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise WorldSpecError(f"{where}: {prefix}{name}: missing field")
            continue
        kwargs[name] = _convert(hints[name], table[name], where, prefix + name)
    return cls(**kwargs)


def _describe(value: Any) -> str:
    return repr(value) if not isinstance(value, dict) else "a table"


def _convert(hint: Any, value: Any, where: str, path: str) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):  # "X | None": None is only the default
        inner = [a for a in args if a is not type(None)]
        return _convert(inner[0], value, where, path)
    if dataclasses.is_dataclass(hint):
        return _build(hint, value, where, path + ".")
    if origin is dict:
        if not isinstance(value, dict):
            raise WorldSpecError(f"{where}: {path}: expected a table, got {_describe(value)}")
        return {k: _convert(args[1], v, where, f"{path}.{k}") for k, v in value.items()}
    if origin is tuple:
        if not isinstance(value, list):
            raise WorldSpecError(f"{where}: {path}: expected a list, got {_describe(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, where, f"{path}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise WorldSpecError(f"{where}: {path}: expected a list of {len(args)}, got {len(value)} items")
        return tuple(
            _convert(a, v, where, f"{path}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True))
        )
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise WorldSpecError(f"{where}: {path}: expected a number, got {_describe(value)}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise WorldSpecError(f"{where}: {path}: expected an integer, got {_describe(value)}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise WorldSpecError(f"{where}: {path}: expected true or false, got {_describe(value)}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise WorldSpecError(f"{where}: {path}: expected a string, got {_describe(value)}")
        return value
    raise TypeError(f"unsupported spec type {hint!r}")  # a bug in this module, not in the spec


def _check_semantics(spec: WorldSpec, where: str) -> None:
    """Checks types cannot express: choices, ranges, references to terrain classes."""

    def fail(path: str, msg: str) -> None:
        raise WorldSpecError(f"{where}: {path}: {msg}")

    def ordered(path: str, r: Range, low: float = 0.0) -> None:
        if not (low <= r[0] <= r[1]):
            fail(path, f"expected {low} <= min <= max, got {list(r)}")

    def known_terrain(path: str, name: str) -> None:
        if name not in spec.terrain:
            fail(path, f"unknown terrain class {name!r} (declared: {', '.join(spec.terrain)})")

    if spec.layout not in LAYOUTS:
        fail("layout", f"expected one of {', '.join(LAYOUTS)}, got {spec.layout!r}")
    if not all(math.isfinite(s) and s > 0 for s in spec.size_m):
        fail("size_m", f"expected positive, finite sizes, got {list(spec.size_m)}")
    if not 0.1 <= spec.resolution_m <= 2.0:
        fail("resolution_m", f"expected 0.1..2.0, got {spec.resolution_m}")
    cols, rows = (round(s / spec.resolution_m) for s in spec.size_m)
    if cols * rows > MAX_GRID_CELLS:
        fail("size_m", f"{list(spec.size_m)} m at resolution_m {spec.resolution_m} is a grid of "
             f"{cols} x {rows} "
             f"cells, over the limit of {MAX_GRID_CELLS:,} cells (e.g. 1000 x 1000 m at 0.5 m)")
    for needed in ("train", "eval"):
        if needed not in spec.sections:
            fail(f"sections.{needed}", "missing section")
    if not spec.terrain:
        fail("terrain", "declare at least one terrain class")
    if len(spec.terrain) > 255:
        fail("terrain", "at most 255 classes")
    for name, t in spec.terrain.items():
        if t.route_cost <= 0:
            fail(f"terrain.{name}.route_cost", "expected a positive number")
        if not all(0.0 <= c <= 1.0 for c in t.color):
            fail(f"terrain.{name}.color", "expected RGB values in [0, 1]")
    r = spec.route
    if r.length_m <= 0:
        fail("route.length_m", "expected a positive number")
    ordered("route.spacing_m", r.spacing_m, 1.0)
    ordered("route.leg_m", r.leg_m, 1.0)
    if r.coarse_resolution_m < spec.resolution_m:
        fail("route.coarse_resolution_m", "must not be finer than resolution_m")
    if r.max_attempts < 1:
        fail("route.max_attempts", "expected at least 1")
    known_terrain("ground.terrain", spec.ground.terrain)
    for name, p in spec.patches.items():
        known_terrain(f"patches.{name}.terrain", p.terrain)
        if not 0.0 <= p.coverage <= 1.0:
            fail(f"patches.{name}.coverage", f"expected 0..1, got {p.coverage}")
    if spec.layout == "urban" and spec.roads is None:
        fail("roads", "the urban layout needs a [roads] table")
    if spec.roads is not None:
        known_terrain("roads.terrain", spec.roads.terrain)
        ordered("roads.spacing_m", spec.roads.spacing_m, 10.0)
        ordered("roads.width_m", spec.roads.width_m, 1.0)
    if spec.water is not None:
        if spec.water.count < 0:
            fail("water.count", "expected a non-negative integer")
        known_terrain("water.deep_terrain", spec.water.deep_terrain)
        known_terrain("water.shallow_terrain", spec.water.shallow_terrain)
        ordered("water.radius_m", spec.water.radius_m, 1.0)
        ordered("water.shallow_margin_m", spec.water.shallow_margin_m)
    for name, rel in spec.relief.items():
        if rel.profile not in RELIEF_PROFILES:
            fail(
                f"relief.{name}.profile", f"expected one of {', '.join(RELIEF_PROFILES)}, got {rel.profile!r}"
            )
        for f_name in ("height_m", "length_m", "width_m", "gap_m", "gap_offset_m"):
            ordered(f"relief.{name}.{f_name}", getattr(rel, f_name))
        if rel.per_100m < 0 or rel.scatter < 0:
            fail(f"relief.{name}", "per_100m and scatter must not be negative")
    for name, o in spec.obstacles.items():
        p = f"obstacles.{name}"
        if o.shape not in SHAPES:
            fail(f"{p}.shape", f"expected one of {', '.join(SHAPES)}, got {o.shape!r}")
        if o.placement not in PLACEMENTS:
            fail(f"{p}.placement", f"expected one of {', '.join(PLACEMENTS)}, got {o.placement!r}")
        if o.coarse and o.placement in ("route", "route_crossing"):
            fail(f"{p}.coarse", "obstacles placed along the route cannot be on the satellite map")
        if o.placement in ("block", "block_edge", "roadside") and spec.roads is None:
            fail(f"{p}.placement", f"{o.placement!r} needs a [roads] table")
        ordered(f"{p}.height_m", o.height_m, 0.01)
        if o.shape == "cylinder":
            ordered(f"{p}.radius_m", o.radius_m, 0.01)
        else:
            ordered(f"{p}.length_m", o.length_m, 0.01)
            ordered(f"{p}.width_m", o.width_m, 0.01)
        if o.density < 0:
            fail(f"{p}.density", "expected a non-negative number")
        for f_name in ("spacing_m", "gap_m", "line_m"):
            ordered(f"{p}.{f_name}", getattr(o, f_name))
        ordered(f"{p}.offset_m", o.offset_m, low=-50.0 if o.placement == "roadside" else 0.0)
        for i, t in enumerate(o.terrains):
            known_terrain(f"{p}.terrains[{i}]", t)
        if not all(0.0 <= c <= 1.0 for c in o.color):
            fail(f"{p}.color", "expected RGB values in [0, 1]")
