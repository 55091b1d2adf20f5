"""The executor contract: `Executor.map_unordered(fn, tasks, timeout=None)` yields one `Done`
per task, in completion order.

`fn` must be a module-level function (picklable by reference) and each task a picklable
value that carries everything `fn` needs (scenario file *content*, not paths), so the same
tasks can run on another machine. An executor never raises because of one task: an
exception inside `fn`, a worker process that dies, or a task past `timeout` seconds (the
executor kills its worker) all come back as a `Done` with `error` set (and `timed_out` for
the latter), and the other tasks go on.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any, Protocol

__all__ = ["WORKER_DIED", "Done", "Executor"]

# How every executor's `Done.error` begins when the worker process running the task died or
# was lost (a crash in native code, the OOM killer, a SIGKILL): such a task did not finish,
# and `archie-sim sweep --resume` runs it again.
WORKER_DIED = "worker process died"


@dataclass(frozen=True)
class Done:
    """The outcome of one task: `value` when `fn` returned, else `error` (one line or a
    traceback) and, when the task ran past its timeout and was killed, `timed_out`."""

    task: Any
    value: Any = None
    error: str | None = None
    timed_out: bool = False
    elapsed_s: float = 0.0

    @property
    def ok(self) -> bool:
        return self.error is None


class Executor(Protocol):
    jobs: int

    def map_unordered(
        self, fn: Callable[[Any], Any], tasks: Iterable[Any], timeout: float | None = None
    ) -> Iterator[Done]: ...
