"""Join actor refits of one frozen world model into one `rider-ensemble` checkpoint.

Each input is a checkpoint written by `benchmarks/rider_actor_refit.py --save` on the same
model (its encoder, D_v and heads must be identical: the script stops otherwise); the first
input's world model, config and meta are kept, every input's (actor, critic) becomes a member,
in the order given.

Run: .venv/bin/python benchmarks/rider_actor_ensemble.py --checkpoints A.pt B.pt ... --save OUT.pt
then: rider-bench run --world urban,marsh --planners rider-ensemble --checkpoint OUT.pt ...
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rider_bench.methods.rider.checkpoint import RiderNetworks, load_checkpoint, save_checkpoint  # noqa: E402


def same_world_model(a: RiderNetworks, b: RiderNetworks) -> bool:
    sa, sb = a.model.state_dict(), b.model.state_dict()
    return sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoints", type=Path, nargs="+", required=True)
    parser.add_argument("--save", type=Path, required=True)
    args = parser.parse_args()
    first, *rest = (load_checkpoint(p) for p in args.checkpoints)
    for path, nets in zip(args.checkpoints[1:], rest, strict=True):
        if not same_world_model(first, nets):
            raise SystemExit(f"error: {path} has another world model than {args.checkpoints[0]}")
    first.ensemble = [pair for nets in rest for pair in nets.members()]
    first.meta = {**first.meta, "ensemble_of": [str(p) for p in args.checkpoints]}
    save_checkpoint(first, args.save)
    print(f"saved {args.save}: {len(first.members())} members")


if __name__ == "__main__":
    main()
