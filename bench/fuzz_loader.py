"""Fuzz the scenario loader through the CLI: mutated scenario files, `validate` and `plan`.

    python bench/fuzz_loader.py [--files 10000] [--seed 0] [--batch 200] [--timeout 120]
                                [--plan-batch 50] [--out DIR]

Writes `--files` mutated scenario files (random edits, truncations, type swaps, huge numbers,
deep nesting, alias bombs, long values, binary junk, special files: a FIFO, a link to
/dev/zero, an empty file, a folder, a sparse file over the size limit), then runs
``archie-sim validate`` on them in batches and ``archie-sim plan --planner optimal`` on the
files validate accepted (in batches) and on a sample of the refused ones (one per call), each
call under a timeout. It prints the counts: files, calls, crashes (a traceback or an exit code
other than 0 and 2), hangs (a call over the timeout), unclear lines (a stderr line that does not
start with one of the call's files and name a field, or longer than 300 characters) and
warnings (a Python warning on stderr, e.g. numpy's overflow in a planner; its indented source
line is not counted again).

`mutated_text(rng, base, index)` and `check_lines` are also used by tests/test_scenario_fuzz.py.
"""

from __future__ import annotations

import argparse
import os
import random
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAX_LINE = 300
SPECIAL = ("fifo", "devzero", "empty", "folder", "sparse", "dangling")

BASE = """\
schema: 1
name: NAME
description: a fuzzed map
start: [0.0, 0.0]
goal: [4.0, 0.5]
robot:
  hip_length: 0.3
  margin: 0.05
obstacles:
  - [1.0, 1.0, 0.5]
  - [2.0, -0.5, 0.3]
  - [3.0, 1.5, 0.4]
"""

_NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
_PALETTE = "[]{}:,-#&*!|>'\"\n\t ?%@`0123456789.eE+abcxyz_\\"
_VALUES = (
    "null",
    "true",
    "no",
    "~",
    "''",
    "text",
    "[]",
    "{}",
    "[1]",
    "[1, 2, 3, 4]",
    "{a: 1}",
    "1e6",
    "1E-3",
    ".5e1",
    "1e309",
    "-1e309",
    "1.7e+308",
    "-1.7e308",
    "4.9e-324",
    ".nan",
    ".inf",
    "-.inf",
    "0x1F",
    "0o17",
    "1_000",
    "1:30",
    "2020-01-01",
    "2020-13-45",
    "2001-12-14t21:59:43.10-05:00",
    "!!binary aGVsbG8=",
    "!!str 3",
    "!!float 1",
    "!!int x",
    "!!python/object:os.system {}",
    "!!set {a, b}",
    "!!omap [a: 1]",
    "&a 1",
    "*a",
    "*nope",
    "'1e6'",
    '"\\x00"',
    '"\\ud800"',
    '"abc\\n"',
    "-0",
    "0",
    "-1",
    "1" + "0" * 400,
    "9" * 5000,
    "[" + ", ".join(["0"] * 3000) + "]",
    "x" * 5000,
    "|\n  block\n  text",
    ">\n  folded",
)


def _bomb(rng: random.Random) -> str:
    width, depth = rng.randint(2, 9), rng.randint(2, 9)
    lines = ['l0: &l0 ["lol"' + ', "lol"' * (width - 1) + "]"]
    for k in range(1, depth):
        lines.append(f"l{k}: &l{k} [" + ", ".join([f"*l{k - 1}"] * width) + "]")
    return "\n".join(lines) + f"\n{rng.choice(['obstacles', 'start', 'robot', 'extra'])}: *l{depth - 1}\n"


def _nest(depth: int, rng: random.Random) -> str:
    if rng.random() < 0.5:
        return "[" * depth + "]" * depth
    return "{a: " * depth + "1" + "}" * depth


