"""Executors in this machine: `SerialExecutor` (in-process) and `LocalExecutor` (a pool
of spawned worker processes that kills an overrunning worker and replaces a dead one)."""

from __future__ import annotations

import multiprocessing
import os
import time
import traceback
from collections.abc import Iterator
from multiprocessing.connection import wait
from typing import Any

from archie_sim.sweep.executors.base import WORKER_DIED, Done

__all__ = ["LocalExecutor", "SerialExecutor"]


class SerialExecutor:
    """Runs tasks one after the other in this process (debugging, profiling). It cannot
    enforce `timeout` nor survive a crash in native code; exceptions are still caught."""

    jobs = 1

    def map_unordered(self, fn, tasks, timeout=None) -> Iterator[Done]:
        for task in tasks:
            began = time.perf_counter()
            try:
                value = fn(task)
            except Exception:  # noqa: BLE001 - reported as the task's error
                yield Done(task, error=traceback.format_exc(limit=5).strip(), elapsed_s=time.perf_counter() - began)
            else:
                yield Done(task, value=value, elapsed_s=time.perf_counter() - began)


def _worker_main(conn, fn) -> None:
    """A pool worker: receive (index, task), send (index, ok, value-or-traceback)."""
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError, KeyboardInterrupt):
            return
        if message is None:
            return
        index, task = message
        try:
            reply = (index, True, fn(task))
        except Exception:  # noqa: BLE001
            reply = (index, False, traceback.format_exc(limit=8).strip())
        try:
            conn.send(reply)
        except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable value
            try:
                conn.send((index, False, f"cannot send the result back: {type(exc).__name__}: {exc}"))
            except (OSError, EOFError):
                return


class _Worker:
    def __init__(self, context, fn):
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_worker_main, args=(child, fn), daemon=True)
        self.process.start()
        child.close()
        self.job: tuple[int, Any, float] | None = None  # (index, task, started)

    def stop(self, kill: bool = False) -> None:
        if kill:
            self.process.kill()
        else:
            try:
                self.conn.send(None)
            except (OSError, EOFError):
                pass
        self.process.join(timeout=5)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(timeout=5)
        self.conn.close()


class LocalExecutor:
    """A pool of `jobs` worker processes (``spawn`` start method: clean, portable, no state
    inherited from the caller). Tasks are fed lazily, at most one per worker in flight, so
    memory stays flat for any number of tasks. A worker past `timeout` is killed and
    replaced; a worker that dies is replaced; both tasks come back with `error` set."""

    def __init__(self, jobs: int | None = None, start_method: str = "spawn"):
        self.jobs = max(1, int(jobs or os.cpu_count() or 1))
        self._context = multiprocessing.get_context(start_method)

    def map_unordered(self, fn, tasks, timeout=None) -> Iterator[Done]:
        source = iter(enumerate(tasks))
        workers: list[_Worker] = []
        exhausted = False
        try:
            workers = [_Worker(self._context, fn) for _ in range(self.jobs)]
            while True:
                for worker in workers:  # feed idle workers
                    if worker.job is None and not exhausted:
                        item = next(source, None)
                        if item is None:
                            exhausted = True
                            break
                        worker.job = (item[0], item[1], time.perf_counter())
                        worker.conn.send(item)
                busy = [w for w in workers if w.job is not None]
                if not busy:
                    return
                wait_s = None
                if timeout is not None:
                    now = time.perf_counter()
                    wait_s = max(0.0, min(w.job[2] + timeout - now for w in busy))
                ready = wait([w.conn for w in busy] + [w.process.sentinel for w in busy], timeout=wait_s)
                for i, worker in enumerate(workers):
                    if worker.job is None:
                        continue
                    index, task, started = worker.job
                    elapsed = time.perf_counter() - started
                    if worker.conn in ready:
                        try:
                            got_index, ok, value = worker.conn.recv()
                        except (EOFError, OSError):
                            got_index = None
                        if got_index == index:
                            worker.job = None
                            yield (
                                Done(task, value=value, elapsed_s=elapsed)
                                if ok
                                else Done(task, error=value, elapsed_s=elapsed)
                            )
                            continue
                    if worker.process.sentinel in ready or not worker.process.is_alive():
                        worker.process.join(timeout=5)
                        code = worker.process.exitcode
                        worker.stop(kill=True)
                        workers[i] = _Worker(self._context, fn)
                        yield Done(task, error=f"{WORKER_DIED} (exit code {code})", elapsed_s=elapsed)
                    elif timeout is not None and elapsed >= timeout:
                        worker.stop(kill=True)
                        workers[i] = _Worker(self._context, fn)
                        yield Done(
                            task,
                            error=f"killed after {elapsed:.1f} s (limit {timeout:g} s)",
                            timed_out=True,
                            elapsed_s=elapsed,
                        )
        finally:
            for worker in workers:
                worker.stop(kill=worker.job is not None)
