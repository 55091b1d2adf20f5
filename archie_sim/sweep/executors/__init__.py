"""Executors: run one function over many tasks and hand back results as they finish.

The contract is in `archie_sim.sweep.executors.base`; `local` runs in this machine, `dask` on
a Dask cluster. To add an executor, implement `map_unordered` with the same promises and add
it to `make_executor`.
"""

from __future__ import annotations

from archie_sim.sweep.executors.base import Done, Executor
from archie_sim.sweep.executors.local import LocalExecutor, SerialExecutor

__all__ = ["EXECUTORS", "Done", "Executor", "LocalExecutor", "SerialExecutor", "make_executor"]


EXECUTORS = ("local", "serial", "dask", "dask-local")


def make_executor(kind: str = "local", jobs: int | None = None, **options) -> Executor:
    """An executor by name: ``local`` (process pool, default), ``serial``, or, with the
    ``dask`` extra, ``dask`` (``scheduler="tcp://HOST:PORT"``) and ``dask-local``
    (`archie_sim.sweep.executors.dask`)."""
    if kind in ("dask", "dask-local"):
        from archie_sim.sweep.executors.dask import make_dask_executor

        return make_dask_executor(kind, jobs, **options)
    options.pop("scheduler", None)
    if kind == "local":
        return LocalExecutor(jobs, **options)
    if kind == "serial":
        return SerialExecutor()
    from archie_sim.errors import ArchieError

    raise ArchieError(f"--executor: unknown executor '{kind}' (known: {', '.join(EXECUTORS)})")
