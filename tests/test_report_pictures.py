"""Scenario and map pictures show what the numbers say: checked from the data passed to the
drawing (`Picture`) and the figure's artists (found by their gid), not by counting pixels."""

import io
import math
import os
import shutil

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from archie_sim.report import plots as report_plots
from archie_sim.report import scenario_plot as sp
from archie_sim.results import RunResult
from archie_sim.scenario import Scenario
from planner.check import first_entry, polyline_clearance
from planner.problem import TOL

# One disk of planning radius 1 at (2, 0) (r = 0.8, inflation 0.2): a straight path through
# it enters at x = 1; a path around it does not.
SCENARIO = Scenario(name="pic", start=(0.0, 0.0), goal=(4.0, 0.0), obstacles=((2.0, 0.0, 0.8),))
THROUGH = [[0.0, 0.0], [4.0, 0.0]]
AROUND = [[0.0, 0.0], [2.0, 1.5], [4.0, 0.0]]
REFERENCE = {"status": "solved", "length": 5.0, "waypoints": AROUND}


def _rows(contact_s=None):
    through = RunResult(
        "pic",
        "bintree",
        "solved",
        1,
        path_length_m=4.0,
        optimal_length_m=5.0,
        ratio=0.8,
        min_clearance_m=-1.0,
        collides=True,
        sim_status="contact" if contact_s is not None else "reached",
        sim_contacts=5 if contact_s is not None else 0,
        sim_first_contact_s=contact_s,
    )
    optimal = RunResult("pic", "optimal", "solved", 1, path_length_m=5.0, optimal_length_m=5.0, ratio=1.0)
    return [through, optimal]


def _trajectory():
    t = np.arange(0.0, 4.01, 0.1)
    return np.column_stack([t, t, np.zeros_like(t), np.zeros_like(t)])  # 1 m/s along the x axis


def _picture(contact_s=1.15, **kwargs):
    colours = sp.planner_colours(["bintree", "bintree-plus", "optimal"])
    trajectory = _trajectory()
    if contact_s is not None:  # the sweep keeps the first contact's sample (folder.write_trajectory)
        trajectory = np.vstack([trajectory, [contact_s, contact_s, 0.02, 0.0]])
        trajectory = trajectory[np.argsort(trajectory[:, 0], kind="stable")]
    return sp.scenario_picture(
        SCENARIO,
        _rows(contact_s),
        {"bintree": THROUGH, "optimal": AROUND},
        REFERENCE,
        colours,
        {"bintree": trajectory},
        **kwargs,
    )


def _artists(fig, gid):
    return [a for a in fig.findobj() if getattr(a, "get_gid", lambda: None)() == gid]


def _legend_texts(fig):
    return [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]


@pytest.fixture
def figure():
    made = []

    def render(picture, draw=sp.render):
        fig = draw(picture)
        made.append(fig)
        return fig

    yield render
    plt = sp.pyplot()
    for fig in made:
        plt.close(fig)


# --- first entry into a planning disk (the exact checker) ------------------------------------


def test_first_entry_worked_examples():
    entry = first_entry(THROUGH, [[2.0, 0.0]], [1.0])
    assert entry.point == pytest.approx((1.0, 0.0)) and entry.disk == 0 and entry.element == 0
    assert first_entry(AROUND, [[2.0, 0.0]], [1.0]) is None
    # Two disks on the path: the earlier one along the path, not the lower index.
    entry = first_entry([[0, 0], [10, 0]], [[7.0, 0.0], [3.0, 0.0]], [1.0, 1.0])
    assert entry.disk == 1 and entry.point == pytest.approx((2.0, 0.0))
    # Touching a disk (less than TOL deep) is no entry; the second segment enters.
    entry = first_entry([[0, 1.0], [4, 1.0], [4, 0]], [[2.0, 0.0], [4.0, -0.2]], [1.0 + TOL / 2, 0.5])
    assert entry.element == 1 and entry.disk == 1 and entry.point == pytest.approx((4.0, 0.3))
    # A path that starts inside a disk enters it at its first point.
    assert first_entry([[2.0, 0.1], [5.0, 0.1]], [[2.0, 0.0]], [1.0]).point == pytest.approx((2.0, 0.1))


