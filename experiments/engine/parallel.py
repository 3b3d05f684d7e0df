"""Independent trials in parallel processes, with explicit per-trial seeds, and the signals that stop them.

Every trial's numbers depend only on its own seed, never on the worker that ran it or the order in
which trials finished, so the results are identical for any number of workers.

No worker outlives its run: workers ignore Ctrl-C (the parent decides), die with the parent (Linux
``PR_SET_PDEATHSIG``, so even a SIGKILL of the parent takes them along), and :func:`worker_pool`
terminates them whenever the parent leaves the pool by an exception (Ctrl-C, SIGTERM via
:func:`sigterm_raises`, a failed trial) instead of waiting for their trials to end.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, Callable, Iterator, Sequence, TypeVar

import numpy as np

T = TypeVar("T")
_PR_SET_PDEATHSIG = 1  # linux/prctl.h


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread like Ctrl-C's KeyboardInterrupt (so every cleanup that runs
    on Ctrl-C runs on it too)."""


@contextlib.contextmanager
def sigterm_raises() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` in the main thread (elsewhere: no change)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _exit_on_sigterm(signum: int, frame: Any) -> None:
    """A child's SIGTERM (sent by :func:`stop_processes`): exit at once, after multiprocessing's own exit
    cleanup (the named semaphores of its locks, e.g. tqdm's, are released: no leak warning)."""
    from multiprocessing import util

    with contextlib.suppress(Exception):
        util._exit_function()
    os._exit(128 + signum)


def die_with_parent(parent: int) -> None:
    """In a child process: ignore Ctrl-C (the parent stops its children), exit cleanly on SIGTERM, and be
    killed when the parent ``parent`` dies (Linux; elsewhere the parent's :func:`stop_processes` is the
    only guard)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    if sys.platform.startswith("linux"):
        import ctypes

        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the guard was set
        os._exit(1)


def _wait_gone(processes: Sequence[Any], timeout_s: float) -> list[Any]:
    """Wait up to ``timeout_s`` until no process of ``processes`` is alive; return those still alive.

    ``join`` alone is not enough: a pool's manager thread may reap a worker at the same moment, and
    then this thread's ``join`` returns before the exit code is recorded (``is_alive()`` still True for
    an instant). So wait on the sentinels and re-check until the exit codes are in."""
    from multiprocessing import connection

    deadline = time.monotonic() + timeout_s
    while True:
        alive = [p for p in processes if _is_alive(p)]
        left = deadline - time.monotonic()
        if not alive or left <= 0:
            return alive
        connection.wait([p.sentinel for p in alive], timeout=min(left, 0.05))
        time.sleep(0.002)  # an exited worker's code may still be being recorded by the other thread


def _is_alive(p: Any) -> bool:
    try:
        return bool(p.is_alive())
    except Exception:  # a process never started or already closed
        return False


def stop_processes(processes: Sequence[Any], grace_s: float = 5.0) -> None:
    """Terminate multiprocessing processes (SIGTERM), then kill the ones still alive after ``grace_s``;
    return once every one is gone (or after a second grace for the killed ones)."""
    for p in processes:
        with contextlib.suppress(Exception):
            if p.is_alive():
                p.terminate()
    for p in _wait_gone(processes, grace_s):
        with contextlib.suppress(Exception):
            p.kill()
    _wait_gone(processes, grace_s)


def trial_seeds(seed: int, n: int) -> list[int]:
    """``n`` independent 32-bit seeds derived from ``seed`` (numpy SeedSequence spawning)."""
    if n < 0:
        raise ValueError(f"n: need >= 0 trials, got {n}")
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(n)]


def default_workers() -> int:
    """The number of cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def spawn_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes started by spawn, not fork (a forked child would inherit OpenGL /
    MuJoCo state it must not share), each dying with this process (:func:`die_with_parent`). Use it
    through :func:`worker_pool`, which also stops the workers when the parent is interrupted."""
    return ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"), initializer=die_with_parent,
                               initargs=(os.getpid(),))


@contextlib.contextmanager
def worker_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """:func:`spawn_pool` for the block; leaving it by an exception (Ctrl-C, SIGTERM, GeneratorExit, an
    error) cancels what is queued and terminates the workers at once; a normal exit waits for them."""
    pool = spawn_pool(workers)
    try:
        yield pool
    except BaseException:
        processes = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        stop_processes(processes)
        raise
    pool.shutdown(wait=True)


def run_parallel(fn: Callable[..., T], tasks: Sequence[tuple[Any, ...]], workers: int | None = None) -> list[T]:
    """``[fn(*task) for task in tasks]``, computed by up to ``workers`` processes (default: cores).

    ``fn`` must be a module-level function. With one worker (or one task) everything runs in this
    process, which keeps tracebacks simple and costs no start-up.
    """
    workers = default_workers() if workers is None else int(workers)
    if workers < 1:
        raise ValueError(f"workers: need >= 1, got {workers}")
    if workers == 1 or len(tasks) <= 1:
        return [fn(*task) for task in tasks]
    results: list[Any] = [None] * len(tasks)
    with worker_pool(min(workers, len(tasks))) as pool:
        futures = {pool.submit(fn, *task): i for i, task in enumerate(tasks)}
        for fut in as_completed(futures):
            results[futures[fut]] = fut.result()
    return results
