"""Header height controllers."""

from hhc.controllers.pid import PI_EQ30, PI_EQ31, PID

__all__ = ["PID", "PI_EQ30", "PI_EQ31"]
