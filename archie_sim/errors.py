"""archie_sim's exceptions, below `planner.errors.ArchieError`."""

from planner.errors import ArchieError, PlannerError, ProblemError, suggest


class ScenarioError(ArchieError):
    """A scenario file that cannot be read or validated; the message names file and field.

    `problems` holds every problem found, one line ``FILE: FIELD: what`` each, in file order;
    the message is the first of them."""

    def __init__(self, message: str, problems=()):
        super().__init__(message)
        self.problems: tuple[str, ...] = tuple(problems) or (message,)


class SimError(ArchieError):
    """The simulation could not be set up (missing or broken URDF, bad follower mode, ...)."""


class ResultsError(ArchieError):
    """A results file or baseline that cannot be read."""


__all__ = ["ArchieError", "PlannerError", "ProblemError", "ScenarioError", "SimError", "ResultsError", "suggest"]
