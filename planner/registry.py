"""The registry of planners: name -> planner class, with "did you mean" on a typo.

A planner is a frozen dataclass whose fields are its parameters, with a class attribute
`name` and a method ``plan(problem: Problem) -> Plan`` that never raises for a bad problem
(it returns a status instead). A `Problem` is one query (start, goal) on one world (the
disks): what a planner derives from the disks alone it keeps with
``problem.world.derived(key, builder)``, so that every query on the same world reuses it.
Modules are imported only when a planner is made, so an optional dependency (ompl) costs
nothing until it is asked for.

To add a planner: write the class in its own module and add one `PlannerSpec` line below,
or call `register(spec)`, or (from another package) declare an entry point in the group
``archie_sim.planners`` that loads to a `PlannerSpec` or to a callable returning one. Entry
points are read once per process, the first time the registry is asked for its names or for
a name it does not know; a plug-in that cannot be loaded gives one warning line on stderr
and is skipped. The contract test (`tests/test_planner_contract.py`) runs over every
registered planner, plug-ins included.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import re
import sys
from dataclasses import dataclass
from typing import Any, Protocol

from planner.errors import PlannerError, suggest
from planner.problem import Plan, Problem


class Planner(Protocol):
    name: str

    def plan(self, problem: Problem) -> Plan: ...


@dataclass(frozen=True)
class PlannerSpec:
    """How to find and describe one planner.

    - `target`: ``"module:Class"``.
    - `requires`: top-level modules that must be importable (optional extras).
    - `install_hint`: what to tell a user who asks for it without them.
    - `safe`: its paths never enter a disk (False for the faithful seed and for OMPL's planners,
      whose discrete motion checks can miss a thin intrusion).
    - `complete`: it finds a path wherever `optimal` does (given its budget).
    - `deterministic`: the same problem always gives the same plan (False for planners whose
      result depends on how much work fits into a wall-clock budget, e.g. OMPL's).
    """

    name: str
    target: str
    summary: str
    requires: tuple[str, ...] = ()
    install_hint: str = ""
    safe: bool = True
    complete: bool = True
    deterministic: bool = True

    def installed(self) -> bool:
        return all(importlib.util.find_spec(module) is not None for module in self.requires)

    def load(self) -> type:
        module_name, _, class_name = self.target.partition(":")
        return getattr(importlib.import_module(module_name), class_name)


# OMPL's sampling planners: optional extra; paths may enter a disk between OMPL's discrete
# motion checks (re-checked exactly by the runner); probabilistically complete only; the result
# depends on how many iterations fit into the time budget.
_OMPL: dict[str, Any] = dict(
    requires=("ompl",), install_hint='pip install -e ".[ompl]"', safe=False, complete=False, deterministic=False
)

SPECS: dict[str, PlannerSpec] = {
    spec.name: spec
    for spec in [
        PlannerSpec(
            "bintree",
            "planner.bintree:BintreePlanner",
            "the seed's binary-tree planner, faithful (flaws included)",
            safe=False,
            complete=False,
        ),
        PlannerSpec(
            "bintree-plus",
            "planner.bintree_plus:BintreePlusPlanner",
            "the seed's tree planner made safe, complete and near-optimal",
        ),
        PlannerSpec(
            "optimal",
            "planner.optimal:OptimalPlanner",
            "exact shortest path among the disks (tangent visibility graph + A*)",
        ),
        PlannerSpec(
            "grid-astar",
            "planner.peers.grid_astar:GridAStarPlanner",
            "8-connected A* on an exact occupancy grid, line-of-sight smoothing (resolution-limited)",
            complete=False,
        ),
        PlannerSpec(
            "ompl-rrtstar", "planner.peers.ompl_planners:OmplRRTstarPlanner", "OMPL's RRT* (time budget)", **_OMPL
        ),
        PlannerSpec(
            "ompl-prmstar", "planner.peers.ompl_planners:OmplPRMstarPlanner", "OMPL's PRM* (time budget)", **_OMPL
        ),
        PlannerSpec(
            "ompl-bitstar", "planner.peers.ompl_planners:OmplBITstarPlanner", "OMPL's BIT* (time budget)", **_OMPL
        ),
        PlannerSpec(
            "ompl-informedrrtstar",
            "planner.peers.ompl_planners:OmplInformedRRTstarPlanner",
            "OMPL's Informed RRT* (time budget)",
            **_OMPL,
        ),
    ]
}


ENTRY_POINT_GROUP = "archie_sim.planners"
"""The entry-point group of plug-in planners: each entry point loads to a `PlannerSpec` or to
a callable returning one."""

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]*")  # no ':' ',' '=' or space: config text stays parseable
_TARGET = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*")
_PLUGINS: dict[str, PlannerSpec] = {}  # the specs found through entry points, by name
_discovered = False


def _validate(spec) -> PlannerSpec:
    """`spec` checked field by field (`PlannerError` naming the field); `requires` given as
    a list becomes a tuple."""
    if not isinstance(spec, PlannerSpec):
        raise PlannerError(f"a planner spec must be a PlannerSpec, got {type(spec).__name__}")
    label = f"planner spec '{spec.name}'" if isinstance(spec.name, str) else "planner spec"
    if not isinstance(spec.name, str) or not _NAME.fullmatch(spec.name):
        raise PlannerError(
            f"{label}: name: expected letters, digits and '-_.+' (no ':', ',', '=' or spaces), got {spec.name!r}"
        )
    if not isinstance(spec.target, str) or not _TARGET.fullmatch(spec.target):
        raise PlannerError(f"{label}: target: expected 'module:Class', got {spec.target!r}")
    for field in ("summary", "install_hint"):
        if not isinstance(getattr(spec, field), str):
            raise PlannerError(f"{label}: {field}: expected text, got {getattr(spec, field)!r}")
    requires = spec.requires
    if not isinstance(requires, (tuple, list)) or not all(
        isinstance(m, str) and _TARGET.fullmatch(m + ":x") for m in requires
    ):
        raise PlannerError(f"{label}: requires: expected a tuple of module names, got {requires!r}")
    for field in ("safe", "complete", "deterministic"):
        if not isinstance(getattr(spec, field), bool):
            raise PlannerError(f"{label}: {field}: expected true or false, got {getattr(spec, field)!r}")
    return spec if isinstance(requires, tuple) else dataclasses.replace(spec, requires=tuple(requires))


def register(spec: PlannerSpec, *, replace: bool = False) -> PlannerSpec:
    """Add `spec` to the registry of this process and return it (validated). A name already
    registered is refused (`PlannerError`) unless `replace` is true. The planner's module is
    not imported here; `make` imports it."""
    spec = _validate(spec)
    specs = _specs()
    if spec.name in specs and not replace:
        raise PlannerError(
            f"planner '{spec.name}' is already registered (target {specs[spec.name].target}); "
            "pass replace=True to replace it"
        )
    specs[spec.name] = spec
    return spec


def _warn(message: str) -> None:
    print(f"archie-sim: warning: {message}", file=sys.stderr, flush=True)


def _entry_points():
    from importlib.metadata import entry_points

    return entry_points(group=ENTRY_POINT_GROUP)


def _load_entry_point(entry_point) -> PlannerSpec:
    loaded = entry_point.load()
    if not isinstance(loaded, PlannerSpec) and callable(loaded):
        loaded = loaded()
    if not isinstance(loaded, PlannerSpec):
        raise PlannerError(f"loads to {type(loaded).__name__}, not a PlannerSpec or a callable returning one")
    return _validate(loaded)


def _describe(entry_point) -> str:
    where = f"entry point '{entry_point.name} = {entry_point.value}'"
    try:
        dist = entry_point.dist
        package = f" (package {dist.metadata['Name']} {dist.version})" if dist is not None else ""
    except Exception:  # noqa: BLE001 - incomplete metadata: the entry point alone names it
        package = ""
    return where + package


def discover(force: bool = False) -> dict[str, PlannerSpec]:
    """Read the plug-in planners of the entry-point group `ENTRY_POINT_GROUP` (once per
    process unless `force`) and add each to the registry. A plug-in that cannot be loaded,
    loads to something else than a spec, or takes a name already registered gives one
    warning line on stderr naming its entry point and is skipped. Returns the plug-ins found."""
    global _discovered
    if _discovered and not force:
        return dict(_PLUGINS)
    _discovered = True
    try:
        found = list(_entry_points())
    except Exception as exc:  # noqa: BLE001 - broken metadata must not stop archie-sim
        _warn(f"planner plug-ins ({ENTRY_POINT_GROUP}) cannot be listed: {type(exc).__name__}: {exc}")
        found = []
    for entry_point in sorted(found, key=lambda ep: (ep.name, ep.value)):
        where = _describe(entry_point)
        try:
            spec = _load_entry_point(entry_point)
        except Exception as exc:  # noqa: BLE001 - a broken plug-in is skipped, never a crash
            _warn(f"planner plug-in {where} skipped: {type(exc).__name__}: {exc}")
            continue
        known = _PLUGINS.get(spec.name) or SPECS.get(spec.name)
        if known is not None and known != spec:
            _warn(f"planner plug-in {where} skipped: the name '{spec.name}' is taken by {known.target}")
            continue
        _PLUGINS[spec.name] = spec
        SPECS.setdefault(spec.name, spec)
    return dict(_PLUGINS)


def _specs() -> dict[str, PlannerSpec]:
    """The registry, plug-ins discovered (and put back if `SPECS` was replaced, e.g. by a test)."""
    discover()
    for name, spec in _PLUGINS.items():
        SPECS.setdefault(name, spec)
    return SPECS


def names() -> list[str]:
    """Every registered planner name, installed or not, plug-ins included."""
    return list(_specs())


def available() -> list[str]:
    """Registered planners whose optional dependencies are installed, plug-ins included."""
    return [name for name, spec in _specs().items() if spec.installed()]


def get_spec(name: str) -> PlannerSpec:
    spec = SPECS.get(name)  # a built-in name needs no discovery (sweep workers never discover)
    if spec is not None:
        return spec
    specs = _specs()
    try:
        return specs[name]
    except KeyError:
        raise PlannerError(f"unknown planner '{name}'{suggest(name, specs)} (known: {', '.join(specs)})") from None


def parameters(name: str) -> dict[str, object]:
    """The planner's parameters and their defaults."""
    cls = get_spec(name).load()
    return {f.name: f.default for f in dataclasses.fields(cls) if f.init}


def _check_parameters(name: str, given, known) -> None:
    for key in given:
        if key not in known:
            hint = suggest(key, known)
            raise PlannerError(
                f"planner '{name}' has no parameter '{key}'{hint} (known: {', '.join(sorted(known)) or 'none'})"
            )


def make(name: str, **params) -> Planner:
    """A planner by registry name, with parameters checked against its fields."""
    spec = get_spec(name)
    if not spec.installed():
        missing = [m for m in spec.requires if importlib.util.find_spec(m) is None]
        raise PlannerError(
            f"planner '{name}' needs {', '.join(missing)}, which is not installed"
            + (f": {spec.install_hint}" if spec.install_hint else "")
        )
    cls = spec.load()
    _check_parameters(name, params, {f.name for f in dataclasses.fields(cls) if f.init})
    try:
        return cls(**params)
    except (TypeError, ValueError) as exc:
        raise PlannerError(f"planner '{name}': {exc}") from None


@dataclass(frozen=True)
class PlannerConfig:
    """A planner name with parameter overrides; `label` is its name in results.

    The text form is ``name`` or ``name:key=value,key=value`` (values parsed as int, float,
    true/false or text), e.g. ``ompl-rrtstar:time_limit=0.05``.
    """

    name: str
    params: tuple[tuple[str, object], ...] = ()

    @property
    def label(self) -> str:
        if not self.params:
            return self.name
        return self.name + ":" + ",".join(f"{k}={_format_value(v)}" for k, v in self.params)

    def make(self) -> Planner:
        return make(self.name, **dict(self.params))

    def with_params(self, **params) -> PlannerConfig:
        merged = dict(self.params)
        merged.update(params)
        return PlannerConfig(self.name, tuple(sorted(merged.items())))


def _format_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def _parse_value(text: str):
    lowered = text.strip().lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text.strip()


def parse_config(text: str) -> PlannerConfig:
    """``"name"`` or ``"name:key=value,..."`` -> `PlannerConfig` (name and keys checked)."""
    name, _, rest = text.strip().partition(":")
    get_spec(name)
    params = {}
    for item in filter(None, (part.strip() for part in rest.split(","))):
        key, sep, value = item.partition("=")
        if not sep:
            raise PlannerError(f"planner '{text}': expected key=value, got '{item}'")
        params[key.strip()] = _parse_value(value)
    config = PlannerConfig(name, tuple(sorted(params.items())))
    if params:
        _check_parameters(name, params, parameters(name))
    return config
