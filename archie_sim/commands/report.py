"""`archie-sim report` (placeholder until implemented)."""


def register(subparsers) -> None:
    pass
