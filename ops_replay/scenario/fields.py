"""What every study's scenario schema is built from: the field types, the shared validators,
the base table and the file-level fields (:class:`ScenarioFile`).

Every table is a frozen pydantic model that forbids unknown keys (:class:`ScenarioTable`);
numbers are strict (a string where a number is expected is an error, an integer where a float is
expected is fine). A check that pydantic cannot word raises
:func:`~ops_replay.scenario.messages.expected`.
"""

from __future__ import annotations

from datetime import UTC, date, datetime, timedelta
from pathlib import Path
from typing import Annotated, Any, Self

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    field_validator,
)

from ops_replay import studies
from ops_replay.errors import ScenarioError

from .messages import expected, show

__all__ = [
    "EARTH_MU_RANGE",
    "EARTH_RADIUS_RANGE_M",
    "FIRST_DATE",
    "LAST_DATE",
    "MAX_SEED",
    "POLAR_RADIUS_M",
    "SIGMA_FLOOR",
    "SUPPORTED_SCHEMA_VERSION",
    "Angle360",
    "Flag",
    "Integer",
    "Latitude",
    "Longitude",
    "MaskDeg",
    "Number",
    "Positive",
    "ScenarioFile",
    "ScenarioTable",
    "StationId",
    "Text",
    "Vector3",
    "at_most",
    "check_count",
    "check_norm",
    "parse_date",
    "parse_utc",
    "reject_duplicates",
    "unique_by",
    "wrap_lon_deg",
]

SUPPORTED_SCHEMA_VERSION = 1

Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]

# --- bounds shared by the studies (README, "Scenario bounds") -----------------------------------

FIRST_DATE = date(1900, 1, 1)
LAST_DATE = date(2200, 12, 31)
"""Every date and time of a scenario lies in these years: the int64-nanosecond instants of the
pipeline end in April 2262, and a study spans at most a year past its dates."""

MAX_SEED = 2**63 - 1
"""The largest seed: seeds are written as int64 (tables, recordings, captures)."""

SIGMA_FLOOR = 1e-6
"""The smallest standard deviation (of its unit: m, mrad, m/s, m/s²). Its square, 1e-12, is
far above float64's smallest normal number (2.2e-308) and, beside variances of up to 1e12
(σ ≤ 1e6), keeps every covariance a filter inverts within float64's 1e16 precision range
per step: no underflow to a singular matrix (σ = 1e-300 squared is 0)."""

EARTH_MU_RANGE = (3.9e14, 4.1e14)
"""The Earth's gravitational parameter, m³/s², accepted: ±2.5 % around 3.986004418e14."""

EARTH_RADIUS_RANGE_M = (6.3e6, 6.5e6)
"""The Earth's equatorial radius, m, accepted (6,378,137 m, WGS-84)."""

POLAR_RADIUS_M = 6356752.0
"""The Earth's polar radius (WGS-84): no state may lie nearer the centre."""


def at_most(limit: float, unit: str = "") -> AfterValidator:
    """A bound above a field that keeps its own (pinned) lower-bound message."""
    shown = f"{limit:g}" + (f" {unit}" if unit else "")

    def check(value: float) -> float:
        if value > limit:
            raise expected(f"a number <= {shown}")
        return value

    check.at_most = limit  # type: ignore[attr-defined]  # the bound, readable (tests/fuzz)
    return AfterValidator(check)


def check_count(count: float, limit: int, what: str, *at: str | int, got: Any = ...) -> None:
    """Refuse a size computed from several fields (samples, steps, days, cells) over ``limit``,
    blaming ``at``."""
    if not count <= limit:
        raise expected(f"at most {limit:,} {what} (this gives {count:,.0f})", *at, got=got)


def check_norm(
    vector: tuple[float, float, float], low: float, high: float, what: str, *at: str | int
) -> None:
    """Refuse a vector whose length is outside [low, high] (``what`` names the bound)."""
    norm = sum(x * x for x in vector) ** 0.5
    if not low <= norm <= high:
        raise expected(f"{what} (its length is {norm:.6g})", *at, got=list(vector))


Integer = Annotated[int, Field(strict=True)]
Flag = Annotated[bool, Field(strict=True)]
Text = Annotated[str, Field(strict=True)]


def _vector3(value: Any) -> Any:
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise expected("a vector of exactly 3 numbers [x, y, z]")
    return tuple(value)


Vector3 = Annotated[tuple[Number, Number, Number], BeforeValidator(_vector3)]
Latitude = Annotated[Number, Field(ge=-90, le=90, description="a latitude in [-90, 90] degrees")]
Longitude = Annotated[
    Number, Field(ge=-180, le=360, description="a longitude in [-180, 360] degrees")
]
MaskDeg = Annotated[
    Number, Field(ge=-10, le=90, description="an elevation mask in [-10, 90] degrees")
]
Positive = Annotated[Number, Field(gt=0)]
Angle360 = Annotated[Number, Field(ge=0, le=360, description="an angle in [0, 360] degrees")]
StationId = Annotated[
    Text,
    Field(
        pattern=r"^[A-Z][A-Z0-9_]*$",
        description="a station id of capitals, digits and _ starting with a letter, like SHAR",
    ),
]


def wrap_lon_deg(lon: float) -> float:
    """A longitude in (180, 360] degrees as its equivalent in (-180, 0]."""
    return lon - 360.0 if lon > 180.0 else lon


