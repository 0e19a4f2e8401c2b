"""The engines by name: the three built in, those ``register`` adds, and third-party ones found
through the ``mbs.engines`` entry-point group.

    from mbs import engines
    engines.names()                          # ('newmark', 'exudyn', 'spectral', ...)
    engines.register("mine", engines.get("newmark"))
    mbs.simulate(sc, "mine")

A built-in engine's module is imported on its first ``get`` (the Exudyn engine imports exudyn,
the Newmark one numba): the names are known without it. Entry points are read once, on the
first ``names`` or ``get``; a package declares one in its pyproject.toml as

    [project.entry-points."mbs.engines"]
    myengine = "mypackage.engine:ENGINE"

where ``ENGINE`` follows ``mbs.engines.protocol.Engine`` (an object, or a class taking no
arguments). One that cannot be loaded is skipped with a RuntimeWarning naming it.
"""
from __future__ import annotations

import warnings

from ..util.errors import ParameterError
from .protocol import Engine, Option

ENTRY_POINT_GROUP = "mbs.engines"
DEFAULT = "exudyn"      # the multibody engine; Newmark is its independent cross-check
# name -> the module holding its ENGINE (imported on first use by _builtin), in names()' order
BUILTIN = {"newmark": "mbs.engines.newmark", "exudyn": "mbs.engines.exudyn",
           "spectral": "mbs.engines.spectral"}

_loaded: dict = {}              # name -> engine object, built-in (once imported) or added
_added: dict = {}               # name -> engine object, by register() or an entry point
_discovered = False


def names() -> tuple[str, ...]:
    """Every engine's name: the built-in ones first, then the added ones in order."""
    discover()
    return tuple(BUILTIN) + tuple(n for n in _added if n not in BUILTIN)


def get(name: str) -> Engine:
    """The engine registered as ``name``; ParameterError listing the names if there is none."""
    discover()
    if name in _added:
        return _added[name]
    if name in BUILTIN:
        if name not in _loaded:
            _loaded[name] = _builtin(name)
        return _loaded[name]
    raise ParameterError(f"engine must be one of {names()}, got {name!r}")


def _builtin(name: str) -> Engine:
    """A built-in engine's ENGINE, its module imported now (exudyn, numba: not at import mbs)."""
    if name == "newmark":
        from . import newmark as module
    elif name == "exudyn":
        from . import exudyn as module
    else:
        from . import spectral as module
    return module.ENGINE


def register(name: str, engine, replace: bool = False) -> None:
    """Add ``engine`` (an object following mbs.engines.protocol.Engine) as ``name``. A name
    already taken is refused unless ``replace``; a built-in name cannot be replaced."""
    if not isinstance(name, str) or not name:
        raise ParameterError(f"an engine's name must be a non-empty string, got {name!r}")
    if name in BUILTIN:
        raise ParameterError(f"engine {name!r} is built in and cannot be replaced; register "
                             "yours under another name")
    discover()
    if name in _added and not replace:
        raise ParameterError(f"engine {name!r} is already registered; pass replace=True to "
                             "replace it")
    _added[name] = _checked(name, engine)


def unregister(name: str) -> None:
    """Remove an engine that ``register`` or an entry point added (built-in ones stay)."""
    if name in BUILTIN:
        raise ParameterError(f"engine {name!r} is built in and cannot be removed")
    if _added.pop(name, None) is None:
        raise ParameterError(f"no engine {name!r} was added; added: {tuple(_added)}")


def _checked(name: str, engine) -> Engine:
    """The engine if it has what simulate() reads, else ParameterError naming what is missing."""
    missing = [a for a in ("run", "options", "refusals", "seed_free", "time_domain")
               if not hasattr(engine, a)]
    if missing or not callable(getattr(engine, "run", None)):
        raise ParameterError(f"engine {name!r} lacks {', '.join(missing) or 'a callable run'} "
                             "(see mbs.engines.protocol.Engine; EngineBase has the defaults)")
    return engine


def discover(refresh: bool = False) -> None:
    """Read the ``mbs.engines`` entry points (once; again with ``refresh``)."""
    global _discovered
    if _discovered and not refresh:
        return
    _discovered = True
    from importlib import metadata
    try:
        points = metadata.entry_points(group=ENTRY_POINT_GROUP)
    except Exception as exc:            # a broken installation must not stop the built-in engines
        warnings.warn(f"the {ENTRY_POINT_GROUP} entry points could not be read: {exc}",
                      RuntimeWarning, stacklevel=3)
        return
    for point in points:
        _add_entry_point(point)


def _add_entry_point(point) -> None:
    """One entry point's engine, or a RuntimeWarning naming it (its package may be broken)."""
    where = f"entry point {point.name!r} ({point.value}) of the {ENTRY_POINT_GROUP} group"
    if point.name in BUILTIN or point.name in _added:
        warnings.warn(f"{where}: engine {point.name!r} is already registered; skipped",
                      RuntimeWarning, stacklevel=4)
        return
    try:
        engine = point.load()
        if isinstance(engine, type):
            engine = engine()
        _added[point.name] = _checked(point.name, engine)
    except Exception as exc:
        warnings.warn(f"{where} could not be loaded, engine skipped: {type(exc).__name__}: {exc}",
                      RuntimeWarning, stacklevel=4)


def option_owners(option: str) -> list[tuple[str, Option]]:
    """(engine name, its Option) of every engine that has ``option`` (a keyword name)."""
    return [(n, o) for n in names() for o in get(n).options if o.name == option]


def resolve_options(engine_name: str, options: dict) -> dict:
    """``options`` (the keywords given) checked against the engine's declared ones and
    completed with their defaults. An option the engine lacks is refused naming it and the
    engine (in the words of the engine that has it, where one declares them)."""
    engine = get(engine_name)
    declared = {o.name: o for o in engine.options}
    for key in options:
        if key not in declared:
            raise ParameterError(_elsewhere(key, engine_name, tuple(declared)))
    return {name: o.check(options[name]) if name in options else o.default
            for name, o in declared.items()}


def _elsewhere(key: str, engine_name: str, own: tuple) -> str:
    owners = option_owners(key)
    for _, o in owners:
        if o.elsewhere:
            return o.elsewhere.format(engine=engine_name)
    if owners:
        where = " or ".join(repr(n) for n, _ in owners)
        return (f"{key}= is an option of engine {where}; engine {engine_name!r} has none "
                f"(its options: {', '.join(own) or 'none'})")
    return (f"{key}= is not an option of engine {engine_name!r} (its options: "
            f"{', '.join(own) or 'none'})")
