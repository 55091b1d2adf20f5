"""bintree-plus's tightening rebuilds a run of waypoints around the disk the taut string rests
on: the run's own disk, or where wrapping that one is not free, the first disk the straight
leg between the run's neighbours enters (`Tightener._rebuild`). Checked against closed-form
tangent-arc-tangent paths."""

import math

import numpy as np
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from planner.bintree_plus import BintreePlusPlanner
from planner.bintree_plus.disks import DiskSet
from planner.bintree_plus.tighten import Tightener
from planner.check import polyline_clearance
from planner.problem import Problem, Query, World, polyline_length

TIGHT_STEP = BintreePlusPlanner().tight_step


def tightener(centres, radii) -> Tightener:
    world = World(np.array(centres, dtype=float), np.array(radii, dtype=float))
    params = BintreePlusPlanner()
    query = Query(np.array([-50.0, -50.0]), np.array([50.0, -50.0]))
    disks = DiskSet(Problem(world=world, query=query), params.first_entered, params.grid_from)
    return Tightener(disks, TIGHT_STEP)


def over_the_top(p, q, centre, r, samples: int = 400):
    """The shortest path from p to q over the top of the disk (centre, r) (the disk on its
    right, clockwise), p and q left and right of it on the x axis: its length and the path
    sampled as a polyline (its arc a hair outside the circle)."""
    cx, cy = centre
    ends = []
    for point, sign in ((p, 1.0), (q, -1.0)):
        dx, dy = point[0] - cx, point[1] - cy
        d = math.hypot(dx, dy)
        # of the two tangent points the upper one: p's at its angle minus acos, q's plus
        ends.append((math.atan2(dy, dx) - sign * math.acos(r / d), math.sqrt(d * d - r * r)))
    (a1, l1), (a2, l2) = ends
    a1 %= 2 * math.pi
    a2 %= 2 * math.pi
    sweep = (a1 - a2) % (2 * math.pi)  # clockwise from p's tangent point to q's
    arc = [a1 - sweep * k / samples for k in range(samples + 1)]
    rho = r * (1 + 1e-9)
    path = [p, *([cx + rho * math.cos(a), cy + rho * math.sin(a)] for a in arc), q]
    return l1 + l2 + r * sweep, np.array(path, dtype=float), sweep


def test_a_run_around_a_disk_the_string_does_not_rest_on_is_rebuilt_around_the_one_it_does():
    """A run over disk A (the search's waypoint above it) whose wrap around A would enter the
    larger disk B in front of it: rebuilt over B, the first disk the straight leg enters, as
    the exact tangent-arc-tangent path over B (plus at most the circumscription's excess)."""
    prev, nxt = np.array([0.0, 0.0]), np.array([10.0, 0.0])
    b_centre, b_r = (4.0, 0.6), 0.8  # B: index 0
    a_centre, a_r = (6.5, 0.3), 0.4  # A: index 1
    tight = tightener([b_centre, a_centre], [b_r, a_r])
    run = [np.array([6.5, 3.0])]
    assert not polyline_clearance(np.array([prev, run[0], nxt]), tight.disks.centres, tight.disks.radii).collides
    rebuilt = tight._rebuild(prev, nxt, 1, run)
    assert rebuilt is not None
    points, disk = rebuilt
    assert disk == 0
    path = np.array([prev, *points, nxt])
    assert not polyline_clearance(path, tight.disks.centres, tight.disks.radii).collides
    exact, _sampled, sweep = over_the_top(prev, nxt, b_centre, b_r)
    excess = b_r * sweep * (math.tan(TIGHT_STEP / 2) / (TIGHT_STEP / 2) - 1)
    assert exact - 1e-9 <= polyline_length(path) <= exact + excess + 1e-9
    # rewrap makes the same change in a path
    points, labels, changed = tight.rewrap([prev, *run, nxt], [-1, 1, -1])
    assert changed and labels[1:-1] == [0] * (len(labels) - 2)