def reject_duplicates(items: list[Any], what: str) -> None:
    """Reject an item listed twice, blaming the later entry and naming the earlier."""
    seen: dict[Any, int] = {}
    for i, item in enumerate(items):
        if item in seen:
            raise expected(f"{what} not already listed at [{seen[item]}]", i, got=item)
        seen[item] = i


class ScenarioTable(BaseModel):
    """The base of every scenario table: frozen, unknown keys rejected."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def parse_utc(value: Any, example: str = "2013-11-05T09:08:00Z") -> datetime:
    """A UTC instant from an ISO 8601 string (or a TOML datetime) with Z or +00:00; anything
    else is a one-line "expected ..." error naming an ``example``."""
    form = f"an ISO 8601 UTC time like {example}"
    if isinstance(value, str):
        try:
            parsed = datetime.fromisoformat(value)
        except ValueError:
            raise expected(form) from None
    elif isinstance(value, datetime):
        parsed = value
    else:
        raise expected(form)
    if parsed.tzinfo is None or parsed.utcoffset() != timedelta(0):
        raise expected(f"an ISO 8601 UTC time with Z or +00:00, like {example}")
    _in_years(parsed.date())
    return parsed.astimezone(UTC)


def _in_years(day: date) -> date:
    if not FIRST_DATE <= day <= LAST_DATE:
        raise expected(f"a date from {FIRST_DATE} to {LAST_DATE}", got=str(day))
    return day


def parse_date(value: Any, example: str = "2013-11-05") -> date:
    """A calendar date from ``YYYY-MM-DD`` (or a TOML date, not a datetime)."""
    form = f"a date like {example}"
    if isinstance(value, datetime):
        raise expected(form)
    if isinstance(value, date):
        return _in_years(value)
    if isinstance(value, str):
        try:
            day = date.fromisoformat(value)
        except ValueError:
            raise expected(form) from None
        return _in_years(day)
    raise expected(form)


class ScenarioFile(ScenarioTable):
    """What every study's scenario shares: its file, the file's hash, the schema version and a
    seed that can be overridden, and the study (a name in the registry,
    :mod:`ops_replay.studies`, which also picks the subclass that validates the file).
    Subclasses add their tables."""

    schema_version: Integer
    name: Annotated[
        Text,
        Field(pattern=r"^[a-z0-9_]+$", description="a name of lower-case letters, digits and _"),
    ]
    description: Text
    seed: Annotated[Integer, Field(ge=0)]
    study: Text

    _path: Path = PrivateAttr(default=Path())
    _sha256: str = PrivateAttr(default="")

    @field_validator("schema_version")
    @classmethod
    def _supported(cls, version: int) -> int:
        if version != SUPPORTED_SCHEMA_VERSION:
            raise expected(
                f"{SUPPORTED_SCHEMA_VERSION}, the only schema version this ops-replay supports"
            )
        return version

    @field_validator("seed")
    @classmethod
    def _int64(cls, seed: int) -> int:
        if seed > MAX_SEED:
            raise expected(f"an integer from 0 to 2**63 - 1 = {MAX_SEED}")
        return seed

    @field_validator("study")
    @classmethod
    def _registered(cls, study: str) -> str:
        if studies.get(study) is None:
            raise expected("one of " + ", ".join(repr(n) for n in studies.names()))
        return study

    def expect_names(self) -> dict[str, frozenset[str]]:
        """The names the scenario declares, by domain (``station``, ``filter``), that its
        ``[expect]`` keys may use under the summary's marked dicts (``products.summary.expect``);
        a domain left out is not checked before the run."""
        return {}

    @property
    def path(self) -> Path:
        """The scenario file this was loaded from."""
        return self._path

    @property
    def sha256(self) -> str:
        """Hex SHA-256 of the file's bytes (with ``extends``: of the whole chain)."""
        return self._sha256

    @classmethod
    def validate_file(cls, data: dict[str, Any], path: Path, sha256: str) -> Self:
        """Validate the merged table of the file at ``path`` (``sha256``: the hash of its
        ``extends`` chain); a :class:`pydantic.ValidationError` if it does not fit."""
        scenario = cls.model_validate(data)
        scenario._path, scenario._sha256 = path, sha256
        return scenario

    def with_seed(self, seed: int) -> Self:
        """A copy with another random seed (``seed`` an integer >= 0)."""
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ScenarioError(f"{self._path}: seed: expected an integer >= 0 (got {show(seed)})")
        if seed > MAX_SEED:
            raise ScenarioError(
                f"{self._path}: seed: expected an integer from 0 to 2**63 - 1 = {MAX_SEED} "
                f"(got {show(seed)})"
            )
        copy = self.model_copy(update={"seed": seed})
        copy._path, copy._sha256 = self._path, self._sha256
        return copy


def unique_by(items: list[Any], attr: str, what: str, listname: str) -> list[Any]:
    """Reject a repeated ``attr`` in a list of tables, naming the earlier entry."""
    seen: dict[Any, int] = {}
    for i, item in enumerate(items):
        key = getattr(item, attr)
        if key in seen:
            raise expected(f"{what} not already used by {listname}[{seen[key]}]", i, attr, got=key)
        seen[key] = i
    return items
