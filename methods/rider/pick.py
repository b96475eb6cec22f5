"""One final actor picked among the candidates of several finished runs, on more of the training
section's worlds: the candidate stage (`validation.py`) widened across seeds and trials.

Why: a run's stage scores its candidates on a few trials (until session 24, 6 candidates on the
section's first 6 worlds x 2 seeds; since, 3 on its first 12 worlds x 2), and draws that score alike
there still differ on eval (docs/rider.md, "Measured: the final actor picked on the train section's
worlds"). Here every candidate of the given runs is first scored on its own run's stage trials (as
many worlds as its stage scored, read from the run's `validation` record; stored by the stage, so
not rerun when `world` is the run's training world); the `finalists` best go on to the section's
next worlds (`variants` in all, the same trial seeds), and the one with the most goals
over all of them, then the longest mean distance, then the earlier in `runs` and the lower
candidate number, is kept. Trials are stored in each run's own validation store
(`trainer.candidate_folder`), so a stopped pick resumes without rerunning one. Never the eval
section.

    python -m rider_bench.methods.rider.pick --runs A/rider.pt B/rider.pt C/rider.pt --out picked.pt
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from rider_bench.errors import UserError
from rider_bench.registry import PlannerLoadError

from .checkpoint import load_checkpoint, save_checkpoint
from .config import BUDGETS
from .trainer import candidate_folder, run_identity, validation_store
from .validation import CandidateScore, best, rank_key, score_candidate


@dataclass(frozen=True)
class Candidate:
    run: Path  # the run's checkpoint; its candidates lie in `candidate_folder(run)`
    number: int  # candidate_<number>.pt of that run (0: the run's own final actor)
    file: Path
    stage: CandidateScore  # on the run's own stage trials; its index is the place in the pool
    wide: CandidateScore | None = None  # on all `variants` worlds (finalists only)

    def as_dict(self) -> dict:
        def score(s: CandidateScore | None) -> dict | None:
            if s is None:
                return None
            return {"goals": s.goals, "trials": s.trials, "mean_distance": s.mean_distance}
        return {"run": str(self.run), "candidate": self.number, "file": str(self.file),
                "stage": score(self.stage), "wide": score(self.wide)}


def candidate_files(run: Path) -> list[tuple[int, Path]]:
    """A finished stage's candidate files, by number; stale files of an earlier run are refused."""
    folder = candidate_folder(run)
    if not run.is_file():
        raise UserError(f"run checkpoint not found: {run}")
    meta = load_checkpoint(run).meta
    if not meta.get("final_candidates"):
        raise UserError(f"{run} has no finished candidate stage: run it first with "
                        f"`rider-bench train rider --budget full --resume {run}`")
    numbered = sorted((int(m.group(1)), f) for f in folder.glob("candidate_*.pt")
                      if (m := re.fullmatch(r"candidate_(\d+)\.pt", f.name)))
    if len(numbered) != meta["final_candidates"]:
        raise UserError(f"{folder} holds {len(numbered)} candidate files, {run}'s stage made "
                        f"{meta['final_candidates']}")
    run_counts = run_identity(meta)
    for _, file in numbered:  # stages before 21 Dec wrote no `candidate_of`: those are taken as found
        made_by = load_checkpoint(file).meta.get("candidate_of")
        if made_by is not None and made_by != run_counts:
            raise UserError(f"{file} was not made by {run}'s stage (another run wrote that folder)")
    return numbered


def stage_worlds(run: Path, trials: int) -> int:
    """How many of the section's worlds `run`'s own stage scored (its trials per candidate, as the
    checkpoint records them, over `trials` seeds a world)."""
    scored = load_checkpoint(run).meta.get("validation")
    if not scored:
        raise UserError(f"{run} records no stage scores (`validation`): its stage cannot be reused")
    return scored[0]["trials"] // trials


def pick(runs: list[Path], finalists: int = 5, variants: int = 24, world: str = "urban",
         section: str = "train", progress: bool = True) -> tuple[Candidate, list[Candidate]]:
    """Score, then widen the `finalists` best; returns the kept candidate and every candidate."""
    stage = BUDGETS["full"]
    trials = stage.validation_trials
    if finalists < 1:
        raise UserError("--finalists must be at least 1")
    files = {run: candidate_files(run) for run in runs}
    sizes = {stage_worlds(run, trials) for run in runs}
    if len(sizes) > 1:  # goals on 12 trials and on 24 do not rank together
        raise UserError(f"the runs' stages scored different numbers of worlds ({sorted(sizes)}): "
                        "pick among runs of one stage size")
    stage_size = sizes.pop()
    if variants <= stage_size:
        raise UserError(f"--variants {variants}: must be more than the stage's {stage_size} worlds")
    pool: list[Candidate] = []
    for run in runs:
        for number, file in files[run]:
            score = score_candidate(len(pool), file, world, section, stage_size, trials,
                                    validation_store(run), stage.validation_seconds, progress)
            pool.append(Candidate(run, number, file, score))
    ranked = sorted(pool, key=lambda c: rank_key(c.stage), reverse=True)
    widened = []
    for cand in ranked[:finalists]:
        wide = score_candidate(cand.stage.index, cand.file, world, section, variants, trials,
                               validation_store(cand.run), stage.validation_seconds, progress)
        widened.append(Candidate(cand.run, cand.number, cand.file, cand.stage, wide))
        if progress:
            print(f"rider pick: {cand.file}: {cand.stage.goals} of {cand.stage.trials} on its stage, "
                  f"{wide.goals} of {wide.trials} on {variants} worlds ({wide.mean_distance:.1f} m a trial)")
    kept_score = best([c.wide for c in widened])  # its index is the pool's: ties go to the earlier
    kept = next(c for c in widened if c.wide is kept_score)
    by_index = {c.stage.index: c for c in widened}
    return kept, [by_index.get(c.stage.index, c) for c in pool]


def write_pick(kept: Candidate, out: Path, variants: int, everyone: list[Candidate]) -> Path:
    """The kept candidate saved as a checkpoint that records where it came from (as a candidate file,
    it carries no stage of its own: `--budget full --resume` on it would run one)."""
    nets = load_checkpoint(kept.file)
    meta = {k: v for k, v in nets.meta.items() if k not in ("candidate", "candidate_of")}
    nets.meta = {**meta, "picked_from": str(kept.file), "pick_variants": variants,
                 "pick_goals": kept.wide.goals, "pick_trials": kept.wide.trials}
    save_checkpoint(nets, out)
    report = out.with_suffix(".pick.json")
    report.write_text(json.dumps({"kept": kept.as_dict(), "candidates": [c.as_dict() for c in everyone]},
                                 indent=2))
    return report


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", nargs="+", type=Path, required=True, help="finished runs' checkpoints")
    parser.add_argument("--out", type=Path, required=True, help="where the kept candidate is written")
    parser.add_argument("--finalists", type=int, default=5)
    parser.add_argument("--variants", type=int, default=24, help="the train section's first K worlds")
    parser.add_argument("--world", default="urban", help="the runs' training world (its train section)")
    args = parser.parse_args(argv)
    try:
        kept, everyone = pick(args.runs, args.finalists, args.variants, args.world)
        report = write_pick(kept, args.out, args.variants, everyone)
    except (UserError, PlannerLoadError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    print(f"rider pick: kept {kept.file} ({kept.wide.goals} of {kept.wide.trials} goals, "
          f"{kept.wide.mean_distance:.1f} m a trial); written {args.out}, report {report}")


if __name__ == "__main__":
    main()
