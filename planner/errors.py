"""The exception hierarchy shared by `planner` and `archie_sim`.

Every error a user can cause (a bad file, an unknown planner, a bad parameter) is an
`ArchieError`; the CLI turns it into one line on stderr and exit code 2. Anything else that
escapes is a bug.
"""


class ArchieError(Exception):
    """Base of every error archie-sim raises on purpose."""


class PlannerError(ArchieError):
    """Unknown planner name, unknown or invalid planner parameter, or a planner dependency
    that is not installed."""


class ProblemError(ArchieError):
    """A planning problem whose arrays have the wrong shape or non-finite values."""
