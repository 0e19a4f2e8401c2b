"""The semi-active hanger dampers on the Exudyn engine: a Newmark stepper's run replayed.

``replay(stepper)`` solves the stepper's scenario on the Exudyn engine (native items, exact
kinematics: each hanger damper is its own ``ObjectConnectorCartesianSpringDamper``) with every
hanger connector's damping set, before each step, to the coefficient the stepper applied over
that step (``NewmarkStepper.damping_history``: commands, lag and all), through
``mbs.SetObjectParameter`` in a pre-step function wrapped around the engine's own. It returns
the Exudyn run's Result over the stepper's steps so far: a cross-check of the control env's
physics on the other engine, with the same coefficient sequence. It is not an interactive env:
the coefficients must be known before the solve.
"""
from __future__ import annotations

import numpy as np

from ...util.errors import ParameterError
from ..newmark_stepper import HANGERS


def replay(stepper, newton: str = "exudyn"):
    """The Exudyn run of ``stepper.scenario`` up to the step the stepper reached, with its
    hanger dampers' coefficients step by step (see the module)."""
    from . import ExudynSystem
    if stepper.n < 1:
        raise ParameterError("replay: the stepper has not advanced yet")
    if np.any(stepper.force_history() != 0.0):
        raise ParameterError("replay: active hanger forces are not replayed (semi-active only)")
    sc = stepper.scenario.replace(duration=stepper.n * stepper.dt)
    from ...physics.scenario import build
    from ...util.blas import single_thread
    with single_thread():
        model = build(sc)
    system = ExudynSystem(model, "exact")
    mbs = system.mbs
    names = [f"motor{i}_K{h[1:]}" for i, h in HANGERS]
    objects = [system.items[n] for n in names]
    system.declare_varied(names, "damping", "the replayed semi-active damper coefficients")
    c_hist = stepper.damping_history()
    inner = system._pre_step
    step_of = system.build.step_of

    def pre_step(mbs_, t):
        k = step_of(t)
        for obj, c in zip(objects, c_hist[k]):
            mbs_.SetObjectParameter(obj, "damping", [0.0, float(c), 0.0])
        return inner(mbs_, t)

    mbs.SetPreStepUserFunction(pre_step)
    return system.solve(newton=newton, progress=False)
