"""Dask distributed behind the executor interface of `archie_sim.sweep.executors` (optional extra).

- ``DaskExecutor(scheduler="tls://HOST:PORT")`` connects to an existing cluster
  (``--executor dask --scheduler tls://HOST:PORT``) with the TLS credentials of Dask's own
  configuration (``distributed.comm.tls.*``, e.g. the ``DASK_DISTRIBUTED__COMM__TLS__...``
  environment variables; README "Sweeps on a Dask cluster"); a ``tcp://`` address works too
  and is unauthenticated;
- ``DaskExecutor(local_workers=N)`` starts a `LocalCluster` of N worker *processes* with one
  thread each, listening on the loopback interface 127.0.0.1 only (``--executor dask-local
  --jobs N``), and shuts it down at the end. It is private: every connection is TLS with a
  key and a self-signed certificate made for this run and held in memory only
  (``Security.temporary()``, needs the ``cryptography`` package), so another local user can
  neither connect nor run code on its workers; no HTTP dashboard, and the scheduler's and
  workers' HTTP servers listen on a random loopback port with no routes.

`map_unordered` keeps at most `window` tasks submitted at a time (default: twice the
cluster's threads) and submits the next one as each finishes, so memory stays flat for any
number of tasks and results stream back in completion order. Each task is one self-contained
value (scenario file *content*, planner ``module:Class`` targets), so workers need the same
archie-sim installed but no shared files; the version of every worker is checked on connect.

Failures (the promises of `archie_sim.sweep.executors`):
- an exception raised by `fn` is retried `retries` times, then comes back as a `Done` with
  `error` set;
- a worker process that dies (or is lost) mid-task: the scheduler re-runs the task on another
  worker; a task that has killed ``distributed.scheduler.allowed-failures`` workers (default
  3) comes back with `error` set (``KilledWorker``);
- a task running past `timeout` seconds (counted from its submission; with the default
  window that is close to its start) comes back with `timed_out`; it is cancelled and its
  worker restarted, so it stops;
- losing the scheduler itself raises `DaskExecutorError`: rows already written stay on disk
  and ``--resume`` runs the rest.

``import dask`` happens only inside functions: without the extra, asking for this executor
gives one line telling how to install it.
"""

from __future__ import annotations

import logging
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from archie_sim.errors import ArchieError
from archie_sim.sweep.executors.base import WORKER_DIED, Done

INSTALL_HINT = 'pip install -e ".[dask]"'
DEFAULT_RETRIES = 1
CONNECT_TIMEOUT_S = 30.0
_END = object()


def _with_shared(fn, task, *values):
    """Runs on a worker: `fn` on `task` with its shared values put back."""
    return fn(task.with_shared(values))


class DaskExecutorError(ArchieError):
    """The Dask extra is missing, the scheduler cannot be reached, or it was lost."""


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise DaskExecutorError(
            f"--executor dask needs Dask distributed, which is not installed: {INSTALL_HINT}"
        ) from None
    return distributed


def _worker_versions() -> str:
    """Runs on each worker: the archie-sim version it would use."""
    import archie_sim

    return archie_sim.__version__


