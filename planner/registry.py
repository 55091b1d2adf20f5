"""The registry of planners: name -> planner class, with "did you mean" on a typo.

A planner is a frozen dataclass whose fields are its parameters, with a class attribute
`name` and a method ``plan(problem: Problem) -> Plan`` that never raises for a bad problem
(it returns a status instead). A `Problem` is one query (start, goal) on one world (the
disks): what a planner derives from the disks alone it keeps with
``problem.world.derived(key, builder)``, so that every query on the same world reuses it. Modules are imported only when a planner is made, so an
optional dependency (ompl) costs nothing until it is asked for.

To add a planner: write the class in its own module and add one `PlannerSpec` line below;
the contract test (`tests/test_planner_contract.py`) then runs over it automatically.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
from dataclasses import dataclass
from typing import Protocol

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
_OMPL = dict(requires=("ompl",), install_hint='pip install -e ".[ompl]"', safe=False, complete=False, deterministic=False)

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
        PlannerSpec("bintree-plus", "planner.bintree_plus:BintreePlusPlanner", "the seed's tree planner made safe, complete and near-optimal"),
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
        PlannerSpec("ompl-rrtstar", "planner.peers.ompl_planners:OmplRRTstarPlanner", "OMPL's RRT* (time budget)", **_OMPL),
        PlannerSpec("ompl-prmstar", "planner.peers.ompl_planners:OmplPRMstarPlanner", "OMPL's PRM* (time budget)", **_OMPL),
        PlannerSpec("ompl-bitstar", "planner.peers.ompl_planners:OmplBITstarPlanner", "OMPL's BIT* (time budget)", **_OMPL),
        PlannerSpec(
            "ompl-informedrrtstar",
            "planner.peers.ompl_planners:OmplInformedRRTstarPlanner",
            "OMPL's Informed RRT* (time budget)",
            **_OMPL,
        ),
    ]
}


def names() -> list[str]:
    """Every registered planner name, installed or not."""
    return list(SPECS)


def available() -> list[str]:
    """Registered planners whose optional dependencies are installed."""
    return [name for name, spec in SPECS.items() if spec.installed()]


def get_spec(name: str) -> PlannerSpec:
    try:
        return SPECS[name]
    except KeyError:
        raise PlannerError(f"unknown planner '{name}'{suggest(name, SPECS)} (known: {', '.join(SPECS)})") from None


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

    def with_params(self, **params) -> "PlannerConfig":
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
