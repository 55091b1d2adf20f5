"""Per-run time limits inside a sweep worker.

`time_limit(seconds)` raises `RunTimeLimit` in the calling thread: by SIGALRM in the main
thread of a POSIX process; in another thread (a Dask worker runs tasks in threads) by an
asynchronous exception that takes effect between Python bytecodes, not inside one long
native call. The executor's hard kill of an overrunning worker remains the backstop.
"""

from __future__ import annotations

import contextlib
import signal
import threading

__all__ = ["RunTimeLimit", "time_limit"]


class RunTimeLimit(BaseException):
    """Raised by the alarm inside a worker. A BaseException, so that a planner's (or
    `timed_plan`'s) ``except Exception`` cannot swallow it."""


@contextlib.contextmanager
def time_limit(seconds: float | None):
    """Raise `RunTimeLimit` in this thread after `seconds`: by SIGALRM in the main thread of
    a POSIX process; in another thread (a Dask worker runs tasks in threads) by an
    asynchronous exception raised in this thread by a timer, which takes effect between
    Python bytecodes (not inside one long native call). The executor's backstop remains."""
    if seconds is None or not seconds > 0:
        yield
        return
    if not (hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()):
        with _thread_time_limit(seconds):
            yield
        return

    def _ring(signum, frame):
        raise RunTimeLimit(f"past the time limit of {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, _ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@contextlib.contextmanager
def _thread_time_limit(seconds: float):
    import ctypes

    target = threading.get_ident()
    lock = threading.Lock()
    state = {"done": False}

    def _ring():
        with lock:
            if not state["done"]:
                ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(target), ctypes.py_object(_ThreadTimeLimit))

    timer = threading.Timer(seconds, _ring)
    timer.daemon = True
    timer.start()
    try:
        yield
    except _ThreadTimeLimit:
        raise RunTimeLimit(f"past the time limit of {seconds:g} s") from None
    finally:
        with lock:
            state["done"] = True
        timer.cancel()


class _ThreadTimeLimit(RunTimeLimit):
    """What the timer raises in the worker thread (turned into a `RunTimeLimit` with its
    message by `_thread_time_limit`)."""
