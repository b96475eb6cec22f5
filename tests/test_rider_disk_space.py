"""The free-disk check before a training run (methods/rider/disk_space.py)."""

import pytest

from rider_bench.errors import UserError
from rider_bench.methods.rider.config import BUDGETS
from rider_bench.methods.rider.disk_space import GB, check_free_disk, written_bytes


def test_refuses_with_one_line_when_the_disk_is_short(tmp_path):
    with pytest.raises(UserError) as err:
        check_free_disk(10.0, tmp_path / "run" / "episodes", [], free_bytes=int(3 * GB))
    message = str(err.value)
    assert "\n" not in message
    assert "about 10 GB" in message and "10.0 GB still to write" in message and "3.0 GB free" in message


def test_a_resumed_run_counts_what_it_has_written(tmp_path):
    folder = tmp_path / "episodes"
    folder.mkdir()
    (folder / "ep.npz").write_bytes(b"x" * 3000)
    rendered = tmp_path / "rendered.npz"
    rendered.write_bytes(b"y" * 1000)
    assert written_bytes([folder, rendered, tmp_path / "absent"]) == 4000
    need = 10_000 / GB
    check_free_disk(need, folder, [folder, rendered], free_bytes=6000)  # 6,000 still to write: enough
    with pytest.raises(UserError):
        check_free_disk(need, folder, [folder, rendered], free_bytes=5999)


def test_only_the_full_budget_asks_for_space():
    assert BUDGETS["full"].scratch_gb >= 9.0  # 9 GB measured beside a full run's checkpoint
    assert BUDGETS["quick"].scratch_gb == 0.0
    check_free_disk(0.0, "/nonexistent/place", [], free_bytes=0)  # nothing asked: never refuses
