"""Gymnasium environments; importing this package registers ``MotorSuspension-v0`` and
``MotorSuspensionControl-v0``.

envs.motor_suspension holds the design-search env, envs.evaluation the evaluation service it
wraps (the conditions as a Scenario template, evaluate, the Table 1 baselines), envs.objective
the objective and constraints; envs.motor_suspension_control the per-step control env of the
hanger dampers (its vector env, the registered vector entry point, in
envs.motor_suspension_control_vec; envs.sb3_adapter wraps it for stable-baselines3),
envs.controllers its classical controllers (envs.motor_lqr the clipped LQR's design model).
"""
from .evaluation import (Conditions, DesignConditions, Evaluation, base_design, evaluate,
                         evaluate_over_speeds, make_objective, on_bound)
from .motor_suspension import MotorSuspensionEnv, register
from .objective import Objective
from .motor_suspension_control import MotorSuspensionControlEnv
from .motor_suspension_control import register as _register_control

register()
_register_control()

__all__ = ["MotorSuspensionEnv", "evaluate", "evaluate_over_speeds", "base_design", "Conditions",
           "DesignConditions", "Evaluation", "Objective", "make_objective", "on_bound",
           "MotorSuspensionControlEnv"]
