"""`generate`: deterministic, start and goal free, counts and ranges honoured."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from archie_sim.cli import main
from archie_sim.scenario import load_scenarios
from archie_sim.scenario.generate import GenerateError, generate_scenarios, parse_obstacles


def test_same_seed_same_scenarios_and_prefix_stable():
    a = generate_scenarios(4, "5-40", clusters=2, seed=7)
    b = generate_scenarios(4, "5-40", clusters=2, seed=7)
    assert a == b
    assert generate_scenarios(2, "5-40", clusters=2, seed=7) == a[:2]
    assert generate_scenarios(4, "5-40", clusters=2, seed=8) != a


def test_names_counts_and_range():
    scenarios = generate_scenarios(20, (5, 12), seed=1)
    counts = [s.n_obstacles for s in scenarios]
    assert min(counts) >= 5 and max(counts) <= 12 and len(set(counts)) > 1
    for i, s in enumerate(scenarios):
        assert s.name == f"gen-s1-n{s.n_obstacles}-{i:04d}"


@settings(max_examples=30, deadline=None)
@given(n=st.integers(0, 60), clusters=st.integers(0, 4), seed=st.integers(0, 2**31))
def test_start_and_goal_outside_every_planning_radius(n, clusters, seed):
    (s,) = generate_scenarios(1, n, clusters=clusters, seed=seed)
    assert s.n_obstacles == n
    problem = s.problem()
    assert problem.endpoint_status() is None
    for point in (problem.start, problem.goal):
        if n:
            assert np.all(np.hypot(*(problem.centres - point).T) > problem.radii)
    # start near (0, 0), goal near the opposite corner
    assert s.goal[0] > s.start[0] and s.goal[1] > s.start[1]


def test_clusters_make_overlapping_disks():
    (s,) = generate_scenarios(1, 30, clusters=3, seed=2)
    disks = np.array(s.obstacles)
    d = np.hypot(*(disks[:, None, :2] - disks[None, :, :2]).transpose(2, 0, 1))
    overlap = d < disks[:, None, 2] + disks[None, :, 2]
    np.fill_diagonal(overlap, False)
    assert overlap.sum() >= 2 * 3


def test_bad_arguments():
    with pytest.raises(GenerateError, match="--obstacles"):
        parse_obstacles("9-3")
    with pytest.raises(GenerateError, match="--obstacles"):
        parse_obstacles("many")
    with pytest.raises(GenerateError, match="--radius"):
        generate_scenarios(1, 3, radius=(0.5, 0.1))


def test_command_writes_identical_files(tmp_path):
    for out in ("a", "b"):
        assert (
            main(
                [
                    "generate",
                    "--count",
                    "3",
                    "--obstacles",
                    "5-20",
                    "--clusters",
                    "1",
                    "--seed",
                    "4",
                    "--out",
                    str(tmp_path / out),
                ]
            )
            == 0
        )
    files_a = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert len(files_a) == 3
    for name in files_a:
        assert (tmp_path / "a" / name).read_text() == (tmp_path / "b" / name).read_text()
    loaded = load_scenarios([tmp_path / "a"])
    assert [s.name for s in loaded] == [f[:-5] for f in files_a]
    assert main(["generate", "--count", "1", "--obstacles", "x", "--out", str(tmp_path)]) == 2
