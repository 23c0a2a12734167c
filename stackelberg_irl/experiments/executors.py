"""Where independent jobs run: a local process pool or Ray, with the same results in the same order.

The local pool's workers die with the process that started them (Linux: ``PR_SET_PDEATHSIG``, asked
for when the pool is driven from the main thread, so a ``SIGKILL`` of the main process leaves no
worker behind, and the resource tracker exits once they are gone), ignore ``SIGINT`` (the main process
decides: an interrupt there cancels what has not started and terminates the running workers, then
propagates as ``KeyboardInterrupt``), and run one thread each.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager
from pathlib import Path

from usv_envs.files import atomic_write_text, load_json

__all__ = ["EXECUTORS", "Interrupted", "imap_local", "imap_ray", "map_local", "ray_session", "run_resumable"]

_PR_SET_PDEATHSIG = 1

EXECUTORS = ("local", "ray")
# Tests only: "N:PATH" makes run_resumable, once N results are written, create the file PATH and then wait
# for a signal, so that an interrupt test signals a run that is certain to be unfinished (never a race).
HOLD_ENV = "USV_STACKELBERG_TEST_HOLD"


def _hold_if_asked(finished: int) -> None:
    """:data:`HOLD_ENV`'s hold: after ``finished`` results, when it names that many, mark and wait."""
    spec = os.environ.get(HOLD_ENV)
    if not spec:
        return
    count, _, marker = spec.partition(":")
    if not count.isdigit() or not marker:
        raise ValueError(f"{HOLD_ENV} must be 'N:PATH', got {spec!r}")
    if finished == int(count):
        Path(marker).write_text(f"{os.getpid()}\n")
        while True:  # until a signal (SIGINT or SIGTERM raise KeyboardInterrupt here; SIGKILL ends the process)
            signal.pause()


def _worker_init(parent: int | None = None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # an interrupt is the main process's to handle
    if parent is not None and sys.platform.startswith("linux"):
        # die with the parent (best effort: where prctl fails the worker is an ordinary child)
        if ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL) == 0 and os.getppid() != parent:
            os._exit(1)  # the parent died before the request took effect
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


def imap_local(fn: Callable, items: list, workers: int | None = None) -> Iterator[tuple[int, object]]:
    """``(i, fn(items[i]))`` as each finishes, in a pool of ``workers`` spawned processes (default: the
    CPUs; 1: in this process, in order). Closing the generator early or an exception in the caller
    (``KeyboardInterrupt`` included) cancels the jobs not started and terminates the running workers."""
    n = workers or os.cpu_count() or 1
    if n == 1:
        for i, x in enumerate(items):
            yield i, fn(x)
        return
    ctx = multiprocessing.get_context("spawn")  # no forked torch state
    # the workers are started by submit() on this thread, and PR_SET_PDEATHSIG fires when the thread that
    # started them exits: ask for it only on the main thread, whose end is the process's
    parent = os.getpid() if threading.current_thread() is threading.main_thread() else None
    pool = ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_worker_init, initargs=(parent,))
    clean = False
    try:
        pending = {pool.submit(fn, x): i for i, x in enumerate(items)}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in sorted(finished, key=pending.get):
                i = pending.pop(fut)
                yield i, fut.result()
        clean = True
    finally:
        if clean:
            pool.shutdown(wait=True)
        else:  # interrupted, or a job failed: stop now rather than wait for the running jobs
            processes = list(getattr(pool, "_processes", {}).values())  # the executor has no public terminate
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in processes:
                proc.terminate()
            for proc in processes:
                proc.join(timeout=5)
            # and the executor's manager thread, which then closes its wakeup pipe: CPython's exit hook
            # (concurrent.futures.process._python_exit) writes to that pipe without the executor's lock, so a
            # thread still closing it at exit prints "OSError: Bad file descriptor" (seen on a loaded CI machine)
            manager = getattr(pool, "_executor_manager_thread", None)
            if manager is not None:
                manager.join(timeout=5)


def map_local(fn: Callable, items: list, workers: int | None = None, on_result: Callable[[], None] | None = None):
    """``[fn(x) for x in items]`` in a pool of ``workers`` spawned processes (default: the CPUs;
    1: in this process), in order; ``on_result()`` after each result (:func:`imap_local`)."""
    results: list = [None] * len(items)
    for i, r in imap_local(fn, items, workers):
        results[i] = r
        if on_result:
            on_result()
    return results


def imap_ray(fn: Callable, items: list, workers: int | None = None, address: str | None = None):
    """``(i, fn(items[i]))`` as each finishes, as Ray tasks of one CPU (:func:`ray_session`)."""
    with ray_session(workers, address) as ray:
        task = ray.remote(num_cpus=1)(fn)
        refs = {task.remote(x): i for i, x in enumerate(items)}
        pending = list(refs)
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                yield refs[ready[0]], ray.get(ready[0])
        finally:
            for ref in pending:  # interrupted or closed early: the tasks not finished are cancelled
                ray.cancel(ref, force=True)


class Interrupted(Exception):
    """An interrupt during :func:`run_resumable`: ``results`` in item order, None where unfinished."""

    def __init__(self, results: list) -> None:
        super().__init__("interrupted")
        self.results = results


def job_key(ident) -> str:
    """A short stable hash of a job's JSON-able identity (with the package version)."""
    from usv_envs import __version__

    text = json.dumps({"job": ident, "version": __version__}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def run_resumable(
    fn: Callable,
    items: list,
    keys: list[str],
    *,
    folder: str | Path | None = None,
    resume: bool = False,
    imap: Callable = imap_local,
    on_result: Callable[[object], None] | None = None,
) -> list:
    """``[fn(x) for x in items]`` through ``imap(fn, items)`` (:func:`imap_local` or :func:`imap_ray`), each
    result written as it finishes to ``folder/KEY.json`` (atomically; ``keys`` are the items' identities,
    e.g. :func:`job_key`). ``resume``: the results found there are reused and only the rest run; without
    it the folder's files are removed first, as are files of keys not among ``keys``. Results must be
    JSON-able (they come back from the files as JSON). ``on_result(result)`` after each result, reused
    ones included. An interrupt (``KeyboardInterrupt``) raises :class:`Interrupted` with what finished."""
    results: list = [None] * len(items)
    have = [False] * len(items)
    out = None if folder is None else Path(folder)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        if not resume:  # a fresh run: the folder's results are not reused (a resume keeps every file)
            for f in out.glob("*.json"):
                f.unlink()
        if resume:
            for i, key in enumerate(keys):
                path = out / f"{key}.json"
                if path.is_file():
                    saved = load_json(path, "finished job")
                    if not isinstance(saved, dict) or saved.get("key") != key or "result" not in saved:
                        raise ValueError(f"{path}: not a finished job of this run; remove it or run without --resume")
                    results[i], have[i] = saved["result"], True
                    if on_result:
                        on_result(results[i])
    todo = [i for i in range(len(items)) if not have[i]]
    try:
        for j, result in imap(fn, [items[i] for i in todo]):
            i = todo[j]
            results[i], have[i] = result, True
            if out is not None:
                atomic_write_text(out / f"{keys[i]}.json", json.dumps({"key": keys[i], "result": result}) + "\n")
            if on_result:
                on_result(result)
            _hold_if_asked(sum(have))
    except KeyboardInterrupt:
        raise Interrupted([r if h else None for r, h in zip(results, have)]) from None
    return results
