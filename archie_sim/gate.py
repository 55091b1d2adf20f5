"""The regression gate: compare new results with a baseline, per (scenario, planner).

A row FAILS when, against its baseline row:

- its status got worse: the baseline solved and the new run did not, or the new run is an
  ``error`` where the baseline was not;
- its path started to collide (``collides`` false -> true);
- it started to touch in simulation (contact where the baseline, simulated, had none);
- its ratio to the optimum rose by more than `ratio_tol` (relative: 0.01 = 1 %);
- it is solved but lacks a value a solved row has (path length, clearance, or the ratio
  where the baseline had one): a missing value is never a pass;
- it is missing from the new results.

Values are not taken on trust: both rows' ratios are recomputed from ``path_length_m /
optimal_length_m`` where both lengths are given, ``collides`` is true whenever
``min_clearance_m < -TOL``, and NaN counts as missing. Either input holding two rows of one
(scenario, planner) is refused (`GateInputError`), since one of them would hide the other.

Planning time is gated per planner, not per row: with `time_factor`, a planner FAILS when the
median over its rows of (new / baseline median planning time) exceeds `time_factor` and the
median rise exceeds `time_floor_ms` milliseconds. One row's time is noise (a run on a busy
machine); a median over many rows moves only when the planner got slower. A single row past
the factor does not fail (its factor is in the table's ``plan ms`` column).

New rows (not in the baseline) are reported and do not fail. Planning time is always
reported. Pure logic: no printing, no files (see `archie_sim.cli.check`).
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from collections.abc import Iterable
from dataclasses import dataclass
from xml.etree import ElementTree as ET

from archie_sim.errors import ResultsError
from archie_sim.results import RunResult
from archie_sim.tables import text_table
from planner.problem import TOL, PlanStatus

DEFAULT_RATIO_TOL = 0.01
DEFAULT_TIME_FLOOR_MS = 1.0


@dataclass(frozen=True)
class RowCheck:
    """The verdict for one (scenario, planner): `verdict` is ``fail``, ``ok``, ``new`` or
    ``missing`` (missing fails too); `reasons` say why it fails, `notes` what else changed."""

    scenario: str
    planner: str
    verdict: str
    reasons: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    base: RunResult | None = None
    new: RunResult | None = None

    @property
    def failed(self) -> bool:
        return self.verdict in ("fail", "missing")

    @property
    def changed(self) -> bool:
        return self.verdict != "ok" or bool(self.notes)

    @property
    def time_factor(self) -> float | None:
        if self.base is None or self.new is None:
            return None
        a, b = self.base.plan_ms_median, self.new.plan_ms_median
        if a is None or b is None or a <= 0:
            return None
        return b / a


class GateInputError(ResultsError):
    """An input the gate cannot judge fairly (two rows for one scenario and planner)."""


@dataclass(frozen=True)
class PlannerTime:
    """The time gate of one planner: over its `rows` compared rows with a planning time in
    both, the median of the per-row factors (new / baseline) and of the rises (ms)."""

    planner: str
    rows: int
    median_factor: float
    median_rise_ms: float
    failed: bool


@dataclass(frozen=True)
class GateResult:
    rows: tuple[RowCheck, ...]
    ratio_tol: float
    time_factor: float | None
    planner_times: tuple[PlannerTime, ...] = ()

    @property
    def failed(self) -> bool:
        return any(r.failed for r in self.rows) or any(t.failed for t in self.planner_times)

    @property
    def slower(self) -> list[PlannerTime]:
        return [t for t in self.planner_times if t.failed]

    def count(self, verdict: str) -> int:
        return sum(r.verdict == verdict for r in self.rows)

    @property
    def failures(self) -> list[RowCheck]:
        return [r for r in self.rows if r.failed]


def _fmt(value, digits=4) -> str:
    if value is None:
        return "-"
    if isinstance(value, float) and math.isinf(value):
        return "inf"
    return f"{value:.{digits}f}"


def _finite(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else value


def recomputed(row: RunResult) -> tuple[RunResult, list[str]]:
    """`row` with what can be recomputed recomputed (ratio from the lengths, collides from
    the clearance) and NaN read as missing, and notes on what was corrected."""
    notes = []
    length, optimum = _finite(row.path_length_m), row.optimal_length_m
    optimum = None if optimum is None or math.isnan(optimum) else optimum
    clearance = None if row.min_clearance_m is None or math.isnan(row.min_clearance_m) else row.min_clearance_m
    ratio = None if row.ratio is None or math.isnan(row.ratio) else row.ratio
    if length is not None and optimum is not None and math.isfinite(optimum) and optimum > 0:
        exact = length / optimum
        if ratio is not None and not math.isclose(ratio, exact, rel_tol=1e-6):
            notes.append(f"stored ratio {_fmt(ratio)} is not path/optimum {_fmt(exact)}: using the latter")
        ratio = exact
    collides = row.collides or (clearance is not None and clearance < -TOL)
    if collides and not row.collides:
        notes.append(f"collides: min clearance {_fmt(clearance)} m < 0 (stored collides: false)")
    fixed = dataclasses.replace(
        row, path_length_m=length, optimal_length_m=optimum, ratio=ratio, min_clearance_m=clearance, collides=collides
    )
    return fixed, notes


def _missing_on_solved(base: RunResult, new: RunResult) -> list[str]:
    """The values a solved new row (as stored: NaN is missing) lacks: its path length, its
    clearance, and its ratio where it names an optimum or the baseline had a ratio."""
    if not new.solved:
        return []

    def absent(value) -> bool:
        return value is None or (isinstance(value, float) and math.isnan(value))

    lacking = [name for name in ("path_length_m", "min_clearance_m") if absent(getattr(new, name))]
    if absent(new.ratio) and not (base.ratio is None and absent(new.optimal_length_m)):
        lacking.append("ratio")
    return [f"solved but no {name}" for name in lacking]


def check_row(
    base: RunResult,
    new: RunResult,
    ratio_tol: float = DEFAULT_RATIO_TOL,
    time_factor: float | None = None,
    time_floor_ms: float = DEFAULT_TIME_FLOOR_MS,
) -> RowCheck:
    """The verdict of one row. Planning time is not judged per row (`compare` gates it per
    planner); `time_factor` and `time_floor_ms` are accepted for callers of old."""
    base, base_notes = recomputed(base)
    reasons: list[str] = _missing_on_solved(base, new)
    new, notes = recomputed(new)
    notes = [f"baseline: {n}" for n in base_notes] + notes
    if base.status != new.status:
        error = PlanStatus.ERROR
        worse = (base.solved and not new.solved) or (new.status is error and base.status is not error)
        (reasons if worse else notes).append(
            f"status {base.status} -> {new.status}" + (f" ({new.error})" if new.error and worse else "")
        )
    if new.collides and not base.collides:
        reasons.append(f"path now collides (min clearance {_fmt(new.min_clearance_m)} m)")
    elif base.collides and not new.collides:
        notes.append("path no longer collides")
    base_simulated = base.simulated
    new_simulated = new.simulated
    if new.sim_touched and not base.sim_touched:
        if base_simulated:
            reasons.append(f"touches in simulation ({new.sim_contacts} contact ticks, sim {new.sim_status})")
        else:
            notes.append("touches in simulation (baseline not simulated)")
    elif base.sim_touched and new_simulated and not new.sim_touched:
        notes.append("no longer touches in simulation")
    if base.ratio is not None and new.ratio is not None:
        if new.ratio > base.ratio * (1 + ratio_tol):
            reasons.append(
                f"ratio {_fmt(base.ratio)} -> {_fmt(new.ratio)} "
                f"(+{100 * (new.ratio / base.ratio - 1):.2f} %, tolerance {100 * ratio_tol:g} %)"
            )
        elif new.ratio < base.ratio * (1 - ratio_tol):
            notes.append(f"ratio improved {_fmt(base.ratio)} -> {_fmt(new.ratio)}")
    elif base.ratio is None and new.ratio is not None and new.solved and base.solved:
        notes.append("ratio now available (optimum found)")
    return RowCheck(base.scenario, base.planner, "fail" if reasons else "ok", tuple(reasons), tuple(notes), base, new)


def compare(
    baseline: Iterable[RunResult],
    results: Iterable[RunResult],
    ratio_tol: float = DEFAULT_RATIO_TOL,
    time_factor: float | None = None,
    time_floor_ms: float = DEFAULT_TIME_FLOOR_MS,
    names: tuple[str, str] = ("baseline", "results"),
) -> GateResult:
    """Check every baseline row against the new results (rows keyed by (scenario, planner);
    a key given twice in either input raises `GateInputError`). Order: the baseline's, then
    new rows. `names` name the two inputs in messages (e.g. their files)."""
    base = _by_key(baseline, names[0])
    new = _by_key(results, names[1])
    rows: list[RowCheck] = []
    for key, b in base.items():
        n = new.get(key)
        if n is None:
            rows.append(RowCheck(*key, "missing", ("missing from the new results",), base=b))
        else:
            rows.append(check_row(b, n, ratio_tol, time_factor, time_floor_ms))
    for key, n in new.items():
        if key not in base:
            rows.append(RowCheck(*key, "new", notes=("not in the baseline",), new=n))
    return GateResult(tuple(rows), ratio_tol, time_factor, _planner_times(rows, time_factor, time_floor_ms))


def _by_key(rows: Iterable[RunResult], what: str) -> dict[tuple[str, str], RunResult]:
    found: dict[tuple[str, str], RunResult] = {}
    first: dict[tuple[str, str], int] = {}
    for line, row in enumerate(rows, start=2):  # line numbers as in a results.csv
        if row.key in found:
            raise GateInputError(
                f"{what}: rows {first[row.key]} and {line}: two rows for scenario "
                f"'{row.scenario}', planner '{row.planner}' (one would hide the other)"
            )
        found[row.key] = row
        first[row.key] = line
    return found


def _planner_times(rows: Iterable[RowCheck], time_factor: float | None, floor_ms: float) -> tuple[PlannerTime, ...]:
    """Per planner, the medians of the time factors and rises of the compared rows."""
    factors: dict[str, list[float]] = {}
    rises: dict[str, list[float]] = {}
    for r in rows:
        factor = r.time_factor
        if factor is None:
            continue
        factors.setdefault(r.planner, []).append(factor)
        rises.setdefault(r.planner, []).append(r.new.plan_ms_median - r.base.plan_ms_median)
    out = []
    for planner, values in factors.items():
        median_factor = statistics.median(values)
        median_rise = statistics.median(rises[planner])
        failed = time_factor is not None and median_factor > time_factor and median_rise > floor_ms
        out.append(PlannerTime(planner, len(values), median_factor, median_rise, failed))
    return tuple(out)


def format_report(result: GateResult, show_all: bool = False) -> str:
    """A table of the rows that failed or changed (every row with `show_all`), then totals."""
    shown = [r for r in result.rows if show_all or (r.changed and r.verdict != "new")]
    new_by_planner: dict[str, int] = {}
    for r in result.rows:
        if r.verdict == "new" and not show_all:
            new_by_planner[r.planner] = new_by_planner.get(r.planner, 0) + 1
    header = ["verdict", "scenario", "planner", "status", "ratio", "plan ms", "what changed"]
    body = []
    for r in shown:
        b, n = r.base, r.new
        status = (
            f"{b.status if b else '-'} -> {n.status if n else '-'}"
            if (b and n and b.status != n.status) or not (b and n)
            else (n or b).status
        )
        ratio = f"{_fmt(b.ratio if b else None)} -> {_fmt(n.ratio if n else None)}"
        factor = r.time_factor
        time = "-" if factor is None else f"{b.plan_ms_median:.3g} -> {n.plan_ms_median:.3g} (x{factor:.2f})"
        what = "; ".join(r.reasons + r.notes)
        body.append([r.verdict.upper() if r.failed else r.verdict, r.scenario, r.planner, status, ratio, time, what])
    lines = []
    if body:
        lines += [text_table(header, body, free_last=True), ""]
    if new_by_planner:
        lines.append(
            "new rows (not in the baseline, not gated): "
            + ", ".join(f"{planner} x{count}" for planner, count in new_by_planner.items())
        )
    for t in result.slower:
        lines.append(
            f"SLOWER  {t.planner}: median planning time x{t.median_factor:.2f} over {t.rows} rows "
            f"(+{t.median_rise_ms:.3g} ms; limit x{result.time_factor:g})"
        )
    factors = sorted(f for f in (r.time_factor for r in result.rows) if f is not None)
    compared = sum(1 for r in result.rows if r.base is not None and r.new is not None)
    lines.append(
        f"check: {compared} rows compared; {result.count('fail')} regressions, {result.count('missing')} missing, "
        f"{result.count('new')} new, {len(result.slower)} planners slower; ratio tolerance {100 * result.ratio_tol:g} %"
        + (f", time factor x{result.time_factor:g}" if result.time_factor is not None else ", time not gated")
    )
    if factors:
        median = factors[len(factors) // 2]
        lines.append(
            f"planning time against baseline: median x{median:.2f}, min x{factors[0]:.2f}, max x{factors[-1]:.2f}"
        )
    lines.append("check: FAILED" if result.failed else "check: passed")
    return "\n".join(lines)


def junit_xml(result: GateResult, suite: str = "archie-sim check") -> str:
    """JUnit XML: one testcase per (scenario, planner); classname = scenario, name = planner."""
    timed = result.planner_times if result.time_factor is not None else ()
    cases = ET.Element(
        "testsuite",
        name=suite,
        tests=str(len(result.rows) + len(timed)),
        failures=str(len(result.failures) + len(result.slower)),
        errors="0",
        skipped=str(result.count("new")),
    )
    for r in result.rows:
        case = ET.SubElement(cases, "testcase", classname=r.scenario, name=r.planner)
        if r.new is not None and r.new.plan_ms_median is not None:
            case.set("time", f"{r.new.plan_ms_median / 1000.0:.6f}")
        if r.failed:
            failure = ET.SubElement(case, "failure", message="; ".join(r.reasons), type=r.verdict)
            failure.text = "; ".join(r.reasons + r.notes)
        elif r.verdict == "new":
            ET.SubElement(case, "skipped", message="new row, not in the baseline")
        if r.notes and not r.failed:
            ET.SubElement(case, "system-out").text = "; ".join(r.notes)
    for t in timed:  # the time gate: one case per planner
        case = ET.SubElement(cases, "testcase", classname="planning-time", name=t.planner)
        text = f"median planning time x{t.median_factor:.2f} over {t.rows} rows (+{t.median_rise_ms:.3g} ms)"
        if t.failed:
            ET.SubElement(case, "failure", message=f"{text}; limit x{result.time_factor:g}", type="slower")
        else:
            ET.SubElement(case, "system-out").text = text
    root = ET.Element("testsuites")
    root.append(cases)
    ET.indent(root)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
