"""The campaign engine (issue #15): where the units of a campaign run — Monte Carlo batches,
sweep combinations, a window study's per-day solves.

Two engines with one interface:

- :class:`SerialEngine` (``--workers 1``): every task runs in this process, when submitted;
  nothing is started, nothing is pickled.
- :class:`DaskEngine`: the tasks go to a ``dask.distributed`` cluster — by default a
  ``LocalCluster`` started here, sized to the machine (one single-threaded worker process per
  core: the filters are loops of small numpy operations that hold the GIL), every server bound
  to 127.0.0.1 (scheduler, workers, nannies; the dashboard too, or off without bokeh); or an
  existing cluster's scheduler (``--scheduler tcp://HOST:PORT``), reached within
  :data:`CONNECT_TIMEOUT_S` or refused in one line.

The caller submits tasks (``submit(func, *args)``; an argument may be a handle of an earlier
task or a :meth:`share`\\ d object) and takes results back with :meth:`Engine.wait_any`. Results
never depend on the engine: what runs where is the caller's fixed partition of the work, and
the caller merges results in task order.

A task whose worker dies is run again on another worker by the scheduler (up to
``distributed.scheduler.allowed-failures`` times); past that, or when no worker is left for
:data:`NO_WORKER_GRACE_S` (an external cluster whose workers are all gone), the campaign stops
with one line (:class:`CampaignError`, exit 2) naming what was lost — never a hang, never a
silently smaller campaign.
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from ..errors import UserError

__all__ = [
    "CONNECT_TIMEOUT_S",
    "NO_WORKER_GRACE_S",
    "CampaignError",
    "DaskEngine",
    "EngineInfo",
    "SerialEngine",
    "open_engine",
]

CONNECT_TIMEOUT_S = 10.0
"""How long ``--scheduler ADDRESS`` may take to answer before the command gives up (exit 2)."""
NO_WORKER_GRACE_S = 30.0
"""How long a campaign waits with no worker at all before it fails naming what is not done."""
POLL_S = 1.0
MAX_WORKERS = 256


class CampaignError(UserError):
    """The engine could not be reached, or work was lost: one line, exit 2."""


@dataclass(frozen=True)
class EngineInfo:
    """What the engine is, for the terminal: kind, workers, scheduler and dashboard addresses,
    and the start-up time (s) it took to be ready."""

    kind: str  # "serial" | "local cluster" | "cluster"
    workers: int
    scheduler: str | None = None
    dashboard: str | None = None
    startup_s: float = 0.0

    def describe(self) -> str:
        if self.kind == "serial":
            return "engine: serial (--workers 1), in this process"
        dash = f"dashboard {self.dashboard}" if self.dashboard else "dashboard off"
        dash += "" if self.dashboard or not _no_bokeh() else " (needs bokeh)"
        return (
            f"engine: {self.kind} at {self.scheduler}, {self.workers} workers, {dash} "
            f"(ready in {self.startup_s:.1f} s)"
        )


def _no_bokeh() -> bool:
    import importlib.util

    return importlib.util.find_spec("bokeh") is None


class _Done:
    """A serial task's handle: its result (or its exception, re-raised on :meth:`result`)."""

    __slots__ = ("_error", "_value", "key")

    def __init__(self, key: int, value: Any = None, error: BaseException | None = None):
        self.key, self._value, self._error = key, value, error

    def result(self) -> Any:
        if self._error is not None:
            raise self._error
        return self._value


class SerialEngine:
    """``--workers 1``: each task runs when submitted, in this process (the plain serial path)."""

    workers = 1

    def __init__(self) -> None:
        self.info = EngineInfo("serial", 1)
        self._n = 0

    def share(self, obj: Any) -> Any:
        return obj

    def submit(self, func: Callable[..., Any], *args: Any, label: str = "") -> _Done:
        self._n += 1
        args = tuple(a.result() if isinstance(a, _Done) else a for a in args)
        return _Done(self._n, func(*args))

    def wait_any(self, handles: list[Any], what: Callable[[Any], str]) -> list[Any]:
        return list(handles)

    def result(self, handle: Any, what: str) -> Any:
        return handle.result()

    def release(self, handle: Any) -> None:
        pass

    def close(self) -> None:
        pass