def test_a_run_already_taut_around_the_blocker_is_left_alone():
    """A run that already is the rebuilt wrap over B (but labelled A) gives nothing shorter:
    no rebuild, so rewrap reports no change and its passes end."""
    prev, nxt = np.array([0.0, 0.0]), np.array([10.0, 0.0])
    tight = tightener([(4.0, 0.6), (6.5, 0.3)], [0.8, 0.4])
    points, disk = tight._rebuild(prev, nxt, 1, [np.array([6.5, 3.0])])
    assert disk == 0
    assert tight._rebuild(prev, nxt, 1, points) is None
    assert tight._rebuild(prev, nxt, 0, points) is None


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    length=st.floats(4.0, 12.0),
    b=st.tuples(st.floats(0.2, 0.8), st.floats(0.0, 0.9), st.floats(0.3, 1.2)),
    a=st.tuples(st.floats(0.1, 0.9), st.floats(0.05, 1.5), st.floats(0.2, 1.0)),
    up=st.floats(0.5, 5.0),
)
def test_a_rebuilt_run_is_the_shortest_free_wrap_of_its_own_disk_or_the_blocker(length, b, a, up):
    """A run of one waypoint over disk A between p = (0, 0) and q = (length, 0), with disk B
    across the straight leg p -> q and A clear of it: the rebuilt run is the exact path over A
    where that is free, else the exact path over B where that is free, else nothing (each up
    to the circumscription's excess); cases within 1 mm of changing their answer are left out."""
    p, q = np.array([0.0, 0.0]), np.array([length, 0.0])
    b_centre, b_r = (b[0] * length, b[1] * b[2]), b[2]  # enters the leg p -> q by at least 0.1 R
    a_r = a[2]
    a_centre = (a[0] * length, a_r + a[1])  # clear of the leg p -> q
    centres, radii = np.array([b_centre, a_centre]), np.array([b_r, a_r])
    assume(math.dist(b_centre, a_centre) > b_r + a_r + 1e-3)  # apart: one disk at a time
    assume(all(math.dist(end, c) > r + 1e-3 for end in (p, q) for c, r in zip(centres, radii)))
    run = [np.array([a_centre[0], a_centre[1] + a_r + up])]
    assume(polyline_clearance(np.array([p, run[0], q]), centres, radii).value > 1e-3)

    def free_over(k):
        exact, sampled, sweep = over_the_top(p, q, centres[k], radii[k])
        gap = polyline_clearance(sampled, centres[1 - k : 2 - k], radii[1 - k : 2 - k]).value
        return exact, sweep, gap

    over_a, over_b = free_over(1), free_over(0)
    assume(abs(over_a[2]) > 1e-3 and abs(over_b[2]) > 1e-3)
    if over_a[2] > 0:
        expected = 1, over_a
    elif over_b[2] > 0:
        expected = 0, over_b
    else:
        expected = None
    event(f"rebuilt around {['B', 'A', 'nothing'][-1 if expected is None else expected[0]]}")
    rebuilt = tightener(centres, radii)._rebuild(p, q, 1, run)
    if expected is None:
        assert rebuilt is None
        return
    assert rebuilt is not None
    points, disk = rebuilt
    k, (exact, sweep, _gap) = expected
    assert disk == k
    path = np.array([p, *points, q])
    assert not polyline_clearance(path, centres, radii).collides
    excess = radii[k] * sweep * (math.tan(TIGHT_STEP / 2) / (TIGHT_STEP / 2) - 1)
    assert exact - 1e-9 <= polyline_length(path) <= exact + excess + 1e-9


