"""Study 1: the constrained optimum per design space at one speed (CMA-ES), against Table 1 and
the rubber-damped Table 1, and the viscous optimum of the motor objective alone. The evaluator
carries the hangers' mount model (common.Evaluator), so the same searches run with the rubber
as the viscous stand-in (the study) or hysteretic (studies.tradeoffs.rubber)."""
from __future__ import annotations

import numpy as np

from envs.objective import Objective
from mbs.physics import mounts
from studies.tradeoffs.common import Evaluator, Space, cma_optimum, describe, table1_row
from studies.tradeoffs.schema import Baselines, DesignResult


def baselines(ev: Evaluator, obj: Objective) -> Baselines:
    """Table 1 and the rubber-damped Table 1 (Table 1's stiffness, eta = 0.1) under ev."""
    el = Space("elastomer")
    rub = np.array([[mounts.rubber_baseline(ev.p)[v] for v in el.vars]])
    return Baselines(table1=describe(ev, Space("viscous"), table1_row(ev.p), obj),
                     rubber=describe(ev, el, rub, obj))


def constrained_optimum(ev: Evaluator, space: Space, constrained: Objective, budget: int,
                        seed: int) -> DesignResult:
    """The recommended design of ``space`` under ev: the constrained optimum by a CMA-ES search
    of ``budget`` evaluations from the space's start."""
    return cma_optimum(ev, space, constrained, budget, seed)


def optima(ev: Evaluator, spaces: dict, constrained: Objective, motor_only: Objective, budget: int,
           seed: int) -> tuple[dict[str, DesignResult], DesignResult]:
    """({mount: the constrained optimum}, the viscous motor-only optimum) under ev, each a
    CMA-ES search of ``budget`` evaluations."""
    rec = {m: constrained_optimum(ev, space, constrained, budget, seed) for m, space in spaces.items()}
    return rec, cma_optimum(ev, spaces["viscous"], motor_only, budget, seed)
