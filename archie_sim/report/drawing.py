"""Drawing a report's pictures in parallel: whole pictures are drawn by a pool of worker
processes (``spawn``: clean interpreters, matplotlib on Agg), each from plain data (a
`Picture`, or the rows of a summary plot), with a progress line on stderr.

A task is ``(function, args)``: a module-level function that writes one PNG and returns its
path, and its arguments; tasks are fed to the pool a few at a time (at most `WINDOW_PER_JOB`
per worker outstanding), so their data need not all be held at once. With one job, or one
task, everything is drawn in this process, in order. The files are the same either way.
"""

from __future__ import annotations

import sys
import time
from collections import deque
from collections.abc import Callable, Iterable
from pathlib import Path

__all__ = ["DrawProgress", "draw_all"]

WINDOW_PER_JOB = 4


class DrawProgress:
    """``drawing N pictures with J processes ...``, then a line per 10 % (and at least every
    minute) and a final ``drawing: N pictures in T s``; a tqdm bar instead on a terminal."""

    def __init__(self, total: int, jobs: int, stream=None, tty: bool | None = None):
        self.total, self.done = total, 0
        self.stream = stream or sys.stderr
        self.began = time.perf_counter()
        self._next_percent = 10
        self._last_line = self.began
        self._bar = None
        if tty is None:
            tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        processes = f"{jobs} processes" if jobs > 1 else "1 process"
        self._say(f"drawing {total} pictures with {processes} ...")
        if tty and total:
            from tqdm import tqdm

            self._bar = tqdm(total=total, unit="picture", file=self.stream, dynamic_ncols=True)

    def _say(self, text: str) -> None:
        print(text, file=self.stream, flush=True)

    def update(self, count: int = 1) -> None:
        self.done += count
        if self._bar is not None:
            self._bar.update(count)
            return
        percent = 100 * self.done / self.total if self.total else 100
        now = time.perf_counter()
        if self.done < self.total and (percent >= self._next_percent or now - self._last_line > 60):
            while self._next_percent <= percent:
                self._next_percent += 10
            self._last_line = now
            self._say(f"drawing: {self.done}/{self.total} pictures ({percent:.0f} %), {now - self.began:.1f} s")

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        self._say(f"drawing: {self.done} pictures in {time.perf_counter() - self.began:.1f} s")


def _init_worker() -> None:
    import matplotlib

    matplotlib.use("Agg", force=True)


def _call(function: Callable, args: tuple):
    return function(*args)


def draw_all(
    tasks: Iterable[tuple[Callable, tuple]],
    total: int,
    jobs: int = 1,
    stream=None,
    tty: bool | None = None,
    start_method: str = "spawn",
) -> list[Path]:
    """Run the `total` drawing `tasks` with `jobs` worker processes (in this process when
    `jobs` or `total` is 1, or `total` is 0) and return what they return, in task order; a
    task's exception is raised here once the pool has stopped."""
    jobs = max(1, min(int(jobs or 1), total or 1))
    progress = DrawProgress(total, jobs, stream, tty)
    results: list = []
    try:
        if jobs == 1:
            for function, args in tasks:
                results.append(function(*args))
                progress.update()
            return results
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        context = multiprocessing.get_context(start_method)
        pending: deque = deque()
        with ProcessPoolExecutor(max_workers=jobs, mp_context=context, initializer=_init_worker) as pool:
            try:
                for function, args in tasks:
                    pending.append(pool.submit(_call, function, args))
                    while len(pending) >= WINDOW_PER_JOB * jobs:
                        results.append(pending.popleft().result())
                        progress.update()
                while pending:
                    results.append(pending.popleft().result())
                    progress.update()
            except BaseException:
                for future in pending:
                    future.cancel()
                raise
        return results
    finally:
        progress.close()
