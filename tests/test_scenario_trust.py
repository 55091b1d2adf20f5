"""The loader on hostile files: no traceback, no hang, no flood; every problem one line."""

import os

import pytest
import yaml

from archie_sim.cli import main
from archie_sim.errors import ScenarioError
from archie_sim.scenario import load_scenarios, parse_scenario, schema
from archie_sim.sweep.catalogue import catalogue, read_text

GOOD = "name: {name}\nstart: [0.0, 0.0]\ngoal: [4.0, 0.0]\nobstacles:\n  - [2.0, 0.0, 0.5]\n"


def write(path, text):
    path.write_text(text)
    return path


def validate(capsys, *paths):
    code = main(["validate", *map(str, paths)])
    out, err = capsys.readouterr()
    return code, out, err.splitlines()


def one_problem(text, source="bad.yaml"):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, source)
    assert "\n" not in str(info.value)
    return str(info.value)


# item 5: what the parser itself cannot take


def test_integer_beyond_the_float_range():
    big = "1" + "0" * 400
    assert one_problem(f"name: a\nstart: [{big}, 0]\ngoal: [1, 0]\nobstacles: []\n") == (
        "bad.yaml: start[0]: too large for a number (beyond 1.8e308), got " + "1" + "0" * 79 + "..."
    )


def test_integer_with_more_digits_than_python_converts():
    message = one_problem(f"name: a\nstart: [{'1' * 5000}, 0]\ngoal: [1, 0]\nobstacles: []\n")
    assert message == "bad.yaml: line 2: not a scenario: an integer of 5000 digits"


@pytest.mark.parametrize("depth", [999, 1000, 5000])
def test_deep_nesting_is_one_line(depth):
    text = "name: a\nstart: " + "[" * depth + "]" * depth + "\ngoal: [1, 0]\nobstacles: []\n"
    assert one_problem(text) == "bad.yaml: line 2: not a scenario: nested deeper than 16 levels"


def test_yaml_bomb_is_refused_at_its_first_alias():
    lines = ["name: a", "start: [0, 0]", "goal: [1, 0]", "a: &a [" + ",".join(['"lol"'] * 9) + "]"]
    for k in range(1, 9):
        prev, this = chr(ord("a") + k - 1), chr(ord("a") + k)
        lines.append(f"{this}: &{this} [" + ",".join([f"*{prev}"] * 9) + "]")
    lines.append("obstacles: *i")
    text = "\n".join(lines) + "\n"
    assert len(text.encode()) < 500
    assert one_problem(text) == "bad.yaml: line 5: not a scenario: YAML aliases (*a) are not allowed"


def test_alias_refused_by_the_libyaml_path_too():
    text = "name: a\nstart: &p [0, 0]\ngoal: *p\nobstacles: []\n"
    with pytest.raises(yaml.YAMLError, match="aliases"):
        yaml.load(text, Loader=schema.FastLoader)
    with pytest.raises(yaml.YAMLError, match="aliases"):
        yaml.load(text, Loader=schema.WordyLoader)
    assert one_problem(text) == "bad.yaml: line 3: not a scenario: YAML aliases (*p) are not allowed"


def test_a_long_list_is_echoed_in_80_characters():
    start = "[" + ", ".join(["0"] * 100_000) + "]"
    message = one_problem(f"name: a\nstart: {start}\ngoal: [1, 0]\nobstacles: []\n")
    assert message == "bad.yaml: start: expected a list [x, y] of 2 numbers, got " + ("[" + "0, " * 30)[:80] + "..."


def test_a_long_name_and_a_long_key_are_bounded():
    message = one_problem("name: " + "x" * 10_000 + "!\nstart: [0, 0]\ngoal: [1, 0]\nobstacles: []\n")
    assert message == "bad.yaml: name: expected letters, digits, '-' or '_', got '" + "x" * 79 + "..."
    message = one_problem("name: a\n" + "k" * 1000 + ": 1\nstart: [0, 0]\ngoal: [1, 0]\nobstacles: []\n")
    assert message.startswith("bad.yaml: " + "k" * 80 + "...: unknown key (allowed: ") and len(message) < 300
    assert one_problem("n:ame: a\nstart: [0, 0]\ngoal: [1, 0]\nobstacles: []\n").startswith(
        "bad.yaml: 'n:ame': unknown key; did you mean 'name'?"
    )


