"""Study 4: verification in the time domain (Newmark and Exudyn, several seeds) of the baselines
and each space's recommended and robust designs, with the shock cases (mbs.shock: 40 mm wheel
flat, dipped joint)."""
from __future__ import annotations

import dataclasses
import sys
from concurrent.futures import ProcessPoolExecutor

from tqdm import tqdm

from envs.evaluation import conditions_of
from envs.motor_suspension import SIGMA_METRICS
from mbs import Parameters, shock, simulate
from studies.tradeoffs.common import DEL_KEYS, FRAME_KEYS
from studies.tradeoffs.schema import TimeDomainRun

TD_KEYS = tuple(SIGMA_METRICS) + FRAME_KEYS + DEL_KEYS + (
    "motor1_z_acc_max", "motor1_km1_force_max", "motor1_km2_force_max", "wheel1_force_std",
    "motor1_km1_travel_max", "motor1_km2_travel_max", "motor1_km1_travel_rms")


def td_run(job: TimeDomainRun) -> TimeDomainRun:
    """The job with its metrics: TD_KEYS of a random-profile run, or mbs.shock's of a shock case."""
    p = Parameters().replace(**job.design)         # checks the design on either path
    if job.kind == "random":
        sc = conditions_of(engine=job.engine, speed_kmh=job.speed, duration=job.duration,
                              discard=job.discard).scenario(job.design, job.seed)
        m = simulate(sc, engine=job.engine, progress=False).metrics()
        return dataclasses.replace(job, metrics={k: m[k] for k in TD_KEYS})
    return dataclasses.replace(job, metrics=shock.run(p, job.kind, job.speed, engine=job.engine))


def time_domain(designs: dict, speeds, engines, seeds, duration, discard, workers) -> list[TimeDomainRun]:
    """The random-profile runs (every seed) and the shock cases of ``designs[v]`` {label: Km, Cm}:
    every engine at the first speed, the first engine (Newmark) at the others. ``duration``,
    ``discard`` s; ``workers`` processes."""
    jobs = []
    for i, v in enumerate(speeds):
        for label, d in designs[v].items():
            for eng in (engines if i == 0 else engines[:1]):
                for seed in seeds:
                    jobs.append(TimeDomainRun(kind="random", speed=v, label=label, design=d, engine=eng,
                                              seed=seed, duration=duration, discard=discard, metrics={}))
                for case in (shock.CASES if i == 0 else ()):
                    jobs.append(TimeDomainRun(kind=case, speed=v, label=label, design=d, engine=eng,
                                              metrics={}))
    out = []
    with ProcessPoolExecutor(workers) as pool:
        for r in tqdm(pool.map(td_run, jobs), total=len(jobs), desc="time domain", file=sys.stderr):
            out.append(r)
    return out


def engine_agreement(td: list[TimeDomainRun]):
    """{pairs, random, shock_pairs, shock}: the largest |exudyn / newmark - 1| over matching runs
    (same kind, speed, design and seed), or None if there are none."""
    def key(x):
        return (x.kind, x.speed, x.label, x.seed)
    nm = {key(x): x for x in td if x.engine == "newmark"}
    out = {"pairs": 0, "random": 0.0, "shock_pairs": 0, "shock": 0.0}
    for x in td:
        if x.engine != "exudyn" or key(x) not in nm:
            continue
        ref = nm[key(x)].metrics
        d = max((abs(x.metrics[k] / ref[k] - 1.0) for k in ref if ref[k]), default=0.0)
        which = "random" if x.kind == "random" else "shock"
        out["pairs" if which == "random" else "shock_pairs"] += 1
        out[which] = max(out[which], d)
    return out if out["pairs"] or out["shock_pairs"] else None
