"""Planners that misbehave on purpose, loaded by the reliability tests as `faulty_planners:Class`.

Each fails at its first act() so that its trial is short; the trials after it must not care.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

from rider_bench.methods.pursuit import PurePursuitPlanner
from rider_bench.planner import Action, Observation, Task

CRASH_MARKER_ENV = "RIDER_BENCH_TEST_CRASH_MARKER"
STARTED_MARKER_ENV = "RIDER_BENCH_TEST_STARTED_MARKER"


class _Faulty:
    name = "faulty"
    default_checkpoint = None

    def reset(self, task: Task, seed: int) -> None:
        self.task = task

    def act(self, obs: Observation | None) -> Action:
        raise NotImplementedError


class RaiseInReset(_Faulty):
    def reset(self, task: Task, seed: int) -> None:
        raise RuntimeError("boom in reset")


class RaiseInAct(_Faulty):
    def act(self, obs: Observation | None) -> Action:
        raise ValueError("boom in act")


class NaNAction(_Faulty):
    def act(self, obs: Observation | None) -> Action:
        return Action(float("nan"), 0.0)


class InfAction(_Faulty):
    def act(self, obs: Observation | None) -> Action:
        return Action(0.5, float("inf"))


class HugeAction(PurePursuitPlanner):
    """Follows the route but asks for ~1000x the speed limit: clamped and counted, not an error."""

    def act(self, obs: Observation | None) -> Action:
        a = super().act(obs)
        return Action(a.v * 1000.0 + 1000.0, a.omega)


class HangInAct(_Faulty):
    """Sleeps forever in act(): interrupted by the worker's per-act alarm."""

    def act(self, obs: Observation | None) -> Action:
        time.sleep(3600)
        return Action(0.0, 0.0)


class HangIgnoringAlarm(_Faulty):
    """Blocks SIGALRM, then sleeps forever in reset(): only the parent's per-trial wall limit
    can end it (the episode checks its own trial limit between calls, which never comes)."""

    def reset(self, task: Task, seed: int) -> None:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})
        time.sleep(3600)


class ExitInAct(_Faulty):
    """Kills its own worker process, every time."""

    def act(self, obs: Observation | None) -> Action:
        os._exit(3)


class CrashOnce(PurePursuitPlanner):
    """SIGKILLs its worker the first time (marker file absent), then drives normally."""

    def act(self, obs: Observation | None) -> Action:
        marker = Path(os.environ[CRASH_MARKER_ENV])
        if not marker.exists():
            marker.write_text("crashed once")
            os.kill(os.getpid(), signal.SIGKILL)
        return super().act(obs)


class SlowStandStill(_Faulty):
    """Thinks 0.2 s per act() (well inside the limit) and never moves: a trial that lasts until
    the stuck rule ends it, tens of seconds of wall time, for killing a run mid-trial. Touches the
    file named by STARTED_MARKER_ENV (if set) once its trial is under way."""

    def reset(self, task: Task, seed: int) -> None:
        super().reset(task, seed)
        marker = os.environ.get(STARTED_MARKER_ENV)
        if marker:
            Path(marker).touch()

    def act(self, obs: Observation | None) -> Action:
        time.sleep(0.2)
        return Action(0.0, 0.0)
