"""The report's pages, read as files (the browser test opens them in Chromium): map scenarios
grouped by map, the worst cases, the per-scenario extract of paths.jsonl, the one-file report."""

import html.parser
import io
import json
import re
import shutil

import pytest

from archie_sim.cli import main
from archie_sim.report import write_report
from archie_sim.report.html import WORST_RATIO_COUNT
from archie_sim.results import read_results
from archie_sim.scenario import save_scenario
from archie_sim.scenario.generate import generate_scenarios
from archie_sim.sweep import SweepOptions, run_sweep
from archie_sim.sweep.folder import SweepDir
from planner import registry, testing


class _Tags(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.refs, self.ids, self.tables, self.rows = [], set(), 0, 0

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.ids.add(attrs.get("id"))
        for key in ("src", "href"):
            if key in attrs:
                self.refs.append(attrs[key])


def _tags(text):
    parser = _Tags()
    parser.feed(text)
    return parser


@pytest.fixture(scope="module")
def site(tmp_path_factory, repo_root):
    """8 generated scenarios and 2 on the tb3_sandbox map x (testing-straight, bintree-plus,
    optimal), no simulation, no scenario pictures (the browser test draws some), and the
    one-file report."""
    saved = registry.SPECS
    registry.SPECS = {**registry.SPECS, **testing.SPECS}
    try:
        root = tmp_path_factory.mktemp("site")
        for scenario in generate_scenarios(8, 4, seed=3):
            save_scenario(scenario, root / "maps" / f"{scenario.name}.yaml")
        ros = root / "ros"
        ros.mkdir()
        for name in ("tb3_sandbox.yaml", "tb3_sandbox.pgm"):
            shutil.copy(repo_root / "tests" / "data" / "ros_maps" / name, ros / name)
        argv = ["import", "ros-map", str(ros / "tb3_sandbox.yaml"), "--queries", "2", "--seed", "1"]
        assert main([*argv, "--out", str(root / "maps" / "tb3")]) == 0
        options = SweepOptions(
            paths=(str(root / "maps"),),
            planners=("testing-straight", "bintree-plus", "optimal"),
            out=root / "out",
            simulate=False,
            repeats=1,
            executor="serial",
            plots="none",
            single_file=True,
        )
        run_sweep(options, report=lambda s, **k: write_report(s, stream=io.StringIO(), **k), stream=io.StringIO())
    finally:
        registry.SPECS = saved
    return SweepDir(root / "out")


def _header(table_html):
    return re.findall(r"<th[^>]*>(.*?)</th>", table_html)


def _section(text, start, end="<h2"):
    part = text[text.index(start) :]
    return part[: part.index(end, len(start))] if end in part[len(start) :] else part


def test_index_groups_map_scenarios_by_map(site):
    text = site.index.read_text()
    maps = _section(text, "<h2 id='sec-maps'>")
    assert "<h3 id='map-tb3_sandbox'>tb3_sandbox</h3>" in maps and "2 scenarios, 6 runs" in maps
    listed = _section(text, "<h2 id='sec-scenarios'>", "</body>")
    group = _section(listed, "<h3>map tb3_sandbox (2)</h3>", "<h3>")
    assert re.findall(r"id='(tb3_sandbox-q\d+)'", group) == ["tb3_sandbox-q000", "tb3_sandbox-q001"]
    assert "<h3>scenarios without a map (8)</h3>" in listed


def test_the_run_table_has_a_map_column_and_filter(site):
    text = site.runs_page.read_text()
    assert "<select name='map' data-col='1'><option value=''>all</option><option value='(none)'>" in text
    assert "<option value='tb3_sandbox'>tb3_sandbox</option>" in text
    rows = re.findall(r"<tr><td><a href='scenarios/([^']+)\.html'>[^<]*</a></td><td data-v='([^']*)'>", text)
    assert len(rows) == 30
    assert {name for name, label in rows if label == "tb3_sandbox"} == {"tb3_sandbox-q000", "tb3_sandbox-q001"}
    assert all(label == "(none)" for name, label in rows if not name.startswith("tb3"))


def test_worst_cases_list_the_highest_ratios_and_every_collision(site):
    rows = read_results(site.results)
    text = site.index.read_text()
    worst = _section(text, "<h2 id='sec-worst'>")
    top = _section(worst, f"<h3>The {WORST_RATIO_COUNT} runs with the highest ratio", "<h3>")
    ratio = _header(top).index("ratio")
    listed = [float(re.findall(r"<td[^>]*>(.*?)</td>", row)[ratio]) for row in re.findall(r"<tr><td.*?</tr>", top)]
    ratios = sorted((r.ratio for r in rows if r.solved and r.ratio is not None), reverse=True)
    assert len(ratios) > WORST_RATIO_COUNT and listed == pytest.approx(ratios[:WORST_RATIO_COUNT], abs=1e-4)
    collisions = _section(worst, "<h3>Every collision", "<h3>")
    expected = sorted({r.scenario for r in rows if r.collides})
    assert expected and sorted(set(re.findall(r"href='scenarios/([^']+)\.html'", collisions))) == expected


def test_each_scenario_page_links_its_extract_of_paths_jsonl(site):
    lines = site.paths.read_text().splitlines()
    for name in ("tb3_sandbox-q001", read_results(site.results)[0].scenario):
        page = site.scenario_page(name).read_text()
        extract = json.loads(site.scenario_extract(name).read_text())
        assert f"href='{site.scenario_extract(name).name}'" in page
        assert extract["scenario"] == name and len(extract["lines"]) == 5  # scenario, reference, 3 paths
        assert [json.loads(lines[n - 1]) for n in extract["lines"]] == extract["records"]
        assert all(record["scenario"] == name for record in extract["records"])
        assert f"lines {', '.join(map(str, extract['lines']))}" in page


def test_the_single_file_needs_nothing_else(site):
    text = site.single_file.read_text()
    tags = _tags(text)
    images = [r for r in tags.refs if r.startswith("data:")]
    assert len(images) == len(list(site.plots.glob("*.png"))) == 5  # the summary plots and the map-wide picture
    assert all(r.startswith("data:image/png;base64,") or r.startswith("#") for r in tags.refs)
    assert {r[1:] for r in tags.refs if r.startswith("#")} <= tags.ids
