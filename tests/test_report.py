"""The report: renders with Agg from the folder's files; the HTML references only files that exist."""

import html.parser
import io
import shutil

import pytest

from archie_sim.cli import main
from archie_sim.report import write_report
from archie_sim.report.summary import summarize
from archie_sim.results import RunResult
from archie_sim.sweep import SweepOptions, run_sweep


class _Sources(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.refs = []

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if name in ("src", "href"):
                self.refs.append(value)


@pytest.fixture(scope="module")
def swept(tmp_path_factory, repo_root):
    from archie_sim.scenario import save_scenario
    from archie_sim.scenario.generate import generate_scenarios

    root = tmp_path_factory.mktemp("report")
    for scenario in generate_scenarios(2, 6, clusters=1, seed=11):
        save_scenario(scenario, root / "maps" / f"{scenario.name}.yaml")
    shutil.copy(repo_root / "scenarios" / "seed" / "fig87.yaml", root / "maps" / "fig87.yaml")
    options = SweepOptions(
        paths=(str(root / "maps"),),
        planners=("bintree", "optimal"),
        out=root / "out",
        simulate=False,
        repeats=1,
        jobs=2,
        tree=True,
        plots="all",
    )
    run_sweep(options, report=lambda s, **k: write_report(s, stream=io.StringIO(), **k), stream=io.StringIO())
    return root / "out"


def _refs(index):
    parser = _Sources()
    parser.feed(index.read_text())
    return parser.refs


def _site_refs(root):
    """(page, reference) for every src and href of every page of the report's site."""
    pages = [root / "index.html", root / "runs.html", *sorted((root / "scenarios").glob("*.html"))]
    return [(page, ref) for page in pages for ref in _refs(page)]


def test_html_references_only_existing_local_files(swept):
    refs = _site_refs(swept)
    assert len([r for p, r in refs if r.startswith("../plots/scenario-")]) == 3  # one per scenario page
    assert len([r for p, r in refs if r.startswith("plots/summary-")]) == 4
    for page, ref in refs:
        assert "://" not in ref and not ref.startswith("/")
        target = ref.split("#")[0].split("?")[0]
        assert target == "" or (page.parent / target).is_file(), (page, ref)
    for png in (swept / "plots").glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "bintree&#x27;s tree regrown by the report" in (swept / "index.html").read_text()  # --tree says so


def test_report_command_redraws_from_files(swept, capsys):
    shutil.rmtree(swept / "plots")
    (swept / "index.html").unlink()
    assert main(["report", str(swept), "--plots", "failures"]) == 0
    out = capsys.readouterr().out
    assert "bintree" in out and "optimal" in out and "ratio p95" in out
    for page, ref in _site_refs(swept):
        target = ref.split("#")[0].split("?")[0]
        assert target == "" or (page.parent / target).is_file(), (page, ref)
    capsys.readouterr()
    (swept / "empty").mkdir()
    (swept / "a-file").write_text("")
    for name, what in (("nothing", "no such folder"), ("empty", "holds no results.csv"), ("a-file", "is not a folder")):
        assert main(["report", str(swept / name)]) == 2
        err = capsys.readouterr().err.strip()
        assert err == f"archie-sim report: {swept / name}: {what}: not the --out folder of an archie-sim sweep", err


def test_summary_counts_failures_honestly():
    rows = [
        RunResult(f"s{i}", "p", "solved", 3, optimal_length_m=1.0, ratio=1.0 + i / 100, plan_ms_median=1.0)
        for i in range(9)
    ]
    rows.append(RunResult("s9", "p", "aborted", 3, optimal_length_m=1.0, plan_ms_median=1.0))
    rows.append(
        RunResult(
            "s10",
            "p",
            "solved",
            3,
            optimal_length_m=1.0,
            ratio=1.2,
            collides=True,
            sim_status="contact",
            sim_contacts=3,
        )
    )
    (summary,) = summarize(rows)
    assert summary.runs == 11 and summary.solved == 10 and summary.failures == "aborted=1"
    assert summary.collision_rate == pytest.approx(1 / 11) and summary.contact_rate == 1.0
    assert summary.ratio_p95 == float("inf")  # the failure is never averaged away
    assert summary.ratio_median == pytest.approx(1.05)


def test_html_summary_marks_the_alarming_cells_by_column():
    from archie_sim.report.summary import html_summary

    rows = [
        RunResult("s", "p", "aborted", 3, optimal_length_m=1.0),
        RunResult("s", "q", "solved", 3, ratio=1.0, optimal_length_m=1.0, collides=True),
    ]
    p_row, q_row = html_summary(summarize(rows)).splitlines()[1:3]
    assert p_row.count("class='bad'") == 1 and "<td class='bad'>0.0%</td><td>aborted=1</td>" in p_row
    assert q_row.count("class='bad'") == 1 and "<td>-</td><td class='bad'>100.0%</td>" in q_row
