"""The orbit-tracking scenario: ``study = "orbit_tracking"`` (issue #14).

A satellite tracked by several ground stations (two-way range and az/el, from a CCSDS TDM):
the initial state and its a-priori covariance, the force model, the measurement model per
station (sigmas, biases with their a-priori sigmas, media corrections), the Earth orientation
parameters, and which model terms are on. Validated once (frozen models, unknown keys refused,
strict numbers, units in the names, one-line errors naming file and field).
"""

from __future__ import annotations

from datetime import datetime
from pathlib import Path
from typing import Annotated, Any, Literal, Self

from pydantic import Field, field_validator, model_validator

from ..core.geopotential import MODELS
from .fields import (
    EARTH_MU_RANGE,
    EARTH_RADIUS_RANGE_M,
    SIGMA_FLOOR,
    Flag,
    Integer,
    Latitude,
    Longitude,
    Number,
    ScenarioFile,
    ScenarioTable,
    Text,
    Vector3,
    check_norm,
    parse_utc,
    reject_duplicates,
)
from .messages import expected

__all__ = ["OrbitTrackingScenario"]

MAX_STATIONS = 100
MAX_EOP_ROWS = 400

Sigma = Annotated[Number, Field(ge=SIGMA_FLOOR, le=1e6, description="a standard deviation")]
AngleSigmaDeg = Annotated[
    Number, Field(ge=SIGMA_FLOOR, le=180, description="an angle sigma in degrees")
]
Bias = Annotated[Number, Field(ge=-1e6, le=1e6)]
AngleBiasDeg = Annotated[Number, Field(ge=-10, le=10, description="an angle bias in [-10, 10]°")]


def _utc(value: Any) -> datetime:
    return parse_utc(value, "2010-11-02T02:56:15.690Z")


class InitialState(ScenarioTable):
    """The initial guess (EME2000) and its a-priori sigmas; or an OPM (``opm``, relative to
    the scenario file) giving the state."""

    epoch_utc: Annotated[datetime | None, Field(default=None)] = None
    r_eme2000_m: Vector3 | None = None
    v_eme2000_m_s: Vector3 | None = None
    opm: Text | None = None
    position_sigma_m: Sigma
    velocity_sigma_m_s: Sigma

    @field_validator("epoch_utc", mode="before")
    @classmethod
    def _epoch(cls, v: Any) -> Any:
        return None if v is None else _utc(v)

    @model_validator(mode="after")
    def _one_source(self) -> Self:
        given = [self.epoch_utc, self.r_eme2000_m, self.v_eme2000_m_s]
        if self.opm is not None:
            if any(g is not None for g in given):
                raise expected("either opm or epoch_utc, r_eme2000_m, v_eme2000_m_s, not both")
        elif any(g is None for g in given):
            raise expected("epoch_utc, r_eme2000_m and v_eme2000_m_s (or an opm file)")
        if self.r_eme2000_m is not None:
            check_norm(self.r_eme2000_m, 6356752.0, 1e9, "a radius of 6,356,752–1e9 m",
                       "r_eme2000_m")  # fmt: skip
            check_norm(self.v_eme2000_m_s, 100.0, 20000.0, "a speed of 100–20,000 m/s",
                       "v_eme2000_m_s")  # fmt: skip
        return self


class Earth(ScenarioTable):
    mu_m3_s2: Annotated[Number, Field(ge=EARTH_MU_RANGE[0], le=EARTH_MU_RANGE[1])]
    re_m: Annotated[Number, Field(ge=EARTH_RADIUS_RANGE_M[0], le=EARTH_RADIUS_RANGE_M[1])]
    j2: Annotated[Number, Field(gt=0, le=2e-3)]


class Empirical(ScenarioTable):
    """The empirical acceleration (EME2000) and its drift: a-priori values and sigmas."""

    degree: Literal[0, 1] = 0
    acceleration_m_s2: Vector3 = (0.0, 0.0, 0.0)
    acceleration_sigma_m_s2: Annotated[Number, Field(ge=SIGMA_FLOOR * 1e-6, le=1.0)]
    drift_sigma_m_s3: Annotated[Number, Field(ge=0, le=1.0)] = 0.0


class Spacecraft(ScenarioTable):
    """What the process noise needs of the satellite (the forces the model leaves out)."""

    mass_kg: Annotated[Number, Field(gt=0, le=1e6)]
    area_m2: Annotated[Number, Field(ge=0, le=1e4)]
    cr: Annotated[Number, Field(ge=0, le=3)]
    cd: Annotated[Number, Field(ge=0, le=5)]


class ProcessNoise(ScenarioTable):
    kaula_degree: Annotated[Integer, Field(ge=2, le=360)] = 20
    max_step_s: Annotated[Number, Field(ge=1, le=86400)] = 300.0