class DaskEngine:
    """Tasks on a dask.distributed cluster: a LocalCluster of ``workers`` processes bound to
    127.0.0.1, or the existing cluster at ``scheduler``."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None) -> None:
        t0 = time.perf_counter()
        _quiet_dask_logs()
        from distributed import Client

        self._cluster = None
        self._scheduler_given = scheduler
        if scheduler is not None:
            try:
                self.client = Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
            except (OSError, TimeoutError, ValueError) as err:
                raise CampaignError(
                    f"--scheduler {scheduler}: cannot reach a dask scheduler there within "
                    f"{CONNECT_TIMEOUT_S:g} s ({type(err).__name__}: {err})"
                ) from None
            n = len(self.client.scheduler_info(n_workers=-1)["workers"])
            kind = "cluster"
        else:
            from distributed import LocalCluster

            n = workers or default_workers()
            self._cluster = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                # the scheduler's HTTP server (the dashboard with bokeh; /health, /metrics
                # without) on loopback and a free port: never 0.0.0.0:8787
                dashboard_address="127.0.0.1:0",
                worker_dashboard_address="127.0.0.1:0",
                silence_logs=logging.ERROR,
                # One worker process per core already: no worker forks a pool of its own.
                env={"OPS_REPLAY_WORKERS": "1"},
            )
            self.client = Client(self._cluster, set_as_default=False)
            kind = "local cluster"
        link = self.client.dashboard_link if self._dashboard_on() else None
        self.workers = max(n, 1)
        self.info = EngineInfo(
            kind, n, self.client.scheduler.address, link, time.perf_counter() - t0
        )
        self._no_worker_since: float | None = None

    def _dashboard_on(self) -> bool:
        """The dashboard is there with bokeh (without, the HTTP server serves /health only)."""
        if _no_bokeh():
            return False
        try:
            return bool(
                self.client.scheduler_info(n_workers=0).get("services", {}).get("dashboard")
            )
        except Exception:  # an older scheduler without the services entry
            return False

    def share(self, obj: Any) -> Any:
        """``obj`` as a task's result, moved to each worker that needs it once (not once per
        task). A task, not ``scatter``: data scattered to a worker that dies is lost with the
        tasks that need it, while a task's result is computed again from its spec."""
        import dask.config

        # the one object a campaign ships on purpose (its context, ≈ 20 MB): not a warning
        with dask.config.set({"distributed.admin.large-graph-warning-threshold": "1GB"}):
            return self.client.submit(_identity, obj, pure=False, key=f"shared-{_uid()}")

    def submit(self, func: Callable[..., Any], *args: Any, label: str = "") -> Any:
        return self.client.submit(func, *args, pure=False, key=f"{label or func.__name__}-{_uid()}")

    def wait_any(self, handles: list[Any], what: Callable[[Any], str]) -> list[Any]:
        """The handles among ``handles`` that are finished (at least one), waiting as long as
        workers are there to run them; with none left for :data:`NO_WORKER_GRACE_S`, a
        :class:`CampaignError` naming what is not done (``what(handle)``)."""
        from distributed import wait

        while True:
            try:
                with self.client.as_current():
                    done, _ = wait(handles, timeout=POLL_S, return_when="FIRST_COMPLETED")
            except TimeoutError:
                done = set()
            if done:
                self._no_worker_since = None
                return [h for h in handles if h in done]
            self._check_workers(handles, what)

    def _check_workers(self, handles: list[Any], what: Callable[[Any], str]) -> None:
        try:
            n = len(self.client.scheduler_info(n_workers=-1)["workers"])
        except (OSError, TimeoutError) as err:
            raise CampaignError(
                f"the dask scheduler {self.info.scheduler} stopped answering "
                f"({type(err).__name__}); not done: {_not_done(handles, what)}; nothing written"
            ) from None
        if n:
            self._no_worker_since = None
            return
        now = time.monotonic()
        self._no_worker_since = self._no_worker_since or now
        if now - self._no_worker_since > NO_WORKER_GRACE_S:
            raise CampaignError(
                f"the dask cluster at {self.info.scheduler} has had no worker for "
                f"{NO_WORKER_GRACE_S:g} s; not done: {_not_done(handles, what)}; nothing written"
            )

    def result(self, handle: Any, what: str) -> Any:
        """A finished task's result; a task lost with its workers is one line naming ``what``."""
        from distributed import KilledWorker

        try:
            return handle.result()
        except KilledWorker as err:
            raise CampaignError(
                f"{what}: lost — the workers running it died {_allowed_failures()} times "
                f"({err}); the campaign is incomplete and nothing was written"
            ) from None

    def release(self, handle: Any) -> None:
        handle.release()

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.client.close(timeout=10)
        if self._cluster is not None:
            with contextlib.suppress(Exception):
                self._cluster.close(timeout=10)


def _identity(obj: Any) -> Any:
    return obj


def _not_done(handles: list[Any], what: Callable[[Any], str]) -> str:
    names = [what(h) for h in handles]
    shown = ", ".join(names[:5])
    return shown + (f" and {len(names) - 5} more" if len(names) > 5 else "")


def _allowed_failures() -> int:
    import dask.config

    return int(dask.config.get("distributed.scheduler.allowed-failures")) + 1


_UID = iter(range(1 << 62))


def _uid() -> str:
    return f"{os.getpid()}-{next(_UID)}"


def _quiet_dask_logs() -> None:
    """Dask's INFO/WARNING logs (worker start, a lost worker) are the engine's to report, in
    one line of its own: its loggers are set to ERROR."""
    for name in ("distributed", "distributed.scheduler", "distributed.nanny", "distributed.worker"):
        logging.getLogger(name).setLevel(logging.ERROR)


def default_workers() -> int:
    """The machine's size: one worker per usable core (``OPS_REPLAY_WORKERS`` overrides)."""
    env = os.environ.get("OPS_REPLAY_WORKERS", "")
    if env.strip().isdigit() and int(env) > 0:
        return min(int(env), MAX_WORKERS)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def open_engine(
    workers: int | None = None,
    scheduler: str | None = None,
    say: Callable[[str], None] | None = None,
) -> Iterator[SerialEngine | DaskEngine]:
    """The engine a command asked for: ``--scheduler`` an existing cluster, ``--workers 1``
    (or a one-core machine) the serial path, else a LocalCluster of ``workers`` (default:
    the machine's size). ``say`` gets the one line naming it (the dashboard's address)."""
    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        raise CampaignError(f"--workers: expected 1 to {MAX_WORKERS} (got {workers})")
    if scheduler is not None and workers is not None:
        raise CampaignError(
            "--workers: the cluster at --scheduler has its own workers; give one or the other"
        )
    if scheduler is None and (workers or default_workers()) == 1:
        engine: SerialEngine | DaskEngine = SerialEngine()
    else:
        engine = DaskEngine(workers, scheduler)
    try:
        if say is not None:
            say(engine.info.describe())
        yield engine
    finally:
        engine.close()
