"""The report's site opened in a real browser (headless Chromium, the Debian package
``chromium``; `.ci/run` installs it): every link resolves to a file and anchor, every image
loads (naturalWidth > 0 after the page's load event), the run table sorts and filters by its
own script (clicks, select changes and the query string), and a screenshot is taken.

Skipped, with the reason, where no Chromium is installed. The screenshot (of the index) goes
to the test's temporary folder; with ARCHIE_SIM_SCREENSHOTS=DIR, the run table and a scenario
page are shot too and all three are copied to DIR."""

from __future__ import annotations

import html.parser
import io
import json
import os
import re
import shutil
import subprocess
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

from archie_sim.cli import main
from archie_sim.report import write_report
from archie_sim.sweep import SweepOptions, run_sweep


def _chromium() -> str | None:
    given = os.environ.get("ARCHIE_SIM_CHROMIUM")
    if given:
        return given
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        found = shutil.which(name)
        if found:
            return found
    return None


CHROMIUM = _chromium()
pytestmark = pytest.mark.skipif(
    CHROMIUM is None,
    reason="no Chromium to open the report in (Debian: apt-get install -y chromium; .ci/run installs it; "
    "or set ARCHIE_SIM_CHROMIUM to a Chrome binary)",
)


def _browser(profile: Path, *args: str) -> str:
    command = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        f"--user-data-dir={profile}",
        *args,
    ]
    done = subprocess.run(command, capture_output=True, text=True, timeout=90)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


# Added at the end of a copy of a page: after the load event, each image's naturalWidth, and
# the page's own check (a script given by the test) written into the DOM for --dump-dom.
PROBE = """<script>window.addEventListener('load', function () {
  var imgs = document.images;
  for (var i = 0; i < imgs.length; i++) imgs[i].setAttribute('data-natural-width', imgs[i].naturalWidth);
  var out = document.createElement('pre'); out.id = 'probe-result';
  try { out.textContent = JSON.stringify((function () { %s })()); }
  catch (e) { out.textContent = JSON.stringify({error: String(e)}); }
  document.body.appendChild(out);
});</script>"""


def _open(
    profile: Path, page: Path, check: str = "return null;", query: str = "", window: str = "1280,2000"
) -> tuple[str, object]:
    """Open a copy of `page` (same folder, so relative links hold) with the probe, in a window
    of `window` pixels; return the DOM after its scripts ran and the result of `check`
    (JavaScript, a function body)."""
    probe = page.with_name(page.stem + ".probe.html")
    probe.write_text(page.read_text().replace("</body>", PROBE % check + "</body>"))
    try:
        dom = _browser(
            profile, f"--window-size={window}", "--virtual-time-budget=5000", "--dump-dom", probe.as_uri() + query
        )
    finally:
        probe.unlink()
    found = re.search(r"<pre id=\"probe-result\">(.*?)</pre>", dom, re.S)
    assert found, dom[-2000:]
    result = json.loads(html.unescape(found.group(1)))
    if isinstance(result, dict) and "error" in result:
        pytest.fail(f"{page.name}: the check's script failed: {result['error']}")
    return dom, result


