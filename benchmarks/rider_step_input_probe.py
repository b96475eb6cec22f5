"""Would an urban-trained cell scorer see the marsh trench if the grid carried step heights?
(docs/rider.md, "Measured: what the urban model reads at the first marsh trench")

T_u's LocalClearance (encoder.py; 3x3 convs over the elevation grid -> per-cell obstacle score -> per-sector
clearance) is fitted here alone, supervised, on urban rendered frames (a full run's
`*_rendered.npz`, urban train section, wedge clearance labels), with three grid inputs:
  height: [height, known]                    (the shipped input; grid_steps "off")
  step:   [steps, known]                     (encoder.step_heights; grid_steps "instead")
  both:   [height, known, steps]             (grid_steps "beside")
and then read on the straight approaches of rider_hazard_approach.py (the marsh eval route's first
trench; an urban eval house wall): front-three clearance per input. The trench is not an obstacle
in any label (the labels know only obstacle bodies); a scorer that reads it as blocked does so by
transfer from urban obstacles. Measurement only.

Run: .venv/bin/python benchmarks/rider_step_input_probe.py --rendered <run>_rendered.npz [--updates 3000]
     [--inputs height,step,both]
(about 10 min a grid input alone on one thread)
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
import torch.nn.functional as F
from rider_hazard_approach import cast_approach

from rider_bench.methods.rider.config import RiderConfig
from rider_bench.methods.rider.encoder import LocalClearance, map_channels
from rider_bench.methods.rider.features import elevation_grid

# the probe's three grid inputs as the encoder's `grid_steps` modes (encoder.map_channels)
MODES = {"height": "off", "step": "instead", "both": "beside"}


def inputs(elevation: np.ndarray, known: np.ndarray, kind: str) -> torch.Tensor:
    return map_channels(elevation_grid(elevation, known, RiderConfig.elevation_scale), MODES[kind])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rendered", required=True)
    ap.add_argument("--updates", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--inputs", default="height,step,both", help="comma-separated grid inputs to fit")
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    cfg = RiderConfig()
    cap = cfg.clearance_cap
    with np.load(args.rendered) as f:
        elevation, known, clearance = f["elevation"], f["known"], f["clearance"]
    n = len(clearance)
    held = np.arange(n) >= int(0.9 * n)  # the last tenth of the frames (later sequences) held out
    target = torch.as_tensor(np.clip(clearance / cap, 0, 1)).float()
    probes = {h: cast_approach(h, cfg, 1.5) for h in ("trench", "wall")}
    rng = np.random.default_rng(args.seed)
    train_idx, test_idx = np.flatnonzero(~held), np.flatnonzero(held)
    front = [7, 0, 1]
    for kind in args.inputs.split(","):
        scorer = LocalClearance(cap, in_channels=3 if MODES[kind] == "beside" else 2)
        opt = torch.optim.Adam(scorer.parameters(), lr=1e-3)
        for _ in range(args.updates):
            idx = rng.choice(train_idx, 256)
            loss = F.mse_loss(scorer(inputs(elevation[idx], known[idx], kind)), target[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
        with torch.no_grad():
            chunks = np.array_split(test_idx, 20)
            pred = torch.cat([scorer(inputs(elevation[c], known[c], kind)) for c in chunks])
            y = target[test_idx]
            pf, yf = pred[:, front].min(1).values, y[:, front].min(1).values
            r2 = 1 - ((pf - yf) ** 2).sum() / ((yf - yf.mean()) ** 2).sum()
            print(f"\n[{kind}] held-out urban rendered frames: front-three R^2 {float(r2):.3f}")
            for hazard, (gaps, fr) in probes.items():
                out = scorer(inputs(fr["elevation"], fr["known"], kind))[:, front].min(1).values * cap
                row = " ".join(f"{g:.1f}:{float(o):.2f}" for g, o in list(zip(gaps, out, strict=True))[::3])
                print(f"  {hazard} (gap m: front-three clearance m) {row}", flush=True)


if __name__ == "__main__":
    main()
