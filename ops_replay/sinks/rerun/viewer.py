"""The Rerun viewer process: a local viewer spawned on loopback, or this process serving gRPC
on loopback. Nothing ever listens on 0.0.0.0 (``rr.spawn`` and ``rr.serve_grpc`` would, and so
would a bare ``rerun FILE.rrd`` or ``rerun --connect``: every ``rerun`` command this package
prints carries ``--bind 127.0.0.1``).

The viewer is started through its own executable, the native ``rerun`` binary shipped in the
``rerun_cli`` package of the installed rerun-sdk (so of the SDK's version): not
``python -m rerun``, which fails to import on rerun-sdk 0.41.0, nor the ``rerun`` on PATH,
a Python wrapper that would leave the native viewer running when killed alone. The viewer runs
in a session (process group) of its own: it outlives this process, and :func:`stop_viewer`
ends the whole group.
"""

from __future__ import annotations

import importlib.util
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import rerun as rr

from ...errors import ViewerError

__all__ = [
    "LOOPBACK",
    "SETTLE_S",
    "SpawnedViewer",
    "connect_command",
    "serve_sink",
    "spawn_viewer",
    "stop_viewer",
    "viewer_command",
    "viewer_executable",
    "wait_for_port",
]

LOOPBACK = "127.0.0.1"
SPAWN_TIMEOUT_S = 30.0
STOP_TIMEOUT_S = 5.0
SETTLE_S = 1.0
"""A viewer listens before it opens its window and graphics adapter (and exits within ≈0.5 s
when it cannot): a spawned viewer still running this long after the stream is taken as up."""
DISPLAY_VARIABLES = ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def serve_sink(port: int) -> rr.GrpcServerSink:
    """The gRPC server sink of ``viewer="serve"``: loopback only (constructing it binds nothing)."""
    return rr.GrpcServerSink(bind_ip=LOOPBACK, port=port)


def connect_command(uri: str) -> str:
    """The command a user runs to view ``uri``: a viewer whose own gRPC server (which
    ``--connect`` still opens, on a free port) listens on loopback only."""
    return f"rerun --bind {LOOPBACK} --connect {uri}"


def viewer_executable() -> str:
    """The native viewer binary of the installed rerun-sdk (``rerun_cli/rerun``, as its
    ``rerun`` entry point finds it); ``ViewerError`` when it is missing."""
    spec = importlib.util.find_spec("rerun_cli")
    if spec is None or spec.origin is None:
        raise ViewerError(
            "no Rerun viewer: the rerun_cli package of rerun-sdk is not installed; the .rrd "
            "file is written"
        )
    folder = Path(spec.origin).parent
    candidates = [folder / "rerun.exe"] if sys.platform.startswith("win") else [folder / "rerun"]
    if sys.platform == "darwin":
        candidates.insert(0, folder / "Rerun.app" / "Contents" / "MacOS" / "Rerun")
    for exe in candidates:
        if exe.is_file() and os.access(exe, os.X_OK):
            return str(exe)
    raise ViewerError(
        f"no Rerun viewer executable at {candidates[-1]} (rerun-sdk incomplete?); the .rrd "
        "file is written"
    )


def viewer_command(
    port: int, *, headless: bool = False, window_size: str | None = None
) -> list[str]:
    """A native viewer of the SDK's rerun version whose gRPC server listens on
    ``127.0.0.1:port`` only; ``headless``: no window (offscreen rendering, e.g. for tests)."""
    cmd = [viewer_executable(), "--bind", LOOPBACK, "--port", str(port), "--expect-data-soon"]
    if headless:
        cmd.append("--headless")
    if window_size is not None:
        cmd += ["--window-size", window_size]  # logical points, e.g. "1600x900"
    return cmd


@dataclass
class SpawnedViewer:
    """A viewer started by :func:`spawn_viewer`: its process (leader of its own process
    group), a sink streaming to it, and the file receiving its stderr (for the error line)."""

    proc: subprocess.Popen[bytes]
    sink: rr.GrpcSink
    url: str
    log: IO[bytes]

    def failure(self, settle_s: float = 0.0) -> str | None:
        """``None`` while the viewer runs (still running ``settle_s`` from now); once it has
        exited, one line: its exit code and the last error it printed."""
        try:
            code = self.proc.wait(timeout=settle_s) if settle_s > 0 else self.proc.poll()
        except subprocess.TimeoutExpired:  # still running after settle_s: it works
            return None
        if code is None:
            return None
        return f"the Rerun viewer exited with code {code}: {_last_error(self.log)}"

    def release(self) -> None:
        """Let the viewer go on alone: close this side of its stderr file (it keeps its own)."""
        self.log.close()

    def stop(self) -> None:
        """End the viewer's whole process group (:func:`stop_viewer`) and release it."""
        stop_viewer(self.proc)
        self.release()


