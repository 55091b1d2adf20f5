"""The regression gate: passes on identical results, fails naming the row otherwise."""

import dataclasses
from xml.etree import ElementTree as ET

import pytest

from archie_sim.cli import main
from archie_sim.gate import compare, format_report, junit_xml
from archie_sim.results import RunResult
from archie_sim.sweep.store import append_rows, write_header

BASE = [
    RunResult(
        "fig87",
        "bintree",
        "solved",
        5,
        path_length_m=4.6,
        optimal_length_m=4.4,
        ratio=4.6 / 4.4,
        plan_ms_median=2.0,
        min_clearance_m=0.01,
        sim_status="reached",
    ),
    RunResult(
        "fig87",
        "optimal",
        "solved",
        5,
        path_length_m=4.4,
        optimal_length_m=4.4,
        ratio=1.0,
        plan_ms_median=5.0,
        min_clearance_m=0.0,
        sim_status="reached",
    ),
    RunResult("fig95", "bintree", "aborted", 11, optimal_length_m=6.0, plan_ms_median=3.0),
]


def _with(index, **changes):
    rows = list(BASE)
    rows[index] = dataclasses.replace(rows[index], **changes)
    return rows


def test_identical_results_pass():
    result = compare(BASE, BASE)
    assert not result.failed and result.count("ok") == 3
    assert format_report(result).endswith("check: passed")


@pytest.mark.parametrize(
    "changes, reason",
    [
        (dict(ratio=1.06, path_length_m=4.664), "ratio 1.0455 -> 1.0600"),
        (dict(collides=True, min_clearance_m=-0.02), "path now collides"),
        (dict(status="aborted", path_length_m=None, ratio=None), "status solved -> aborted"),
        (dict(sim_status="contact", sim_contacts=12), "touches in simulation"),
        (dict(status="error", error="Boom"), "status solved -> error"),
    ],
)
def test_regressions_fail_naming_the_row(changes, reason):
    result = compare(BASE, _with(0, **changes))
    assert result.failed
    (failure,) = result.failures
    assert (failure.scenario, failure.planner) == ("fig87", "bintree")
    assert any(reason in r for r in failure.reasons), failure.reasons
    text = format_report(result)
    assert "FAIL" in text and "fig87" in text and "bintree" in text and reason in text


def test_within_tolerance_improvements_and_time():
    longer = _with(0, ratio=BASE[0].ratio * 1.009, path_length_m=4.6 * 1.009)  # the gate recomputes the ratio
    assert not compare(BASE, longer).failed
    assert compare(BASE, longer, ratio_tol=0.005).failed
    better = compare(BASE, _with(2, status="solved", ratio=1.1, path_length_m=6.6, min_clearance_m=0.1))
    assert not better.failed and any("aborted -> solved" in n for n in better.rows[2].notes)
    slow = _with(1, plan_ms_median=50.0)
    assert not compare(BASE, slow).failed
    assert "x10.00" in format_report(compare(BASE, slow))
    assert compare(BASE, slow, time_factor=3).failed
    assert not compare(BASE, _with(0, plan_ms_median=2.5), time_factor=1.1).failed  # below the 1 ms floor


def test_missing_rows_fail_and_new_rows_are_reported():
    result = compare(BASE, BASE[:2] + [RunResult("fig99", "bintree", "solved", 1)])
    assert result.failed
    verdicts = {(r.scenario, r.planner): r.verdict for r in result.rows}
    assert verdicts[("fig95", "bintree")] == "missing" and verdicts[("fig99", "bintree")] == "new"
    only_new = compare(BASE, BASE + [RunResult("fig99", "bintree", "solved", 1)])
    assert not only_new.failed and only_new.count("new") == 1
    assert "new rows (not in the baseline, not gated): bintree x1" in format_report(only_new)


def test_junit_has_one_testcase_per_row():
    xml = junit_xml(compare(BASE, _with(1, collides=True, min_clearance_m=-0.5)))
    suite = ET.fromstring(xml).find("testsuite")
    cases = suite.findall("testcase")
    assert len(cases) == 3 and suite.get("failures") == "1"
    failed = [c for c in cases if c.find("failure") is not None]
    assert [(c.get("classname"), c.get("name")) for c in failed] == [("fig87", "optimal")]


def _write(path, rows):
    path.parent.mkdir(parents=True, exist_ok=True)
    write_header(path)
    append_rows(path, rows)
    return path


def test_command_exit_codes_and_junit(tmp_path, capsys):
    base = _write(tmp_path / "base" / "results.csv", BASE)
    same = _write(tmp_path / "same.csv", BASE)
    _write(tmp_path / "worse" / "results.csv", _with(0, ratio=1.5, path_length_m=6.6))  # a folder holding results.csv
    assert main(["check", str(same), "--baseline", str(tmp_path / "base")]) == 0
    junit = tmp_path / "junit.xml"
    assert main(["check", str(tmp_path / "worse"), "--baseline", str(base), "--junit", str(junit)]) == 1
    out = capsys.readouterr().out
    assert "FAIL" in out and "fig87" in out and "check: FAILED" in out
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite.get("failures") == "1"
    (failed,) = [c for c in suite.findall("testcase") if c.find("failure") is not None]
    assert (failed.get("classname"), failed.get("name")) == ("fig87", "bintree")
    assert main(["check", str(tmp_path / "nothing"), "--baseline", str(base)]) == 2
    (tmp_path / "junk.csv").write_text("a,b\n1,2\n")
    assert main(["check", str(tmp_path / "junk.csv"), "--baseline", str(base)]) == 2
    assert "missing column" in capsys.readouterr().err