coordinate = st.floats(-5, 5, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(
    points=st.lists(st.tuples(coordinate, coordinate), min_size=2, max_size=6),
    disks=st.lists(st.tuples(coordinate, coordinate, st.floats(0.05, 2.0)), min_size=1, max_size=5),
)
def test_first_entry_agrees_with_the_exact_checker(points, disks):
    points = np.array(points)
    centres, radii = np.array([d[:2] for d in disks]), np.array([d[2] for d in disks])
    entry = first_entry(points, centres, radii)
    assert (entry is None) == (not polyline_clearance(points, centres, radii).collides)
    if entry is None:
        return
    p = np.array(entry.point)
    a, b = points[entry.element], points[entry.element + 1]
    assert np.hypot(*(p - a)) + np.hypot(*(b - p)) == pytest.approx(np.hypot(*(b - a)), abs=1e-9)  # on the segment
    gap = np.hypot(*(p - centres[entry.disk])) - radii[entry.disk]
    if gap < -1e-6:  # the path starts inside the disk: it enters at its very first point
        assert entry.element == 0 and np.array_equal(p, points[0])
        return
    assert gap == pytest.approx(0.0, abs=1e-6)  # on the disk's circle
    prefix = np.vstack([points[: entry.element + 1], p])
    assert polyline_clearance(prefix, centres, radii).value >= -TOL - 1e-6  # nothing entered before it


# --- the scenario picture's data and artists ------------------------------------------------


def test_entry_marker_is_where_the_path_first_enters(figure):
    picture = _picture()
    layers = {layer.planner: layer for layer in picture.planners}
    assert layers["bintree"].entry == pytest.approx((1.0, 0.0))
    assert layers["optimal"].entry is None
    fig = figure(picture)
    (marker,) = _artists(fig, "entry:bintree")
    assert np.allclose(marker.get_xydata(), [[1.0, 0.0]]) and marker.get_marker() == "X"
    assert not _artists(fig, "entry:optimal")
    assert "path first enters a planning disk" in _legend_texts(fig)


def test_contact_marker_is_the_robot_at_its_first_contact(figure):
    picture = _picture(contact_s=1.15)
    bintree = next(layer for layer in picture.planners if layer.planner == "bintree")
    assert bintree.contact == pytest.approx((1.15, 0.02, 1.15))  # the kept sample, not interpolated (y 0)
    fig = figure(picture)
    (circle,) = _artists(fig, "contact:bintree")
    assert circle.center == pytest.approx((1.15, 0.02)) and circle.get_radius() == pytest.approx(0.15)
    assert "robot at its first contact (sim)" in _legend_texts(fig)
    # Without the kept sample (an older sweep) the pose is interpolated at that time.
    assert sp.contact_pose(_trajectory(), 1.15) == pytest.approx((1.15, 0.0, 1.15))
    assert not _artists(figure(_picture(contact_s=None)), "contact:bintree")


def test_footprints_along_the_executed_trajectory(figure):
    picture = _picture(contact_s=None)
    bintree = next(layer for layer in picture.planners if layer.planner == "bintree")
    assert bintree.footprints[:, 0] == pytest.approx([1.0, 2.0, 3.0, 4.0])  # at 1/4 ... 4/4 of the run
    fig = figure(picture)
    (feet,) = _artists(fig, "footprint:bintree")
    assert len(feet.get_paths()) == 4
    extent = feet.get_paths()[0].get_extents()  # data coordinates
    assert extent.width == pytest.approx(2 * 0.15, rel=1e-6)  # the footprint radius
    assert _artists(fig, "trajectory:bintree")
    assert any(t.startswith("robot footprint (radius 0.15 m)") for t in _legend_texts(fig))


def test_coinciding_paths_stay_visible(figure):
    """optimal's own path is drawn (over the optimum), and every later planner's line is
    thinner and drawn above the earlier ones, with another dash pattern."""
    fig = figure(_picture())
    (optimum,) = _artists(fig, "optimum")
    (optimal,) = _artists(fig, "path:optimal")
    (bintree,) = _artists(fig, "path:bintree")
    assert np.allclose(optimal.get_xydata(), AROUND) and optimal.get_zorder() > optimum.get_zorder()
    assert optimum.get_linewidth() > bintree.get_linewidth() > optimal.get_linewidth()
    assert optimal.get_zorder() > bintree.get_zorder()
    styles = sp.path_styles([f"p{k}" for k in range(6)])
    assert len({str(style) for _, style, _ in styles.values()}) == 6
    widths = [width for width, _, _ in styles.values()]
    assert widths == sorted(widths, reverse=True) and widths[0] > widths[-1]


def test_flat_maps_get_a_minimum_height(tmp_path, seed_scenarios):
    from PIL import Image

    flat = next(s for s in seed_scenarios if s.name == "fig86b")
    picture = sp.scenario_picture(flat, [], {}, None, {})
    png = sp.save_picture(picture, tmp_path / "flat.png")
    with Image.open(png) as image:
        width, height = image.size
        dpi = image.info["dpi"]
    assert dpi == pytest.approx((sp.DPI, sp.DPI), abs=0.05)  # PNG stores dots per metre
    assert height >= sp.DPI * sp.MIN_AXES_HEIGHT_IN  # fig86b was 186 px tall at 100 dpi
    assert sp.axes_size(6.0, 1.0) == (sp.AXES_WIDTH_IN, sp.MIN_AXES_HEIGHT_IN)
    bounds = sp.fill_box((0.0, 0.0, 6.0, 1.0), *sp.axes_size(6.0, 1.0))
    assert (bounds[3] - bounds[1]) / (bounds[2] - bounds[0]) == pytest.approx(sp.MIN_AXES_HEIGHT_IN / sp.AXES_WIDTH_IN)


def test_every_line_and_marker_of_a_scenario_picture_is_in_the_legend(figure):
    fig = figure(_picture())
    texts = _legend_texts(fig)
    for wanted in ("obstacle (physical radius r)", "start", "goal", "executed trajectory (sim), dotted"):
        assert wanted in texts
    assert any(t.startswith("planning disk") for t in texts)
    assert any(t.startswith("optimum on the circles: 5.000 m") for t in texts)
    assert any(t.startswith("bintree: ratio 0.8000, COLLIDES") for t in texts)
    # The legend fits in the figure (no bbox_inches='tight').
    renderer = fig.canvas.get_renderer()
    box = fig.axes[0].get_legend().get_window_extent(renderer)
    assert box.x1 <= fig.bbox.x1 + 1 and box.y0 >= fig.bbox.y0 - 1


@pytest.mark.parametrize("name", ["ratio", "time", "clearance", "pareto"])
def test_every_line_of_a_summary_plot_is_explained(name, monkeypatch, tmp_path):
    figures = []
    monkeypatch.setattr(report_plots, "_save", lambda fig, path: figures.append(fig) or path)
    rows = _rows() + [
        RunResult(name, "bintree", "aborted", 2, optimal_length_m=1.0, plan_ms_median=0.5) for name in ("q", "s")
    ]
    rows = [r if r.plan_ms_median else RunResult(**{**_asdict(r), "plan_ms_median": 1.0}) for r in rows]
    planners, colours = ["bintree", "optimal"], sp.planner_colours(["bintree", "optimal"])
    from archie_sim.report.summary import summarize

    call = {
        "ratio": lambda: report_plots.plot_ratio(tmp_path / "r.png", rows, planners, colours),
        "time": lambda: report_plots.plot_time(tmp_path / "t.png", rows, planners, colours),
        "clearance": lambda: report_plots.plot_clearance(
            tmp_path / "c.png", rows, planners, {"pic": 0.05, "q": 0.05, "s": 0.05}
        ),
        "pareto": lambda: report_plots.plot_pareto(tmp_path / "p.png", summarize(rows, planners)),
    }[name]
    call()
    (fig,) = figures
    ax = fig.axes[0]
    legend = [t.get_text() for t in ax.get_legend().get_texts()] if ax.get_legend() else []
    for line in ax.get_lines():
        if not line.get_visible() or len(line.get_xdata()) == 0:
            continue
        if line.get_gid() == "boxplot":
            continue  # boxplot parts: explained by the legend's box entry
        label = line.get_label()
        assert not label.startswith("_") and label in legend, (name, label, legend)
    if name == "pareto":
        assert any("failed" in text for text in legend)  # the dotted line of failures
    if name == "clearance":
        assert any(text.startswith("box: quartiles") for text in legend)


def _asdict(row):
    import dataclasses

    return {f.name: getattr(row, f.name) for f in dataclasses.fields(row)}


# --- map pictures ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tb3(tmp_path_factory, repo_root):
    from archie_sim.cli import main

    out = tmp_path_factory.mktemp("tb3")
    shutil.copytree(repo_root / "tests" / "data" / "ros_maps", out / "maps")
    code = main(
        [
            "import",
            "ros-map",
            str(out / "maps" / "tb3_sandbox.yaml"),
            "--queries",
            "3",
            "--seed",
            "1",
            "--out",
            str(out / "scenarios"),
        ]
    )
    assert code == 0
    return out


def test_map_scenario_picture_draws_the_occupancy_image(tb3, figure):
    from archie_sim.scenario import load_scenarios
    from archie_sim.scenario.ros_map import Cell

    scenario = load_scenarios([tb3 / "scenarios"])[0]
    true_path = [list(scenario.start), [0.0, -1.6], list(scenario.goal)]
    reference = {
        "status": "solved",
        "length": 4.0,
        "waypoints": [list(scenario.start), list(scenario.goal)],
        "true_optimum": {"status": "solved", "length": 4.2, "waypoints": true_path, "exact": True, "bracket": None},
    }
    picture = sp.scenario_picture(scenario, [], {}, reference, {})
    assert picture.map is not None and picture.true_optimum.label == "true optimum (map): 4.200 m (exact)"
    fig = figure(picture)
    (image,) = _artists(fig, "map-image")
    grid = scenario.map.load()
    xmin, ymin, xmax, ymax = grid.extent
    assert image.get_extent() == pytest.approx([xmin, xmax, ymin, ymax]) and image.origin == "upper"  # row 0 on top
    rgb = image.get_array()
    occupied, unknown, free = (np.argwhere(grid.occupancy == c)[0] for c in (Cell.OCCUPIED, Cell.UNKNOWN, Cell.FREE))
    assert rgb[tuple(occupied)].max() < 0.3 and 0.5 < rgb[tuple(unknown)].min() < 0.75 and rgb[tuple(free)].min() == 1
    assert image.get_zorder() < min(a.get_zorder() for a in _artists(fig, "obstacles") + _artists(fig, "disks"))
    (true_line,) = _artists(fig, "true-optimum")
    assert np.allclose(true_line.get_xydata(), true_path)
    assert {"occupied (map)", "unknown (map)", "true optimum (map): 4.200 m (exact)"} <= set(_legend_texts(fig))
    ax = fig.axes[0]  # framed on the map's known cells, not the whole image (mostly unknown)
    assert ax.get_xlim()[1] - ax.get_xlim()[0] < 0.5 * (xmax - xmin)


def test_report_of_a_map_sweep_draws_a_map_wide_picture(tb3, monkeypatch):
    from archie_sim.report import write_report
    from archie_sim.sweep import SweepOptions, run_sweep

    monkeypatch.chdir(tb3)
    drawn = []
    real = sp.render_map
    monkeypatch.setattr(sp, "render_map", lambda picture: drawn.append(picture) or real(picture))
    options = SweepOptions(
        paths=("scenarios",),
        planners=("bintree", "optimal"),
        out=tb3 / "out",
        simulate=False,
        repeats=1,
        jobs=1,
        executor="serial",
        plots="none",  # the map-wide picture is drawn whatever --plots says, as the summary plots are
    )
    run_sweep(options, report=lambda s, **k: write_report(s, stream=io.StringIO(), **k), stream=io.StringIO())
    assert (tb3 / "out" / "plots" / "map-tb3_sandbox.png").is_file()
    (picture,) = drawn
    assert picture.name == "tb3_sandbox" and len(picture.queries) == 3
    assert {q.name for q in picture.queries} == {f"tb3_sandbox-q00{k}" for k in range(3)}
    from archie_sim.sweep.folder import SweepDir, read_artifacts

    references = read_artifacts(SweepDir(tb3 / "out")).references  # the sweep stores each query's true optimum
    for q in picture.queries:
        assert q.path_kind == "true optimum"
        assert np.allclose(q.path, references[q.name]["true_optimum"]["waypoints"])
    fig = real(picture)
    try:
        assert len(_artists(fig, "map-image")) == 1
        assert (
            len([a for a in fig.findobj() if str(getattr(a, "get_gid", lambda: "")() or "").startswith("query:")]) == 3
        )
    finally:
        sp.pyplot().close(fig)
    from archie_sim.sweep.folder import written_files

    assert tb3 / "out" / "plots" / "map-tb3_sandbox.png" in written_files(SweepDir(tb3 / "out"))


def test_first_contact_sample_is_kept_in_the_trajectory_file(tmp_path):
    from archie_sim.sweep.folder import read_trajectory, write_trajectory

    ticks = np.arange(0, 301) / 60.0
    trajectory = np.column_stack([ticks, ticks, ticks * 0, ticks * 0])
    contact = ticks[101]  # a tick that 0.02 s thinning drops
    write_trajectory(tmp_path / "t.csv", trajectory)
    assert not np.any(np.isclose(read_trajectory(tmp_path / "t.csv")[:, 0], contact, atol=1e-5))
    write_trajectory(tmp_path / "t.csv", trajectory, keep_times=(contact,))
    kept = read_trajectory(tmp_path / "t.csv")
    assert np.any(np.isclose(kept[:, 0], contact, atol=1e-5))
    assert math.isclose(sp.contact_pose(kept, contact)[0], contact, abs_tol=1e-5)


# --- drawing in parallel, with progress -------------------------------------------------------


def test_pictures_drawn_by_the_pool_are_the_serial_ones(tmp_path, seed_scenarios):
    from archie_sim.report.drawing import draw_all

    pictures = [_picture()] + [sp.scenario_picture(s, [], {}, None, {}) for s in seed_scenarios[:3]]

    def tasks(folder):
        return [(sp.save_picture, (picture, folder / f"{k}.png")) for k, picture in enumerate(pictures)]

    serial = draw_all(tasks(tmp_path / "serial"), len(pictures), jobs=1, stream=io.StringIO())
    said = io.StringIO()
    pooled = draw_all(tasks(tmp_path / "pool") + [(os.getpid, ())], len(pictures) + 1, jobs=2, stream=said, tty=False)
    assert pooled.pop() != os.getpid()  # drawn in a worker process
    assert [p.name for p in pooled] == [p.name for p in serial] == [f"{k}.png" for k in range(len(pictures))]
    for a, b in zip(serial, pooled):
        assert a.read_bytes() == b.read_bytes(), a.name
    lines = said.getvalue().splitlines()
    assert lines[0] == "drawing 5 pictures with 2 processes ..."
    assert lines[-1].startswith("drawing: 5 pictures in ") and lines[-1].endswith(" s")
    assert any(line.startswith("drawing: 3/5 pictures (60 %)") for line in lines[1:-1])


def test_a_failing_picture_fails_the_drawing(tmp_path):
    from archie_sim.report.drawing import draw_all

    bad = (sp.save_picture, ("not a picture", tmp_path / "x.png"))
    with pytest.raises(AttributeError):
        draw_all([bad, bad], 2, jobs=2, stream=io.StringIO(), start_method="fork")  # fork: quick to start


def test_report_and_sweep_pass_jobs_to_the_drawing(monkeypatch, tmp_path):
    from archie_sim.cli import build_parser
    from archie_sim.cli import report as report_cli

    args = build_parser().parse_args(["report", str(tmp_path), "--jobs", "3"])
    assert args.jobs == 3
    seen = {}
    monkeypatch.setattr("archie_sim.report.write_report", lambda sweep, **kw: seen.update(kw))
    report_cli.run(args)
    assert seen["jobs"] == 3


@pytest.mark.sim
def test_a_sweep_keeps_the_first_contact_pose_and_the_report_marks_it(tmp_path, testing_planners, monkeypatch):
    from archie_sim.report import write_report
    from archie_sim.results import read_results
    from archie_sim.scenario import save_scenario
    from archie_sim.sweep import SweepOptions, run_sweep
    from archie_sim.sweep.folder import SweepDir, read_trajectory

    bump = Scenario(name="bump", start=(0.0, 0.0), goal=(1.2, 0.0), obstacles=((0.6, 0.0, 0.15),))
    save_scenario(bump, tmp_path / "maps" / "bump.yaml")
    drawn = []
    real = sp.render
    monkeypatch.setattr(sp, "render", lambda picture: drawn.append(picture) or real(picture))
    options = SweepOptions(
        paths=(str(tmp_path / "maps"),),
        planners=("testing-straight",),
        out=tmp_path / "out",
        simulate=True,
        repeats=1,
        jobs=1,
        executor="serial",
        plots="all",
    )
    run_sweep(options, report=lambda s, **k: write_report(s, stream=io.StringIO(), **k), stream=io.StringIO())
    (row,) = read_results(tmp_path / "out" / "results.csv")
    assert row.sim_touched and row.sim_first_contact_s is not None
    trajectory = read_trajectory(SweepDir(tmp_path / "out").trajectory_file("bump", "testing-straight"))
    (k,) = np.flatnonzero(np.isclose(trajectory[:, 0], row.sim_first_contact_s, atol=1e-5))
    (picture,) = drawn
    (layer,) = picture.planners
    assert layer.contact == pytest.approx((trajectory[k, 1], trajectory[k, 2], row.sim_first_contact_s))
    assert layer.entry == pytest.approx((0.6 - 0.15 - bump.inflation, 0.0))