def test_an_impossible_date_is_one_line():
    assert one_problem("name: a\nstart: [2020-13-45, 0]\ngoal: [1, 0]\nobstacles: []\n") == (
        "bad.yaml: line 2: not a scenario: not a valid date or time: '2020-13-45'"
    )


def test_a_long_tag_and_a_key_with_a_newline_stay_one_short_line():
    message = one_problem("name: !" + "t" * 1000 + " a\nstart: [0, 0]\ngoal: [1, 0]\nobstacles: []\n")
    assert message.startswith("bad.yaml: line 1: not valid YAML: could not determine a constructor for the tag")
    assert message.endswith("...") and len(message) <= 300
    assert one_problem('name: a\n"x\\ny": 1\nstart: [0, 0]\ngoal: [1, 0]\nobstacles: []\n') == (
        "bad.yaml: 'x\\ny': unknown key "
        "(allowed: schema, name, description, start, goal, robot, obstacles, map, sensing)"
    )


def test_a_file_name_with_a_newline_stays_one_line(tmp_path, capsys):
    odd = write(tmp_path / "we\nird.yaml", "name: [\n")
    code, _, err = validate(capsys, odd)
    what = "line 2: not valid YAML: expected the node content, but found '<stream end>'"
    assert (code, err) == (2, [f"{tmp_path}/we\\nird.yaml: {what}"])


@pytest.mark.timeout(20)
def test_symlink_to_dev_zero_is_not_read(tmp_path, capsys):
    link = tmp_path / "zero.yaml"
    link.symlink_to("/dev/zero")
    code, _, err = validate(capsys, link)
    assert (code, err) == (2, [f"{link}: (file): not a regular file (a character device)"])


@pytest.mark.timeout(20)
def test_fifo_is_never_opened(tmp_path, capsys):
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    code, _, err = validate(capsys, fifo)
    assert (code, err) == (2, [f"{fifo}: (file): not a regular file (a FIFO)"])
    code, _, err = validate(capsys, tmp_path)  # found in a folder: refused the same way, not skipped
    assert (code, err) == (2, [f"{fifo}: (file): not a regular file (a FIFO)"])
    with pytest.raises(ScenarioError, match="not a regular file"):
        read_text(str(fifo))


def test_fifo_and_device_are_not_even_opened(tmp_path, capsys, monkeypatch):
    fifo, zero = tmp_path / "pipe.yaml", tmp_path / "zero.yaml"
    os.mkfifo(fifo)
    zero.symlink_to("/dev/zero")
    opened = []
    real = os.open

    def spy(path, *args, **kwargs):
        opened.append(os.fspath(path))
        return real(path, *args, **kwargs)

    monkeypatch.setattr(os, "open", spy)
    code, _, err = validate(capsys, fifo, zero)
    assert code == 2 and len(err) == 2
    assert str(fifo) not in opened and str(zero) not in opened


def test_file_larger_than_the_limit_is_not_read(tmp_path, capsys):
    big = tmp_path / "big.yaml"
    with open(big, "wb") as handle:
        handle.truncate(schema.MAX_FILE_BYTES + 1)  # sparse: nothing is written
    code, _, err = validate(capsys, big)
    assert (code, err) == (2, [f"{big}: (file): larger than the 64 MB limit ({schema.MAX_FILE_BYTES + 1} bytes)"])
    with pytest.raises(ScenarioError, match="64 MB"):
        read_text(str(big))


def test_radii_that_overflow_once_inflated_name_the_file_and_validate_goes_on(tmp_path, capsys):
    bad = write(
        tmp_path / "a.yaml",
        GOOD.format(name="a").replace("0.5]", "1.0e+308]") + "robot: {hip_length: 1.7e+308, margin: 0}\n",
    )
    good = write(tmp_path / "b.yaml", GOOD.format(name="b"))
    code, out, err = validate(capsys, bad, good)
    assert code == 2
    # beyond the supported range (+-1e12 m) already as numbers
    assert err == [
        f"{bad}: robot.hip_length: must be within +-1e+12 m, got 1.7e+308",
        f"{bad}: obstacles[0][2]: must be within +-1e+12 m, got 1e+308",
    ]
    assert out == f"{good}: ok: b, 1 obstacles\n"
    wide = write(
        tmp_path / "c.yaml",
        GOOD.format(name="c").replace("0.5]", "9.0e+11]") + "robot: {hip_length: 4.0e+11, margin: 0}\n",
    )
    code, out, err = validate(capsys, wide, good)
    assert code == 2
    assert err == [
        f"{wide}: obstacles[0][2]: planning radius r + hip_length / 2 + margin = 1100000000000.0 m exceeds 1e+12 m"
    ]
    assert out == f"{good}: ok: b, 1 obstacles\n"


