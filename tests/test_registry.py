"""The planner registry: entry points (a real, if tiny, installed distribution), module:Class, errors."""

from __future__ import annotations

import sys
import textwrap

import pytest

from rider_bench.methods.pursuit import PurePursuitPlanner, PursuitConfig
from rider_bench.registry import (
    DEFAULT_PLANNERS,
    PlannerLoadError,
    checkpoint_sha,
    config_hash,
    is_available,
    list_planners,
    load_planner,
    resolve,
)


@pytest.fixture
def plugin_dist(tmp_path, monkeypatch):
    """An installed plugin distribution: a module plus a .dist-info with an entry point."""
    (tmp_path / "toy_plugin_mod.py").write_text(textwrap.dedent("""
        from pathlib import Path
        from rider_bench.planner import Action

        class ToyPlanner:
            name = "toy"
            default_checkpoint = Path(__file__).with_name("toy_weights.bin")

            def __init__(self, checkpoint=None):
                self.checkpoint = Path(checkpoint) if checkpoint else self.default_checkpoint

            def checkpoint_path(self):
                return self.checkpoint

            def reset(self, task, seed):
                pass

            def act(self, obs):
                return Action(0.0, 0.0)
    """))
    (tmp_path / "toy_weights.bin").write_bytes(b"weights v1")
    info = tmp_path / "toy_plugin-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: toy-plugin\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[rider_bench.planners]\ntoy = toy_plugin_mod:ToyPlanner\nbroken = toy_plugin_missing:Nothing\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    sys.modules.pop("toy_plugin_mod", None)


def test_builtin_pursuit_is_registered_by_entry_point():
    ref = resolve("pursuit")
    assert ref.origin == "built-in"
    assert ref.target == "rider_bench.methods.pursuit:PurePursuitPlanner"
    assert isinstance(load_planner("pursuit"), PurePursuitPlanner)


def test_default_planners_are_the_papers_five():
    assert DEFAULT_PLANNERS == ("mppi-s", "mppi-g", "tral", "ecgm", "rider")


def test_plugin_entry_point_is_found_listed_and_loaded(plugin_dist):
    infos = {i.name: i for i in list_planners()}
    toy = infos["toy"]
    assert toy.origin == "plugin toy-plugin"
    assert toy.checkpoint_present is True and toy.checkpoint.endswith("toy_weights.bin")
    assert is_available(toy)
    # A plugin whose module does not import is listed as unavailable, and fails to load cleanly.
    assert not is_available(infos["broken"])
    assert "ModuleNotFoundError" in infos["broken"].notes[0]
    with pytest.raises(PlannerLoadError, match="'broken' is unavailable"):
        load_planner("broken")
    planner = load_planner("toy")
    assert type(planner).__name__ == "ToyPlanner"


def test_checkpoint_sha_follows_the_weights(plugin_dist):
    first = checkpoint_sha(load_planner("toy"))
    other = plugin_dist / "other.bin"
    other.write_bytes(b"weights v2")
    second = checkpoint_sha(load_planner("toy", checkpoint=str(other)))
    assert first != second and len(first) == 16
    assert checkpoint_sha(load_planner("pursuit")) == "none"
    with pytest.raises(PlannerLoadError, match="does not exist"):
        load_planner("toy", checkpoint=str(plugin_dist / "missing.bin"))


def test_module_class_target_loads_an_unregistered_planner():
    planner = load_planner("faulty_planners:RaiseInAct")
    assert type(planner).__name__ == "RaiseInAct"
    assert resolve("faulty_planners:RaiseInAct").label == "faulty_planners:RaiseInAct"


@pytest.mark.parametrize("name, message", [
    ("no-such-planner", "unknown planner 'no-such-planner'"),
    ("no_such_module_xyz:Planner", "is unavailable: ModuleNotFoundError"),
    ("faulty_planners:NoSuchClass", "is unavailable: AttributeError"),
    ("faulty_planners:CRASH_MARKER_ENV", "is not a class"),
    (":Planner", "expected module:Class"),
])
def test_bad_names_give_one_line_errors(name, message):
    with pytest.raises(PlannerLoadError, match=message) as info:
        load_planner(name)
    assert "\n" not in str(info.value)


def test_config_hash_changes_with_the_config():
    default = PurePursuitPlanner()
    same = PurePursuitPlanner()
    other = PurePursuitPlanner(config=PursuitConfig(lookahead=5.0))
    assert config_hash(default) == config_hash(same)
    assert config_hash(default) != config_hash(other)
