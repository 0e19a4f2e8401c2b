"""Railway vehicle-track vertical dynamics with frame-mounted traction motors.

Parameters (the model's numbers) -> Scenario (one run) -> physics.scenario.build (the coupled
system) -> an engine (Exudyn, Newmark or spectral) -> Result (metrics, PSDs, plots, files).

The layers, lowest first (a layer imports only the layers before it; docs/architecture.md):
``util`` (errors, files, caches, threads) -> ``excitation`` (track irregularity, measured
profiles, defects) -> ``physics`` (parameters, vehicle, track, contact, scenario and coupled
model) -> ``analysis`` (results, indices, modes, comparison, animation) -> ``engines`` (Newmark,
Exudyn, spectral) -> ``simulation``, ``shock`` and ``cli`` here at the top.
"""
from .util import blas as _blas

if _blas.started_as_command_line():     # before numpy is imported (below, by numba): mbs.util.blas
    _blas.preset_single_thread()
    from .util import interrupt as _interrupt

    _interrupt.quit_on_ctrl_c()         # Ctrl-C during the imports: exit 130 (mbs.util.interrupt)

from .util import kernel_cache as _kernel_cache  # noqa: E402

_kernel_cache.configure()   # before any compiled kernel is decorated (mbs/util/kernel_cache.py)

from . import _aliases  # noqa: E402
from .util.errors import ParameterError, SolverError  # noqa: E402

_aliases.install()          # the flat layout's module paths (mbs.parameters, ...), deprecated

# The public names load their modules (and numpy) on first use, so that the command line can set
# up the process (mbs.util.blas) before numpy is imported.
_LAZY = {"Parameters": "physics.parameters", "Scenario": "physics.scenario",
         "build": "physics.scenario", "simulate": "simulation", "Result": "analysis.results"}

__all__ = ["Parameters", "Scenario", "build", "simulate", "Result", "ParameterError", "SolverError"]


def __getattr__(name):
    if name in _LAZY:
        import importlib
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    old = _aliases.old_module(name)     # mbs.parameters & co. without an import statement
    if old is not None:
        return old
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
