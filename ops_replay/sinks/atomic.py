"""Atomic outputs (issue #12 §3): every file the package writes — ``.rrd`` recordings (the live
one included), Parquet tables, ``summary.json`` / ``montecarlo.json``, MCAP captures — appears
under its final name only once it is complete, and no symlink at an output path is followed.

How a file is written (:func:`atomic_path` for a library that wants a path, :func:`atomic_file`
for one that wants a file object):

1. the final name is checked: a symlink there (or a directory) is refused with an
   :class:`~ops_replay.errors.OutputError` (one line, exit 2) — its target is never written;
2. the content is written to an *unnamed* file in the destination folder (Linux ``O_TMPFILE``),
   reached by the library as ``/proc/self/fd/<fd>``: if the process is killed (SIGKILL
   included) the kernel drops it, so nothing is left behind;
3. once the writer has finished (and, for Rerun, flushed and disconnected), the file is
   ``fsync``-ed, linked to a hidden name in the same folder (``.<name>.<pid>.tmp``) and
   renamed over the final name. A rename replaces a symlink that appeared there meanwhile
   rather than following it. A killed run therefore leaves the previous complete file or none.
   (Only a kill in the instant between the link and the rename — two system calls — can leave
   the hidden name; it is swept at the next write.)

Where ``O_TMPFILE`` or linking an unnamed file is not available (another OS, a filesystem
without it), the content is written to the hidden named temporary directly and renamed the same
way; it is removed on any exception, and stale ones of a dead process (and the
``<name>.tmp`` files of earlier versions) are swept at the next write of the same name.

An exception inside the ``with`` block (``KeyboardInterrupt`` included) discards the new
content: the previous file stays. A writer that must keep what it wrote when interrupted (the
live recording) catches the interrupt inside the block, as :mod:`.rerun.live` does.

Several files that belong together (a run's tables, ``summary.json`` and ``.rrd``) are written
inside :func:`atomic_group`: each is completed as above, but none is named until the whole group
has completed — an exception anywhere in the group (a numeric failure in one sink, say)
discards every one of them, and the previous files stay. The group reaches the threads that
run the block's work through :func:`in_group` (a ``contextvars`` context).

The folder given by the user (``--out``) may itself be reached through a symlink — that is the
user's choice of location; a folder the package creates inside it (``<out>/<name>/``) must not
be one: :func:`output_folder` refuses it.
"""

from __future__ import annotations

import contextlib
import contextvars
import ctypes
import os
import re
import stat
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import BinaryIO

from ..errors import OutputError

__all__ = [
    "atomic_file",
    "atomic_group",
    "atomic_path",
    "check_output_folder",
    "check_output_path",
    "in_group",
    "is_temporary",
    "output_folder",
    "write_text",
]

_AT_FDCWD = -100
_AT_EMPTY_PATH = 0x1000
_unnamed_ok: dict[int, bool] = {}  # st_dev -> can an O_TMPFILE file be linked there


def _tmp_name(final: Path) -> str:
    return f".{final.name}.{os.getpid()}.tmp"


def check_output_path(final: Path) -> Path:
    """``final`` if a regular file (or nothing) is there; an ``OutputError`` for a symlink or a
    directory (never followed, never replaced)."""
    final = Path(final)
    try:
        st = os.lstat(final)
    except FileNotFoundError:
        return final
    except OSError as err:
        raise OutputError(f"{final}: cannot write: {err.strerror or err}") from err
    if stat.S_ISLNK(st.st_mode):
        raise OutputError(f"{final}: is a symlink; refusing to write through it (remove it)")
    if stat.S_ISDIR(st.st_mode):
        raise OutputError(f"{final}: is a directory, expected a file or nothing")
    return final


def check_output_folder(folder: Path) -> Path:
    """``folder`` if a directory (not a symlink) or nothing is there; else an ``OutputError``."""
    folder = Path(folder)
    if folder.is_symlink():
        raise OutputError(f"{folder}: is a symlink; refusing to write through it (remove it)")
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{folder}: exists and is not a directory")
    return folder


def output_folder(folder: Path) -> Path:
    """Create ``folder`` (and its parents); an ``OutputError`` if ``folder`` itself is a symlink
    or not a directory. For the folders the package names inside the user's ``--out``."""
    folder = check_output_folder(Path(folder))
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(f"{folder}: exists and is not a directory") from None
    except OSError as err:
        raise OutputError(f"{folder}: cannot create the folder: {err.strerror or err}") from err
    return folder


def _sweep(final: Path) -> None:
    """Remove temporaries of ``final`` left by a dead process (named fallback) or by earlier
    versions (``<name>.tmp``); only regular files of exactly our patterns."""
    pattern = re.compile(rf"\.{re.escape(final.name)}\.(\d+)\.tmp")
    try:
        entries = list(os.scandir(final.parent))
    except OSError:
        return
    for e in entries:
        m = pattern.fullmatch(e.name)
        if m is None and e.name != f"{final.name}.tmp":
            continue
        if m is not None and int(m.group(1)) != os.getpid() and _alive(int(m.group(1))):
            continue  # another live writer's
        with contextlib.suppress(OSError):
            if e.is_file(follow_symlinks=False):
                os.unlink(e.path)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def _link_unnamed(fd: int, dst: str) -> None:
    """Give the unnamed file ``fd`` the name ``dst``: ``linkat`` through ``/proc/self/fd``,
    else ``linkat(fd, "", AT_EMPTY_PATH)`` (Linux ≥ 6.10, or CAP_DAC_READ_SEARCH)."""
    try:
        os.link(f"/proc/self/fd/{fd}", dst, follow_symlinks=True)
        return
    except OSError as first:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.linkat(fd, b"", _AT_FDCWD, os.fsencode(dst), _AT_EMPTY_PATH) == 0:
            return
        raise first from None


