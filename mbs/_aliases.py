"""The module paths of the flat layout (mbs.parameters, mbs.model, ...), kept for one version.

Each old path is a thin alias of the module's new home: importing it gives a module that reads
and writes through to the new one and warns once with a DeprecationWarning that names the new
path. ``MOVED`` is the one list of them; ``mbs/__init__`` installs the finder before anything else
is imported, so ``import mbs.parameters``, ``from mbs.model import Scenario`` and attribute access
``mbs.results`` all work. Remove in the version after next.
"""
from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import types
import warnings

REMOVED_IN = "0.3"

MOVED = {
    # model: the physics of the vehicle, the track and the contact, and the coupled model
    "mbs.parameters": "mbs.physics.parameters",
    "mbs.paramfiles": "mbs.physics.paramfiles",
    "mbs.vehicle": "mbs.physics.vehicle",
    "mbs.carbody": "mbs.physics.carbody",
    "mbs.assembly": "mbs.physics.assembly",
    "mbs.track": "mbs.physics.track",
    "mbs.track_basis": "mbs.physics.track_basis",
    "mbs.rail": "mbs.physics.rail",
    "mbs.slab": "mbs.physics.slab",
    "mbs.contact": "mbs.physics.contact",
    "mbs.model": "mbs.physics.scenario",
    "mbs.discretisation": "mbs.physics.discretisation",
    # excitation
    "mbs.irregularity": "mbs.excitation.irregularity",
    "mbs.measured": "mbs.excitation.measured",
    "mbs.defects": "mbs.excitation.defects",
    # analysis
    "mbs.results": "mbs.analysis.results",
    "mbs.summary": "mbs.analysis.summary",
    "mbs.comfort": "mbs.analysis.comfort",
    "mbs.safety": "mbs.analysis.safety",
    "mbs.motor_health": "mbs.analysis.motor_health",
    "mbs.fatigue": "mbs.analysis.fatigue",
    "mbs.modes": "mbs.analysis.modes",
    "mbs.compare": "mbs.analysis.compare",
    "mbs.animate": "mbs.analysis.animate",
    # util
    "mbs.errors": "mbs.util.errors",
    "mbs.checks": "mbs.util.checks",
    "mbs.fileio": "mbs.util.fileio",
    "mbs.kernel_cache": "mbs.util.kernel_cache",
    "mbs.blas": "mbs.util.blas",
    "mbs.progress": "mbs.util.progress",
    "mbs.compile_notice": "mbs.util.compile_notice",
}


class AliasModule(types.ModuleType):
    """An old module path: attribute reads, writes and deletions go to the module it names."""

    def __getattr__(self, name):
        return getattr(object.__getattribute__(self, "_target"), name)

    def __setattr__(self, name, value):
        if name.startswith("__") or name == "_target":
            object.__setattr__(self, name, value)
        else:
            setattr(self._target, name, value)

    def __delattr__(self, name):
        delattr(self._target, name)

    def __dir__(self):
        return dir(self._target)


class _Loader(importlib.abc.Loader):
    def create_module(self, spec):
        module = AliasModule(spec.name)
        module._target = importlib.import_module(MOVED[spec.name])
        return module

    def exec_module(self, module):
        # stacklevel 2 is the importing code: warnings skips the importlib frames between
        warnings.warn(f"{module.__name__} is deprecated and will be removed in version {REMOVED_IN}: "
                      f"import {MOVED[module.__name__]}", DeprecationWarning, stacklevel=2)


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        if fullname in MOVED:
            return importlib.util.spec_from_loader(fullname, _Loader())
        return None


def install() -> None:
    """Put the finder of the old paths first on sys.meta_path (once)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())


def old_module(name: str):
    """The alias module of the old path mbs.<name> (for mbs.__getattr__), or None."""
    full = f"mbs.{name}"
    if full not in MOVED:
        return None
    return importlib.import_module(full)
