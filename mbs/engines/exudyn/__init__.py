"""Exudyn engine: the coupled vehicle-track model as a native Exudyn multibody system.

    from mbs import Scenario
    from mbs.engines.exudyn import build_system
    system = build_system(Scenario(duration=1.0))
    system.items["carbody"]          # Exudyn object index of the car body
    res = system.solve()             # or solve(newton="exudyn"): Exudyn's own Newton
    system.mbs.SolveDynamic(system.settings); res = system.result()    # the same, Exudyn's way

Modules: ``items`` (the named Exudyn items: rigid bodies, spring-dampers, loads, the track
substructure and the wheel-rail contact), ``newton`` (the contact force and Jacobian, the
accelerated Newton update and the per-step recorder: numba kernels), ``system`` (ExudynSystem: sensors, solution file, solver loop).
docs/exudyn.md has the item table, the sign conventions and the two Newton paths.
"""
from __future__ import annotations

from ...util.errors import ParameterError

REQUIRED_EXUDYN = (1, 13)   # s.linearSolver, s.solution.file and exu.config (absent on 1.9, 1.11)


def _exudyn():
    """Import exudyn, checking its version."""
    try:
        import exudyn as exu
    except ImportError as exc:      # pragma: no cover - exudyn is a dependency
        raise ImportError("the exudyn engine needs the 'exudyn' package "
                          f">= {'.'.join(map(str, REQUIRED_EXUDYN))} (pip install exudyn)") from exc
    version = installed_version(exu)
    if _parse(version) < REQUIRED_EXUDYN:
        raise ImportError(f"the exudyn engine needs exudyn >= {'.'.join(map(str, REQUIRED_EXUDYN))}, "
                          f"installed: {version} (pip install -U exudyn)")
    return exu


def installed_version(exu) -> str:
    try:
        from importlib.metadata import version
        return version("exudyn")
    except Exception:
        return str(getattr(exu, "__version__", "0"))


def _parse(version: str) -> tuple:
    parts = []
    for piece in version.split(".")[:2]:
        digits = "".join(ch for ch in piece if ch.isdigit())
        parts.append(int(digits) if digits else 0)
    return tuple(parts)


_exudyn()

from .system import (ABSOLUTE_TOLERANCE, CONTACT_OPTIONS, KINEMATICS, NEWTON_OPTIONS, AcceleratedNewtonUnavailable,  # noqa: E402
                     ExudynSystem, newton_path, residual_resolution)


def build_system(scenario, kinematics: str = "exact", contact: str = "object") -> ExudynSystem:
    """The Exudyn model of a Scenario (mbs.physics.scenario.Scenario), ready to extend and to
    solve by ``system.solve()`` or Exudyn's ``SolveDynamic(system.settings)``.

    kinematics: "exact" (default: native Cartesian spring-dampers between the attachment markers
    of the geometrically exact rigid bodies) or "small-angle" (the other engines' kinematics:
    the suspension as one spring-damper object over the bodies' coordinates); contact: "object"
    (default: one generic object, the accelerated Newton path) or "connector" (Exudyn
    connectors with Force sensors, Exudyn's own Newton); docs/exudyn.md."""
    from ...physics.scenario import build
    return ExudynSystem(build(scenario), kinematics, contact)


def solve(model, progress: bool = True, newton: str | None = None, solution_file=None,
          sensors_dir=None, kinematics: str = "exact", contact: str = "object"):
    """Integrate a CoupledModel in Exudyn. Returns (q, qd, qdd, P, zr) like the Newmark engine.
    newton None: the contact's own path (newton_path)."""
    newton = newton_path(newton, contact)
    system = ExudynSystem(model, kinematics, contact)
    try:
        if sensors_dir is not None:
            system.add_output_sensors(sensors_dir)
        return system.run(newton, progress, solution_file)
    finally:
        system.release()


from ..protocol import EngineBase, Option, Refusal, wants_progress  # noqa: E402


