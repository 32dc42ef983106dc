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


def run_bounded(case: Callable[[], dict], *, time_bound_s: float = TIME_BOUND_S) -> dict:
    """``case()`` in a forked child; returns its dict plus ``seconds``, or ``{"outcome":
    "timeout"}``, ``{"outcome": "memory"}`` (MemoryError under the limit) or ``{"outcome":
    "exception", "traceback": ...}``. stdout and stderr of the child are ``io.StringIO``s that
    the case reads as ``sys.stdout`` / ``sys.stderr``."""
    read_fd, write_fd = os.pipe()
    limit = _vm_size() + MEMORY_BOUND
    start = time.monotonic()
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
    chunks: list[bytes] = []
    deadline = start + time_bound_s
    with os.fdopen(read_fd, "rb", buffering=0) as stream:
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                return {"outcome": "timeout", "seconds": time.monotonic() - start}
            ready, _, _ = select.select([stream], [], [], left)
            if ready:
                chunk = stream.read(1 << 20)
                if not chunk:
                    break
                chunks.append(chunk)
    _, status = os.waitpid(pid, 0)
    seconds = time.monotonic() - start
    if not chunks:
        return {"outcome": "died", "status": status, "seconds": seconds}
    result = json.loads(b"".join(chunks))
    result["seconds"] = seconds
    return result
