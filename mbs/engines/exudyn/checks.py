"""What an Exudyn user may change on a built system, and how the system sees it (docs/exudyn.md,
"Exudyn settings and calls"): which solver call is running and with which settings, the items
the engine built (SetObjectParameter and its siblings), and a released system.

A run is honoured when the Result can say what ran (its step, integrator and Newton settings,
from the settings the call was given) and refused, with one line naming the setting, when it
cannot (an explicit solver, a changed item the Result's forces depend on, changed initial
values, a released system).
"""
from __future__ import annotations

import numpy as np

from ...util.errors import SolverError

# Exudyn's implicit second-order solvers: the ones that call the pre-Newton residual function
# the contact force is set in (explicit solvers never call it: the contact would stand still)
IMPLICIT = ("GeneralizedAlpha", "TrapezoidalIndex2")
# fields of an item that are not its mechanics: drawing (V...), Exudyn's work arrays (temp...),
# names, and user functions (the engine replaces some by symbolic recordings itself)
_NOT_MECHANICS = ("name",)


class SolverCalls(dict):
    """``mbs.sys`` of the built system: a dict that notes which of Exudyn's solver calls stored
    itself last (``exudyn.solver.SolveDynamic`` / ``SolveStatic`` store their solver and settings
    here before they run) so that the user functions know whether a static or a dynamic solve is
    calling them, and with which settings. ``set_static(bool)`` (ModelItems.set_static) is
    called as each solver stores itself."""

    def __init__(self, initial, set_static):
        super().__init__(initial)
        self.set_static = set_static
        self.generation = 0         # settings stored so far (a run reads each generation once)

    def __setitem__(self, key, value):
        super().__setitem__(key, value)
        if key == "staticSolver":
            self.set_static(True)
        elif key == "dynamicSolver":
            self.set_static(False)
        elif key == "simulationSettings":
            self.generation += 1


def solver_name(s) -> str:
    return str(s.timeIntegration.solverType).split(".")[-1]


def describe(s, call: str) -> dict:
    """What a dynamic run with exudyn.SimulationSettings s runs (for Result.inputs): solver,
    integrator, step, Newton settings; call: how it was started."""
    ti = s.timeIntegration
    ga, nt = ti.generalizedAlpha, ti.newton
    newmark = bool(ga.useNewmark) or solver_name(s) == "TrapezoidalIndex2"
    return {
        "call": call, "solverType": solver_name(s),
        "integrator": "newmark" if newmark else "generalized-alpha",
        "newmarkBeta": float(ga.newmarkBeta) if newmark else None,
        "newmarkGamma": float(ga.newmarkGamma) if newmark else None,
        "spectralRadius": None if newmark else float(ga.spectralRadius),
        "stepSize": (float(ti.endTime) - float(ti.startTime)) / float(ti.numberOfSteps),
        "startTime": float(ti.startTime), "endTime": float(ti.endTime),
        "numberOfSteps": int(ti.numberOfSteps),
        "useModifiedNewton": bool(nt.useModifiedNewton),
        "relativeTolerance": float(nt.relativeTolerance),
        "absoluteTolerance": float(nt.absoluteTolerance),
        "maxIterations": int(nt.maxIterations),
        "linearSolverType": str(s.linearSolver.solverType).split(".")[-1],
    }


def refuse_solver(s) -> None:
    """An explicit solver type: refused before its first step."""
    name = solver_name(s)
    if name not in IMPLICIT:
        raise SolverError(
            f"solverType={name} is not supported on this system: the wheel-rail contact force is "
            "set before each Newton residual of an implicit step, which explicit solvers never "
            "call (and the Hertz contact is stiff); use DynamicSolverType.GeneralizedAlpha (the "
            "default) or TrapezoidalIndex2", 0.0)


def settings_changes(s, reference) -> list[str]:
    """Dotted names of the fields of settings s that differ from ``reference``."""
    out = []

    def walk(a, b, prefix):
        for key in sorted(set(a) | set(b)):
            va, vb = a.get(key), b.get(key)
            if isinstance(va, dict) and isinstance(vb, dict):
                walk(va, vb, prefix + key + ".")
            elif not _same(va, vb):
                out.append(prefix + key)
    walk(s.GetDictionary(), reference.GetDictionary(), "")
    return out


def _plain(value):
    if hasattr(value, "Convert2DenseMatrix"):
        return np.asarray(value.Convert2DenseMatrix())
    if type(value).__name__.endswith("Index"):
        return int(value)
    return value


def _same(a, b) -> bool:
    try:
        return bool(np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float)))
    except (TypeError, ValueError):
        return a == b


_GETTERS = (("object", "GetObject", "NumberOfObjects"), ("node", "GetNode", "NumberOfNodes"),
            ("marker", "GetMarker", "NumberOfMarkers"), ("load", "GetLoad", "NumberOfLoads"))


def _mechanics(d: dict, skip=()) -> dict:
    return {k: _plain(v) for k, v in d.items()
            if not k.startswith(("V", "temp")) and "UserFunction" not in k and k not in _NOT_MECHANICS
            and k not in skip}


def item_snapshot(mbs, skip: dict) -> dict:
    """The mechanical parameters of every object, node, marker and load in mbs now, by
    (kind, index); skip: {(kind, index): fields the engine itself sets during a run}."""
    sd = mbs.systemData
    snap = {}
    for kind, get, count in _GETTERS:
        for i in range(getattr(sd, count)()):
            d = getattr(mbs, get)(i)
            snap[(kind, i)] = (d.get("name", f"{kind}{i}"),
                               _mechanics(d, skip.get((kind, i), ())))
    return snap


def changed_items(mbs, snapshot: dict, skip: dict) -> list[str]:
    """'<kind> <name>: <field> <old> -> <new>' for each field of an item of ``snapshot`` that
    has changed in mbs (SetObjectParameter, SetNodeParameter, ...)."""
    out = []
    for (kind, i), (name, old) in snapshot.items():
        new = _mechanics(getattr(mbs, dict((k, g) for k, g, _ in _GETTERS)[kind])(i),
                         skip.get((kind, i), ()))
        for field, value in old.items():
            if not _same(value, new.get(field)):
                out.append(f"{kind} {name!r}: {field} {_short(value)} -> {_short(new.get(field))}")
    return out


def listed(changes: list, sep: str, most: int) -> str:
    """The first ``most`` changes joined by ``sep``, and how many more there are."""
    more = f"{sep}{len(changes) - most} more" if len(changes) > most else ""
    return sep.join(changes[:most]) + more


def _short(value) -> str:
    a = np.asarray(value)
    return np.array2string(a, precision=6, threshold=6) if a.ndim else repr(value)


class Released:
    """What ``system.mbs`` and ``system.SC`` become after ``system.release()``: any use raises
    a clear error instead of reaching Exudyn's freed C++ system ("double free or corruption")."""

    def __init__(self, what: str):
        object.__setattr__(self, "_what", what)

    def __getattr__(self, name):
        raise RuntimeError(f"this ExudynSystem was released (system.release()): its {self._what} "
                           f"no longer exists ({name!r}); build a new one with build_system")

    def __setattr__(self, name, value):
        self.__getattr__(name)
