"""Where a sweep's runs execute: local processes (default) or Ray core tasks (``pip install '.[ray]'``).

:func:`stream` yields each run's result as it finishes, whatever the backend. A run that raises is
submitted once more, then its error is yielded as one line (a :class:`WorkerError`, which also carries
the worker's traceback and, on Ray, its host and pid, for the sweep's report): the sweep goes on (Ray
also retries a task whose worker died, ``max_retries=1``). Every run's numbers depend only on its
arguments (explicit seeds), so both backends give the same numbers.

Ray: with no address a local runtime is started (``ray.init(address="local", num_cpus=workers)``, on
loopback) and stopped at the end; ``address`` (``--address``, else ``RAY_ADDRESS``) joins an existing cluster
(``ray start --head`` prints the address). :func:`check_cluster` asks the address before any work (a TCP
connection, then ``ray.init`` in a child process, each under a timeout) and :func:`ray_session` joins
it under a timeout, so an unreachable address ends in one line naming it. Each task declares the one
CPU it uses (twin plants in sweep tasks run their batch evaluations on one thread). ``runtime_env``
(``--ray-runtime-env``: :func:`package_runtime_env`) ships bha's code to the nodes. A runtime already
initialised by the caller is used as is.
"""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import threading
import traceback
from concurrent.futures import Future, as_completed
from typing import Any, Callable, Iterator, Sequence

BACKENDS = ("processes", "ray")
RAY_MISSING = "--backend: ray is not installed (pip install 'bha-twin[ray]', or '.[ray]' in the repository)"
CONNECT_TIMEOUT_S = 5.0  # a TCP connection to the cluster's address
INIT_TIMEOUT_S = 25.0  # ray.init joining a cluster (each of: the probe in a child process, the driver's own)
TASK_CPUS = 1  # what a sweep task uses: one learner, its plant's evaluations on one thread

Outcome = tuple[int, Any, "WorkerError | None"]  # (task index, result or None, error or None)


class WorkerError(str):
    """A failed run's error as one line ``Type: message``, with ``traceback`` (the worker's, as text) and
    ``where`` (the Ray worker's host and pid; "" for local processes)."""

    traceback: str
    where: str

    def __new__(cls, line: str, traceback_text: str = "", where: str = "") -> "WorkerError":
        self = super().__new__(cls, line)
        self.traceback, self.where = traceback_text, where
        return self


def check_backend(name: str, address: str | None = None) -> None:
    """ValueError (one line, naming --backend) when ``name`` cannot run here."""
    if name not in BACKENDS:
        raise ValueError(f"--backend: choose one of {', '.join(BACKENDS)}, got {name!r}")
    if name == "ray":
        _import_ray(address)


def _import_ray(address: str | None) -> Any:
    """The ray module; for a local runtime (no address) bound to loopback, as Ray does on a laptop
    (read by Ray when it is first imported)."""
    if not _address(address) and "ray" not in sys.modules:
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    try:
        import ray
    except ImportError:
        raise ValueError(RAY_MISSING) from None
    return ray


def _address(address: str | None) -> str | None:
    """``address``, else $RAY_ADDRESS, else None (a local runtime)."""
    return address or os.environ.get("RAY_ADDRESS") or None


def _named(address: str | None) -> str:
    """The cluster address as the user gave it: ``--address A`` or ``RAY_ADDRESS=A``."""
    return f"--address: {address}" if address else f"RAY_ADDRESS: {os.environ.get('RAY_ADDRESS')}"


def _host_port(address: str) -> tuple[str, int] | None:
    """(host, port) of ``HOST:PORT`` or ``ray://HOST:PORT``; None for ``auto`` / ``local`` and other forms."""
    text = address.removeprefix("ray://").strip()
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit() or not host:
        return None
    return host.strip("[]"), int(port)


def check_cluster(address: str | None) -> None:
    """ValueError naming the address unless a Ray cluster answers there (nothing to do without one):
    a TCP connection within 5 s, then ``ray.init`` in a child process within 25 s (its log lines kept off
    this terminal)."""
    addr = _address(address)
    if not addr:
        return
    _import_ray(addr)
    hp = _host_port(addr)
    if hp is not None:
        try:
            socket.create_connection(hp, timeout=CONNECT_TIMEOUT_S).close()
        except OSError as exc:
            why = "timed out" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
            raise ValueError(f"{_named(address)}: no Ray cluster answers there ({why}); start one with `ray start --head` "
                             "or give its address") from None
    probe = "import logging, ray; ray.init(address=%r, log_to_driver=False, logging_level=logging.ERROR); ray.shutdown()" % addr
    try:
        r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=INIT_TIMEOUT_S,
                           env={**os.environ, "RAY_ADDRESS": addr})
    except subprocess.TimeoutExpired:
        raise ValueError(f"{_named(address)}: no Ray cluster answered there within {INIT_TIMEOUT_S:g} s") from None
    if r.returncode != 0:
        last = next((ln for ln in reversed(r.stderr.strip().splitlines()) if ln.strip()), f"exit code {r.returncode}")
        raise ValueError(f"{_named(address)}: ray cannot join the cluster there ({' '.join(last.split())[:200]})")