class Station(ScenarioTable):
    """One ground station: the TDM participant name it answers to, its geodetic point
    (WGS-84), its measurement sigmas and biases (a bias needs its a-priori sigma)."""

    name: Annotated[Text, Field(min_length=1, max_length=64)]
    lat_deg: Latitude
    lon_deg: Longitude
    alt_m: Annotated[Number, Field(ge=-500, le=9000)]
    range_sigma_m: Sigma
    az_sigma_deg: AngleSigmaDeg
    el_sigma_deg: AngleSigmaDeg
    range_bias_m: Bias | None = None
    range_bias_sigma_m: Sigma | None = None
    az_bias_deg: AngleBiasDeg | None = None
    az_bias_sigma_deg: AngleSigmaDeg | None = None
    el_bias_deg: AngleBiasDeg | None = None
    el_bias_sigma_deg: AngleSigmaDeg | None = None
    refraction: Flag = True
    troposphere: Flag = True

    @model_validator(mode="after")
    def _bias_has_sigma(self) -> Self:
        for kind in ("range_bias", "az_bias", "el_bias"):
            unit = "m" if kind == "range_bias" else "deg"
            if getattr(self, f"{kind}_{unit}") is not None and (
                getattr(self, f"{kind}_sigma_{unit}") is None
            ):
                raise expected(
                    f"{kind}_sigma_{unit}: an a-priori sigma for the bias {kind}_{unit} "
                    "(a bias state needs one)"
                )
        return self


class EopRow(ScenarioTable):
    """IERS Bulletin B, one day at 0 h UTC."""

    utc: datetime
    ut1_minus_utc_s: Annotated[Number, Field(ge=-1, le=1)]
    xp_arcsec: Annotated[Number, Field(ge=-2, le=2)]
    yp_arcsec: Annotated[Number, Field(ge=-2, le=2)]

    @field_validator("utc", mode="before")
    @classmethod
    def _t(cls, v: Any) -> datetime:
        return _utc(v)


class ModelTerms(ScenarioTable):
    """Switch model terms off (the per-term table does it in turn)."""

    j2: Flag = True
    # the gravity field beyond J2: field_model (EGM2008 to 20 or EGM96 to 12) to degree and
    # order field_degree
    field: Flag = True
    field_model: Literal["egm2008", "egm96"] = "egm2008"
    field_degree: Annotated[Integer, Field(ge=2, le=20)] = 20
    sun_moon: Flag = True
    empirical: Flag = True
    light_time: Flag = True
    refraction: Flag = True
    troposphere: Flag = True

    @model_validator(mode="after")
    def _degree_in_model(self) -> Self:
        top = MODELS[self.field_model][1]
        if self.field_degree > top:
            raise expected(
                f"2 to {top} (the {self.field_model} field holds degrees 2–{top})",
                "field_degree",
                got=self.field_degree,
            )
        return self


class Divergence(ScenarioTable):
    """A diverging filter: NIS above ``nis_factor`` × its 99.9 % χ² point for ``count``
    consecutive measurements."""

    nis_factor: Annotated[Number, Field(gt=1, le=1e6)] = 10.0
    count: Annotated[Integer, Field(ge=1, le=100000)] = 20


class Report(ScenarioTable):
    prefit_from_utc: Annotated[datetime | None, Field(default=None)] = None
    term_table: Flag = True

    @field_validator("prefit_from_utc", mode="before")
    @classmethod
    def _t(cls, v: Any) -> Any:
        return None if v is None else _utc(v)


class ReferenceSolution(ScenarioTable):
    """Another tool's solution to compare with (Orekit's least squares for W3B): its state at
    the initial epoch and its range biases by station."""

    source: Text
    epoch_utc: datetime
    r_eme2000_m: Vector3
    range_bias_m: dict[str, Bias] = Field(default_factory=dict)

    @field_validator("epoch_utc", mode="before")
    @classmethod
    def _t(cls, v: Any) -> datetime:
        return _utc(v)


class OrbitTrackingScenario(ScenarioFile):
    """``study = "orbit_tracking"``."""

    satellite: Annotated[Text, Field(min_length=1, max_length=64)]
    onboard_range_bias_m: Bias = 0.0
    initial: InitialState
    earth: Earth
    empirical: Empirical
    spacecraft: Spacecraft
    process_noise: ProcessNoise = ProcessNoise()
    stations: Annotated[list[Station], Field(min_length=1, max_length=MAX_STATIONS)]
    eop: Annotated[list[EopRow], Field(min_length=1, max_length=MAX_EOP_ROWS)]
    model: ModelTerms = ModelTerms()
    divergence: Divergence = Divergence()
    report: Report = Report()
    reference: ReferenceSolution | None = None
    expect: dict[str, Any] | None = None

    def expect_names(self) -> dict[str, frozenset[str]]:
        """The station names."""
        return {"station": frozenset(s.name for s in self.stations)}

    @field_validator("stations")
    @classmethod
    def _unique(cls, stations: list[Station]) -> list[Station]:
        reject_duplicates([s.name for s in stations], "a station name")
        return stations

    @field_validator("eop")
    @classmethod
    def _ordered(cls, rows: list[EopRow]) -> list[EopRow]:
        for i in range(1, len(rows)):
            if rows[i].utc <= rows[i - 1].utc:
                raise expected("EOP rows in increasing time", i, "utc", got=str(rows[i].utc))
        return rows

    def opm_path(self) -> Path | None:
        """The OPM of the initial state, relative to the scenario's folder."""
        if self.initial.opm is None:
            return None
        p = Path(self.initial.opm)
        return p if p.is_absolute() else self.path.parent / p