class _Links(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.links, self.images, self.ids, self.natural = [], [], set(), []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if "id" in attrs:
            self.ids.add(attrs["id"])
        if tag == "a" and "href" in attrs:
            self.links.append(attrs["href"])
        if tag == "img":
            self.images.append(attrs.get("src", ""))
            self.natural.append(attrs.get("data-natural-width"))


def _parse(text: str) -> _Links:
    parser = _Links()
    parser.feed(text)
    return parser


def _broken_links(page: Path, text: str) -> list[str]:
    """The links of `text` (the HTML of `page`) that name no existing file, or an anchor that
    the target does not have (any link off the folder, a scheme or an absolute path, counts),
    and its pictures that are neither a file nor an embedded PNG."""
    bad = []
    found = _parse(text)
    for src in found.images:
        if not src.startswith("data:image/png;base64,") and not (page.parent / unquote(urlsplit(src).path)).is_file():
            bad.append(f"{src}: no picture")
    for href in found.links:
        parts = urlsplit(href)
        if parts.scheme or parts.netloc or parts.path.startswith("/"):
            bad.append(f"{href}: not a relative link")
            continue
        target = (page.parent / unquote(parts.path)) if parts.path else page
        if not target.is_file():
            bad.append(f"{href}: no file {target}")
            continue
        if parts.fragment and target.suffix == ".html":
            ids = _parse(text if target == page else target.read_text()).ids
            if unquote(parts.fragment) not in ids:
                bad.append(f"{href}: no id {parts.fragment!r} in {target.name}")
    return bad


@pytest.fixture(scope="module")
def site(tmp_path_factory, repo_root):
    """A small simulated sweep's report: two seed maps (fig87: bintree collides and touches)
    and one query on the tb3_sandbox ROS map, with the one-file report."""
    root = tmp_path_factory.mktemp("browser")
    maps = root / "maps"
    maps.mkdir()
    for name in ("fig87", "fig93"):
        shutil.copy(repo_root / "scenarios" / "seed" / f"{name}.yaml", maps / f"{name}.yaml")
    ros_map = repo_root / "tests" / "data" / "ros_maps" / "tb3_sandbox.yaml"
    assert main(["import", "ros-map", str(ros_map), "--queries", "1", "--seed", "1", "--out", str(maps / "tb3")]) == 0
    options = SweepOptions(
        paths=(str(maps),),
        planners=("bintree", "optimal"),
        out=root / "out",
        repeats=1,
        jobs=2,
        plots="all",
        single_file=True,
    )
    run_sweep(options, report=lambda s, **k: write_report(s, stream=io.StringIO(), **k), stream=io.StringIO())
    return root / "out"


@pytest.fixture(scope="module")
def profile(tmp_path_factory):
    return tmp_path_factory.mktemp("chromium-profile")


def _pages(out: Path) -> list[Path]:
    return [out / "index.html", out / "runs.html", out / "report.html", *sorted((out / "scenarios").glob("*.html"))]


def test_every_link_of_every_page_resolves(site):
    pages = _pages(site)
    assert len(pages) == 6  # index, runs, report.html and three scenario pages
    for page in pages:
        assert _broken_links(page, page.read_text()) == [], page.name


@pytest.mark.parametrize("page", ["index.html", "scenarios/fig87.html", "report.html"])
def test_images_load_and_links_resolve_in_the_browser(site, profile, page):
    path = site / page
    dom, count = _open(profile, path, "return document.images.length;")
    found = _parse(dom)
    assert count == len(found.images) and count >= 1
    assert all(w not in (None, "0") for w in found.natural), list(zip(found.images, found.natural))
    if page == "report.html":  # one file: every picture inside it, every link an anchor in it
        assert all(src.startswith("data:image/png;base64,") for src in found.images)
        assert all(href.startswith("#") for href in found.links)
    assert _broken_links(path, dom) == []


WIDTH_CHECK = """
  var page = document.documentElement;
  var wide = Array.prototype.filter.call(document.querySelectorAll('body *'), function (e) {
    var box = e.getBoundingClientRect();
    return box.right > window.innerWidth + 1 && !e.closest('table');
  }).slice(0, 5).map(function (e) { return e.tagName + '.' + e.className + ' ' + (e.textContent || '').slice(0, 40); });
  return {scroll: page.scrollWidth, inner: window.innerWidth, wide: wide};
"""


@pytest.mark.parametrize("page", ["index.html", "runs.html", "report.html", "scenarios/tb3_sandbox-q000.html"])
def test_pages_fit_a_1280_pixel_window(site, profile, page):
    """No page is wider than a 1280 px window: wide tables scroll inside their own box."""
    _, got = _open(profile, site / page, WIDTH_CHECK, window="1280,1000")
    assert got["scroll"] <= got["inner"], got


RUNS_CHECK = """
  var t = document.getElementById('runs');
  function visible() {
    return Array.prototype.filter.call(t.tBodies[0].rows, function (r) { return !r.hidden; });
  }
  function column(key) {
    var k = Array.prototype.findIndex.call(t.tHead.rows[0].cells, function (h) { return h.dataset.key === key; });
    return visible().map(function (r) { return r.cells[k].textContent; });
  }
  var shown = document.getElementById('shown').textContent;
  var out = {initial: {planner: column('planner'), ratio: column('ratio'), shown: shown}};
  var head = t.querySelector("th[data-key='ratio']");
  head.click(); out.ascending = column('ratio');
  head.click(); out.descending = column('ratio'); out.sorted = head.getAttribute('aria-sort');
  var planner = document.querySelector("select[name='planner']");
  planner.value = 'bintree'; planner.dispatchEvent(new Event('change'));
  out.bintree = column('planner');
  var flags = document.querySelector("select[name='flags']");
  flags.value = 'contact'; flags.dispatchEvent(new Event('change'));
  out.contact = column('scenario');
  planner.value = ''; flags.value = ''; planner.dispatchEvent(new Event('change'));
  var text = document.querySelector("input[name='scenario']");
  text.value = 'TB3'; text.dispatchEvent(new Event('input'));
  out.text = column('scenario'); out.shown = document.getElementById('shown').textContent;
  var map = document.querySelector("select[name='map']");
  out.maps = Array.prototype.map.call(map.options, function (o) { return o.value; });
  return out;
"""


def _numbers(cells):
    return [float(c) if c else None for c in cells]


def test_the_run_table_sorts_and_filters(site, profile):
    _, got = _open(profile, site / "runs.html", RUNS_CHECK)
    runs = 6  # three scenarios x two planners
    assert got["initial"]["shown"] == str(runs) and len(got["initial"]["planner"]) == runs
    ratios = [x for x in _numbers(got["ascending"]) if x is not None]
    assert ratios == sorted(ratios) and len(ratios) == runs
    assert _numbers(got["descending"]) == sorted(ratios, reverse=True) and got["sorted"] == "descending"
    assert got["bintree"] == ["bintree"] * 3
    assert got["contact"] == ["fig87"]  # bintree's path on fig87 touches in simulation
    assert got["text"] == ["tb3_sandbox-q000"] * 2 and got["shown"] == "2"  # any case, part of the name
    assert got["maps"] == ["", "(none)", "tb3_sandbox"]  # all, no map, the map


def test_the_run_table_opens_filtered_and_sorted_from_its_query_string(site, profile):
    check = "return {planner: column('planner'), ratio: column('ratio')};"
    check = RUNS_CHECK.split("var out =")[0] + check
    _, got = _open(profile, site / "runs.html", check, query="?planner=optimal&map=%28none%29&sort=ratio&desc=1")
    assert got["planner"] == ["optimal"] * 2  # fig87 and fig93, not the map's scenario
    assert _numbers(got["ratio"]) == sorted(_numbers(got["ratio"]), reverse=True)


def test_screenshots(site, profile, tmp_path):
    """A screenshot of the index; with ARCHIE_SIM_SCREENSHOTS=DIR also of the run table and
    a scenario page, all three kept in DIR."""
    keep = os.environ.get("ARCHIE_SIM_SCREENSHOTS")
    shots = {"index": "index.html"}
    if keep:
        shots.update(runs="runs.html", scenario="scenarios/tb3_sandbox-q000.html")
    for name, page in shots.items():
        png = tmp_path / f"{name}.png"
        _browser(profile, f"--screenshot={png}", "--window-size=1280,2000", (site / page).as_uri())
        data = png.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
        if keep:
            Path(keep).mkdir(parents=True, exist_ok=True)
            shutil.copy(png, Path(keep) / png.name)
