"""Tiny planners for testing the machinery around planners (sweeps, reports, the gate).

They are NOT in the default registry: a test adds them with
``monkeypatch.setattr(registry, "SPECS", {**registry.SPECS, **testing.SPECS})`` or, in a
subprocess, with `install()`. Worker processes never need the registry entry: sweep tasks
carry each planner's ``module:Class`` target, and this module is importable everywhere.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from planner.problem import Plan, PlanStatus, Problem
from planner.registry import SPECS as REGISTRY_SPECS
from planner.registry import PlannerSpec


@dataclass(frozen=True)
class StraightPlanner:
    """The straight segment start -> goal, whatever is in the way (collides on purpose).
    `detour` (metres) lifts a middle waypoint sideways, to make paths longer in tests;
    `time_limit` (seconds) is accepted and ignored, so budgets expand over it."""

    name: ClassVar[str] = "testing-straight"
    detour: float = 0.0
    time_limit: float = 1.0

    def plan(self, problem: Problem) -> Plan:
        status = problem.endpoint_status()
        if status is not None:
            return Plan.failed(status)
        if self.detour:
            middle = (problem.start + problem.goal) / 2 + [0.0, self.detour]
            return Plan(PlanStatus.SOLVED, np.array([problem.start, middle, problem.goal]), stats={"nodes": 3})
        return Plan(PlanStatus.SOLVED, np.array([problem.start, problem.goal]), stats={"nodes": 2})


@dataclass(frozen=True)
class RaisingPlanner:
    """Raises on every call (a planner bug)."""

    name: ClassVar[str] = "testing-raise"

    def plan(self, problem: Problem) -> Plan:
        raise RuntimeError("testing-raise always raises")


@dataclass(frozen=True)
class SleepingPlanner:
    """Sleeps `seconds`, then plans the straight line; `crash` ends the process instead
    (a worker dying in native code); `busy` spins in Python bytecode instead of sleeping."""

    name: ClassVar[str] = "testing-sleep"
    seconds: float = 0.2
    crash: bool = False
    busy: bool = False

    def plan(self, problem: Problem) -> Plan:
        if self.crash:
            os._exit(3)
        if self.busy:
            end = time.perf_counter() + self.seconds
            while time.perf_counter() < end:
                pass
        else:
            time.sleep(self.seconds)
        return StraightPlanner().plan(problem)


@dataclass(frozen=True)
class BlockingPlanner:
    """Plans the straight line for its first `after` calls, then blocks until the file
    ``GATE/release`` exists (forever, unless a test creates it): a sweep that is certain to
    be mid-run when it is killed. Calls are counted across processes in the folder `gate`
    (one file ``call-K`` per call, created atomically); a call that blocks first writes
    ``GATE/blocked-K`` holding its process id. `poll` is the wait between checks for the release file (seconds)."""

    name: ClassVar[str] = "testing-block"
    gate: str = ""
    after: int = 0
    poll: float = 0.02

    def plan(self, problem: Problem) -> Plan:
        if not self.gate:
            raise ValueError("testing-block needs gate=FOLDER")
        os.makedirs(self.gate, exist_ok=True)
        call = 0
        while True:  # claim the next call number: O_EXCL makes the count exact across processes
            try:
                os.close(os.open(os.path.join(self.gate, f"call-{call}"), os.O_CREAT | os.O_EXCL | os.O_WRONLY))
                break
            except FileExistsError:
                call += 1
        release = os.path.join(self.gate, "release")
        if call >= self.after and not os.path.exists(release):
            with open(os.path.join(self.gate, f"blocked-{call}"), "w") as marker:
                marker.write(f"{os.getpid()}\n")
            while not os.path.exists(release):
                time.sleep(self.poll)
        return StraightPlanner().plan(problem)


SPECS: dict[str, PlannerSpec] = {
    "testing-straight": PlannerSpec(
        "testing-straight", "planner.testing:StraightPlanner", "test: straight line", safe=False, complete=False
    ),
    "testing-raise": PlannerSpec(
        "testing-raise", "planner.testing:RaisingPlanner", "test: always raises", safe=False, complete=False
    ),
    "testing-sleep": PlannerSpec(
        "testing-sleep", "planner.testing:SleepingPlanner", "test: sleeps or crashes", safe=False, complete=False
    ),
    "testing-block": PlannerSpec(
        "testing-block",
        "planner.testing:BlockingPlanner",
        "test: blocks after N calls until released",
        safe=False,
        complete=False,
    ),
}


def install() -> None:
    """Add the testing planners to the registry of THIS process (for subprocess tests)."""
    REGISTRY_SPECS.update(SPECS)
