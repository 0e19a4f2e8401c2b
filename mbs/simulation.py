"""Run a scenario on an engine and wrap the histories in a Result (the Python API for scripts).

    from mbs import Scenario, Parameters, simulate
    res = simulate(Scenario(speed_kmh=300, params=Parameters().replace(Km1=2e6)))
    res.metrics()["motor1_z_acc_rms"]
"""
from __future__ import annotations

import time

from .util.blas import single_thread
from .util.compile_notice import compile_notice
from .util.errors import ParameterError
from .util.memory import available_memory  # noqa: F401  (read by check_memory; tests replace it)
from .util.progress import PROGRESS_MIN_STEPS
from .physics.scenario import Scenario, build
from .analysis.results import Result, make_result  # noqa: F401  (make_result: re-exported)

ENGINES = ("newmark", "exudyn", "spectral")
DEFAULT_ENGINE = "exudyn"  # the multibody engine; Newmark is its independent cross-check
# Engines whose result does not depend on Scenario.seed: the spectral engine gives the ensemble
# (expected) values, so the irregularity realisation plays no role; caches keyed on the seed
# (the env's Table 1 baseline) keep one entry for all seeds of these engines.
SEED_FREE_ENGINES = frozenset({"spectral"})


def simulate(scenario: Scenario | None = None, engine: str = DEFAULT_ENGINE,
             progress: bool | None = None, newton: str | None = None,
             kinematics: str | None = None) -> Result:
    """Simulate ``scenario`` (default: Scenario()) with ``engine``; raises SolverError on failure.

    The time-domain engines return a Result (histories); ``engine="spectral"`` returns a
    SpectralResult (expected RMS values and PSDs of the linearised model, no histories).
    ``newton`` (exudyn engine only): "accelerated" (default) or "exudyn" (Exudyn's own Newton),
    see docs/exudyn.md. ``kinematics`` (exudyn engine only): "exact" (default, native Cartesian
    spring-dampers) or "small-angle" (the other engines' kinematics)."""
    scenario = scenario or Scenario()
    if engine not in ENGINES:
        raise ParameterError(f"engine must be one of {ENGINES}, got {engine!r}")
    if newton is not None and engine != "exudyn":
        raise ParameterError(f"newton= selects the exudyn engine's Newton path; engine {engine!r} "
                             "has none")
    if kinematics is not None and engine != "exudyn":
        raise ParameterError(f"kinematics= selects the exudyn engine's suspension elements; engine "
                             f"{engine!r} has the model's small-angle kinematics only")
    if engine != "spectral":
        check_memory(scenario)
    if progress is None:
        progress = scenario.steps >= PROGRESS_MIN_STEPS
    start = time.perf_counter()
    if engine == "spectral":
        from .engines import spectral
        with single_thread(), compile_notice(engine):
            return spectral.solve(scenario)
    # Everything that calls BLAS runs on one thread, the transforms to body coordinates too:
    # an idle OpenBLAS thread spins for a while after each call and takes a core from the
    # other workers of a sweep or vector env.
    with single_thread(), compile_notice(engine):
        model = build(scenario)
        if engine == "newmark":
            from .engines import newmark
            q, qd, qdd, P, zr = newmark.solve(model, progress=progress)
        else:
            from .engines import exudyn
            q, qd, qdd, P, zr = exudyn.solve(model, progress=progress,
                                             newton=newton or "accelerated",
                                             kinematics=kinematics or "exact")
        res = make_result(model, engine, q, qd, qdd, P, zr, start)
        if engine == "exudyn":
            res.inputs["kinematics"] = kinematics or "exact"
        return res


def memory_estimate(sc: Scenario) -> int:
    """Bytes a time-domain run keeps per its histories, metrics included: measured ~1.0 kB per
    step (Newmark) and ~1.5 kB (Exudyn) with the 18 rigid coordinates, ~50 B more per car body
    mode (tracemalloc peaks, docs/reliability.md); 60 B per coordinate + 400 B covers both."""
    n_coords = 18 + sc.bending_modes
    return int((sc.steps + 1) * (60 * n_coords + 400))


def check_memory(sc: Scenario) -> None:
    """Refuse, before any work, a run whose histories would not fit in the memory available."""
    need, have = memory_estimate(sc), available_memory()
    if have is not None and need > have:
        raise ParameterError(
            f"duration {sc.duration:g} s at dt {sc.dt:g} s is {sc.steps} steps, about "
            f"{need / 1e9:.1f} GB of time histories in memory, more than the {have / 1e9:.1f} GB "
            "available (free memory, the process's ulimit -v and its cgroup's limit): shorten the duration, raise dt (within the converged range, <= 1 ms) or "
            "split the run into shorter ones")
