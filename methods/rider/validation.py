"""B_w's final actor picked among several draws by driving trials on the training section's
worlds, never on eval: the last stage of `trainer.train` when `Budget.final_candidates` > 1.

Why: 300-update refits of one frozen model's actor, differing only in their seed, finished 0 to 5
of 5 urban eval trials (twelve draws: 19 of 60 goals; one never moved). Scored on the train route
and generated train-section worlds, 8 trials each, the draws ranked as on eval (docs/rider.md,
"Measured: B_w as four members"); over 14 draws scored on 12 such trials, those at 5 or more goals
reached the eval goal in 18 of 35 trials, the rest in 3 of 35, though the draw it rates best may
still fail eval ("Measured: the final actor picked on the train section's worlds"). The candidates
are the final actor and refits of it, and with `Budget.rounds_candidate` first the rounds' actor,
from before the final fit; each drives the same trials (the section's first `variants`
generated worlds, `trials` seeds on each) through the benchmark's own runner, so a stopped stage
resumes from its store without rerunning a finished trial. The pick: most goals, then the longest
mean distance (a trial lost to the harness counts as a failure at 0 m), then the lowest index.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rider_bench.console import ProgressView
from rider_bench.runner import RunRequest, run_trials
from rider_bench.trial import SUCCESS, EpisodeConfig
from rider_bench.worlds.world import World


@dataclass(frozen=True)
class CandidateScore:
    index: int
    goals: int
    trials: int
    mean_distance: float  # metres driven per planned trial

    def as_dict(self) -> dict:
        return {"candidate": self.index, "goals": self.goals, "trials": self.trials,
                "mean_distance": self.mean_distance}


def score_candidate(index: int, checkpoint: Path, world: str | World, section: str, variants: int,
                    trials: int, db: Path, max_time: float | None = None,
                    progress: bool = True) -> CandidateScore:
    """Drive `rider` with `checkpoint` on the validation trials; stored trials are not rerun.
    `act_timeout_s` 10 as `make tables`: a loaded machine can stretch one act() past the 2 s default."""
    config = EpisodeConfig(act_timeout_s=10.0, max_time=max_time)
    request = RunRequest(world, ("rider",), trials=trials, section=section, config=config,
                         db=db, checkpoint=str(checkpoint), variants=variants)
    with ProgressView(enabled=progress) as view:
        summary = run_trials(request, view)
    rows = summary.rows
    if rows is None or rows.empty:  # every trial lost to the harness: failures at 0 m
        return CandidateScore(index, 0, summary.planned, 0.0)
    goals = int((rows["outcome"] == SUCCESS).sum())
    return CandidateScore(index, goals, summary.planned, float(rows["distance"].sum()) / summary.planned)


def rank_key(score: CandidateScore) -> tuple[int, float, int]:
    """Larger is better: most goals, then the longest mean distance, then the first drawn."""
    return score.goals, score.mean_distance, -score.index


def best(scores: list[CandidateScore]) -> CandidateScore:
    """Most goals, then the longest mean distance, then the first drawn (`rank_key`)."""
    return max(scores, key=rank_key)
