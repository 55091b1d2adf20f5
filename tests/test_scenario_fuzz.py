"""Fuzzed scenario files: `validate` never raises, never floods, and names the file and the field
in every line. The mutations (random edits, truncations, type swaps, huge numbers, deep nesting,
alias bombs, long values, invalid UTF-8, special files) come from bench/fuzz_loader.py."""

import importlib.util
import math

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from archie_sim.cli import main
from archie_sim.errors import ScenarioError
from archie_sim.scenario import parse_scenario


@pytest.fixture(scope="module")
def fuzz(repo_root):
    spec = importlib.util.spec_from_file_location("fuzz_loader", repo_root / "bench" / "fuzz_loader.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def validate_one(capsys, fuzz, path):
    code = main(["validate", str(path)])  # anything but an ArchieError escapes and fails the test
    out, err = capsys.readouterr()
    assert code in (0, 2)
    assert fuzz.check_lines(err, [path]) == []
    if code == 0:
        assert err == "" and out.startswith(f"{path}") and ": ok: " in out
    else:
        assert out == "" and err.count("\n") >= 1
    return code


def fuzz_corpus(capsys, fuzz, tmp_path, count, seed):
    codes = [validate_one(capsys, fuzz, path) for path in fuzz.write_corpus(tmp_path / "corpus", count, seed)]
    assert 0 < codes.count(0) < count  # some valid, some not: the mutations do something
    return codes


@pytest.mark.timeout(60)
def test_fuzzed_files_through_validate(capsys, fuzz, tmp_path):
    fuzz_corpus(capsys, fuzz, tmp_path, 300, seed=14)


@pytest.mark.slow
@pytest.mark.timeout(1800)
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fuzzed_files_through_validate_many(capsys, fuzz, tmp_path, seed):
    fuzz_corpus(capsys, fuzz, tmp_path, 3000, seed)


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_fuzz_campaign_through_the_cli(fuzz, tmp_path, capsys):
    argv = ["--files", "1000", "--seed", "5", "--out", str(tmp_path / "campaign"), "--plan-refused", "20"]
    assert fuzz.main(argv) == 0


@pytest.mark.timeout(60)
@pytest.mark.parametrize("kind", ["fifo", "devzero", "empty", "folder", "sparse", "dangling"])
def test_every_special_file_kind(capsys, fuzz, tmp_path, kind):
    path = tmp_path / "special.yaml"
    fuzz.make_special(path, kind)
    assert validate_one(capsys, fuzz, path) == (0 if kind == "folder" else 2)


# hypothesis: documents of any shape, dumped to YAML

_leaf = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=120),
)
_value = st.recursive(
    _leaf,
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=12), inner, max_size=4),
    max_leaves=30,
)
_point = st.lists(st.one_of(st.floats(allow_nan=False, min_value=-1e6, max_value=1e6), _leaf), min_size=0, max_size=4)
_document = st.fixed_dictionaries(
    {},
    optional={
        "schema": st.one_of(st.just(1), _leaf),
        "name": st.one_of(st.from_regex(r"[A-Za-z0-9_-]{1,20}", fullmatch=True), _value),
        "description": _value,
        "start": st.one_of(_point, _value),
        "goal": st.one_of(_point, _value),
        "robot": st.one_of(st.fixed_dictionaries({}, optional={"hip_length": _leaf, "margin": _leaf}), _value),
        "obstacles": st.one_of(st.lists(_point, max_size=6), _value),
        "extra": _value,
    },
)


_extra_keys = st.dictionaries(st.one_of(st.text(max_size=100), _leaf), _value, max_size=2)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_document, _extra_keys, _extra_keys)
def test_any_document_is_a_scenario_or_one_line_per_problem(document, extra, extra_robot):
    document = {**extra, **document}
    if isinstance(document.get("robot"), dict):
        document["robot"] = {**extra_robot, **document["robot"]}
    text = yaml.safe_dump(document, allow_unicode=True)
    try:
        scenario = parse_scenario(text, "doc.yaml")
    except ScenarioError as exc:
        assert exc.problems and str(exc) == exc.problems[0]
        for line in exc.problems:
            assert line.startswith("doc.yaml: ") and "\n" not in line and len(line) <= 300, line
        return
    problem = scenario.problem()  # what validate and plan do next must not fail either
    assert all(math.isfinite(r) for r in problem.radii)