def _last_error(log: IO[bytes]) -> str:
    """The viewer's last ``Error``/``panicked`` line (else its last line), without colours."""
    if log.closed:  # released: the viewer ran on alone
        return "(its output is no longer kept)"
    log.flush()
    log.seek(0)
    lines = [_ANSI.sub("", ln).strip() for ln in log.read().decode(errors="replace").splitlines()]
    lines = [ln for ln in lines if ln]
    for ln in reversed(lines):
        if ln.lower().startswith("error") or "panicked" in ln or " ERROR " in ln:
            return ln
    return lines[-1] if lines else "(it printed nothing)"


def _no_display_error(port: int, recording: Path | None) -> ViewerError | None:
    """On Linux, a windowed viewer needs X11 or Wayland: without either it exits at once."""
    if not sys.platform.startswith("linux") or any(os.environ.get(v) for v in DISPLAY_VARIABLES):
        return None
    uri = f"rerun+http://{LOOPBACK}:{port}/proxy"
    return ViewerError(
        "cannot spawn the Rerun viewer: no display (DISPLAY and WAYLAND_DISPLAY are unset); "
        f"{recording or 'the .rrd file'} is written: open it with "
        f"`rerun --bind {LOOPBACK} {recording or 'FILE.rrd'}` where there is a display, or use "
        f"--serve and `{connect_command(uri)}`"
    )


def wait_for_port(viewer: SpawnedViewer, port: int, timeout_s: float) -> None:
    """Return once ``LOOPBACK:port`` accepts a connection; ``ViewerError`` if the viewer exits
    first or ``timeout_s`` passes."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        failure = viewer.failure()
        if failure is not None:
            raise ViewerError(
                f"{failure} (before listening on {LOOPBACK}:{port}); the .rrd file is written"
            )
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.settimeout(0.2)
            if s.connect_ex((LOOPBACK, port)) == 0:
                return
        time.sleep(0.05)
    raise ViewerError(
        f"the Rerun viewer did not listen on {LOOPBACK}:{port} in {timeout_s} s; the .rrd file "
        "is written"
    )


def spawn_viewer(
    port: int,
    *,
    headless: bool = False,
    timeout_s: float = SPAWN_TIMEOUT_S,
    recording: Path | None = None,
    window_size: str | None = None,
) -> SpawnedViewer:
    """Start a local viewer listening on 127.0.0.1:``port`` in a process group of its own
    (it outlives this process); return it once it listens. ``rr.spawn`` would do the same but
    its viewer listens on 0.0.0.0. ``ViewerError`` (one line) when it cannot run: no display
    (unless ``headless``), no executable, no graphics adapter, port taken; ``recording``, the
    file already written, is named in the no-display message."""
    if not headless and (err := _no_display_error(port, recording)) is not None:
        raise err
    cmd = viewer_command(port, headless=headless, window_size=window_size)
    env = {**os.environ, "RERUN_APP_ONLY": "true"}  # skips the analytics opt-in prompt
    log = tempfile.TemporaryFile(prefix="ops-replay-viewer-")
    proc = subprocess.Popen(
        cmd,
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=log,
        start_new_session=True,  # its own process group: outlives this process
    )
    url = f"rerun+http://{LOOPBACK}:{port}/proxy"
    viewer = SpawnedViewer(proc=proc, sink=rr.GrpcSink(url), url=url, log=log)
    try:
        wait_for_port(viewer, port, timeout_s=timeout_s)
    except BaseException:
        viewer.stop()
        raise
    return viewer


def stop_viewer(proc: subprocess.Popen[bytes], timeout_s: float = STOP_TIMEOUT_S) -> None:
    """End a spawned viewer's whole process group (SIGTERM, then SIGKILL after ``timeout_s``)
    and reap it."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except ProcessLookupError:  # the group is already gone
        proc.wait()
        return
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    try:  # members other than the leader (none for the native binary, but be sure)
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
