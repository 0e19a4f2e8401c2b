"""Gymnasium environments; importing this package registers ``MotorSuspension-v0``.

envs.motor_suspension holds the env, envs.evaluation the evaluation service it wraps (the
conditions as a Scenario template, evaluate, the Table 1 baselines), envs.objective the
objective and constraints.
"""
from .evaluation import (Conditions, DesignConditions, Evaluation, evaluate, evaluate_over_speeds,
                         make_objective, on_bound)
from .motor_suspension import MotorSuspensionEnv, register
from .objective import Objective

register()

__all__ = ["MotorSuspensionEnv", "evaluate", "evaluate_over_speeds", "Conditions",
           "DesignConditions", "Evaluation", "Objective", "make_objective", "on_bound"]