# the rubber hangers' Maxwell ladders (internal variables) are not built in Exudyn yet
_NO_RUBBER = ("the exudyn engine has the viscous hangers only: {names} hysteretic (rubber hangers "
              "as fitted Maxwell ladders) runs on --engine newmark, or exactly on --engine spectral")


class ExudynEngine(EngineBase):
    """The registry's Exudyn engine (mbs.engines.protocol.Engine): its Newton path, its
    suspension elements, and two outputs Exudyn writes itself (sensor files, solution file)."""
    name = "exudyn"
    options = (
        # default None: the contact's own path (accelerated for the contact object, Exudyn's
        # Newton for the connectors, which the accelerated update cannot treat)
        Option("newton", None, NEWTON_OPTIONS, cli="--newton",
               help="exudyn engine only: its Newton path, 'accelerated' (default: the contact "
                    "solved exactly in each update) or 'exudyn' (Exudyn's own modified Newton "
                    "with the analytic contact Jacobian, ~14x the CPU on the ballasted track; "
                    "the default and only path with --contact connector)",
               elsewhere="newton= selects the exudyn engine's Newton path; engine {engine!r} "
                         "has none"),
        Option("kinematics", "exact", KINEMATICS, cli="--kinematics",
               help="exudyn engine only: its suspension elements, 'exact' (default: native "
                    "Cartesian spring-dampers between the attachment points) or 'small-angle' "
                    "(the model's kinematics, as the other engines)",
               elsewhere="kinematics= selects the exudyn engine's suspension elements; engine "
                         "{engine!r} has the model's small-angle kinematics only"),
        Option("contact", "object", CONTACT_OPTIONS, cli="--contact",
               help="exudyn engine only: the wheel-rail contact, 'object' (default: one generic "
                    "object over the rail modes and the wheels) or 'connector' (Exudyn "
                    "connectors tied to the rail modes by a coordinate constraint, each wheel's "
                    "Hertz spring with a Force sensor; flexible track only, Exudyn's Newton, "
                    "30-50x the default path's CPU, docs/exudyn.md)",
               elsewhere="contact= selects the exudyn engine's contact items; engine {engine!r} "
                         "has the model's contact law only"),
        Option("sensors_dir", cli="--exudyn-sensors", metavar="DIR", output="folder",
               help="exudyn engine only: write Exudyn sensors (car body, frame and motor "
                    "accelerations, wheel-rail forces) to DIR/<sensor>.txt"),
        Option("solution_file", cli="--exudyn-solution", metavar="FILE", output="file",
               help="exudyn engine only: write Exudyn's solution file (coordinates every "
                    "1 ms; opens in exudyn's SolutionViewer)"),
    )

    refusals = (Refusal(("mount_model",), _NO_RUBBER),)

    def run(self, scenario, progress: bool | None = None, newton: str | None = None,
            kinematics: str = "exact", contact: str = "object", sensors_dir: str | None = None,
            solution_file: str | None = None):
        """The Result of ``scenario``; sensors_dir (a folder) and solution_file (a path): what
        ExudynSystem.solve writes there. newton None: the contact's own path."""
        import time

        if scenario.mount_model != "viscous":
            raise ParameterError("mount_model=" + repr(scenario.mount_model) + ": "
                                 + _NO_RUBBER.format(names="mount_model"))
        newton = newton_path(newton, contact)      # refused before the model is built

        from ...analysis.results import make_result
        from ...physics.scenario import build
        start = time.perf_counter()
        model = build(scenario)
        histories = solve(model, progress=wants_progress(progress, scenario), newton=newton,
                          solution_file=solution_file, sensors_dir=sensors_dir,
                          kinematics=kinematics, contact=contact)
        res = make_result(model, self.name, *histories, start)
        res.inputs.update(kinematics=kinematics, contact=contact, newton=newton)
        return res


ENGINE = ExudynEngine()

__all__ = ["ENGINE", "ExudynEngine", "build_system", "solve", "ExudynSystem", "NEWTON_OPTIONS", "KINEMATICS", "REQUIRED_EXUDYN",
           "AcceleratedNewtonUnavailable", "ABSOLUTE_TOLERANCE", "residual_resolution"]
