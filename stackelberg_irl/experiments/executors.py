"""Where independent jobs run: a local process pool or Ray, with the same results in the same order."""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager

__all__ = ["EXECUTORS", "map_local", "ray_session"]

EXECUTORS = ("local", "ray")


def _worker_init() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import numba

    numba.set_num_threads(1)  # the pool is the parallelism: no threads inside a worker's batch kernels


@contextmanager
def ray_session(workers: int | None = None, address: str | None = None, need: str = "ray"):
    """Ray, connected to the cluster at ``address`` or to a local one with ``workers`` CPUs
    (started here and shut down after, unless Ray was already initialized)."""
    try:
        import ray

        if need == "ray[tune]":
            import ray.tune  # noqa: F401
    except ImportError:
        raise ValueError(f"--executor ray needs {need}: pip install 'usv-stackelberg[ray]'") from None
    started = not ray.is_initialized()
    if started:
        kw = {"address": address} if address else {"num_cpus": workers or os.cpu_count()}
        ray.init(include_dashboard=False, log_to_driver=False, **kw)
    try:
        yield ray
    finally:
        if started:
            ray.shutdown()


def map_local(fn: Callable, items: list, workers: int | None = None, on_result: Callable[[], None] | None = None):
    """``[fn(x) for x in items]`` in a pool of ``workers`` spawned processes (default: the CPUs;
    1: in this process), in order; ``on_result()`` after each result."""
    n = workers or os.cpu_count() or 1
    results = []
    if n == 1:
        for x in items:
            results.append(fn(x))
            if on_result:
                on_result()
        return results
    ctx = multiprocessing.get_context("spawn")  # no forked torch state
    with ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_worker_init) as pool:
        for r in pool.map(fn, items):
            results.append(r)
            if on_result:
                on_result()
    return results
