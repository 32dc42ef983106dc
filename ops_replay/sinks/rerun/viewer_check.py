"""The viewer check (issue #11): every tab of a recording as the real Rerun viewer paints it.

A headless Rerun viewer (the native executable of the installed rerun-sdk, ``--headless``,
bound to 127.0.0.1 on a free port; on a machine without a GPU it renders with Mesa's software
Vulkan driver, Debian's ``mesa-vulkan-drivers``) is driven through
``rerun.experimental.ViewerClient``. Each recording is opened, paused where the viewer lands
(the first time of the timeline its blueprint names), and each leaf of every (nested) tab
container is made the active tab in turn by rewriting the blueprint (``set_blueprint``); for
each such *page*:

(a) the whole window is screenshot to ``<screens>/<recording>/NN-<tab>.png``;
(b) the reports of the page's views (what failed to visualise, filled once painted) must be
    empty;
(c) every view must hold something: its screenshot must differ from the same view with its
    contents removed (query ``- /**``) in at least ``MIN_CHANGED_FRACTION`` of its pixels (a
    pixel differs when a channel moves by more than ``PIXEL_TOLERANCE``). A time-series or
    state-lane view must carry a time-axis range of its own: without one Rerun 0.41 opens it
    on a one-minute window around the cursor, and the window of an empty view is the whole
    timeline, so axes alone would differ and hide an empty plot.

A view that is empty or reports a problem is a failure naming the recording, the tab and the
view. The viewer's process group is killed at the end whatever happened (the ``rerun`` on
PATH is a Python wrapper; the native executable is started directly, see :mod:`.viewer`).

Cost with the software renderer: a page costs four or five paints — one to lay the new tab
out, then the window and its views together (requested concurrently, one client each, served
by one paint) until two windows in a row agree (a new tab's plots fit their axes, animated
by the clock: ``ANIMATION_S`` between paints), then its views emptied; each round after the
viewer is seen to hold the page's blueprint (read back), so that no screenshot paints the
previous page. Two viewers work at
once (``OPS_REPLAY_CHECK_VIEWERS``), one recording each.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import os
import re
import signal
import socket
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import rerun as rr

from ops_replay.errors import UserError, ViewerError

from ..atomic import atomic_file, write_text
from . import viewer

__all__ = [
    "MIN_CHANGED_FRACTION",
    "CheckReport",
    "Page",
    "check_recordings",
    "pages",
    "read_rrd_version",
]

RRD_MAGIC = b"RRF2"
"""The first four bytes of an ``.rrd`` file (Rerun ≥ 0.20), then the writer's version bytes
(major, minor, patch, pre-release)."""

MIN_CHANGED_FRACTION = 1e-3
"""A view holds something when ≥ 0.1 % of its pixels change with its contents (issue #11)."""

PIXEL_TOLERANCE = 24
"""Per channel, of 255: two paints of the same content differ by less (anti-aliasing)."""

EMPTY_QUERY = "- /**"
"""A view-contents query that includes nothing."""

LOAD_TIMEOUT_S = 60.0
APPLY_TIMEOUT_S = 5.0
SETTLE_PAINTS = 6
WINDOW_SIZE = "1600x900"
"""The viewer's window in the check: a laptop screen. What reads without collisions here
reads on a larger one; and a paint costs ~0.6 CPU-s here against ~0.8 at 1920×1080."""
ANIMATION_S = 0.3
"""Between paints of a new tab: the viewer's animations (plot bounds fitting, egui's
transitions of about 1/12 s) run by the wall clock, not by frames."""
VIEWERS = int(os.environ.get("OPS_REPLAY_CHECK_VIEWERS", "2"))
APPLY_ATTEMPTS = 3

_CONTAINER = "/container/"
_VIEW = "/view/"


class CheckInputError(UserError):
    """A recording given to the check cannot be checked (missing, not an .rrd, another
    Rerun version)."""


@dataclass(frozen=True)
class Page:
    """One tab page: the tab labels from the root (``"Radar SHIP_FIJI › EKF"``), the active
    child chosen for each tab container on the way (``{container uuid: "container/…"|
    "view/…"}``) and the views it shows (uuids, in layout order)."""

    label: str
    active: dict[str, str]
    views: tuple[str, ...]


@dataclass
class ViewResult:
    view_id: str
    name: str
    view_class: str
    changed_fraction: float
    reports: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    @property
    def empty(self) -> bool:
        return self.changed_fraction < MIN_CHANGED_FRACTION


@dataclass
class PageResult:
    label: str
    screenshot: str
    views: list[ViewResult]
    seconds: float
    paints_to_settle: int = 0

    def failures(self, recording: str) -> list[str]:
        out = []
        for v in self.views:
            where = f"{recording}: tab {self.label or '(root)'!r}, view {v.name!r}"
            if v.empty:
                out.append(
                    f"{where} is empty ({v.changed_fraction:.4%} of its pixels change with its "
                    f"contents; ≥ {MIN_CHANGED_FRACTION:.1%} expected)"
                )
            out.extend(f"{where} reports: {r}" for r in v.reports)
            out.extend(f"{where}: {p}" for p in v.problems)
        if not self.views:
            out.append(f"{recording}: tab {self.label or '(root)'!r} shows no view")
        return out


@dataclass
class RecordingResult:
    path: str
    timeline: str | None
    time: int | None
    pages: list[PageResult]
    seconds: float
    play_state: str | None = None
    """As the recording's blueprint opens it (``Paused``, ``Playing``, ``Following``), before
    the check pauses it."""

    def failures(self) -> list[str]:
        return [f for p in self.pages for f in p.failures(self.path)]


@dataclass
class CheckReport:
    recordings: list[RecordingResult]
    seconds: float

    def failures(self) -> list[str]:
        return [f for r in self.recordings for f in r.failures()]

    def to_json(self) -> str:
        return json.dumps(
            {
                "seconds": round(self.seconds, 2),
                "min_changed_fraction": MIN_CHANGED_FRACTION,
                "recordings": [asdict(r) for r in self.recordings],
                "failures": self.failures(),
            },
            indent=2,
            ensure_ascii=False,
        )


# -- input ---------------------------------------------------------------------------------------


def read_rrd_version(path: Path) -> tuple[int, int, int]:
    """The Rerun version that wrote ``path`` (major, minor, patch), from its header;
    ``CheckInputError`` (one line) if it is missing or not an ``.rrd``."""
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except FileNotFoundError:
        raise CheckInputError(f"{path}: no such recording") from None
    except IsADirectoryError:
        raise CheckInputError(f"{path}: is a directory, expected an .rrd file") from None
    except OSError as e:
        raise CheckInputError(f"{path}: cannot read ({e.strerror})") from None
    if len(head) < 8 or head[:4] != RRD_MAGIC:
        raise CheckInputError(
            f"{path}: not a Rerun recording (expected an .rrd file starting with "
            f"{RRD_MAGIC.decode()!r}, found {head[:4]!r})"
        )
    return head[4], head[5], head[6]


def _check_version(path: Path) -> None:
    major, minor, patch = read_rrd_version(path)
    ours = tuple(int(x) for x in re.findall(r"\d+", rr.__version__)[:2])
    if (major, minor) != ours:
        raise CheckInputError(
            f"{path}: written by Rerun {major}.{minor}.{patch}; this check's viewer is Rerun "
            f"{rr.__version__} and reads {ours[0]}.{ours[1]}.x recordings only (re-run the "
            "scenario to write it again)"
        )


# -- the blueprint as a tree of tabs -------------------------------------------------------------


def _containers(bp: dict) -> dict[str, dict]:
    return {
        k[len(_CONTAINER) :]: v["ContainerBlueprint"]
        for k, v in bp.items()
        if k.startswith(_CONTAINER) and "ContainerBlueprint" in v
    }


def _view_blueprints(bp: dict) -> dict[str, dict]:
    return {
        k[len(_VIEW) :]: v["ViewBlueprint"]
        for k, v in bp.items()
        if k.startswith(_VIEW) and k.count("/") == 2 and "ViewBlueprint" in v
    }


def _contents(c: dict) -> list[str]:
    """A container's children as written: the viewer reads a single child back as a bare
    string and may write references with or without a leading ``/``."""
    contents = c.get("contents") or []
    return [contents] if isinstance(contents, str) else list(contents)


def _split(ref: str) -> tuple[str, str]:
    """``("view"|"container", uuid)`` of a reference ``[/]kind/uuid``."""
    kind, _, uuid = ref.lstrip("/").partition("/")
    return kind, uuid


def _root_ref(bp: dict) -> str | None:
    root = bp.get("/viewport", {}).get("ViewportBlueprint", {}).get("root_container")
    return f"container/{root}" if root else None


def _visible_views(bp: dict, active: dict[str, str]) -> list[str]:
    """The views painted when each tab container shows ``active``'s child (else its own
    active tab, else its first): views and containers marked invisible are not painted."""
    containers, views = _containers(bp), _view_blueprints(bp)
    out: list[str] = []

    def walk(ref: str) -> None:
        kind, uuid = _split(ref)
        if kind == "view":
            if uuid in views and views[uuid].get("visible", True):
                out.append(uuid)
            return
        c = containers.get(uuid)
        if c is None or not c.get("visible", True):
            return
        contents = _contents(c)
        if c.get("container_kind") == "Tabs":
            if contents:
                chosen = active.get(uuid) or c.get("active_tab")
                walk(chosen if chosen in contents else contents[0])
        else:
            for child in contents:
                walk(child)

    root = _root_ref(bp)
    if root is not None:
        walk(root)
    return out


def _label(bp: dict, ref: str) -> str:
    kind, uuid = _split(ref)
    if kind == "view":
        return _view_blueprints(bp).get(uuid, {}).get("display_name") or "view"
    c = _containers(bp).get(uuid, {})
    return c.get("display_name") or c.get("container_kind", "container")


def pages(bp: dict) -> list[Page]:
    """Every leaf of every (nested) tab container of blueprint ``bp`` (as ``get_blueprint``
    reads it), each as the page the viewer paints with it active; pages that paint the same
    views are one (the deeper label kept). A blueprint without tabs is one page."""
    containers = _containers(bp)
    found: list[tuple[list[str], dict[str, str]]] = []

    def walk(ref: str, labels: list[str], active: dict[str, str]) -> None:
        kind, uuid = _split(ref)
        c = containers.get(uuid) if kind == "container" else None
        if c is None:
            return
        contents = _contents(c)
        if c.get("container_kind") == "Tabs":
            for child in contents:
                chosen = {**active, uuid: child}
                names = [*labels, _label(bp, child)]
                ckind, cuuid = _split(child)
                if not (
                    ckind == "container"
                    and containers.get(cuuid, {}).get("container_kind") == "Tabs"
                ):
                    found.append((names, chosen))
                walk(child, names, chosen)
        else:
            for child in contents:
                walk(child, labels, active)

    root = _root_ref(bp)
    if root is not None:
        walk(root, [], {})
    if not found:
        found.append(([], {}))
    by_views: dict[tuple[str, ...], Page] = {}
    for names, active in found:
        views = tuple(_visible_views(bp, active))
        label = " › ".join(names)
        seen = by_views.get(views)
        if seen is None or len(names) > seen.label.count(" › ") + (1 if seen.label else 0):
            by_views[views] = Page(label=label, active=active, views=views)
    return list(by_views.values())


def _with_page(bp: dict, page: Page) -> dict:
    out = copy.deepcopy(bp)
    for uuid, child in page.active.items():
        out[f"{_CONTAINER}{uuid}"]["ContainerBlueprint"]["active_tab"] = child
    return out


TIME_AXIS_CLASSES = ("TimeSeries", "StateTimeline")


def time_axis_problem(bp: dict, view_id: str) -> str | None:
    """A time-axis view (time series, state lanes) without a view range of its own lands on
    Rerun 0.41's default window, a minute around the cursor; and its emptiness cannot be
    judged (the viewer's default window of an empty view is the whole timeline, so the axes
    alone would differ)."""
    cls = _view_blueprints(bp).get(view_id, {}).get("class_identifier")
    if cls not in TIME_AXIS_CLASSES:
        return None
    axis = bp.get(f"{_VIEW}{view_id}/TimeAxis", {}).get("TimeAxis", {})
    if axis.get("view_range"):
        return None
    return (
        "has no time-axis view range (rrb.TimeAxis(view_range=...)): it opens on the viewer's "
        "one-minute window around the cursor, not its pass"
    )


def _contents_removed(bp: dict, views: Iterable[str]) -> dict:
    """``bp`` with the contents of ``views`` removed (a query that includes nothing): what
    each view paints when it has nothing to show, its axes, grid and cursor included."""
    out = copy.deepcopy(bp)
    for vid in views:
        out[f"{_VIEW}{vid}/ViewContents"] = {"ViewContents": {"query": EMPTY_QUERY}}
    return out


# -- pixels --------------------------------------------------------------------------------------


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    with Image.open(io.BytesIO(png)) as im:
        return np.asarray(im.convert("RGB"), dtype=np.int16)


def changed_fraction(a_png: bytes, b_png: bytes) -> float:
    """The fraction of pixels where two screenshots of one view differ (a channel by more
    than ``PIXEL_TOLERANCE``); over their common size."""
    a, b = _pixels(a_png), _pixels(b_png)
    h, w = min(a.shape[0], b.shape[0]), min(a.shape[1], b.shape[1])
    if h == 0 or w == 0:
        return 0.0
    diff = np.abs(a[:h, :w] - b[:h, :w]).max(axis=2) > PIXEL_TOLERANCE
    return float(diff.mean())


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower()[:60] or "root"


# -- the viewer ----------------------------------------------------------------------------------


def _free_port() -> int:
    with socket.socket() as s:
        s.bind((viewer.LOOPBACK, 0))
        return s.getsockname()[1]


class _Session:
    """A headless viewer and ``workers`` clients of it (one per concurrent screenshot)."""

    def __init__(self, workers: int = 16) -> None:
        from rerun.experimental import ViewerClient

        self.port = _free_port()
        self.spawned = viewer.spawn_viewer(self.port, headless=True, window_size=WINDOW_SIZE)
        self.url = f"rerun+http://{viewer.LOOPBACK}:{self.port}/proxy"
        self.pool = ThreadPoolExecutor(max_workers=workers)
        try:
            self.client = ViewerClient.connect(self.url)
            self.clients = [ViewerClient.connect(self.url) for _ in range(workers)]
        except Exception:
            failure = self.spawned.failure(settle_s=2.0)
            self.close()
            if failure is None:
                raise
            raise ViewerError(_adapter_hint(failure)) from None

    def alive(self) -> None:
        failure = self.spawned.failure()
        if failure is not None:
            raise ViewerError(_adapter_hint(failure))

    def screenshots(self, view_ids: Sequence[str | None]) -> list[bytes | None]:
        """Screenshots of ``view_ids`` (``None``: the whole window), requested concurrently,
        one client each, so that one paint serves them all; ``None`` for a view no frame has
        laid out yet."""
        n = len(self.clients)
        futures = [
            self.pool.submit(_screenshot_or_none, self.clients[i % n], vid)
            for i, vid in enumerate(view_ids)
        ]
        return [f.result() for f in futures]

    def close(self) -> None:
        self.pool.shutdown(wait=False, cancel_futures=True)
        self.spawned.stop()


def _screenshot_or_none(client, view_id: str | None) -> bytes | None:
    try:
        return client.take_screenshot(view_id)
    except ConnectionError as e:
        if view_id is not None and "NotFound" in str(e):
            return None  # not laid out by a frame yet (nested containers take a frame more)
        raise


def _adapter_hint(failure: str) -> str:
    text = failure.lower()
    if any(
        w in text
        for w in ("adapter", "vulkan", "wgpu", "gpu", "graphics", "surface", "render context")
    ):
        return (
            f"the headless Rerun viewer cannot render: no usable graphics adapter ({failure}); "
            "on Debian/Ubuntu install Mesa's software Vulkan driver: "
            "apt-get install mesa-vulkan-drivers libvulkan1"
        )
    return failure


def _wait_loaded(session: _Session, path: Path) -> tuple[object, object]:
    """(state, recording) once ``path`` is open and fully loaded."""
    deadline = time.monotonic() + LOAD_TIMEOUT_S
    while True:
        session.alive()
        state = session.client.get_state()
        rec = next((r for r in state.recordings if r.store_id == state.active_recording), None)
        if (
            rec is not None
            and not state.loading
            and rec.timelines
            and all(t.start is not None for t in rec.timelines)
        ):
            return state, rec
        if time.monotonic() > deadline:
            raise ViewerError(f"{path}: the viewer did not finish loading it in {LOAD_TIMEOUT_S} s")
        time.sleep(0.1)


def _pause_at_landing(session: _Session, rec) -> tuple[str | None, int | None]:
    """Pause on the timeline the viewer opened on, at its first time (where a reviewer
    lands); returns (timeline, time)."""
    name = rec.current_timeline
    timeline = next((t for t in rec.timelines if t.name == name), None)
    if timeline is None or timeline.start is None:
        session.client.set_time(play_state="paused")
        return name, None
    start = int(timeline.start)
    kwargs: dict = {}
    if timeline.time_type == "duration":
        kwargs["duration"] = np.timedelta64(start, "ns")
    elif timeline.time_type == "timestamp":
        kwargs["timestamp"] = np.datetime64(start, "ns")
    else:
        kwargs["sequence"] = start
    session.client.set_time(name, play_state="paused", **kwargs)
    return name, start


def _apply(session: _Session, store_id: str, bp: dict, landed: Callable[[dict], bool]) -> None:
    """Set blueprint ``bp`` and return once the viewer holds it (``landed`` of what it reads
    back): a screenshot requested before then may paint the previous page."""
    for _attempt in range(APPLY_ATTEMPTS):
        session.client.set_blueprint(bp, store_id=store_id)
        deadline = time.monotonic() + APPLY_TIMEOUT_S
        while time.monotonic() < deadline:
            if landed(session.client.get_blueprint(store_id=store_id).blueprint):
                return  # read back: the next paint has it
            session.alive()
            time.sleep(0.02)
    raise ViewerError(
        f"the viewer did not take a blueprint in {APPLY_ATTEMPTS} tries of {APPLY_TIMEOUT_S} s"
    )


def _tabs_are(page: Page) -> Callable[[dict], bool]:
    """The viewer holds ``page``: its tabs active and its views' contents back (a view shown
    on the page before had them removed)."""

    def landed(got: dict) -> bool:
        containers = _containers(got)
        return all(
            _split(str(containers.get(uuid, {}).get("active_tab", ""))) == _split(child)
            for uuid, child in page.active.items()
        ) and not any(_query(got, vid) == EMPTY_QUERY for vid in page.views)

    return landed


def _query(bp: dict, view_id: str) -> str | None:
    return bp.get(f"{_VIEW}{view_id}/ViewContents", {}).get("ViewContents", {}).get("query")


def _emptied(views: Sequence[str]) -> Callable[[dict], bool]:
    def landed(got: dict) -> bool:
        return all(_query(got, vid) == EMPTY_QUERY for vid in views)

    return landed


def _settled_page(
    session: _Session, page: Page, views: Sequence[str]
) -> tuple[bytes, list[bytes | None], int]:
    """The window and each view once two paints in a row agree on the window, and the paints
    it took. The first paint of a new tab lays it out (a view can be captured only once a frame
    has done so); the plots then fit their axes, animated by the clock (``ANIMATION_S``
    between paints). Window and views are requested together, so one paint serves them."""
    previous = session.client.take_screenshot()
    for n in range(2, SETTLE_PAINTS + 2):
        time.sleep(ANIMATION_S)  # egui animates by the clock: let it finish unpainted
        window, *shots = session.screenshots([None, *views])
        assert window is not None
        if all(v is not None for v in shots) and changed_fraction(previous, window) == 0.0:
            return window, shots, n
        previous = window
    raise ViewerError(
        f"tab {page.label or '(root)'!r} did not settle in {SETTLE_PAINTS + 1} paints "
        "(a view animates without end?)"
    )


def _check_page(
    session: _Session,
    store_id: str,
    bp: dict,
    page: Page,
    names: dict[str, tuple[str, str]],
    png_path: Path,
) -> PageResult:
    """The page as a reviewer sees it, window and views, once still (:func:`_settled_page`),
    then each view with its contents removed (one paint more)."""
    t0 = time.monotonic()
    shown = _with_page(bp, page)
    views = list(page.views)
    _apply(session, store_id, shown, _tabs_are(page))
    window, full, paints = _settled_page(session, page, views)
    with atomic_file(png_path) as f:  # (a) what a reviewer sees
        f.write(window)
    session.alive()
    state = session.client.get_state()
    reports = {
        v.view_id: [f"{r.severity}: {r.summary}" for r in v.reports]
        for v in state.views
        if v.view_id in page.views
    }
    _apply(session, store_id, _contents_removed(shown, views), _emptied(views))
    empty = session.screenshots(views)  # laid out as the page was: every view is found
    results = [
        ViewResult(
            view_id=vid,
            name=names.get(vid, ("?", "?"))[0],
            view_class=names.get(vid, ("?", "?"))[1],
            changed_fraction=changed_fraction(a, b) if a and b else 0.0,
            reports=reports.get(vid, []),
            problems=[
                p
                for p in (time_axis_problem(bp, vid), None if b else "was not painted emptied")
                if p is not None
            ],
        )
        for vid, a, b in zip(views, full, empty, strict=True)
    ]
    return PageResult(
        label=page.label,
        screenshot=str(png_path.resolve()),
        views=results,
        seconds=time.monotonic() - t0,
        paints_to_settle=paints,
    )


def check_recordings(
    paths: Sequence[Path],
    screens_dir: Path,
    *,
    progress: Callable[[str], None] | None = None,
) -> CheckReport:
    """Open each recording in one headless viewer and check every page of its blueprint
    (module docstring); screenshots under ``screens_dir/<recording stem>/``. Bad input
    (``CheckInputError``) is found before the viewer starts; an unusable viewer is a
    ``ViewerError``; both one line."""
    paths = [Path(p) for p in paths]
    if not paths:
        raise CheckInputError("no recording given (expected one or more .rrd files)")
    for p in paths:
        _check_version(p)
    stems = [_unique_stem(p, paths) for p in paths]
    t_start = time.monotonic()
    with _terminate_as_interrupt():
        return _run_check(paths, stems, screens_dir, t_start, progress)


@contextlib.contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM (a CI timeout, ``kill``) unwinds like Ctrl-C, so the viewer is stopped."""

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run_check(
    paths: Sequence[Path],
    stems: Sequence[str],
    screens_dir: Path,
    t_start: float,
    progress: Callable[[str], None] | None,
) -> CheckReport:
    """Each recording in a viewer of its own, as a reviewer opens one file: recordings of one
    application id share the viewer's blueprint state, which a page of the check must not
    leave to the next recording."""
    with ThreadPoolExecutor(max_workers=max(1, VIEWERS)) as pool:
        results = list(
            pool.map(
                lambda ps: _in_own_viewer(ps[0], ps[1], screens_dir, progress),
                zip(paths, stems, strict=True),
            )
        )
    report = CheckReport(recordings=results, seconds=time.monotonic() - t_start)
    screens_dir.mkdir(parents=True, exist_ok=True)
    write_text(screens_dir / "report.json", report.to_json() + "\n")
    return report


def _in_own_viewer(
    path: Path, stem: str, screens_dir: Path, progress: Callable[[str], None] | None
) -> RecordingResult:
    session = _Session()
    try:
        return _check_one(session, path, stem, screens_dir, progress)
    except ViewerError:
        raise
    except Exception:
        # A viewer that died (no usable graphics adapter: it listens, then fails at its first
        # paint) surfaces here as a transport error: one line with its own last error.
        failure = session.spawned.failure(settle_s=2.0)
        if failure is None:
            raise
        raise ViewerError(_adapter_hint(failure)) from None
    finally:
        session.close()


def _check_one(
    session: _Session,
    path: Path,
    stem: str,
    screens_dir: Path,
    progress: Callable[[str], None] | None,
) -> RecordingResult:
    t0 = time.monotonic()
    session.client.open(str(path.resolve()))
    state, rec = _wait_loaded(session, path)
    opened = session.client.get_blueprint(store_id=rec.store_id).blueprint
    play_state = opened.get("/time_panel", {}).get("TimePanelBlueprint", {}).get("play_state")
    timeline, landing = _pause_at_landing(session, rec)
    bp = session.client.get_blueprint(store_id=rec.store_id).blueprint
    names = {v.view_id: (v.name, v.view_class) for v in state.views}
    out_dir = screens_dir / stem
    out_dir.mkdir(parents=True, exist_ok=True)
    for old in out_dir.glob("*.png"):
        old.unlink()
    page_results = []
    for i, page in enumerate(pages(bp), start=1):
        png = out_dir / f"{i:02d}-{_slug(page.label)}.png"
        page_results.append(_check_page(session, rec.store_id, bp, page, names, png))
        if progress is not None:
            r = page_results[-1]
            bad = len(r.failures(str(path)))
            progress(
                f"{stem}: {page.label or '(root)'} — {len(r.views)} views, "
                f"{'ok' if not bad else f'{bad} failing'} ({r.seconds:.1f} s, "
                f"settled in {r.paints_to_settle} paints)"
            )
    return RecordingResult(
        path=str(path.resolve()),
        timeline=timeline,
        time=landing,
        pages=page_results,
        seconds=time.monotonic() - t0,
        play_state=play_state,
    )


def _unique_stem(path: Path, paths: Sequence[Path]) -> str:
    """The recording's file stem, prefixed by its folder where two recordings share one."""
    same = [p for p in paths if p.stem == path.stem]
    return path.stem if len(same) == 1 else f"{path.parent.name}-{path.stem}"
