"""Expert demonstrations for TRAL and ECGM: the privileged expert driven over route stretches,
every frame's features and command written to an `.npz` (arrays only, no pickle)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rider_bench.methods.expert import ExpertPlanner
from rider_bench.methods.lfd.features import FEATURE_MODALITY, FEATURE_NAMES, FEATURES_VERSION, MODALITIES
from rider_bench.methods.lfd.rollout import drive_episodes, episode_worlds
from rider_bench.planner import Action, Observation
from rider_bench.robot_model import ROBOT_MODEL

DEMOS_DIR = Path("results") / "demos"
DEMOS_FORMAT = 2  # 2: episodes drive World.stretch cuts (older files are not reused)


def default_demos_path(world: str, section: str) -> Path:
    return DEMOS_DIR / f"{Path(world).stem}_{section}.npz"


def _matching_demos(path: Path, meta: dict[str, object]) -> bool:
    """True when `path` holds demos recorded with exactly `meta` (so they can be reused)."""
    if not path.is_file():
        return False
    try:
        with np.load(path, allow_pickle=False) as d:
            return all(k in d.files and d[k].item() == v for k, v in meta.items())
    except (OSError, ValueError, EOFError):
        return False


def record_demos(world: str = "urban", episodes: int = 10, out: Path | None = None, seed: int = 0,
                 section: str = "train", progress: bool = True, route_length: float | None = None,
                 reuse: bool = True, coverage: str = "route") -> Path:
    """Drive the expert for `episodes` trials and write its demonstrations to an `.npz` (no pickle).

    coverage "route": episode i drives the i-th stretch of the route (`route_length` metres long;
    None: stretches of 1/episodes of the route that together cover it); "map": episode i drives
    the i-th of `episodes` random routes of `route_length` metres across the whole section. Each
    episode has its own seed for start jitter and noise.

    Per frame: the TRAL/ECGM feature vector (terrain, state, goal and history features, computed
    with the command in force before the frame), the expert's command (v, omega) for that frame,
    the measured (v, omega), the episode index and the time. With `reuse`, an existing file made
    with the same settings is returned as it is.
    """
    from rich.console import Console

    out = Path(out) if out is not None else default_demos_path(world, section)
    meta: dict[str, object] = {
        "format_version": DEMOS_FORMAT, "features_version": FEATURES_VERSION, "world": world,
        "section": section, "episodes": episodes, "seed": seed,
        "route_length": float(route_length) if route_length is not None else -1.0, "coverage": coverage,
        "robot_model": ROBOT_MODEL}  # demos driven by another simulated robot are recorded anew
    if reuse and _matching_demos(out, meta):
        if progress:
            Console().print(f"reusing demonstrations {out}")
        return out

    feats: list[np.ndarray] = []
    actions: list[tuple[float, float]] = []
    measured: list[tuple[float, float]] = []
    episode_of: list[int] = []
    times: list[float] = []
    current = [0]

    def on_frame(obs: Observation, x: np.ndarray, action: Action) -> None:
        feats.append(x.astype(np.float32))
        actions.append((action.v, action.omega))
        measured.append((float(obs.state.linear_velocity[0]), float(obs.state.angular_velocity[2])))
        episode_of.append(current[0])
        times.append(float(obs.time))

    def on_episode(i: int) -> None:
        current[0] = i

    worlds = episode_worlds(world, section, episodes, route_length, coverage=coverage, seed=seed)
    logs = drive_episodes(worlds, ExpertPlanner(), seed, on_frame, progress=progress, label="expert demos",
                          on_episode=on_episode)
    if not feats:
        raise RuntimeError("the expert recorded no frames")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp.npz")
    np.savez_compressed(
        tmp, features=np.asarray(feats, dtype=np.float32), actions=np.asarray(actions, dtype=np.float32),
        measured=np.asarray(measured, dtype=np.float32), episode=np.asarray(episode_of, dtype=np.int32),
        time=np.asarray(times, dtype=np.float32), feature_names=np.array(FEATURE_NAMES),
        feature_modality=FEATURE_MODALITY, modalities=np.array(MODALITIES),
        reasons=np.array([log.result.reason for log in logs]),
        distances=np.array([log.result.distance for log in logs]),
        durations=np.array([log.result.time for log in logs]),
        **{k: np.array(v) for k, v in meta.items()})
    tmp.replace(out)
    if progress:
        wins = sum(log.result.success for log in logs)
        reasons = ", ".join(log.result.reason for log in logs)
        Console().print(f"expert: {wins}/{episodes} episodes reached the goal ({reasons}); "
                        f"{len(feats)} frames -> {out}")
    return out
