"""File-name-safe labels: what a scenario or planner name becomes in a sweep folder's files."""

import re

_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")


def safe_name(text: str) -> str:
    """A file-name-safe form of a scenario or planner label (``a:b=1`` -> ``a_b_1``)."""
    return _UNSAFE.sub("_", text).strip("_") or "_"
