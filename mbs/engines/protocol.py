"""What an engine is: its name, its run options and their checks, the inputs it refuses, and one
``run(scenario, progress=None, **options) -> Result``.

An engine is any object with the attributes of ``Engine`` (a ``typing.Protocol``: subclassing
is not needed); ``EngineBase`` gives the defaults. The registry (``mbs.engines.registry``) holds
them by name, and ``mbs.simulation.simulate`` runs them: it applies the memory check (to
``time_domain`` engines), the compile notice and the single BLAS thread around ``run``, so an
engine's ``run`` does only the solving. This module imports nothing heavy: the command line
reads the declarations (its ``--newton``, ``--exudyn-sensors``, ...) of every engine.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from ..util.errors import ParameterError


@dataclass(frozen=True)
class Option:
    """A run option of an engine: a keyword of its ``run`` and of ``mbs.simulate``.

    ``choices``: the values allowed (None: any, the engine checks it); ``default``: the value
    when it is not given. ``cli``: its command-line option of ``mbs simulate`` (None: Python
    only), with ``metavar`` and ``help``. ``output``: "file" or "folder" for a path the run
    writes (the command line checks it can be written before the run, and reports it written).
    ``elsewhere``: the refusal when the option is given to an engine that lacks it, with
    ``{engine}`` for that engine's name (None: a generic one naming the option's engines)."""
    name: str
    default: Any = None
    choices: tuple | None = None
    cli: str | None = None
    metavar: str | None = None
    help: str = ""
    output: str | None = None
    elsewhere: str | None = None

    def check(self, value):
        """``value`` if allowed, else ParameterError naming the option and its allowed values."""
        if self.choices is not None and value not in self.choices:
            raise ParameterError(f"{self.name} must be one of {self.choices}, got {value!r}")
        return value


@dataclass(frozen=True)
class Refusal:
    """Inputs of a run that an engine cannot represent, refused where it is known that they were
    given (the command line: a Scenario field at its default cannot be told from one given).

    ``inputs``: Scenario field names, or "output" (a time-history file); ``why``: the reason,
    in the command line's words, with ``{names}`` for the options as the message spells them."""
    inputs: tuple[str, ...]
    why: str


@runtime_checkable
class Engine(Protocol):
    """The engine protocol. ``seed_free``: its result does not depend on Scenario.seed (caches
    keyed on the seed keep one entry for all seeds); ``time_domain``: it keeps time histories
    (the memory check applies, the Result has histories)."""
    name: str
    options: tuple[Option, ...]
    refusals: tuple[Refusal, ...]
    seed_free: bool
    time_domain: bool

    def run(self, scenario, progress: bool | None = None, **options):
        """Solve ``scenario`` (mbs.physics.scenario.Scenario) with ``options`` already checked
        and completed with their defaults; returns its Result. ``progress``: show a progress bar
        (mbs.simulate passes a bool)."""
        ...


def wants_progress(progress: bool | None, scenario) -> bool:
    """``progress`` as given, or for None: a bar for runs of PROGRESS_MIN_STEPS steps or more."""
    if progress is None:
        from ..util.progress import PROGRESS_MIN_STEPS
        return scenario.steps >= PROGRESS_MIN_STEPS
    return bool(progress)


class EngineBase:
    """Defaults for an engine class: no options, no refusals, a seed-dependent time-domain
    engine. Subclasses set ``name`` and write ``run``."""
    name: str = ""
    options: tuple[Option, ...] = ()
    refusals: tuple[Refusal, ...] = ()
    seed_free: bool = False
    time_domain: bool = True

    def run(self, scenario, progress: bool | None = None, **options):   # pragma: no cover
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"<mbs engine {self.name!r}>"
