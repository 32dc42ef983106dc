"""What one fuzz case does in its child process (:mod:`.harness`): module-level functions of
picklable arguments, returning a JSON-able dict. The fork server imports this module (and what
it imports) once, so a child starts with the package loaded."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import sys
from pathlib import Path

import numpy as np

from ops_replay.cli import main
from ops_replay.errors import MAX_MESSAGE_CHARS, UserError
from ops_replay.sinks.mcap_read import read_capture

__all__ = ["MAX_LINE", "capture_digest", "non_finite", "read_case", "run_case", "validate_case"]

MAX_LINE = len("ops-replay: ") + MAX_MESSAGE_CHARS + len("… (1000000 more characters cut)")
"""The longest error line: the prefix, the capped message and the note of what was cut."""

_PARTS = ("scenario", "build", "n_steps", "tables", "recording", "printer", "summary")


def _import_every_study() -> None:
    """Every part of every study of the registry imported (they are imported lazily): in the
    fork server, once, rather than in each child."""
    from ops_replay.studies import STUDIES

    for study in STUDIES.values():
        for part in _PARTS:
            study.load(part)


_import_every_study()


def capture_digest(capture) -> str:
    """A digest of everything a capture decodes to but its damage report."""
    h = hashlib.sha256()

    def walk(value) -> None:
        if isinstance(value, np.ndarray):
            h.update(str(value.dtype).encode() + str(value.shape).encode())
            h.update(np.ascontiguousarray(value).tobytes())
        elif dataclasses.is_dataclass(value) and not isinstance(value, type):
            for f in dataclasses.fields(value):
                if f.name != "damage":
                    h.update(f.name.encode())
                    walk(getattr(value, f.name))
        elif isinstance(value, dict):
            for k in sorted(value, key=str):
                h.update(repr(k).encode())
                walk(value[k])
        elif isinstance(value, list | tuple):
            h.update(f"[{len(value)}".encode())
            for v in value:
                walk(v)
        else:
            h.update(repr(value).encode())

    walk(capture)
    return h.hexdigest()


def non_finite(value, at: str = "") -> list[str]:
    """The dotted keys of every NaN or infinite number in a JSON value."""
    if isinstance(value, float) and not math.isfinite(value):
        return [at]
    if isinstance(value, dict):
        return [x for k, v in value.items() for x in non_finite(v, f"{at}.{k}")]
    if isinstance(value, list):
        return [x for i, v in enumerate(value) for x in non_finite(v, f"{at}[{i}]")]
    return []


def validate_case(path: str) -> dict:
    """``ops-replay validate PATH`` in-process: its exit code and stderr."""
    code = main(["validate", str(path)])
    return {"outcome": "exit", "code": code, "err": sys.stderr.getvalue()}


def read_case(path: str) -> dict:
    """``read_capture(PATH)``: refused (the one-line message) or read (damage, digest)."""
    try:
        capture = read_capture(Path(path))
    except UserError as err:
        return {"outcome": "refused", "message": str(err)}
    d = capture.damage
    return {
        "outcome": "read",
        "damaged": d.damaged,
        "lost": d.messages_lost,
        "unverified": len(d.unverified),
        "digest": capture_digest(capture),
    }


def run_case(path: str, out: str) -> dict:
    """``ops-replay run PATH --quiet --out OUT`` in-process: exit code, stderr, the files left
    under ``OUT`` and the non-finite keys of the ``summary.json`` written (if any)."""
    code = main(["run", str(path), "--quiet", "--out", str(out)])
    written = sorted(str(p.relative_to(out)) for p in Path(out).rglob("*") if p.is_file())
    summaries = sorted(Path(out).glob("*/summary.json"))
    bad: list[str] = []
    for s in summaries:
        bad += non_finite(json.loads(s.read_text(encoding="utf-8")))
    return {
        "outcome": "exit",
        "code": code,
        "err": sys.stderr.getvalue(),
        "written": written,
        "summaries": len(summaries),
        "non_finite": bad,
    }


# --- cases that check the harness itself (tests/fuzz/test_fuzz_harness.py) -----------------


def whoami_case() -> dict:
    """The child's pid and its parent's."""
    import os

    return {"outcome": "exit", "pid": os.getpid(), "parent": os.getppid()}


def sleep_case(seconds: float) -> dict:
    import time

    time.sleep(seconds)
    return {"outcome": "exit"}


def allocate_case(n_bytes: int) -> dict:
    """Touch ``n_bytes`` of memory (MemoryError past the child's address-space limit)."""
    block = np.ones(n_bytes // 8)
    return {"outcome": "exit", "sum": float(block[::4096].sum())}
