"""Reading scenario files safely: bounded reads, YAML loaders that refuse what a scenario never
needs, and bounded echoes of values in messages.

Every failure is a `ScenarioError` with one line ``FILE: FIELD: what``. Only regular files up
to `MAX_FILE_BYTES` are read (a FIFO is never opened, a device never read); YAML aliases are
refused (a scenario never needs them, and they make "billion laughs" bombs), as is nesting
deeper than `MAX_DEPTH`; a number with an exponent and no dot (``1e6``) is a float, as in
YAML 1.2.
"""

from __future__ import annotations

import math
import os
import re
import stat
from pathlib import Path

import yaml

from archie_sim.errors import ScenarioError

MAX_FILE_BYTES = 64 * 1024 * 1024
"""The largest scenario file read (bytes): 64 MB."""
MAX_DEPTH = 16
"""The deepest nesting of YAML collections and scalars accepted (a scenario needs 4)."""
ECHO_LIMIT = 80
"""Characters of a value echoed in a message; longer echoes end with "..."."""
RETRY_LIMIT = 1 << 20
"""Texts up to this size (characters) that libyaml refuses are parsed again by the pure-Python
loader, whose messages are better; larger ones keep libyaml's message."""
_WHAT_LIMIT = 200
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")
_FLOAT_WITH_EXPONENT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$")


def clip(text: str, limit: int = ECHO_LIMIT) -> str:
    """`text` cut to its first `limit` characters, then "..."."""
    return text if len(text) <= limit else text[:limit] + "..."


def show(value, limit: int = ECHO_LIMIT) -> str:
    """``repr(value)`` cut to `limit` characters, then "...", built lazily: a huge or deeply
    nested value costs no more than its first `limit` characters."""
    pieces: list[str] = []
    size = 0
    for piece in _repr_pieces(value, limit, 0):
        pieces.append(piece)
        size += len(piece)
        if size > limit:
            break
    return clip("".join(pieces), limit)


def _repr_pieces(value, limit: int, depth: int):
    if depth > MAX_DEPTH:
        yield "..."
    elif isinstance(value, (list, tuple, dict)):
        opening, closing = "[]" if isinstance(value, list) else "()" if isinstance(value, tuple) else "{}"
        yield opening
        items = value.items() if isinstance(value, dict) else value
        for i, item in enumerate(items):
            if i:
                yield ", "
            if isinstance(value, dict):
                yield from _repr_pieces(item[0], limit, depth + 1)
                yield ": "
                item = item[1]
            yield from _repr_pieces(item, limit, depth + 1)
        if isinstance(value, tuple) and len(value) == 1:
            yield ","
        yield closing
    elif isinstance(value, (str, bytes)):
        yield repr(value[: limit + 1])
    else:
        try:
            yield repr(value)
        except ValueError:  # an int too long to print
            yield f"<an integer of {value.bit_length()} bits>"


def line(source: str, where: str, what: str) -> str:
    """One message line ``FILE: FIELD: what`` (control characters escaped, `what` bounded)."""
    text = f"{source}: {where}: {clip(what, _WHAT_LIMIT)}"
    return _CONTROL.sub(lambda m: repr(m.group())[1:-1], text)


def fail(source: str, where: str, what: str):
    raise ScenarioError(line(source, where, what))


# reading


_KINDS = (
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISSOCK, "a socket"),
)


def _check_regular(name: str, info: os.stat_result, kind: str = "scenario file") -> None:
    if stat.S_ISDIR(info.st_mode):
        fail(name, "(file)", f"is a folder, not a {kind}")
    if not stat.S_ISREG(info.st_mode):
        kind = next((text for test, text in _KINDS if test(info.st_mode)), "not a file")
        fail(name, "(file)", f"not a regular file ({kind})")
    if info.st_size > MAX_FILE_BYTES:
        fail(name, "(file)", f"larger than the {MAX_FILE_BYTES >> 20} MB limit ({info.st_size} bytes)")


def read_scenario_file(path, kind: str = "scenario file") -> str:
    """The text (UTF-8) of the scenario file (or other `kind` of YAML file) `path`: a regular
    file of at most `MAX_FILE_BYTES`, checked before it is opened (a FIFO is never opened) and
    again once open."""
    name = str(path)
    try:
        _check_regular(name, os.stat(path), kind)
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
        with os.fdopen(fd, "rb") as handle:
            _check_regular(name, os.fstat(handle.fileno()), kind)  # replaced between the checks
            data = handle.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        fail(name, "(file)", "no such file")
    except OSError as exc:
        fail(name, "(file)", f"cannot be read: {exc.strerror or exc}")
    if len(data) > MAX_FILE_BYTES:
        fail(name, "(file)", f"larger than the {MAX_FILE_BYTES >> 20} MB limit (grew while read)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        fail(name, "(file)", f"cannot be read: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})")
    raise AssertionError("unreachable")


