"""`archie-sim check` (placeholder until implemented)."""


def register(subparsers) -> None:
    pass
