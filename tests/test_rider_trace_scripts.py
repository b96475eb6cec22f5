"""The two trace scripts docs/rider.md quotes, run as a user runs them, on the shipped checkpoint:
benchmarks/rider_crash_trace.py (the last frames before contact: commands and heads against the
truth) and benchmarks/rider_reverse_use.py (how often an actor commands v < 0, and where)."""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
BENCHMARKS = REPO / "benchmarks"
NUMBER = r"([-+]?[\d.]+|inf|nan)"


def _run(script: str, *args: str) -> str:
    return subprocess.run([sys.executable, str(BENCHMARKS / script), *args], capture_output=True,
                          text=True, timeout=300, check=True, cwd=REPO).stdout


def test_crash_trace_prints_each_last_frame_with_truth_heads_and_held_returns():
    out = _run("rider_crash_trace.py", "--seconds", "2", "--frames", "4")
    head = re.match(r"(\w+) after ([\d.]+) m of route progress, (\d+) frames", out)
    assert head and int(head.group(3)) >= 4
    rows = re.findall(rf"t-(\d+) +speed {NUMBER} m/s, command {NUMBER} m/s {NUMBER} rad/s \| "
                      rf"TTC true {NUMBER} s, head {NUMBER} \| front clearance true {NUMBER} m, "
                      rf"head {NUMBER} \| r_obs true {NUMBER}, head {NUMBER}", out)
    assert [int(r[0]) for r in rows] == [3, 2, 1, 0]  # the last four frames, oldest first
    values = np.array([[float(v) for v in r[1:]] for r in rows])
    assert np.isfinite(values).all()
    ttc_cap = 3.0
    assert (values[:, 3:5] >= 0.0).all() and (values[:, 3:5] <= ttc_cap + 1e-6).all()
    assert (values[:, 5:7] >= 0.0).all()  # clearances, true and read, in metres
    returns = re.findall(r"t-(\d+) +imagined 2-s return held: drive_on ([-+][\d.]+), brake ([-+][\d.]+), "
                         r"swerve_left ([-+][\d.]+), swerve_right ([-+][\d.]+)", out)
    assert [int(r[0]) for r in returns] == [3, 2, 1, 0]


def test_reverse_summary_counts_backward_commands_and_the_clearance_at_them():
    sys.path.insert(0, str(BENCHMARKS))
    try:
        from rider_reverse_use import reverse_summary
    finally:
        sys.path.remove(str(BENCHMARKS))
    summary = reverse_summary(np.array([1.0, -0.5, 2.0, -0.2]), np.array([5.0, 1.0, 4.0, 2.0]))
    assert summary == {"frames": 4, "reverse_share": 0.5,
                       "median_front_clearance_when_reversing_m": pytest.approx(1.5),
                       "median_front_clearance_otherwise_m": pytest.approx(4.5)}
    forward_only = reverse_summary(np.array([0.3, 0.0]), np.array([5.0, 5.0]))
    assert forward_only["reverse_share"] == 0.0
    assert forward_only["median_front_clearance_when_reversing_m"] is None


def test_reverse_use_script_finds_no_reverse_in_a_forward_only_checkpoint():
    """The shipped checkpoint trained with reverse_fraction 0: its commands are never below 0."""
    out = _run("rider_reverse_use.py", "--checkpoint", "methods/checkpoints/rider.pt",
               "--variants", "1", "--seconds", "2")
    line = re.search(r"rider, train world 0: \w+, [\d.]+ m, \{'frames': (\d+), 'reverse_share': ([\d.]+)",
                     out)
    assert line and int(line.group(1)) > 0 and float(line.group(2)) == 0.0
