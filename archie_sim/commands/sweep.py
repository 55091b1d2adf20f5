"""`archie-sim sweep` (placeholder until implemented)."""


def register(subparsers) -> None:
    pass