def _unnamed_supported(folder: Path) -> bool:
    """Whether an ``O_TMPFILE`` file in ``folder`` can be created and then linked (probed once
    per filesystem and process)."""
    if not sys.platform.startswith("linux") or not hasattr(os, "O_TMPFILE"):
        return False
    try:
        dev = os.stat(folder).st_dev
    except OSError:
        return False
    if dev not in _unnamed_ok:
        ok = False
        try:
            fd = os.open(folder, os.O_TMPFILE | os.O_WRONLY, 0o644)
        except OSError:
            fd = None
        if fd is not None:
            probe = str(folder / f".ops-replay-probe.{os.getpid()}.tmp")
            try:
                _link_unnamed(fd, probe)
                os.unlink(probe)
                ok = True
            except OSError:
                pass
            finally:
                os.close(fd)
        _unnamed_ok[dev] = ok
    return _unnamed_ok[dev]


def _written(final: Path) -> None:
    """Called when ``final``'s new content is complete, before it is named (a test's hook)."""


class _Pending:
    """One completed file of an open group, not yet named: an unnamed file's descriptor (or
    the named fallback temporary) and where it goes."""

    def __init__(self, final: Path, tmp: Path, fd: int | None) -> None:
        self.final, self.tmp, self.fd = final, tmp, fd

    def commit(self) -> None:
        try:
            if self.fd is not None:
                _link_unnamed(self.fd, str(self.tmp))
            os.replace(self.tmp, self.final)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(self.tmp)
            raise
        finally:
            self.close()

    def discard(self) -> None:
        if self.fd is None:
            with contextlib.suppress(OSError):
                os.unlink(self.tmp)
        self.close()

    def close(self) -> None:
        if self.fd is not None:
            with contextlib.suppress(OSError):
                os.close(self.fd)
            self.fd = None


class _Group:
    def __init__(self) -> None:
        self.pending: list[_Pending] = []
        self.lock = threading.Lock()

    def add(self, item: _Pending) -> None:
        with self.lock:
            self.pending.append(item)


_GROUP: contextvars.ContextVar[_Group | None] = contextvars.ContextVar("_GROUP", default=None)


@contextlib.contextmanager
def atomic_group() -> Iterator[None]:
    """Every file :func:`atomic_path` completes inside the block (in this context, or in a
    thread started with :func:`in_group`) is named only when the block ends normally, in the
    order they completed; an exception discards them all (the previous files stay) and is
    re-raised. A kill inside the block leaves none of them (unnamed files). Groups nest: an
    inner group commits into the outer one."""
    group = _Group()
    token = _GROUP.set(group)
    try:
        yield
    except BaseException:
        for item in group.pending:
            item.discard()
        raise
    finally:
        _GROUP.reset(token)
    outer = _GROUP.get()
    if outer is not None:
        for item in group.pending:
            outer.add(item)
        return
    for k, item in enumerate(group.pending):
        try:
            item.commit()
        except BaseException:
            for rest in group.pending[k + 1 :]:
                rest.discard()
            raise


def in_group(func: Callable, *args, **kwargs):
    """``func`` bound to the current context (its open :func:`atomic_group`, if any), for a
    thread pool: ``pool.submit(in_group(write, products, folder))``."""
    context = contextvars.copy_context()
    return lambda: context.run(func, *args, **kwargs)


@contextlib.contextmanager
def atomic_path(final: Path) -> Iterator[str]:
    """A path to write ``final``'s content to (a library's file sink, ``write_parquet``…); on a
    clean exit of the block the content is renamed into place (inside an
    :func:`atomic_group`: when the group ends), on an exception discarded (see the module
    docstring). Raises ``OutputError`` for a symlink or a directory at ``final``, ``OSError``
    when the folder cannot be written."""
    final = check_output_path(Path(final))
    folder = final.parent
    _sweep(final)
    tmp = folder / _tmp_name(final)
    group = _GROUP.get()
    if _unnamed_supported(folder):
        fd: int | None = os.open(folder, os.O_TMPFILE | os.O_WRONLY, 0o644)
        try:
            yield f"/proc/self/fd/{fd}"
            _written(final)
            os.fsync(fd)
            pending, fd = _Pending(final, tmp, fd), None
            if group is not None:
                group.add(pending)
            else:
                pending.commit()
        finally:
            if fd is not None:
                os.close(fd)
        return
    # Fallback: a named temporary in the same folder, removed on any exception.
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW, 0o644)
        os.close(fd)
        yield str(tmp)
        _written(final)
        fd = os.open(tmp, os.O_RDONLY | os.O_NOFOLLOW)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        pending = _Pending(final, tmp, None)
        if group is not None:
            group.add(pending)
        else:
            pending.commit()
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_file(final: Path) -> Iterator[BinaryIO]:
    """:func:`atomic_path` as a binary file object (closed, then renamed into place)."""
    with atomic_path(final) as path, open(path, "wb") as f:
        yield f
        f.flush()


def write_text(final: Path, text: str, encoding: str = "utf-8") -> Path:
    """``text`` at ``final``, atomically (see :func:`atomic_path`)."""
    final = Path(final)
    with atomic_file(final) as f:
        f.write(text.encode(encoding))
    return final


def is_temporary(name: str) -> bool:
    """Whether a file name is one of this module's temporaries (tests, sweeps)."""
    return name.endswith(".tmp") or name.startswith(".ops-replay-probe.")
