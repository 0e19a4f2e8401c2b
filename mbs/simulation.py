"""Run a scenario on an engine and wrap the histories in a Result (the Python API for scripts).

    from mbs import Scenario, Parameters, simulate
    res = simulate(Scenario(speed_kmh=300, params=Parameters().replace(Km1=2e6)))
    res.metrics()["motor1_z_acc_rms"]
"""
from __future__ import annotations

from .util.blas import single_thread
from .util.compile_notice import compile_notice
from .util.errors import ParameterError
from .util.memory import available_memory  # noqa: F401  (read by check_memory; tests replace it)
from .util.progress import PROGRESS_MIN_STEPS
from .physics.scenario import Scenario, build  # noqa: F401  (build: re-exported)
from .analysis.results import Result, make_result  # noqa: F401  (make_result: re-exported)

from .engines import registry as _registry

DEFAULT_ENGINE = _registry.DEFAULT   # the multibody engine; Newmark is its independent cross-check


def __getattr__(name):
    """``ENGINES`` (every registered engine's name) and ``SEED_FREE_ENGINES`` (those whose
    result does not depend on Scenario.seed: the spectral engine gives the ensemble values, so
    the realisation plays no role; caches keyed on the seed, as the env's Table 1 baseline, keep
    one entry for all seeds of these engines), read from the registry when asked for, so that
    an engine registered later is among them."""
    if name == "ENGINES":
        return _registry.names()
    if name == "SEED_FREE_ENGINES":
        return frozenset(n for n in _registry.names() if _registry.get(n).seed_free)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def simulate(scenario: Scenario | None = None, engine: str = DEFAULT_ENGINE,
             progress: bool | None = None, newton: str | None = None,
             kinematics: str | None = None, **options) -> Result:
    """Simulate ``scenario`` (default: Scenario()) with the engine registered as ``engine``
    (mbs.engines.names()); raises SolverError on failure.

    The time-domain engines return a Result (histories); ``engine="spectral"`` returns a
    SpectralResult (expected RMS values and PSDs of the linearised model, no histories).
    ``newton`` (exudyn engine only): "accelerated" (default) or "exudyn" (Exudyn's own Newton),
    see docs/exudyn.md. ``kinematics`` (exudyn engine only): "exact" (default, native Cartesian
    spring-dampers) or "small-angle" (the other engines' kinematics). ``options``: the engine's
    other declared options (exudyn: ``sensors_dir``, a folder for its sensor files, and
    ``solution_file``, its solution file); None means not given. An option the engine does not
    declare is refused naming it and the engine.

    Every engine runs here: the memory check (time-domain engines), then on one BLAS thread
    (an idle OpenBLAS thread spins for a while after each call and takes a core from the other
    workers of a sweep or vector env) with the compile notice."""
    scenario = scenario or Scenario()
    given = {k: v for k, v in dict(options, newton=newton, kinematics=kinematics).items()
             if v is not None}
    runner = _registry.get(engine)
    options = _registry.resolve_options(engine, given)
    if runner.time_domain:
        check_memory(scenario)
    if progress is None:
        progress = scenario.steps >= PROGRESS_MIN_STEPS
    # the notice under the engine's own name: its kernels, whatever name it is registered as
    with single_thread(), compile_notice(getattr(runner, "name", "") or engine):
        return runner.run(scenario, progress=progress, **options)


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
