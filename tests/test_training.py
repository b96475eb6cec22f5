"""Trainers: `rider-bench train NAME` finds built-ins and plugins in the group rider_bench.trainers."""

from __future__ import annotations

import sys
import textwrap

import pytest
from typer.testing import CliRunner

from rider_bench.cli import app
from rider_bench.training import find_trainer, trainer_names

runner = CliRunner()


@pytest.fixture
def trainer_plugin(tmp_path, monkeypatch):
    """An installed plugin distribution that ships a trainer with budgets of its own."""
    (tmp_path / "toy_trainer_mod.py").write_text(textwrap.dedent("""
        from pathlib import Path
        from rider_bench.training import Trainer

        def train(world, section, budget, out, seed, progress):
            path = Path(out) if out is not None else Path("toy.ckpt")
            path.write_text(f"{world} {section} {budget} {seed}")
            return path

        TRAINER = Trainer(budgets=("tiny", "huge"), run=train, default_budget="tiny")
        NOT_A_TRAINER = object()
    """))
    info = tmp_path / "toy_trainer-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: toy-trainer\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[rider_bench.trainers]\ntoy = toy_trainer_mod:TRAINER\nbogus = toy_trainer_mod:NOT_A_TRAINER\n"
        "gone = toy_trainer_missing:TRAINER\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    sys.modules.pop("toy_trainer_mod", None)


def test_the_built_in_trainers_are_registered_with_their_budgets():
    assert {"tral", "ecgm", "rider", "sb3", "sb3-ppo"} <= set(trainer_names())
    for name in ("tral", "ecgm", "rider", "sb3"):
        trainer = find_trainer(name)
        assert {"quick", "full"} <= set(trainer.budgets) and trainer.default_budget == "full"
    assert set(find_trainer("rider").budgets) == {"quick", "full"}  # full includes the candidate stage


def test_a_plugin_trainer_runs_with_its_own_budget(trainer_plugin):
    out = trainer_plugin / "weights.ckpt"
    result = runner.invoke(app, ["train", "toy", "--world", "marsh", "--out", str(out), "--seed", "3"])
    assert result.exit_code == 0, result.output
    assert out.read_text() == "marsh train tiny 3"  # its default budget, not "full"
    result = runner.invoke(app, ["train", "toy", "--budget", "huge", "--out", str(out)])
    assert result.exit_code == 0 and out.read_text() == "urban train huge 0"


@pytest.mark.parametrize("args, fragment", [
    (["train", "toy", "--budget", "full"], "unknown budget for toy 'full' (known: tiny, huge"),
    (["train", "bogus"], "is not a trainer"),
    (["train", "gone"], "method 'gone' is unavailable: ModuleNotFoundError"),
    (["train", "toyy"], "did you mean 'toy'?"),
])
def test_trainer_mistakes_are_one_line_errors(trainer_plugin, args, fragment):
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and fragment in lines[0], result.stderr


def test_the_readme_trainer_snippet_installs_and_trains(tmp_path, monkeypatch):
    """The README's "Adding a trainer" blocks, installed as a plugin, run by `rider-bench train`."""
    import importlib
    import re
    import tomllib
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    start = text.index("## Adding a trainer\n")
    body = text[start:text.find("\n## ", start + 1)]
    blocks = dict(reversed(re.findall(r"```(\w+)\n(.*?)```", body, flags=re.S)))  # the first of each
    package = tmp_path / "my_pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "training.py").write_text(blocks["python"])
    entry = tomllib.loads(blocks["toml"])["project"]["entry-points"]["rider_bench.trainers"]
    info = tmp_path / "my_pkg-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: my-pkg\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[rider_bench.trainers]\n" + "".join(f"{k} = {v}\n" for k, v in entry.items()))
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    try:
        out = tmp_path / "my.npz"
        result = runner.invoke(app, ["train", "my-planner", "--budget", "quick", "--out", str(out)])
        assert result.exit_code == 0, result.output
        assert out.read_text() == "10 steps on urban/train, seed 0"
        bad = runner.invoke(app, ["train", "my-planner", "--budget", "x"])
        assert bad.exit_code == 2 and "unknown budget for my-planner 'x' (known: quick, full)" in bad.stderr
    finally:
        sys.modules.pop("my_pkg.training", None)
        sys.modules.pop("my_pkg", None)


def test_a_training_piped_to_a_file_reports_every_few_minutes_and_a_terminal_gets_only_the_bar():
    import io

    from rich.console import Console

    from rider_bench.console import PipedStatus

    to_file = Console(file=io.StringIO(), force_terminal=False, width=200)
    status = PipedStatus(to_file, "rider", every_minutes=5.0)
    for minute, text in [(0.1, "round 1"), (1.0, "round 2"), (5.2, "round 30"), (9.9, "round 50"),
                         (10.0, "round 51"), (31.0, "round 99")]:
        status(minute, text)
    lines = to_file.file.getvalue().splitlines()
    assert lines == ["rider 0.1 min: round 1", "rider 5.2 min: round 30", "rider 10.0 min: round 51",
                     "rider 31.0 min: round 99"]

    on_terminal = Console(file=io.StringIO(), force_terminal=True)
    PipedStatus(on_terminal, "rider")(0.0, "round 1")
    assert on_terminal.file.getvalue() == ""