def folder_files(folder: Path) -> list[Path]:
    """The ``*.yaml`` / ``*.yml`` entries under `folder` (recursively, sorted; anything that is
    not a folder, so that a FIFO or a dangling link is refused by name, not skipped)."""
    try:
        with os.scandir(folder):
            pass
    except OSError as exc:
        fail(str(folder), "(folder)", f"cannot be read: {exc.strerror or exc}")
    files = sorted(p for p in folder.rglob("*") if p.suffix in (".yaml", ".yml") and not p.is_dir())
    if not files:
        fail(str(folder), "(folder)", "no scenario files (*.yaml, *.yml) found")
    return files


# YAML


class Refused(yaml.MarkedYAMLError):
    """Valid YAML that no scenario file holds (aliases, deep nesting, huge integers)."""


class _Constructing:
    """Constructors that turn Python's own failures into YAML errors with a mark."""

    def construct_yaml_int(self, node):
        try:
            return super().construct_yaml_int(node)
        except ValueError:
            digits = sum(c.isdigit() for c in node.value)
            raise Refused(None, None, f"an integer of {digits} digits", node.start_mark) from None

    def construct_yaml_timestamp(self, node):
        try:
            return super().construct_yaml_timestamp(node)
        except (ValueError, OverflowError):
            raise Refused(None, None, f"not a valid date or time: {show(node.value)}", node.start_mark) from None

    def construct_document(self, node):
        _check_graph(node)
        return super().construct_document(node)


def _check_graph(root) -> None:
    """Refuse a composed node graph with shared nodes (aliases) or deeper than `MAX_DEPTH`."""
    seen: set[int] = set()
    stack = [(root, 1)]
    while stack:
        node, depth = stack.pop()
        if id(node) in seen:
            raise Refused(None, None, "YAML aliases are not allowed", node.start_mark)
        seen.add(id(node))
        if depth > MAX_DEPTH:
            raise Refused(None, None, f"nested deeper than {MAX_DEPTH} levels", node.start_mark)
        if isinstance(node, yaml.SequenceNode):
            stack.extend((child, depth + 1) for child in node.value)
        elif isinstance(node, yaml.MappingNode):
            stack.extend((child, depth + 1) for pair in node.value for child in pair)


class WordyLoader(_Constructing, yaml.SafeLoader):
    """The pure-Python safe loader (the best messages), refusing aliases and deep nesting
    while composing, before either can cost memory or recursion."""

    _depth = 0

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise Refused(None, None, f"YAML aliases (*{clip(event.anchor, 40)}) are not allowed", event.start_mark)
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise Refused(None, None, f"nested deeper than {MAX_DEPTH} levels", self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


if hasattr(yaml, "CSafeLoader"):

    class FastLoader(_Constructing, yaml.CSafeLoader):  # type: ignore[misc]
        """The libyaml safe loader (about ten times faster), with the same refusals, checked
        on the composed graph before anything is constructed."""

else:  # pragma: no cover - PyYAML without libyaml
    FastLoader = WordyLoader  # type: ignore[misc]

_loaders: list = [FastLoader, WordyLoader] if FastLoader is not WordyLoader else [WordyLoader]
for _loader in _loaders:
    _loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_WITH_EXPONENT, list("-+0123456789."))
    _loader.add_constructor("tag:yaml.org,2002:int", _Constructing.construct_yaml_int)
    _loader.add_constructor("tag:yaml.org,2002:timestamp", _Constructing.construct_yaml_timestamp)


def load_yaml(text: str, source: str):
    """The YAML document in `text`; a `ScenarioError` naming `source` and the line if it cannot
    be parsed or holds what a scenario never does."""
    try:
        try:
            return yaml.load(text, Loader=FastLoader)
        except yaml.YAMLError:
            if len(text) > RETRY_LIMIT:
                raise
            return yaml.load(text, Loader=WordyLoader)  # the pure-Python parser words errors best
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "(file)"
        problem = getattr(exc, "problem", None) or (str(exc).splitlines() or [""])[0]
        kind = "not a scenario" if isinstance(exc, Refused) else "not valid YAML"
        fail(source, where, f"{kind}: {problem}")
    except (RecursionError, MemoryError, ValueError, OverflowError, TypeError) as exc:
        fail(source, "(file)", f"not valid YAML: the parser failed ({type(exc).__name__})")


def finite_number(value) -> tuple[float, str | None]:
    """`value` (a YAML scalar) as a finite float, and the problem with it when it is not one:
    the text that follows ``FILE: FIELD: `` in the one-line message (None when it is fine)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return math.nan, f"expected a number, got {type(value).__name__} {show(value)}"
    try:
        number = float(value)
    except OverflowError:
        return math.nan, f"too large for a number (beyond 1.8e308), got {show(value)}"
    if not math.isfinite(number):
        return number, f"must be finite, got {value!r}"
    return number, None
