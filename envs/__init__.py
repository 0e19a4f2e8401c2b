"""Gymnasium environments; importing this package registers ``MotorSuspension-v0``."""
from .motor_suspension import MotorSuspensionEnv, evaluate, DesignConditions, Evaluation, register

register()

__all__ = ["MotorSuspensionEnv", "evaluate", "DesignConditions", "Evaluation"]
