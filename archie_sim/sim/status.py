"""`SimStatus`: what happened when a plan was executed in the simulation."""

from __future__ import annotations

import enum

__all__ = ["SimStatus"]


class SimStatus(str, enum.Enum):
    """Outcome of one simulated run (the ``sim_status`` column). The string values are the
    outward contract; the order is that of the OMPL database's enum."""

    REACHED = "reached"
    CONTACT = "contact"  # the robot touched an obstacle at some tick (even if it reached the goal)
    TIMEOUT = "timeout"  # simulated time ran out, or the robot was stuck
    SKIPPED = "skipped"  # no simulation asked, or nothing to follow
    ERROR = "error"  # the simulation failed; the message is kept

    def __str__(self) -> str:
        return self.value