def test_a_disk_the_rebuilt_path_no_longer_needs_is_dropped():
    """A path over disk P, then over disk D much higher up: P's run is needed on the way to
    D's old waypoint, but once D's run is rebuilt from the point before P (the start), the
    tangent path over D passes below P: P's run is dropped, and the path is the exact one
    over D."""
    start, goal = np.array([0.0, 0.0]), np.array([10.0, 0.0])
    d_centre, d_r = (6.0, 0.5), 1.0  # index 0
    p_centre, p_r = (3.0, 1.4), 0.3  # index 1
    tight = tightener([d_centre, p_centre], [d_r, p_r])
    points = [start, np.array([3.0, 2.0]), np.array([6.0, 3.0]), goal]
    labels = [-1, 1, 0, -1]
    centres, radii = tight.disks.centres, tight.disks.radii
    assert not polyline_clearance(np.array(points), centres, radii).collides
    out, out_labels, changed = tight.rewrap(points, labels)
    assert changed and 1 not in out_labels and out_labels[1:-1] == [0] * (len(out_labels) - 2)
    path = np.array(out)
    assert not polyline_clearance(path, centres, radii).collides
    exact, _sampled, sweep = over_the_top(start, goal, d_centre, d_r)
    excess = d_r * sweep * (math.tan(TIGHT_STEP / 2) / (TIGHT_STEP / 2) - 1)
    assert exact - 1e-9 <= polyline_length(path) <= exact + excess + 1e-9


def searched_paths() -> list:
    """``(tightener, points, labels)`` of bintree-plus's search (before tightening) both ways
    on two generated 600-disk fields with clusters (the grid in use)."""
    from archie_sim.scenario.generate import generate_scenarios
    from planner.bintree_plus.call import PlanningCall

    out = []
    for scenario in generate_scenarios(2, 600, clusters=5, seed=31):
        problem = scenario.problem()
        for query in (problem.query, Query(problem.query.goal, problem.query.start)):
            call = PlanningCall(BintreePlusPlanner(), Problem(world=problem.world, query=query))
            assert call.disks.grid is not None
            points, labels = call.search.best_first()
            out.append((call.tightener, points, labels))
    return out


def count_calls(monkeypatch, owner, name: str) -> dict:
    """Replace the method `name` of class `owner` by one that counts its calls in the returned
    ``{"n": calls}`` and then calls the original."""
    calls = {"n": 0}
    original = getattr(owner, name)

    def counted(self, *args):
        calls["n"] += 1
        return original(self, *args)

    monkeypatch.setattr(owner, name, counted)
    return calls


def test_the_quick_refusal_of_a_dropped_disk_changes_no_answer_and_saves_checks(monkeypatch):
    """`Tightener._misses` refuses a run that would drop a disk the path needs before the
    full check: rewrap gives the same paths without it (every candidate checked in full), and
    fewer full checks are made with it."""
    paths = [(tight, *tight.shortcut(points, labels)) for tight, points, labels in searched_paths()]
    full_checks = count_calls(monkeypatch, Tightener, "_wrap_free")
    quick = [tight.rewrap(points, labels) for tight, points, labels in paths]
    with_refusal = full_checks["n"]
    monkeypatch.setattr(Tightener, "_misses", lambda self, cand, disk: True)
    full_checks["n"] = 0
    plain = [tight.rewrap(points, labels) for tight, points, labels in paths]
    for (qp, ql, qc), (pp, pl, pc) in zip(quick, plain):
        assert ql == pl and qc == pc and np.array_equal(np.array(qp), np.array(pp))
    assert with_refusal < full_checks["n"]


def test_shortcuts_test_the_wrapped_disks_before_the_grid_and_change_no_answer(monkeypatch):
    """On a map with the grid, `Tightener.shortcut` tests a leg against the disks the path
    wraps in between before walking the grid: the same shortcuts as walking every leg, with
    fewer walks."""
    paths = searched_paths()
    walks = count_calls(monkeypatch, DiskSet, "_grid_first_blocker")
    quick = [tight.shortcut(points, labels) for tight, points, labels in paths]
    with_test = walks["n"]
    monkeypatch.setattr(DiskSet, "local_free", lambda self, ax, ay, bx, by, disks: True)
    walks["n"] = 0
    plain = [tight.shortcut(points, labels) for tight, points, labels in paths]
    for (qp, ql), (pp, pl) in zip(quick, plain):
        assert ql == pl and np.array_equal(np.array(qp), np.array(pp))
    assert with_test < walks["n"]
