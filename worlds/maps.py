"""Top-down world maps (like the paper's Fig. 4): terrain classes, hillshade, obstacles, water, route."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: maps are always written to files

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.patches import Circle, Patch, Polygon  # noqa: E402

from .routing import step_heights  # noqa: E402
from .world import Obstacle, World  # noqa: E402

CLIFF_SLOPE = 0.4  # rise over run between neighbouring cells drawn as a cliff (the route spec default)


def hillshade(
    heights: np.ndarray, resolution: float, azimuth_deg: float = 315.0, altitude_deg: float = 40.0
) -> np.ndarray:
    """Lambertian shading in [0, 1] of the height grid lit from `azimuth` (clockwise from north)."""
    gy, gx = np.gradient(heights.astype(np.float64), resolution)
    az, alt = np.radians(azimuth_deg), np.radians(altitude_deg)
    light = np.array([np.sin(az) * np.cos(alt), np.cos(az) * np.cos(alt), np.sin(alt)])
    normal = np.stack([-gx, -gy, np.ones_like(gx)])
    normal /= np.linalg.norm(normal, axis=0)
    return np.clip(np.tensordot(light, normal, axes=1), 0.0, 1.0)


def _obstacle_patch(ob: Obstacle) -> Polygon | Circle:
    if ob.shape == "cylinder":
        # poles are thinner than a pixel at map scale: draw them at least 0.35 m across
        return Circle((ob.x, ob.y), max(ob.size[0], 0.35))
    hx, hy = 0.5 * ob.size[0], 0.5 * ob.size[1]
    c, s = np.cos(ob.yaw), np.sin(ob.yaw)
    corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]) @ np.array([[c, s], [-s, c]])
    return Polygon(corners + [ob.x, ob.y], closed=True)


def draw_world_map(world: World, ax: Axes, legend: bool = True) -> None:
    """Draw the world onto `ax` in world coordinates (metres)."""
    palette = np.array([c.color for c in world.classes], dtype=np.float64)
    rgb = palette[world.terrain]
    shade = hillshade(world.heights, world.resolution)
    rgb = np.clip(rgb * (0.55 + 0.6 * shade[..., None]), 0.0, 1.0)
    # cliffs a wheel cannot climb (trench walls, ridge flanks, kerbs over the limit) drawn dark
    cliff = step_heights(world.heights.astype(np.float64)) / world.resolution > CLIFF_SLOPE
    rgb[cliff] *= 0.35
    x0, x1, y0, y1 = world.extent
    ax.imshow(rgb, origin="lower", extent=(x0, x1, y0, y1), interpolation="nearest")

    kinds = sorted({ob.kind for ob in world.obstacles})
    handles = [Patch(color=c.color, label=c.name.replace("_", " ")) for c in world.classes]
    if cliff.any():
        handles.append(Patch(color=(0.15, 0.15, 0.12), label="cliff / trench wall"))
    for kind in kinds:
        group = [ob for ob in world.obstacles if ob.kind == kind]
        colour = np.mean([ob.color for ob in group], axis=0)
        patches = [_obstacle_patch(ob) for ob in group]
        ax.add_collection(
            PatchCollection(patches, facecolor=colour, edgecolor="black", linewidth=0.3, zorder=3)
        )
        handles.append(Patch(facecolor=colour, edgecolor="black", label=f"{kind} ({len(group)})"))

    route = world.route
    ax.plot(route[:, 0], route[:, 1], "-", color="white", lw=2.6, zorder=4)
    ax.plot(route[:, 0], route[:, 1], "-o", color="crimson", lw=1.3, ms=2.5, zorder=5, label="route")
    ax.plot(*route[0], marker="o", ms=9, color="lime", mec="black", zorder=6)
    ax.plot(*route[-1], marker="*", ms=14, color="gold", mec="black", zorder=6)
    ax.annotate("start", route[0], xytext=(5, 5), textcoords="offset points", fontsize=8, zorder=7)
    ax.annotate("goal", route[-1], xytext=(5, 5), textcoords="offset points", fontsize=8, zorder=7)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(
        f"{world.name} / {world.section}  (seed {world.seed}, route {world.route_length:.0f} m, "
        f"{len(world.obstacles)} obstacles)",
        fontsize=9,
    )
    if legend:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)


def save_world_map(world: World, out_path: str | Path, dpi: int = 150) -> Path:
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    w, h = world.extent[1] - world.extent[0], world.extent[3] - world.extent[2]
    fig, ax = plt.subplots(figsize=(8.0 + 2.0, 8.0 * h / w))
    try:
        draw_world_map(world, ax)
        fig.tight_layout()
        fig.savefig(out, dpi=dpi)
    finally:
        plt.close(fig)
    return out
