"""Gymnasium environments; importing this package registers ``MotorSuspension-v0``."""
from .motor_suspension import (MotorSuspensionEnv, evaluate, evaluate_over_speeds, DesignConditions,
                               Evaluation, make_objective, on_bound, register)
from .objective import Objective
from .motor_suspension_control import MotorSuspensionControlEnv
from .motor_suspension_control import register as _register_control

register()
_register_control()

__all__ = ["MotorSuspensionEnv", "evaluate", "evaluate_over_speeds", "DesignConditions", "Evaluation",
           "Objective", "make_objective", "on_bound", "MotorSuspensionControlEnv"]