def _mutate_once(rng: random.Random, text: str) -> str:
    kind = rng.randrange(12)
    if kind == 0 and text:  # random character edits
        chars = list(text)
        for _ in range(rng.randint(1, 8)):
            at = rng.randrange(len(chars) + 1)
            op = rng.randrange(3)
            if op == 0 and at < len(chars):
                chars[at] = rng.choice(_PALETTE)
            elif op == 1:
                chars.insert(at, rng.choice(_PALETTE))
            elif at < len(chars):
                del chars[at]
        return "".join(chars)
    if kind == 1:  # truncation
        return text[: rng.randrange(len(text) + 1)]
    if kind == 2:  # a number swapped for another value or type
        numbers = list(_NUMBER.finditer(text))
        if numbers:
            m = rng.choice(numbers)
            return text[: m.start()] + rng.choice(_VALUES) + text[m.end() :]
    if kind == 3:  # a whole value swapped
        lines = text.splitlines(keepends=True)
        keyed = [i for i, s in enumerate(lines) if re.match(r"\s*[a-z_]+:", s)]
        if keyed:
            i = rng.choice(keyed)
            key = lines[i].split(":", 1)[0]
            lines[i] = f"{key}: {rng.choice(_VALUES)}\n"
            return "".join(lines)
    if kind == 4:  # huge or tiny numbers
        numbers = list(_NUMBER.finditer(text))
        if numbers:
            m = rng.choice(numbers)
            value = rng.choice(
                [
                    "1" + "0" * rng.randint(300, 5000),
                    f"1e{rng.randint(300, 400)}",
                    f"-{rng.random()}e308",
                    "1e-400",
                    f"{rng.random() * 10.0 ** rng.randint(0, 308)!r}",
                ]
            )
            return text[: m.start()] + value + text[m.end() :]
    if kind == 5:  # deep nesting
        depth = rng.choice([15, 16, 17, 100, 999, 1000, 1001, 3000])
        numbers = list(_NUMBER.finditer(text))
        if numbers:
            m = rng.choice(numbers)
            return text[: m.start()] + _nest(depth, rng) + text[m.end() :]
    if kind == 6:  # a bomb
        return text + _bomb(rng)
    if kind == 7:  # key typos, duplicates, losses
        keys = ["name", "start", "goal", "obstacles", "robot", "hip_length", "margin", "schema", "description"]
        key = rng.choice(keys)
        op = rng.randrange(3)
        if op == 0:
            return text.replace(f"{key}:", f"{key[:-1]}{rng.choice('xyz')}{key[-1]}:", 1)
        if op == 1:
            return text + f"{key}: {rng.choice(_VALUES)}\n"
        return re.sub(rf"(?m)^\s*{key}:.*\n", "", text, count=1)
    if kind == 8:  # long values
        field = rng.choice(["name", "description"])
        value = rng.choice(["x" * rng.randint(90, 20000), "a b" * 1000, "ü" * 5000, "'" + "q" * 4000 + "'"])
        return re.sub(rf"(?m)^{field}:.*$", lambda _: f"{field}: {value}", text, count=1)
    if kind == 9:  # many obstacles or elements
        count = rng.choice([100, 1000, 1000, 10000])
        if rng.random() < 0.5:
            return text.replace("start: [0.0, 0.0]", "start: [" + ", ".join(["0"] * count) + "]")
        row = rng.choice(["[1, 2, -1]", "[1, 2]", "[x, 2, 1]", "[5.0, 5.0, 0.1]"])
        return text + "".join(f"  - {row}\n" for _ in range(count)) if text.rstrip().endswith("]") else text
    if kind == 10:  # YAML oddities
        return rng.choice(
            [
                "---\n" + text + "---\n" + text,
                "\ufeff" + text,
                text.replace("  ", "\t", 1),
                text + "\n...\n",
                "%YAML 1.1\n---\n" + text,
                "%TAG ! tag:x,2000:\n---\n" + text,
                "&top " + text,
                text + "? [a]\n: 1\n",
                text.replace("\n", "\r\n"),
                text + "\x00",
                "- " + text.replace("\n", "\n  "),
            ]
        )
    return text  # kind 11, or a mutation that found nothing to change: a valid file now and then


def mutated_text(rng: random.Random, base: str, index: int) -> str | bytes:
    """One fuzzed scenario file: `base` with a unique name, mutated 0 to 3 times; now and then
    raw bytes (invalid UTF-8)."""
    text = base.replace("NAME", f"fuzz{index}")
    for _ in range(rng.choice([0, 1, 1, 2, 3])):
        text = _mutate_once(rng, text)
    if rng.random() < 0.03:
        data = bytearray(text.encode("utf-8", "surrogatepass"))
        for _ in range(rng.randint(1, 5)):
            data.insert(rng.randrange(len(data) + 1), rng.randrange(128, 256))
        return bytes(data)
    return text


def base_texts() -> list[str]:
    """The fuzz bases: one hand-written map and the seed maps (their names replaced)."""
    texts = [BASE]
    seed = ROOT / "archie_sim" / "scenario" / "seed"
    for path in sorted(seed.glob("*.yaml")):
        texts.append(re.sub(r"(?m)^name: .*$", "name: NAME", path.read_text()))
    return texts


def make_special(path: Path, kind: str, index: int = 0) -> None:
    """A special file at `path`: one of `SPECIAL` (a "folder" holds one valid scenario)."""
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "devzero":
        path.symlink_to("/dev/zero")
    elif kind == "empty":
        path.write_text("")
    elif kind == "folder":
        path.mkdir()
        (path / "inner.yaml").write_text(BASE.replace("NAME", f"inner{index}"))
    elif kind == "sparse":
        with open(path, "wb") as handle:
            handle.truncate(64 * 1024 * 1024 + 1 + index % 1000)
    else:
        path.symlink_to(path.parent / "nowhere")


def write_corpus(folder: Path, count: int, seed: int) -> list[Path]:
    """`count` fuzzed files in `folder` (a few of them special files)."""
    rng = random.Random(seed)
    bases = base_texts()
    paths = []
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(count):
        path = folder / f"f{i:05d}.yaml"
        if rng.random() < 0.003:
            make_special(path, rng.choice(SPECIAL), i)
        else:
            content = mutated_text(rng, rng.choice(bases), i)
            if isinstance(content, bytes):
                path.write_bytes(content)
            else:
                path.write_text(content, encoding="utf-8", errors="surrogatepass")
        paths.append(path)
    return paths


