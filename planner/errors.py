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


def suggest(name: object, known, otherwise: str = "") -> str:
    """The "did you mean" hint for an unknown `name`: ``"; did you mean 'X'?"`` with the closest
    of `known`, or `otherwise` when none is close (names over 100 characters are not compared)."""
    import difflib

    text = str(name)
    close = difflib.get_close_matches(text, [str(k) for k in known], n=1) if len(text) <= 100 else []
    return f"; did you mean '{close[0]}'?" if close else otherwise