def test_validate_goes_on_when_the_planning_problem_refuses_a_file(tmp_path, capsys, monkeypatch):
    from archie_sim.scenario import Scenario
    from planner.errors import ProblemError

    a = write(tmp_path / "a.yaml", GOOD.format(name="a"))
    b = write(tmp_path / "b.yaml", GOOD.format(name="b"))
    real = Scenario.problem

    def problem(self):
        if self.name == "a":
            raise ProblemError("disks: not finite")
        return real(self)

    monkeypatch.setattr(Scenario, "problem", problem)
    code, out, err = validate(capsys, a, b)
    assert (code, err, out) == (2, [f"{a}: (problem): disks: not finite"], f"{b}: ok: b, 1 obstacles\n")


def test_folders_passed_explicitly_that_hold_nothing(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    code, _, err = validate(capsys, empty)
    assert (code, err) == (2, [f"{empty}: (folder): no scenario files (*.yaml, *.yml) found"])
    assert main(["plan", str(empty)]) == 2
    assert capsys.readouterr().err == f"archie-sim plan: {empty}: (folder): no scenario files (*.yaml, *.yml) found\n"
    assert main(["sweep", str(empty), "--no-sim", "--planners", "optimal", "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err == f"archie-sim sweep: {empty}: (folder): no scenario files (*.yaml, *.yml) found\n"
    assert not (tmp_path / "out").exists()


def test_unreadable_folder(tmp_path, capsys, monkeypatch):
    locked = tmp_path / "locked"
    locked.mkdir()
    real = os.scandir

    def scandir(path="."):
        if os.fspath(path) == str(locked):
            raise PermissionError(13, "Permission denied", str(locked))
        return real(path)

    monkeypatch.setattr(os, "scandir", scandir)
    code, _, err = validate(capsys, locked)
    assert (code, err) == (2, [f"{locked}: (folder): cannot be read: Permission denied"])


# item 6: what users mean


@pytest.mark.parametrize(
    "text, value",
    [("1e6", 1e6), ("-2E+3", -2000.0), ("1.5e-3", 1.5e-3), ("1_0e1", 100.0), (".5e1", 5.0), ("3", 3), ("1.0e+6", 1e6)],
)
@pytest.mark.parametrize("loader", ["FastLoader", "WordyLoader"])
def test_exponent_without_dot_is_a_number(text, value, loader):
    data = yaml.load(f"x: {text}\ny: 1e6x\n", Loader=getattr(schema, loader))
    assert data["x"] == value and type(data["x"]) is type(value)
    assert data["y"] == "1e6x"
    assert parse_scenario(f"name: a\nstart: [{text}, 0]\ngoal: [1, 0]\nobstacles: []\n").start == (value, 0.0)


def test_an_empty_file_says_so(tmp_path, capsys):
    empty = write(tmp_path / "empty.yaml", "# nothing yet\n")
    code, _, err = validate(capsys, empty)
    assert (code, err) == (2, [f"{empty}: (top level): expected a mapping of keys, got nothing (an empty document)"])


def test_name_with_a_trailing_newline_is_refused():
    assert one_problem('name: "abc\\n"\nstart: [0, 0]\ngoal: [1, 0]\nobstacles: []\n') == (
        "bad.yaml: name: expected letters, digits, '-' or '_', got 'abc\\n'"
    )


def test_names_that_write_the_same_files_clash(tmp_path, capsys):
    a = write(tmp_path / "a.yaml", GOOD.format(name="dup"))
    b = write(tmp_path / "b.yaml", GOOD.format(name="_dup_"))
    c = write(tmp_path / "c.yaml", GOOD.format(name="other"))
    line = f"{b}: name: '_dup_' writes the same files as 'dup' of {a}"
    with pytest.raises(ScenarioError) as info:
        load_scenarios([tmp_path])
    assert str(info.value) == line
    with pytest.raises(ScenarioError) as info:
        catalogue([str(tmp_path)])
    assert str(info.value) == line
    code, out, err = validate(capsys, a, b, c)
    assert (code, err) == (2, [line])
    assert out.splitlines()[-1] == f"{c}: ok: other, 1 obstacles"


def test_same_name_twice_in_validate_keeps_its_line(tmp_path, capsys):
    a = write(tmp_path / "a.yaml", GOOD.format(name="dup"))
    b = write(tmp_path / "b.yaml", GOOD.format(name="dup"))
    code, _, err = validate(capsys, a, b)
    assert (code, err) == (2, [f"{b}: name: 'dup' is also the name of {a}"])


# item 7: every problem of a file, and every file


SIX_MISTAKES = """\
name: fig 87
start: [0.0, zero]
goal: [4.0]
robot: {hip_length: -1, margn: 0.1}
obstacles:
  - [1.0, 1.0, -0.5]
"""


def test_validate_reports_every_problem_one_line_each(tmp_path, capsys):
    bad = write(tmp_path / "six.yaml", SIX_MISTAKES)
    good = write(tmp_path / "good.yaml", GOOD.format(name="fine"))
    code, out, err = validate(capsys, bad, good)
    assert code == 2
    assert err == [
        f"{bad}: name: expected letters, digits, '-' or '_', got 'fig 87'",
        f"{bad}: start[1]: expected a number, got str 'zero'",
        f"{bad}: goal: expected a list [x, y] of 2 numbers, got [4.0]",
        f"{bad}: robot.margn: unknown key; did you mean 'margin'?",
        f"{bad}: robot.hip_length: must not be negative, got -1.0",
        f"{bad}: obstacles[0][2]: radius must not be negative, got -0.5",
    ]
    assert out == f"{good}: ok: fine, 1 obstacles\n"


def test_problems_beyond_the_cap_are_counted_on_one_line(tmp_path, capsys):
    bad = write(
        tmp_path / "many.yaml",
        "name: a\nstart: [0, 0]\ngoal: [1, 0]\nobstacles:\n" + "".join(f"  - [{i}, 0, -1]\n" for i in range(1000)),
    )
    code, _, err = validate(capsys, bad)
    assert code == 2 and len(err) == schema.MAX_PROBLEMS + 1
    assert err[-1] == f"{bad}: (file): {1000 - schema.MAX_PROBLEMS} more problems not shown"


def test_the_first_problem_is_what_plan_says(tmp_path, capsys):
    bad = write(tmp_path / "six.yaml", SIX_MISTAKES)
    assert main(["plan", str(bad)]) == 2
    expected = f"archie-sim plan: {bad}: name: expected letters, digits, '-' or '_', got 'fig 87'\n"
    assert capsys.readouterr().err == expected


# the shared "did you mean"


def test_suggest():
    from planner.errors import suggest

    assert suggest("gaol", ["goal", "start"]) == "; did you mean 'goal'?"
    assert suggest("zzz", ["goal", "start"]) == ""
    assert suggest("zzz", ["goal"], " (known: goal)") == " (known: goal)"
    assert suggest("g" * 10_000, ["goal"]) == ""


# a schema-2 scenario's map YAML is read as boundedly as a scenario file


@pytest.mark.timeout(20)
def test_a_map_yaml_bomb_or_fifo_is_one_line(tmp_path, capsys):
    bomb = write(tmp_path / "bomb-map.yaml", 'a: &a ["x","x","x"]\nb: &b [*a,*a,*a]\nimage: *b\n')
    os.mkfifo(tmp_path / "pipe-map.yaml")
    lines = []
    for i, (map_file, expected) in enumerate(
        [
            ("bomb-map.yaml", f"map.file: {bomb}: line 2: not a scenario: YAML aliases (*a) are not allowed"),
            ("pipe-map.yaml", "map.file: pipe-map.yaml: no such map file"),
        ]
    ):
        text = "schema: 2\n" + GOOD.format(name=f"s{i}") + f"map: {{file: {map_file}}}\n"
        scenario = write(tmp_path / f"s{i}.yaml", text)
        code, _, err = validate(capsys, scenario)
        assert code == 2 and len(err) == 1 and err[0].startswith(f"{scenario}: {expected}"), err
        lines += err
    assert all(len(text) < 300 for text in lines)
