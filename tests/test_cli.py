"""The CLI through Typer's CliRunner: help everywhere, one-line exit-2 errors, real short runs."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rider_bench.cli import app
from rider_bench.store import Store
from rider_bench.trial import REASONS
from rider_bench.worlds.generate import resolve_spec_path

runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, list(args))


def assert_one_line_error(result, *fragments: str) -> None:
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    for fragment in fragments:
        assert fragment in lines[0]


@pytest.mark.parametrize("command", [
    [], ["run"], ["planners"], ["worlds"], ["show"], ["latency"], ["demos"], ["train"], ["table"],
    ["plot"], ["study"],
])
def test_help_on_every_command(command):
    result = invoke(*command, "--help")
    assert result.exit_code == 0, result.output
    assert "Usage" in result.output


@pytest.fixture
def bad_spec(tmp_path):
    """Write marsh.toml with one edit: (old line regex, new line) or an appended line."""
    text = resolve_spec_path("marsh").read_text()

    def make(pattern: str | None, replacement: str) -> str:
        edited = re.sub(pattern, replacement, text, count=1, flags=re.M) if pattern else text + replacement
        assert edited != text
        path = tmp_path / "bad.toml"
        path.write_text(edited)
        return str(path)

    return make


def run_args(tmp_path: Path, *extra: str) -> list[str]:
    return ["run", "--planners", "pursuit", "--db", str(tmp_path / "r.sqlite"), "--no-progress", *extra]


@pytest.mark.parametrize("extra, fragments", [
    (["--world", "atlantis"], ["unknown world 'atlantis'"]),
    (["--world", "urban", "--planners", "warp-drive"], ["unknown planner 'warp-drive'"]),
    (["--world", "urban", "--planner", "no_such_module_q:Planner"], ["no_such_module_q"]),
    (["--world", "urban", "--section", "test"], ["--section"]),
    (["--world", "urban", "--trials", "0"], ["--trials"]),
    (["--world", "urban", "--trials", "-3"], ["--trials"]),
    (["--world", "urban", "--trials", "many"], ["--trials"]),
    (["--world", "urban", "--obs-hz", "fast"], ["--obs-hz"]),
    (["--world", "urban", "--obs-hz", "0"], ["--obs-hz"]),
    (["--world", "urban", "--control-hz", "-15"], ["--control-hz"]),
    (["--world", "urban", "--control-hz", "nan"], ["--control-hz"]),
    (["--world", "urban", "--act-timeout", "0"], ["--act-timeout"]),
    (["--world", "urban", "--workers", "0"], ["--workers"]),
    (["--world", "urban", "--executor", "slurm"], ["--executor"]),
    (["--world", "urban", "--route-length", "-1"], ["--route-length"]),
    (["--planners", "pursuit"], ["--world"]),
])
def test_run_mistakes_are_one_line_exit_2(tmp_path, extra, fragments):
    args = run_args(tmp_path)
    if "--planners" in extra or "--planner" in extra:
        args = [a for a in args if a != "pursuit" and a != "--planners"]
    assert_one_line_error(invoke(*args, *extra), *fragments)


@pytest.mark.parametrize("db, fragment", [
    ("missing_dir/r.sqlite", "does not exist"),
    ("/proc/rider_bench.sqlite", "/proc"),  # not writable, even as root
])
def test_bad_db_paths(tmp_path, db, fragment):
    path = db if db.startswith("/") else str(tmp_path / db)
    result = invoke("run", "--world", "urban", "--planners", "pursuit", "--db", path)
    assert_one_line_error(result, fragment)


@pytest.mark.parametrize("pattern, replacement, fragment", [
    (r"^resolution_m = .*$", 'resolution_m = "fine"', "resolution_m"),  # bad type
    (r"^resolution_m = .*$", "", "resolution_m"),  # missing field
    (None, "\nsparkles = 3\n", "sparkles"),  # unknown key
    (None, "\n[broken\n", "TOML"),  # not TOML at all
])
def test_malformed_world_toml(tmp_path, bad_spec, pattern, replacement, fragment):
    path = bad_spec(pattern, replacement)
    assert_one_line_error(invoke(*run_args(tmp_path, "--world", path)), fragment)


@pytest.mark.parametrize("args, fragment", [
    (["train", "alchemy"], "unknown method 'alchemy'"),
    (["train", "tral", "--resume", "README.md"], "cannot resume"),
    (["train", "rider", "--resume", "missing.pt"], "not found"),
    (["train", "rider", "--reset-actor"], "--reset-actor needs --resume"),
    (["train", "tral", "--set", "kl_weight=0.2"], "takes no --set"),
    (["train", "rider", "--set", "kl_weight"], "expected NAME=VALUE"),
    (["train", "rider", "--budget", "quick", "--set", "kl_wieght=0.2"], "unknown RIDER setting 'kl_wieght'"),
    (["train", "rider", "--budget", "quick", "--set", "ttc_band_balanced=0.5"], "takes a bool"),
    (["train", "rider", "--budget", "quick", "--set", "actor_gradient=\"magic\""], "actor_gradient"),
    (["latency", "--planners", "warp-drive"], "unknown planner"),
    (["latency", "--planners", "rider,mppi-s", "--checkpoint", "README.md"], "exactly one planner"),
    (["latency", "--planners", "rider", "--checkpoint", "missing.pt"], "not found"),
    (["show", "--world", "atlantis"], "unknown world"),
    (["table", "--format", "docx"], "--format"),
    (["nonsense-command"], "nonsense-command"),
])
def test_other_commands_mistakes(args, fragment):
    assert_one_line_error(invoke(*args), fragment)


def test_planners_lists_builtins_with_origin_and_checkpoint():
    result = invoke("planners", "--json")
    assert result.exit_code == 0, result.output
    infos = {i["name"]: i for i in json.loads(result.stdout)}
    assert {"pursuit", "mppi-s", "mppi-g", "tral", "ecgm", "rider"} <= set(infos)
    assert infos["pursuit"]["origin"] == "built-in" and infos["pursuit"]["available"]
    assert infos["pursuit"]["checkpoint"] is None
    assert all(i["paper"] for name, i in infos.items() if name in ("mppi-s", "tral", "rider"))
    table = invoke("planners")
    assert table.exit_code == 0 and "pursuit" in table.output


def test_worlds_json_lists_both_worlds():
    result = invoke("worlds", "--json")
    assert result.exit_code == 0, result.output
    names = {row["name"] for row in json.loads(result.stdout)}
    assert {"urban", "marsh"} <= names


@pytest.mark.parametrize("world", ["urban", "marsh"])
def test_one_short_real_trial_per_world_with_pursuit(tmp_path, world):
    db = tmp_path / "r.sqlite"
    args = ["run", "--world", world, "--planners", "pursuit", "--trials", "1", "--route-length", "6",
            "--executor", "inline", "--db", str(db), "--no-progress"]
    result = invoke(*args)
    assert result.exit_code == 0, result.output
    assert "pursuit" in result.stdout
    with Store(db) as store:
        df = store.trials(world=world)
    assert len(df) == 1
    row = df.iloc[0]
    assert row.reason in REASONS and row.route_length == pytest.approx(6.0)
    assert row.distance > 0.5 and row.section == "eval"
    # The same command again finds the trial stored and runs nothing.
    again = invoke(*args)
    assert again.exit_code == 0 and "0 run, 1 already stored" in again.stdout.replace("\n", " ")


@pytest.mark.parametrize("planner, suffix", [("tral", ".npz"), ("ecgm", ".npz"), ("rider", ".pt"),
                                             ("sb3-ppo", ".pt")])
def test_a_corrupt_checkpoint_is_one_line_not_a_traceback(tmp_path, planner, suffix):
    bad = tmp_path / f"corrupt{suffix}"
    bad.write_bytes(b"\x00not a checkpoint\x00" * 64)
    result = invoke("run", "--world", "marsh", "--planners", planner, "--checkpoint", str(bad),
                    "--db", str(tmp_path / "r.sqlite"), "--no-progress")
    assert_one_line_error(result, f"planner '{planner}'")