def package_runtime_env(folder: str) -> dict[str, Any]:
    """A Ray ``runtime_env`` that ships bha's code to the nodes: a copy of the installed package
    (every subpackage, wherever an editable install keeps it) in ``folder``/bha, as ``py_modules``.
    The nodes need Python and bha's dependencies (numpy, scipy, mujoco, ...), not bha itself."""
    import importlib.util
    import shutil
    from pathlib import Path

    import bha

    dest = Path(folder) / "bha"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    shutil.copytree(Path(bha.__file__).parent, dest, ignore=ignore, dirs_exist_ok=True)
    for sub in ("learning", "twin", "experiments", "gym", "models"):
        spec = importlib.util.find_spec(f"bha.{sub}")
        if spec is None or not spec.submodule_search_locations:
            continue
        src = Path(list(spec.submodule_search_locations)[0])
        if src.resolve() != (dest / sub).resolve():
            shutil.copytree(src, dest / sub, ignore=ignore, dirs_exist_ok=True)
    return {"py_modules": [str(dest)]}


_STARTED: dict[str, Any] = {}  # the runtime_env of the Ray session ray_session started (while it lasts)


@contextlib.contextmanager
def ray_session(workers: int | None = None, address: str | None = None, runtime_env: dict[str, Any] | None = None) -> Iterator[Any]:
    """Ray initialised for the block (the ray module); stopped at its end when this started it. Joining
    runs under a timeout: ValueError naming the address when it does not answer within 25 s."""
    import logging

    from bha.experiments.engine.parallel import default_workers

    ray = _import_ray(address)
    if ray.is_initialized():
        yield ray
        return
    addr = _address(address)
    # worker output stays off the driver's stdout (the sweep's JSON); their errors come back with the results
    opts: dict[str, Any] = {"log_to_driver": False, "logging_level": logging.ERROR}
    if runtime_env:
        opts["runtime_env"] = runtime_env
    if addr:
        opts["address"] = addr
    else:  # "local": always a new runtime, never a cluster that `ray start` left on this machine
        opts.update(address="local", num_cpus=workers or default_workers(), include_dashboard=False)
    failed: list[BaseException] = []

    def init() -> None:
        try:
            ray.init(**opts)
        except BaseException as exc:  # noqa: BLE001 - reported below, in the caller's thread
            failed.append(exc)

    if addr:  # joining a cluster: in a thread, under a timeout (a silent address must not hang the sweep)
        thread = threading.Thread(target=init, name="ray.init", daemon=True)
        thread.start()
        thread.join(INIT_TIMEOUT_S)
        if thread.is_alive():
            raise ValueError(f"{_named(address)}: the Ray cluster there did not answer within {INIT_TIMEOUT_S:g} s")
    else:  # a local runtime: in this thread, which its head processes die with (Ray sets PR_SET_PDEATHSIG)
        init()
    if failed:
        raise ValueError(f"{_named(address) if addr else '--backend: ray'}: ray.init failed ({error_line(failed[0])})")
    _STARTED["runtime_env"] = runtime_env
    try:
        yield ray
    finally:
        _STARTED.clear()
        ray.shutdown()


def session(backend: str, workers: int | None = None, address: str | None = None,
            runtime_env: dict[str, Any] | None = None) -> contextlib.AbstractContextManager:
    """The backend's session for a whole sweep: Ray joined (or started) once, before the run folder is
    written (:func:`ray_session`); nothing for local processes."""
    check_backend(backend, address)
    return ray_session(workers, address, runtime_env) if backend == "ray" else contextlib.nullcontext()


def error_line(exc: BaseException) -> str:
    """``Type: message`` of the original exception (a Ray task error carries it as ``cause``), one line."""
    cause = getattr(exc, "cause", None) or exc
    return f"{type(cause).__name__}: {' '.join(str(cause).split()) or type(cause).__name__}"