def check_lines(stderr: str, files, command: str = "") -> list[str]:
    """The unclear lines of `stderr`: not ``FILE: FIELD: what`` with FILE one of `files` (after
    an optional ``archie-sim COMMAND: ``), or longer than `MAX_LINE` characters."""
    names = sorted({str(f) for f in files}, key=len, reverse=True)
    prefix = f"archie-sim {command}: " if command else ""
    bad = []
    for text in stderr.splitlines():
        body = text[len(prefix) :] if prefix and text.startswith(prefix) else text
        ok = len(text) <= MAX_LINE and any(
            body.startswith(name + ": ") and re.match(r"\S.*?: \S", body[len(name) + 2 :]) for name in names
        )
        if not ok:
            bad.append(text)
    return bad


def _run(argv, timeout):
    began = time.perf_counter()
    try:
        out = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, errors="replace", check=False)
    except subprocess.TimeoutExpired:
        return None, "", "", time.perf_counter() - began
    return out.returncode, out.stdout, out.stderr, time.perf_counter() - began


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--files", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--batch", type=int, default=200, help="files per validate call")
    parser.add_argument("--plan-batch", type=int, default=50, help="accepted files per plan call")
    parser.add_argument("--plan-refused", type=int, default=200, help="refused files planned one per call")
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds per call")
    parser.add_argument("--out", help="folder for the files (default: a temporary one)")
    parser.add_argument("--cli", default=str(Path(sys.executable).with_name("archie-sim")))
    args = parser.parse_args(argv)

    folder = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="fuzz-"))
    began = time.perf_counter()
    paths = write_corpus(folder, args.files, args.seed)
    counts = {key: 0 for key in ("calls", "crashes", "hangs", "unclear", "warnings", "accepted", "refused", "problems")}
    counts["files"] = len(paths)
    examples: dict[str, list[str]] = {"crashes": [], "hangs": [], "unclear": [], "warnings": []}

    def judge(kind, batch, code, stderr, command):
        counts["calls"] += 1
        if counts["calls"] % 25 == 0:
            print(f"  ... {counts['calls']} calls, {time.perf_counter() - began:.0f} s", file=sys.stderr, flush=True)
        if code is None:
            counts["hangs"] += 1
            examples["hangs"].append(f"{kind} {batch[0]}..{batch[-1]}")
            return
        if "Traceback" in stderr or code not in (0, 2):
            counts["crashes"] += 1
            examples["crashes"].append(f"{kind} exit {code}: {stderr.strip().splitlines()[-1:]}")
        bad = check_lines(stderr, batch, command)
        warned = [text for text in bad if "Warning: " in text]  # a Python warning (its source line follows)
        if warned:
            counts["warnings"] += len(warned)
            examples["warnings"].extend(warned[:2])
            bad = [text for text in bad if "Warning: " not in text and not text.startswith("  ")]
        counts["unclear"] += len(bad)
        examples["unclear"].extend(bad[:3])

    accepted, refused = [], []
    for k in range(0, len(paths), args.batch):
        batch = paths[k : k + args.batch]
        code, out, err, _ = _run([args.cli, "validate", *map(str, batch)], args.timeout)
        judge("validate", batch, code, err, "validate")
        ok = {line.split(": ok: ")[0] for line in out.splitlines() if ": ok: " in line}
        counts["problems"] += len(err.splitlines())
        for path in batch:
            (accepted if str(path) in ok else refused).append(path)
    counts["accepted"], counts["refused"] = len(accepted), len(refused)

    for k in range(0, len(accepted), args.plan_batch):
        batch = accepted[k : k + args.plan_batch]
        code, _, err, _ = _run([args.cli, "plan", "--planner", "optimal", *map(str, batch)], args.timeout)
        judge("plan", batch, code, err, "plan")
    sample = random.Random(args.seed).sample(refused, min(args.plan_refused, len(refused)))
    for path in sample:
        code, _, err, _ = _run([args.cli, "plan", "--planner", "optimal", str(path)], args.timeout)
        judge("plan", [path], code, err, "plan")
        if code == 0:
            counts["crashes"] += 1  # validate refused it, plan must too
            examples["crashes"].append(f"plan accepted {path}, which validate refused")

    print(f"fuzz_loader: seed {args.seed}, folder {folder}, {time.perf_counter() - began:.0f} s")
    print(
        f"  files {counts['files']}: validate accepted {counts['accepted']}, refused {counts['refused']} "
        f"({counts['problems']} problem lines)"
    )
    print(
        f"  CLI calls {counts['calls']} (validate in batches of {args.batch}, plan --planner optimal on the "
        f"accepted in batches of {args.plan_batch} and on {len(sample)} refused files one by one)"
    )
    for key in ("crashes", "hangs", "unclear", "warnings"):
        print(f"  {key}: {counts[key]}")
        for example in examples[key][:5]:
            print(f"    e.g. {example[:300]}")
    return 1 if counts["crashes"] or counts["hangs"] or counts["unclear"] or counts["warnings"] else 0


if __name__ == "__main__":
    sys.exit(main())
