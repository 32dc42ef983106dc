"""What the range logs (issue #5): the contract between the capture writer/reader and the
pipeline. A simulated run produces a :class:`Capture`; ``ops-replay capture`` writes it to MCAP;
``ops-replay replay`` reads one back (possibly damaged) and runs the same pipeline on it.

Times are flight times in seconds since lift-off (``t_s``); the MCAP ``log_time`` of a message
is the absolute instant in UTC nanoseconds, ``liftoff_utc_ns + round(t_s·1e9)``. SI units,
ECEF frame, Earth-relative velocities.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class RadarStream:
    """One radar's measurements as logged at 10 Hz."""

    station: str
    t_s: np.ndarray  # (M,)
    range_m: np.ndarray
    az_rad: np.ndarray  # [0, 2π)
    el_rad: np.ndarray
    sigma_range_m: np.ndarray  # (M,) the σ the radar reports with each sample
    sigma_az_rad: np.ndarray
    sigma_el_rad: np.ndarray
    quality: np.ndarray  # (M,) int: 0 good, 1 degraded, 2 invalid (a dropout flag)


@dataclass(frozen=True)
class NavStream:
    """One navigation chain's state vectors in telemetry (2 Hz while a station receives)."""

    chain: str  # "ins" | "gains"
    t_s: np.ndarray  # (K,)
    r_ecef_m: np.ndarray  # (K, 3)
    v_ecef_m_s: np.ndarray  # (K, 3)
    station: np.ndarray  # (K,) str: the telemetry station the frame came through


@dataclass(frozen=True)
class StationStatus:
    """AOS/LOS of a station as the range logs it."""

    t_s: float
    station: str
    status: str  # "AOS" | "LOS"


@dataclass(frozen=True)
class LoggedEvent:
    t_s: float
    code: str
    text: str
    level: str = "INFO"


@dataclass(frozen=True)
class TruthStream:
    """Simulation-only truth (``/sim/truth``): absent from a real capture."""

    t_s: np.ndarray
    r_ecef_m: np.ndarray
    v_ecef_m_s: np.ndarray


@dataclass(frozen=True)
class CaptureMeta:
    scenario_name: str
    scenario_sha256: str
    seed: int
    liftoff_utc_ns: int
    simulated: bool = True
    schema_version: int = 1


@dataclass(frozen=True)
class Lost:
    """Messages of one channel that a capture lost, for one reason: ``not_read`` (a gap in the
    channel's sequence numbers, or fewer than the summary's Statistics count — the times are
    estimated from the neighbouring messages' rate) or the reason the reader rejected them
    (``out_of_bounds``, ``non_finite``, … — the times are the messages' own log_times).
    Times are flight time (s after lift-off), None when nothing tells them."""

    channel: str
    reason: str
    count: int
    t_first_s: float | None = None
    t_last_s: float | None = None


@dataclass(frozen=True)
class Damage:
    """What reading a capture skipped or could not recover (reported, never a traceback)."""

    truncated: bool = False
    truncated_at_offset: int | None = None  # byte offset where reading stopped
    summary_missing: bool = False
    crc_errors: int = 0
    messages_recovered: int = 0
    skipped: dict[str, int] = field(default_factory=dict)  # reason → count
    notes: list[str] = field(default_factory=list)
    lost: list[Lost] = field(default_factory=list)  # per channel and reason
    unverified: list[str] = field(default_factory=list)  # checks the file did not allow
    unknown_records: int = 0  # records of unknown type in the data section or in chunks
    chunk_index_mismatches: int = 0  # chunks in the index not read, or read but not indexed

    @property
    def damaged(self) -> bool:
        """Anything lost, corrupt or not verifiable: a replay of it exits 3."""
        return bool(
            self.truncated
            or self.summary_missing
            or self.crc_errors > 0
            or self.lost
            or self.unverified
            or self.unknown_records
            or self.chunk_index_mismatches
        )

    @property
    def messages_lost(self) -> int:
        return sum(x.count for x in self.lost)


@dataclass(frozen=True)
class Capture:
    meta: CaptureMeta
    radars: list[RadarStream]
    nav: list[NavStream]
    status: list[StationStatus]
    events: list[LoggedEvent]
    truth: TruthStream | None = None
    damage: Damage = field(default_factory=Damage)