def worker_error(exc: BaseException) -> WorkerError:
    """:func:`error_line` with the worker's traceback (a process pool's ``_RemoteTraceback``, a Ray
    task's ``traceback_str``, else this process's) and, on Ray, the worker's host and pid."""
    import re

    where = ""
    if "RayTaskError" in type(exc).__name__ or any("RayTaskError" in c.__name__ for c in type(exc).__mro__):
        text = re.sub(r"\x1b\[[0-9;]*m", "", str(exc))  # "ray::fn() (pid=P, ip=H)" and the worker's traceback
        m = re.search(r"\(pid=(\d+), ip=([^)\s]+)\)", text)
        where = f"ray worker pid {m.group(1)} on {m.group(2)}" if m else ""
    elif exc.__cause__ is not None and type(exc.__cause__).__name__ == "_RemoteTraceback":  # a process pool's worker
        text = str(exc.__cause__)
    else:
        text = "".join(traceback.format_exception(exc))
    return WorkerError(error_line(exc), text.strip(), where)


def stream(fn: Callable[..., Any], tasks: Sequence[tuple[Any, ...]], backend: str = "processes", workers: int | None = None,
           address: str | None = None, runtime_env: dict[str, Any] | None = None) -> Iterator[Outcome]:
    """``fn(*task)`` for every task, yielded as (index, result, error) in the order they finish.

    ``fn`` must be a module-level function (sent by reference to the workers). ``runtime_env``: Ray only.
    """
    check_backend(backend, address)
    if not tasks:
        return (o for o in ())  # a generator, like the others (callers close it)
    if backend == "ray":
        return _ray(fn, tasks, workers, address, runtime_env)
    return _processes(fn, tasks, workers)


def _processes(fn: Callable[..., Any], tasks: Sequence[tuple[Any, ...]], workers: int | None) -> Iterator[Outcome]:
    from bha.experiments.engine.parallel import default_workers, worker_pool

    workers = min(default_workers() if workers is None else int(workers), len(tasks))
    if workers <= 1:
        for i, task in enumerate(tasks):
            yield _in_process(fn, i, task)
        return
    with worker_pool(workers) as pool:  # an interrupted sweep terminates its workers
        futures: dict[Future, tuple[int, int]] = {pool.submit(fn, *task): (i, 1) for i, task in enumerate(tasks)}
        while futures:
            fut = next(as_completed(futures))
            i, attempt = futures.pop(fut)
            exc = fut.exception()
            if exc is None:
                yield i, fut.result(), None
            elif attempt == 1:
                futures[pool.submit(fn, *tasks[i])] = (i, 2)
            else:
                yield i, None, worker_error(exc)


def _in_process(fn: Callable[..., Any], i: int, task: tuple[Any, ...]) -> Outcome:
    for attempt in (1, 2):
        try:
            return i, fn(*task), None
        except Exception as exc:  # noqa: BLE001 - reported in the sweep's table
            if attempt == 2:
                return i, None, worker_error(exc)
    raise AssertionError("unreachable")


def _ray(fn: Callable[..., Any], tasks: Sequence[tuple[Any, ...]], workers: int | None, address: str | None,
         runtime_env: dict[str, Any] | None) -> Iterator[Outcome]:
    if runtime_env and _import_ray(address).is_initialized() and _STARTED.get("runtime_env") != runtime_env:
        # Ray uploads a local folder for a job only (ray.init), so a runtime started elsewhere cannot take it
        raise ValueError("--ray-runtime-env: Ray is already initialised here; pass the runtime_env to ray.init instead")
    with ray_session(workers, address, runtime_env) as ray:
        # Ray retries a crashed worker itself; a raising run is submitted again here, once (Ray's own
        # exception retry would print its notice on the driver's stdout, into the sweep's JSON).
        remote = ray.remote(num_cpus=TASK_CPUS, max_retries=1)(fn)
        refs = {remote.remote(*task): (i, 1) for i, task in enumerate(tasks)}
        try:
            while refs:
                (ref,), _ = ray.wait(list(refs), num_returns=1)
                i, attempt = refs.pop(ref)
                try:
                    result = ray.get(ref)
                except Exception as exc:  # noqa: BLE001 - a RayTaskError: retried, then reported in the table
                    if attempt == 1:
                        refs[remote.remote(*tasks[i])] = (i, 2)
                    else:
                        yield i, None, worker_error(exc)
                    continue
                yield i, result, None
        finally:
            for ref in refs:  # interrupted: the cluster's tasks stop too
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)