class DaskExecutor:
    """See the module docstring. `jobs` is the number of worker threads of the cluster
    (known once connected; `local_workers` before)."""

    def __init__(
        self,
        scheduler: str | None = None,
        local_workers: int | None = None,
        window: int | None = None,
        retries: int = DEFAULT_RETRIES,
        connect_timeout: float = CONNECT_TIMEOUT_S,
    ):
        if (scheduler is None) == (local_workers is None):
            raise DaskExecutorError("--executor dask needs --scheduler tcp://HOST:PORT (or use --executor dask-local)")
        _import_distributed()  # fail early, with the install hint
        self.scheduler = scheduler
        self.local_workers = local_workers
        self.window = window
        self.retries = max(0, int(retries))
        self.connect_timeout = connect_timeout
        self.jobs = int(local_workers or 1)

    # ------------------------------------------------------------------------ connection

    def _start(self):
        distributed = _import_distributed()
        cluster = None
        security = None  # an external cluster: Dask's configuration (distributed.comm.tls.*)
        if self.local_workers is not None:
            cluster, security = start_private_cluster(self.local_workers)
            address = cluster.scheduler_address
        else:
            address = self.scheduler
        try:
            client = distributed.Client(address, timeout=self.connect_timeout, set_as_default=False, security=security)
        except Exception as exc:  # noqa: BLE001 - OSError, TimeoutError, TLS without credentials (TypeError)
            if cluster is not None:
                cluster.close()
            hint = ""
            if str(address).startswith("tls://"):
                hint = (
                    " (a tls:// scheduler needs Dask's TLS settings: distributed.comm.tls.ca-file, .client.cert, "
                    ".client.key, e.g. as DASK_DISTRIBUTED__COMM__TLS__CA_FILE=...)"
                )
            raise DaskExecutorError(
                f"--scheduler: cannot reach the Dask scheduler at {address}: {type(exc).__name__}: {exc}{hint}"
            ) from None
        try:
            if self.local_workers is not None:
                client.wait_for_workers(self.local_workers, timeout=self.connect_timeout)
            self._check_workers(client, address)
        except BaseException:
            client.close()
            if cluster is not None:
                cluster.close()
            raise
        return client, cluster

    def _check_workers(self, client, address: str) -> None:
        import archie_sim

        threads = client.nthreads()
        if not threads:
            raise DaskExecutorError(f"--scheduler: the Dask cluster at {address} has no workers")
        self.jobs = sum(threads.values())
        try:
            versions = client.run(_worker_versions)
        except Exception as exc:  # noqa: BLE001 - e.g. archie_sim not importable on a worker
            raise DaskExecutorError(
                f"--scheduler: archie-sim is not importable on the workers of {address} "
                f"({type(exc).__name__}: {exc}); install the same archie-sim there"
            ) from None
        wrong = {w: v for w, v in versions.items() if v != archie_sim.__version__}
        if wrong:
            worker, version = next(iter(wrong.items()))
            raise DaskExecutorError(
                f"--scheduler: worker {worker} runs archie-sim {version}, this client {archie_sim.__version__}; "
                "install the same version on every worker"
            )

    # ------------------------------------------------------------------------ the map

    def map_unordered(
        self, fn: Callable[[Any], Any], tasks: Iterable[Any], timeout: float | None = None
    ) -> Iterator[Done]:
        distributed = _import_distributed()
        client, cluster = self._start()
        window = max(1, int(self.window or 2 * self.jobs))
        source = iter(tasks)
        pending: dict[Any, tuple[Any, float]] = {}  # future -> (task, submitted at)
        shared: dict[str, Any] = {}  # content key -> future of the value scattered to every worker
        exhausted = False

        def submit(task):
            split = getattr(task, "split_shared", None)
            try:
                light, parts = split() if split is not None else (task, ())
            except Exception:  # noqa: BLE001 - e.g. a file changed since: the worker reports it
                light, parts = task, ()
            if not parts:
                return client.submit(fn, task, pure=False, retries=self.retries)
            futures = []
            for key, value in parts:
                if key not in shared:
                    shared[key] = client.scatter(value, broadcast=True, hash=False)
                futures.append(shared[key])
            return client.submit(_with_shared, fn, light, *futures, pure=False, retries=self.retries)

        def top_up() -> None:
            nonlocal exhausted
            while not exhausted and len(pending) < window:
                task = next(source, _END)
                if task is _END:
                    exhausted = True
                    return
                future = submit(task)
                pending[future] = (task, time.perf_counter())

        try:
            top_up()
            while pending:
                wait_s = None
                if timeout is not None:
                    now = time.perf_counter()
                    wait_s = max(0.05, min(t0 + timeout - now for _, t0 in pending.values()))
                try:
                    with client.as_current():
                        finished, _ = distributed.wait(list(pending), timeout=wait_s, return_when="FIRST_COMPLETED")
                except (TimeoutError, distributed.TimeoutError):
                    finished = set()
                for future in finished:
                    task, t0 = pending.pop(future)
                    yield self._outcome(future, task, time.perf_counter() - t0, client)
                if timeout is not None:
                    now = time.perf_counter()
                    late = [f for f, (_, t0) in pending.items() if now - t0 >= timeout and f not in finished]
                    if late:
                        self._stop(client, late)
                        shared.clear()  # a restarted worker lost its copies: scatter them anew
                    for future in late:
                        task, t0 = pending.pop(future)
                        elapsed = now - t0
                        yield Done(
                            task,
                            error=f"killed after {elapsed:.1f} s (limit {timeout:g} s)",
                            timed_out=True,
                            elapsed_s=elapsed,
                        )
                top_up()
        finally:
            for future in pending:
                future.cancel()
            client.close()
            if cluster is not None:
                cluster.close()

    @staticmethod
    def _outcome(future, task, elapsed: float, client) -> Done:
        status = future.status
        if status == "finished":
            try:
                return Done(task, value=future.result(), elapsed_s=elapsed)
            except Exception:  # noqa: BLE001 - a result that cannot be fetched
                return Done(task, error=traceback.format_exc(limit=3).strip(), elapsed_s=elapsed)
        if status == "error":
            exc = future.exception()
            name = type(exc).__name__
            if name == "KilledWorker":
                return Done(task, error=f"{WORKER_DIED} or was lost ({exc})", elapsed_s=elapsed)
            tb = future.traceback()
            text = "".join(traceback.format_exception(type(exc), exc, tb, limit=8)).strip()
            return Done(task, error=text or f"{name}: {exc}", elapsed_s=elapsed)
        # cancelled or lost: the scheduler went away (a client running normally never cancels)
        raise DaskExecutorError(
            f"lost the Dask scheduler (task {status}); finished rows are on disk: rerun with --resume"
        )

    @staticmethod
    def _stop(client, futures) -> None:
        """Cancel overrunning tasks and restart the workers running them (a thread cannot be
        interrupted, a worker process can)."""
        keys = {f.key for f in futures}
        try:
            processing = client.processing()
            workers = [w for w, running in processing.items() if keys & set(running)]
        except Exception:  # noqa: BLE001 - best effort
            workers = []
        for future in futures:
            future.cancel()
        if workers:
            try:
                client.restart_workers(workers, raise_for_error=False)
            except Exception:  # noqa: BLE001 - best effort; the task is reported either way
                pass


