"""`archie-sim check RESULTS --baseline BASELINE`: the path-quality regression gate.

Exit 0 when nothing got worse, 1 on a regression (or a row missing from RESULTS), 2 on bad
input. RESULTS and BASELINE are results.csv files or folders holding one.
"""

from __future__ import annotations

from pathlib import Path

from archie_sim.cli._args import positive_float


def _non_negative(text: str) -> float:
    import argparse

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "check",
        help="compare results with a baseline; exit 1 when a path got worse",
        description="Compare RESULTS with BASELINE per (scenario, planner). Fails (exit 1) when a "
        "status got worse, a path started to collide or to touch in simulation, the ratio rose "
        "beyond the tolerance, a solved row lacks a value, a row is missing, or (with --time-factor) "
        "a planner's median planning time grew. Ratios are recomputed from the lengths and collisions "
        "from the clearance; two rows for one scenario and planner are refused (exit 2).",
    )
    parser.add_argument("results", type=Path, metavar="RESULTS", help="results.csv or a sweep folder")
    parser.add_argument(
        "--baseline",
        type=Path,
        required=True,
        metavar="BASELINE",
        help="baseline results.csv or folder (e.g. reports/baseline)",
    )
    parser.add_argument(
        "--ratio-tol",
        type=_non_negative,
        default=0.01,
        metavar="X",
        help="allowed relative rise of the ratio (default 0.01 = 1 %%)",
    )
    parser.add_argument(
        "--time-factor",
        type=positive_float,
        default=None,
        metavar="F",
        help="fail a planner whose median over its rows of (new / baseline planning time) exceeds F "
        "(and whose median rise exceeds 1 ms)",
    )
    parser.add_argument("--junit", type=Path, default=None, metavar="FILE", help="write JUnit XML here")
    parser.add_argument("--all", action="store_true", help="list every row, not only changed ones")
    parser.set_defaults(func=run)


def run(args) -> int:
    from archie_sim.gate import compare, format_report, junit_xml
    from archie_sim.results import read_results

    baseline = read_results(args.baseline)
    results = read_results(args.results)
    outcome = compare(
        baseline,
        results,
        ratio_tol=args.ratio_tol,
        time_factor=args.time_factor,
        names=(str(args.baseline), str(args.results)),
    )
    print(format_report(outcome, show_all=args.all))
    if args.junit:
        args.junit.parent.mkdir(parents=True, exist_ok=True)
        args.junit.write_text(junit_xml(outcome))
    return 1 if outcome.failed else 0
