"""The `archie-sim` command line: a thin argparse layer that returns exit codes.

Each subcommand lives in its own module under `archie_sim.cli` with two functions:
``register(subparsers)`` (adds its parser and sets ``func``) and the ``func(args) -> int`` it
points to. Modules import heavy libraries (pybullet, matplotlib, pandas) inside their
functions, so ``archie-sim --help`` stays fast.

Exit codes: 0 success; 1 a check found a regression; 2 bad input or usage (one line on
stderr naming the file and the field, never a traceback); 130 interrupted (Ctrl-C); 143
terminated (SIGTERM). Both stop a sweep's worker processes before exiting (what was written
stays: ``--resume`` goes on from it).
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading

from archie_sim import __version__
from planner.errors import ArchieError

COMMANDS = (
    "archie_sim.cli.plan",
    "archie_sim.cli.validate",
    "archie_sim.cli.generate",
    "archie_sim.cli.sweep",
    "archie_sim.cli.report",
    "archie_sim.cli.check",
    "archie_sim.cli.import_ompl",
    "archie_sim.cli.export_ompl_db",
    "archie_sim.cli.run",
)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # usage errors: exit code 2, one line
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="archie-sim", description="Evaluate Archie's obstacle-avoidance planners.")
    parser.add_argument("--version", action="version", version=f"archie-sim {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(name).register(subparsers)
    return parser


class Terminated(BaseException):
    """SIGTERM arrived: unwinds the command like Ctrl-C (every ``finally`` runs: a sweep's
    pool kills its busy workers instead of leaving them running as orphans)."""


def _terminate(signum, frame) -> None:
    raise Terminated()


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return int(args.func(args) or 0)
    except Terminated:
        print(f"archie-sim {args.command}: terminated", file=sys.stderr)
        return 143
    except ArchieError as exc:
        print(f"archie-sim {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"archie-sim {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
