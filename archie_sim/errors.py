"""archie_sim's exceptions, below `planner.errors.ArchieError`."""

from planner.errors import ArchieError, PlannerError, ProblemError


class ScenarioError(ArchieError):
    """A scenario file that cannot be read or validated; the message names file and field."""


class SimError(ArchieError):
    """The simulation could not be set up (missing or broken URDF, bad follower mode, ...)."""


class ResultsError(ArchieError):
    """A results file or baseline that cannot be read."""


__all__ = ["ArchieError", "PlannerError", "ProblemError", "ScenarioError", "SimError", "ResultsError"]
