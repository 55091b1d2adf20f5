"""The regression gate: compare new results with a baseline, per (scenario, planner).

A row FAILS when, against its baseline row:

- its status got worse: the baseline solved and the new run did not, or the new run is an
  ``error`` where the baseline was not;
- its path started to collide (``collides`` false -> true);
- it started to touch in simulation (contact where the baseline, simulated, had none);
- its ratio to the optimum rose by more than `ratio_tol` (relative: 0.01 = 1 %);
- with `time_factor`, its median planning time grew by more than that factor (and by more
  than `time_floor_ms`, so sub-millisecond noise never fails);
- it is missing from the new results.

New rows (not in the baseline) are reported and do not fail. Planning time is always
reported. Pure logic: no printing, no files (see `archie_sim.cli.check`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable
from xml.etree import ElementTree as ET

from archie_sim.results import RunResult
from archie_sim.tables import text_table
from planner.problem import PlanStatus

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


@dataclass(frozen=True)
class GateResult:
    rows: tuple[RowCheck, ...]
    ratio_tol: float
    time_factor: float | None

    @property
    def failed(self) -> bool:
        return any(r.failed for r in self.rows)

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


def check_row(
    base: RunResult, new: RunResult, ratio_tol: float = DEFAULT_RATIO_TOL,
    time_factor: float | None = None, time_floor_ms: float = DEFAULT_TIME_FLOOR_MS,
) -> RowCheck:
    reasons: list[str] = []
    notes: list[str] = []
    if base.status != new.status:
        error = PlanStatus.ERROR
        worse = (base.solved and not new.solved) or (new.status is error and base.status is not error)
        (reasons if worse else notes).append(f"status {base.status} -> {new.status}"
                                             + (f" ({new.error})" if new.error and worse else ""))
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
            reasons.append(f"ratio {_fmt(base.ratio)} -> {_fmt(new.ratio)} "
                           f"(+{100 * (new.ratio / base.ratio - 1):.2f} %, tolerance {100 * ratio_tol:g} %)")
        elif new.ratio < base.ratio * (1 - ratio_tol):
            notes.append(f"ratio improved {_fmt(base.ratio)} -> {_fmt(new.ratio)}")
    elif base.ratio is None and new.ratio is not None and new.solved and base.solved:
        notes.append("ratio now available (optimum found)")
    check = RowCheck(base.scenario, base.planner, "ok", base=base, new=new)
    factor = check.time_factor
    if time_factor is not None and factor is not None and factor > time_factor:
        if new.plan_ms_median - base.plan_ms_median > time_floor_ms:
            reasons.append(f"planning time {base.plan_ms_median:.3g} -> {new.plan_ms_median:.3g} ms "
                           f"(x{factor:.2f}, limit x{time_factor:g})")
    return RowCheck(base.scenario, base.planner, "fail" if reasons else "ok", tuple(reasons), tuple(notes), base, new)


def compare(
    baseline: Iterable[RunResult], results: Iterable[RunResult], ratio_tol: float = DEFAULT_RATIO_TOL,
    time_factor: float | None = None, time_floor_ms: float = DEFAULT_TIME_FLOOR_MS,
) -> GateResult:
    """Check every baseline row against the new results (rows keyed by (scenario, planner);
    a later duplicate replaces an earlier one). Order: the baseline's, then new rows."""
    base = {r.key: r for r in baseline}
    new = {r.key: r for r in results}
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
    return GateResult(tuple(rows), ratio_tol, time_factor)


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
        status = f"{b.status if b else '-'} -> {n.status if n else '-'}" if (b and n and b.status != n.status) or not (b and n) \
            else (n or b).status
        ratio = f"{_fmt(b.ratio if b else None)} -> {_fmt(n.ratio if n else None)}"
        factor = r.time_factor
        time = "-" if factor is None else f"{b.plan_ms_median:.3g} -> {n.plan_ms_median:.3g} (x{factor:.2f})"
        what = "; ".join(r.reasons + r.notes)
        body.append([r.verdict.upper() if r.failed else r.verdict, r.scenario, r.planner, status, ratio, time, what])
    lines = []
    if body:
        lines += [text_table(header, body, free_last=True), ""]
    if new_by_planner:
        lines.append("new rows (not in the baseline, not gated): "
                     + ", ".join(f"{planner} x{count}" for planner, count in new_by_planner.items()))
    factors = sorted(f for f in (r.time_factor for r in result.rows) if f is not None)
    compared = sum(1 for r in result.rows if r.base is not None and r.new is not None)
    lines.append(
        f"check: {compared} rows compared; {result.count('fail')} regressions, {result.count('missing')} missing, "
        f"{result.count('new')} new; ratio tolerance {100 * result.ratio_tol:g} %"
        + (f", time factor x{result.time_factor:g}" if result.time_factor is not None else ", time not gated")
    )
    if factors:
        median = factors[len(factors) // 2]
        lines.append(f"planning time against baseline: median x{median:.2f}, min x{factors[0]:.2f}, max x{factors[-1]:.2f}")
    lines.append("check: FAILED" if result.failed else "check: passed")
    return "\n".join(lines)


def junit_xml(result: GateResult, suite: str = "archie-sim check") -> str:
    """JUnit XML: one testcase per (scenario, planner); classname = scenario, name = planner."""
    cases = ET.Element("testsuite", name=suite, tests=str(len(result.rows)),
                       failures=str(len(result.failures)), errors="0",
                       skipped=str(result.count("new")))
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
    root = ET.Element("testsuites")
    root.append(cases)
    ET.indent(root)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