# Dask settings of a private cluster: no HTTP routes on the scheduler's and the workers' HTTP
# servers (their health, metrics and info pages are unauthenticated).
PRIVATE_CONFIG = {"distributed.scheduler.http.routes": [], "distributed.worker.http.routes": []}


def start_private_cluster(workers: int, **options):
    """A `LocalCluster` of `workers` single-threaded worker processes on 127.0.0.1 that only a
    holder of this run's credentials can use: TLS with a temporary key and certificate
    (mutual: client, scheduler and workers each present it), no dashboard, HTTP servers on a
    random loopback port with no routes. Returns (cluster, security): connect with
    ``Client(cluster.scheduler_address, security=security)``."""
    import dask

    distributed = _import_distributed()
    try:
        security = distributed.Security.temporary()
    except ImportError:
        raise DaskExecutorError(
            "--executor dask-local needs the cryptography package for its TLS credentials, which is not "
            f"installed: {INSTALL_HINT}"
        ) from None
    settings = {
        "n_workers": workers,
        "threads_per_worker": 1,
        "processes": True,
        "host": "127.0.0.1",
        "scheduler_port": 0,
        "protocol": "tls://",
        "security": security,
        "dashboard_address": None,
        "scheduler_kwargs": {"dashboard": False, "dashboard_address": "127.0.0.1:0"},
        "silence_logs": logging.ERROR,
    }
    settings.update(options)
    with dask.config.set(PRIVATE_CONFIG):  # the nannies hand this configuration to their workers
        cluster = distributed.LocalCluster(**settings)
    return cluster, security


def make_dask_executor(kind: str, jobs: int | None = None, scheduler: str | None = None, **options) -> DaskExecutor:
    """``dask`` (connect to `scheduler`) or ``dask-local`` (a LocalCluster of `jobs`
    single-threaded worker processes, default the number of cores)."""
    import os

    if kind == "dask":
        if not scheduler:
            raise DaskExecutorError("--executor dask needs --scheduler tls://HOST:PORT (or use --executor dask-local)")
        return DaskExecutor(scheduler=scheduler, **options)
    if kind == "dask-local":
        if scheduler:
            raise DaskExecutorError("--scheduler is for --executor dask; dask-local starts its own cluster")
        return DaskExecutor(local_workers=max(1, int(jobs or os.cpu_count() or 1)), **options)
    raise DaskExecutorError(f"--executor: unknown Dask executor '{kind}'")
