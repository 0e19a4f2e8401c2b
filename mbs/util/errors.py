"""Exceptions raised by the package, so callers can tell bad input from a failed solve."""


class ParameterError(ValueError):
    """An input value (physical parameter or run setting) is missing, unknown or out of range.

    The message always names the parameter and the allowed range.
    """


class SolverError(RuntimeError):
    """The time integration could not continue.

    ``time_reached`` is the simulated time (s) of the last completed step.
    """

    def __init__(self, message: str, time_reached: float):
        super().__init__(f"{message} (simulated time reached: {time_reached:.6f} s)")
        self.time_reached = time_reached
