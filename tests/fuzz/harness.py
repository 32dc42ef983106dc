"""Running one fuzz case under a wall-clock and a memory bound: in a forked child whose address
space is limited (``RLIMIT_AS``: what the process already maps plus :data:`MEMORY_BOUND`), killed
after :data:`TIME_BOUND_S`. The child's result (a JSON-able dict) comes back through a pipe; an
exception that escapes the case comes back as its traceback text."""

from __future__ import annotations

import contextlib
import io
import json
import os
import resource
import select
import signal
import sys
import time
import traceback
from collections.abc import Callable

TIME_BOUND_S = 20.0
MEMORY_BOUND = 2 * 1024**3  # bytes the case may add to what the process maps already


def _vm_size() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    return 0


def _start(case: Callable[[], dict], limit: int) -> tuple[int, int]:
    """Fork a child that runs ``case`` under the address-space ``limit``; (pid, read fd)."""
    read_fd, write_fd = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: never returns
        os.close(read_fd)
        code = 0
        try:
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
            sys.stdout, sys.stderr = io.StringIO(), io.StringIO()
            try:
                result = case()
            except MemoryError:
                result = {"outcome": "memory"}
            except BaseException:
                result = {"outcome": "exception", "traceback": traceback.format_exc()[-4000:]}
            payload = json.dumps(result, default=str).encode()
            with os.fdopen(write_fd, "wb") as out:
                out.write(payload)
        except BaseException:
            code = 1
        finally:
            os._exit(code)
    os.close(write_fd)
    return pid, read_fd


def run_many(
    cases: list[Callable[[], dict]], *, workers: int = 2, time_bound_s: float = TIME_BOUND_S
) -> list[dict]:
    """Each of ``cases`` in its own forked child, ``workers`` at a time; each result is the
    case's dict plus ``seconds``, or ``{"outcome": "timeout"}`` (killed after
    ``time_bound_s``), ``{"outcome": "memory"}`` (MemoryError under the limit: what the process
    maps plus :data:`MEMORY_BOUND`), ``{"outcome": "exception", "traceback": …}`` or
    ``{"outcome": "died"}``. In the child ``sys.stdout`` / ``sys.stderr`` are ``io.StringIO``s
    that the case may read back."""
    limit = _vm_size() + MEMORY_BOUND
    results: list[dict | None] = [None] * len(cases)
    running: dict[int, tuple[int, int, float, list[bytes]]] = {}  # fd -> (index, pid, t0, data)
    queue = list(enumerate(cases))
    queue.reverse()
    while queue or running:
        while queue and len(running) < workers:
            index, case = queue.pop()
            pid, fd = _start(case, limit)
            running[fd] = (index, pid, time.monotonic(), [])
        now = time.monotonic()
        wait = max(0.0, min(t0 + time_bound_s for _, _, t0, _ in running.values()) - now)
        ready, _, _ = select.select(list(running), [], [], wait)
        for fd in ready:
            index, pid, t0, data = running[fd]
            chunk = os.read(fd, 1 << 20)
            if chunk:
                data.append(chunk)
                continue
            os.close(fd)
            del running[fd]
            os.waitpid(pid, 0)
            seconds = time.monotonic() - t0
            result = json.loads(b"".join(data)) if data else {"outcome": "died"}
            result["seconds"] = seconds
            results[index] = result
        now = time.monotonic()
        for fd, (index, pid, t0, _) in list(running.items()):
            if now - t0 > time_bound_s:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                os.close(fd)
                del running[fd]
                results[index] = {"outcome": "timeout", "seconds": now - t0}
    return [r if r is not None else {"outcome": "died"} for r in results]
