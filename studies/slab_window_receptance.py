"""The slab track window's receptance against a window five or more times longer.

    python -m studies.slab_window_receptance [--base elastic] [--bays 60 120 180 300] [--reference 600]

The 4 x 4 moving-load receptance at the wheels (the spectral engine's impulse runs,
``mbs.engines.spectral.receptance``) at 250 km/h, 3 rail and 2 slab modes per bay, for each
window, against the reference window: per wheel the largest deviation of |R_ii| over 0.5-500 Hz
and where it is, and the largest |R_12 - R_12,ref| / |R_11,ref|. One JSON line per window.
"""
from __future__ import annotations

import argparse
import json

import numpy as np

from mbs import Scenario
from mbs.engines.spectral.receptance import _compute_receptance

F_MAX = 500.0


def receptance(base: str, bays: int, speed_kmh: float):
    sc = Scenario(speed_kmh=speed_kmh, track="slab", slab_base=base, n_sleepers=bays)
    r = _compute_receptance(sc, 2 * np.pi * (F_MAX + 20.0))
    return r.omega / (2 * np.pi), r.R


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", choices=("rigid", "elastic"), default="elastic")
    ap.add_argument("--bays", type=int, nargs="+", default=[60, 120, 180, 300])
    ap.add_argument("--reference", type=int, default=600)
    ap.add_argument("--speed", type=float, default=250.0)
    args = ap.parse_args(argv)
    f, ref = receptance(args.base, args.reference, args.speed)
    band = (f > 0.5) & (f <= F_MAX)
    for n in args.bays:
        _, R = receptance(args.base, n, args.speed)
        dev = np.abs(R[band]) / np.abs(ref[band]) - 1
        worst = [int(np.argmax(np.abs(dev[:, i, i]))) for i in range(4)]
        cross = np.abs(R[band, 0, 1] - ref[band, 0, 1]) / np.abs(ref[band, 0, 0])
        print(json.dumps({"base": args.base, "bays": n, "reference_bays": args.reference,
                          "point_deviation_%": [round(100 * dev[k, i, i], 2) for i, k in enumerate(worst)],
                          "at_hz": [round(float(f[band][k]), 1) for k in worst],
                          "cross_deviation_%": round(100 * float(cross.max()), 2)}), flush=True)


if __name__ == "__main__":
    main()
