"""Engines: independent ways to solve the same coupled model (mbs.physics.scenario.CoupledModel):
``exudyn`` (the multibody engine), ``newmark`` (the in-house cross-check) and ``spectral`` (the
linearised model's ensemble RMS). They import mbs.util, excitation, physics and analysis (to
build their Results), never mbs.simulation, the command line or the env.

Each one declares itself as an ``ENGINE`` object (``mbs.engines.protocol.Engine``: name, run
options with their checks, refusals, one ``run``); the registry holds them by name:

    from mbs import engines
    engines.get("newmark").run(scenario)     # as mbs.simulate runs it, less its checks
    engines.register("mine", MyEngine())     # then mbs.simulate(sc, "mine"), --engine mine
    engines.names()

Third-party packages add engines through the ``mbs.engines`` entry-point group
(mbs.engines.registry). Importing this package imports no engine: each loads on first use.
"""
from .protocol import Engine, EngineBase, Option, Refusal
from .registry import DEFAULT, discover, get, names, register, resolve_options, unregister

__all__ = ["Engine", "EngineBase", "Option", "Refusal", "DEFAULT", "discover", "get", "names",
           "register", "resolve_options", "unregister"]
