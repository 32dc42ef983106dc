"""Running one fuzz case under a wall-clock and a memory bound: in a child process whose address
space is limited (``RLIMIT_AS``: what the child maps when it starts plus :data:`MEMORY_BOUND`),
killed after :data:`TIME_BOUND_S`. The child's result (a JSON-able dict) comes back through a
pipe; an exception that escapes the case comes back as its traceback text.

The children come from multiprocessing's ``forkserver``: a server process started once (a fresh
interpreter, single-threaded but for what its imports start) that has imported
:data:`PRELOAD` and forks a child per case. The test process itself never forks: it may hold
threads by then — polars' and Rerun's pools, OpenBLAS's, the thread pools of earlier tests in
the same session — and a child forked from a multi-threaded process can deadlock on a lock one
of those threads held (Python ≥ 3.12 warns, ``DeprecationWarning``, on ``os.fork()`` there). A
case is a module-level function and its arguments (they are pickled to the server)."""

from __future__ import annotations

import contextlib
import io
import json
import multiprocessing
import os
import resource
import sys
import time
import traceback
from collections.abc import Callable
from multiprocessing.connection import wait

TIME_BOUND_S = 20.0
MEMORY_BOUND = 2 * 1024**3  # bytes the case may add to what the child maps when it starts

PRELOAD = [
    # What the cases need, imported once in the server instead of once per child. The server
    # has run nothing: polars' and the pipeline's worker pools do not exist yet; the threads
    # that importing polars and Rerun starts (jemalloc's, tokio's) are what every forked user
    # of them inherits — Rerun drops its forked state itself (os.register_at_fork) — and the
    # children of test_fuzz_bounds write recordings and tables from there.
    "numpy",
    "scipy.integrate",
    "scipy.linalg",
    "scipy.optimize",
    "pydantic",
    "polars",
    "rerun",
    "ops_replay.cli",
    "ops_replay.sinks.mcap_read",
    "tests.fuzz.cases",
]
_CONTEXT = multiprocessing.get_context("forkserver")
_CONTEXT.set_forkserver_preload(PRELOAD)

Case = tuple[Callable[..., dict], tuple]
"""A case: a module-level function (picklable by name) and its arguments."""


def _vm_size() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    return 0


def _child(conn, fn: Callable[..., dict], args: tuple) -> None:
    """In the child: limit the address space, run the case, send its result; never returns."""
    code = 0
    try:
        limit = _vm_size() + MEMORY_BOUND
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        sys.stdout, sys.stderr = io.StringIO(), io.StringIO()
        t0 = time.monotonic()
        try:
            result = fn(*args)
        except MemoryError:
            result = {"outcome": "memory"}
        except BaseException:
            result = {"outcome": "exception", "traceback": traceback.format_exc()[-4000:]}
        result["child_seconds"] = time.monotonic() - t0
        own, forked = (
            resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
        )
        result["cpu_seconds"] = own.ru_utime + own.ru_stime + forked.ru_utime + forked.ru_stime
        result["peak_rss"] = max(own.ru_maxrss, forked.ru_maxrss) * 1024
        result["ppid"] = os.getppid()
        conn.send_bytes(json.dumps(result, default=str).encode())
        conn.close()
    except BaseException:
        code = 1
    finally:
        os._exit(code)  # no atexit hooks, no flush of the parent's buffers


def run_many(
    cases: list[Case], *, workers: int = 2, time_bound_s: float = TIME_BOUND_S
) -> list[dict]:
    """Each of ``cases`` in its own child, ``workers`` at a time; each result is the case's dict
    plus ``seconds`` (wall clock from the start), ``child_seconds``, ``cpu_seconds`` (the
    case's and its own children's, user + system), ``peak_rss`` (bytes, the largest process) and
    ``ppid`` (the child's parent: the fork server), or ``{"outcome": "timeout"}`` (killed after
    ``time_bound_s``), ``{"outcome": "memory"}`` (MemoryError under the limit),
    ``{"outcome": "exception", "traceback": …}`` or ``{"outcome": "died"}``. In the child
    ``sys.stdout`` / ``sys.stderr`` are ``io.StringIO``s that the case may read back."""
    results: list[dict | None] = [None] * len(cases)
    running: dict = {}  # connection -> (index, process, t0)
    queue = list(enumerate(cases))
    queue.reverse()
    while queue or running:
        while queue and len(running) < workers:
            index, (fn, args) = queue.pop()
            receive, send = _CONTEXT.Pipe(duplex=False)
            proc = _CONTEXT.Process(target=_child, args=(send, fn, args))  # may fork its own
            proc.start()
            send.close()
            running[receive] = (index, proc, time.monotonic())
        now = time.monotonic()
        timeout = max(0.0, min(t0 + time_bound_s for _, _, t0 in running.values()) - now)
        for conn in wait(list(running), timeout):
            index, proc, t0 = running.pop(conn)
            try:
                result = json.loads(conn.recv_bytes())
            except (EOFError, OSError):
                result = {"outcome": "died"}
            conn.close()
            proc.join()
            result["seconds"] = time.monotonic() - t0
            results[index] = result
        now = time.monotonic()
        for conn, (index, proc, t0) in list(running.items()):
            if now - t0 > time_bound_s:
                with contextlib.suppress(OSError):
                    proc.kill()
                proc.join()
                conn.close()
                del running[conn]
                results[index] = {"outcome": "timeout", "seconds": now - t0}
    return [r if r is not None else {"outcome": "died"} for r in results]
