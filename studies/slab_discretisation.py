"""Discretisation of the slab track window: wheel-force std against bays, rail and slab modes.

    python -m studies.slab_discretisation [--speed 250] [--base rigid|elastic]

Newmark, German low, seed 1, 10 s with 0.5 s discarded. Each setting varies one of window bays
(3 rail and 2 slab modes per bay), rail modes (60 bays) or slab modes (60 bays); the reference
is 100 bays with 4 rail and 3 slab modes per bay. Prints one JSON line per run: the numbers
behind the thresholds of ``mbs.physics.discretisation`` and the table of docs/reliability.md.
"""
from __future__ import annotations

import argparse
import json

from mbs import Scenario, simulate

BAYS = (35, 36, 37, 38, 40, 42, 44, 46, 48, 50, 52, 54, 56, 60, 64, 70, 80, 100)
RAIL_MODES = (10, 30, 45, 60, 90, 120, 150, 180, 240)
SLAB_MODES = (1, 5, 10, 20, 30, 45, 60, 90, 120, 180)


def settings():
    yield "reference", dict(n_sleepers=100, n_modes=400, slab_modes=300)
    yield "default", {}
    for n in BAYS:
        yield "bays", dict(n_sleepers=n)
    for n in RAIL_MODES:
        yield "rail modes", dict(n_modes=n)
    for n in SLAB_MODES:
        yield "slab modes", dict(slab_modes=n)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=250.0)
    ap.add_argument("--base", choices=("rigid", "elastic"), default="rigid")
    args = ap.parse_args(argv)
    ref = None
    for what, kw in settings():
        sc = Scenario(speed_kmh=args.speed, duration=10.0, seed=1, track="slab",
                      slab_base=args.base, discard=0.5, **kw)
        m = simulate(sc, engine="newmark", progress=False).metrics()
        ref = ref or m["wheel1_force_std"]
        print(json.dumps({"vary": what, "bays": sc.n_sleepers, "rail_modes": sc.modes,
                          "slab_modes": sc.slab_modes_resolved,
                          "wheel1_force_std": m["wheel1_force_std"],
                          "vs_reference_%": 100 * (m["wheel1_force_std"] / ref - 1),
                          "motor1_z_acc_rms": m["motor1_z_acc_rms"],
                          "motor1_pitch_acc_rms": m["motor1_pitch_acc_rms"]}), flush=True)


if __name__ == "__main__":
    main()
