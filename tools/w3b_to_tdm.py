"""Convert Orekit's real W3B tracking (``W3B.aer`` + ``od_test_W3.in`` + the IERS Bulletins B)
into a CCSDS TDM and an ``orbit_tracking`` scenario, for ``ops-replay replay``:

    python tools/w3b_to_tdm.py --out DIR [--source ../shared/external/tracking/orekit_W3B]
    ops-replay replay DIR/w3b.tdm --scenario DIR/w3b.toml --out DIR/out

The files are converted, never copied into the repository (the tests call :func:`convert`
into a temporary folder).

How Orekit's input is read (``AbstractOrbitDetermination``, ``RangeParser``, ``AzElParser``):
``RANGE`` lines are two-way ranges in km (``new Range(station, true, …)``: half the round
trip) → one TDM segment per station with ``PATH = 1,2,1``; ``AZ_EL`` lines are azimuth and
elevation in degrees → ``ANGLE_TYPE = AZEL``, ``PATH = 2,1``; dates are UTC reception
times (``TIMETAG_REF = RECEIVE``). Each station's ``range.bias`` and ``azimuth/elevation.bias``
are the a-priori values of its bias states (Orekit's ``Bias`` modifiers add them to the
model); ``onboard.range.bias`` is the fixed transponder bias; ``range.sigma`` and
``azimuth/elevation.sigma`` are R; ``elevation.refraction.correction`` and
``range.tropospheric.correction`` switch the media models on; the polynomial "leak"
accelerations' coefficient count sets the empirical model's degree (2 coefficients: degree 1).

What the input file does not give, and how it is chosen here (stated, not fitted):

- a-priori orbit sigmas: 100 km and 10 m/s per axis (an initial guess of injection quality;
  the file's guess is ~108 km from the solution);
- a-priori bias sigmas: 500 m (range) and 0.06° (az, el): the values of Orekit's own Kalman
  run of this arc (``KalmanNumericalOrbitDeterminationTest.testW3B``, ``measurementP``);
- the empirical acceleration: a-priori 0 ± 1e-5 m/s² per axis (an upper bound for the leaks
  and thermal forces of a GEO communications satellite), its drift ± (1e-5 m/s²)/(arc span):
  the drift may change the leak by its own a-priori size over the arc;
- the spacecraft mass for the process noise: 5,370 kg (the file's commented ``mass``: Orekit
  runs with its 1,000 kg default, which only scales drag and SRP — estimated there);
- the gravity field: Orekit's ``central.body.degree``/``order`` (20×20) of EIGEN-6S, its
  tutorial data's field; here EGM2008 to the same degree and order (``[model]``; the nearest
  field the package holds, also a GRACE-era solution), and the process noise's Kaula sum up to
  that degree (``kaula_degree``) — so it covers no field degree the dynamics carry;
- the reference solution: Orekit's least-squares state and range biases quoted in issue #14
  (``NumericalOrbitDeterminationTest.testW3B``), for the differences in the summary only.
"""

from __future__ import annotations

import argparse
import re
import sys
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ops_replay.sinks.atomic import write_text  # noqa: E402

SATELLITE = "W3B"


def _default_source() -> Path:
    """``$OPS_REPLAY_EXTERNAL`` or ``../shared/external`` (as tests/external.py)."""
    import os

    env = os.environ.get("OPS_REPLAY_EXTERNAL")
    bases = (
        [Path(env)] if env else [ROOT.parent / "shared" / "external", Path("/work/shared/external")]
    )
    for base in bases:
        if base.is_dir():
            return base / "tracking" / "orekit_W3B"
    return bases[0] / "tracking" / "orekit_W3B"


# Orekit's batch least-squares solution of this arc, as issue #14 quotes it.
OREKIT_LS_EPOCH = "2010-11-02T02:56:15.690Z"
OREKIT_LS_R_M = (-40541446.2, -9905357.9, 206777.1)
OREKIT_LS_RANGE_BIAS_M = {
    "CastleRock": 11274.4,
    "Fucino": 13467.8,
    "Kumsan": 13512.5,
    "Pretoria": 13594.2,
    "Uralla": 13450.2,
}


def read_input(path: Path) -> dict[str, str]:
    """Orekit's key = value file (indexed keys as ``key[i]``), comments and blanks skipped."""
    out: dict[str, str] = {}
    for raw in path.read_text(encoding="utf-8").splitlines():
        line = raw.strip()
        if not line or line.startswith("#") or "=" not in line:
            continue
        key, _, value = line.partition("=")
        key = re.sub(r"\s+", "", key).lower()
        out[key] = value.strip().rstrip(";")
    return out


def read_measurements(path: Path) -> list[tuple[str, str, str, list[str]]]:
    """(date, kind, station, values) per line of W3B.aer."""
    rows = []
    for raw in path.read_text(encoding="utf-8").splitlines():
        f = raw.split()
        if not f or f[0].startswith("#"):
            continue
        rows.append((f[0], f[1], f[2], f[3:]))
    return rows


def read_bulletin_b(paths: list[Path]) -> dict[str, tuple[float, float, float]]:
    """Section 1 of IERS Bulletins B: date → (UT1 − UTC s, x″, y″)."""
    out: dict[str, tuple[float, float, float]] = {}
    pat = re.compile(
        r"^\s*(\d{4})\s+(\d{1,2})\s+(\d{1,2})\s+(\d{5})\s+([-\d.]+)\s+([-\d.]+)\s+([-\d.]+)"
    )
    for p in paths:
        section = 0
        for line in p.read_text(encoding="latin-1").splitlines():
            if re.match(r"^\s*\d\s+-\s+", line):
                section = int(line.split()[0])
            m = pat.match(line)
            if section == 1 and m:
                y, mo, d = int(m[1]), int(m[2]), int(m[3])
                key = f"{y:04d}-{mo:02d}-{d:02d}"
                out[key] = (float(m[7]) / 1000.0, float(m[5]) / 1000.0, float(m[6]) / 1000.0)
    return out


def _stations(cfg: dict[str, str]) -> list[dict[str, object]]:
    out = []
    i = 0
    while f"ground.station.name[{i}]" in cfg:
        g = lambda k, i=i: cfg[f"ground.station.{k}[{i}]"]  # noqa: E731
        out.append(
            {
                "name": g("name"),
                "lat_deg": float(g("latitude")),
                "lon_deg": float(g("longitude")),
                "alt_m": float(g("altitude")),
                "range_sigma_m": float(g("range.sigma")),
                "az_sigma_deg": float(g("azimuth.sigma")),
                "el_sigma_deg": float(g("elevation.sigma")),
                "range_bias_m": float(g("range.bias")),
                "range_bias_sigma_m": 500.0,
                "az_bias_deg": float(g("azimuth.bias")),
                "az_bias_sigma_deg": 0.06,
                "el_bias_deg": float(g("elevation.bias")),
                "el_bias_sigma_deg": 0.06,
                "refraction": g("elevation.refraction.correction").lower() == "true",
                "troposphere": g("range.tropospheric.correction").lower() == "true",
            }
        )
        i += 1
    return out


def tdm_text(rows, stations: list[str]) -> str:
    """A TDM (KVN, CCSDS 503.0-B-2): per station, a two-way range segment and an az/el one."""
    now = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S")
    out = [
        "CCSDS_TDM_VERS = 2.0",
        "COMMENT Eutelsat W3B, 2 Nov 2010: Orekit's W3B.aer (real tracking, Telespazio),",
        "COMMENT converted by ops-replay tools/w3b_to_tdm.py",
        f"CREATION_DATE = {now}",
        "ORIGINATOR = OPS-REPLAY",
    ]
    for st in stations:
        for kind in ("RANGE", "AZ_EL"):
            mine = [r for r in rows if r[2] == st and r[1] == kind]
            if not mine:
                continue
            out += [
                "META_START",
                "TIME_SYSTEM = UTC",
                f"PARTICIPANT_1 = {st}",
                f"PARTICIPANT_2 = {SATELLITE}",
                "MODE = SEQUENTIAL",
                "PATH = 1,2,1" if kind == "RANGE" else "PATH = 2,1",
                "TIMETAG_REF = RECEIVE",
            ]
            out += ["RANGE_UNITS = km"] if kind == "RANGE" else ["ANGLE_TYPE = AZEL"]
            out += ["META_STOP", "DATA_START"]
            for date, _, _, vals in mine:
                if kind == "RANGE":
                    out.append(f"RANGE = {date} {vals[0]}")
                else:
                    out.append(f"ANGLE_1 = {date} {vals[0]}")
                    out.append(f"ANGLE_2 = {date} {vals[1]}")
            out.append("DATA_STOP")
    return "\n".join(out) + "\n"


def _toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(float(v)) if isinstance(v, float) else str(v)


def scenario_text(cfg, rows, eop, stations) -> str:
    epoch = cfg["orbit.date"] + "Z"
    r = [float(cfg[f"orbit.cartesian.p{c}"]) for c in "xyz"]
    v = [float(cfg[f"orbit.cartesian.v{c}"]) for c in "xyz"]
    dates = sorted({row[0] for row in rows})
    t0 = datetime.fromisoformat(epoch)
    t1 = datetime.fromisoformat(dates[-1] + "+00:00")
    arc_s = (t1 - t0).total_seconds()
    n_coef = len(cfg["polynomial.acceleration.coefficients[0]"].split(","))
    mass = 5370.0
    sigma_a = 1e-5
    days = sorted({d[:10] for d in dates} | {epoch[:10]})
    first = datetime.fromisoformat(days[0]).toordinal() - 1
    last = datetime.fromisoformat(days[-1]).toordinal() + 1
    lines = [
        "# Made by tools/w3b_to_tdm.py from Orekit's od_test_W3.in, W3B.aer and the IERS",
        "# Bulletins B 274/275 (see the tool's docstring for every choice the file leaves open).",
        "schema_version = 1",
        'name = "w3b"',
        'description = "Eutelsat W3B transfer orbit, 2 Nov 2010: real range and az/el tracking '
        "from 5 stations (Orekit's W3B orbit determination)\"",
        "seed = 0",
        'study = "orbit_tracking"',
        f'satellite = "{SATELLITE}"',
        f"onboard_range_bias_m = {float(cfg['onboard.range.bias'])!r}",
        "",
        "[initial]",
        f'epoch_utc = "{epoch}"',
        f"r_eme2000_m = {_toml_value(r)}",
        f"v_eme2000_m_s = {_toml_value(v)}",
        "position_sigma_m = 100000.0",
        "velocity_sigma_m_s = 10.0",
        "",
        "[earth]  # EIGEN-6S (Orekit's field): mu, equatorial radius; J2 as EGM-96",
        "mu_m3_s2 = 3.986004415e14",
        "re_m = 6378136.3",
        "j2 = 1.08262668e-3",
        "",
        "[empirical]",
        f"degree = {min(n_coef - 1, 1)}",
        f"acceleration_sigma_m_s2 = {sigma_a!r}",
        f"drift_sigma_m_s3 = {sigma_a / arc_s!r}",
        "",
        "[spacecraft]",
        f"mass_kg = {mass!r}",
        f"area_m2 = {float(cfg['drag.area'])!r}",
        f"cr = {float(cfg['solar.radiation.pressure.cr'])!r}",
        f"cd = {float(cfg['drag.cd'])!r}",
        "",
        "[model]  # Orekit's field (EIGEN-6S) to its degree and order: EGM2008, the nearest held",
        'field_model = "egm2008"',
        f"field_degree = {min(int(cfg['central.body.degree']), int(cfg['central.body.order']))}",
        "",
        "[process_noise]",
        f"kaula_degree = {int(cfg['central.body.degree'])}",
        "",
        "[report]",
        'prefit_from_utc = "2010-11-02T10:00:00Z"',
        "",
        "[reference]",
        'source = "Orekit batch least squares (issue #14)"',
        f'epoch_utc = "{OREKIT_LS_EPOCH}"',
        f"r_eme2000_m = {_toml_value(list(OREKIT_LS_R_M))}",
        "[reference.range_bias_m]",
        *[f"{k} = {v!r}" for k, v in OREKIT_LS_RANGE_BIAS_M.items()],
    ]
    for st in stations:
        lines += ["", "[[stations]]"] + [f"{k} = {_toml_value(val)}" for k, val in st.items()]
    for day in range(first, last + 1):
        key = datetime.fromordinal(day).strftime("%Y-%m-%d")
        if key not in eop:
            raise SystemExit(f"w3b_to_tdm: no Bulletin B values for {key}")
        ut1, xp, yp = eop[key]
        lines += [
            "",
            "[[eop]]",
            f'utc = "{key}T00:00:00Z"',
            f"ut1_minus_utc_s = {ut1!r}",
            f"xp_arcsec = {xp!r}",
            f"yp_arcsec = {yp!r}",
        ]
    return "\n".join(lines) + "\n"


def convert(source: Path, out: Path) -> tuple[Path, Path]:
    """Write ``out/w3b.tdm`` and ``out/w3b.toml`` from the Orekit files in ``source``."""
    cfg = read_input(source / "od_test_W3.in")
    rows = read_measurements(source / cfg.get("measurements.files", "W3B.aer"))
    eop = read_bulletin_b(sorted(source.glob("bulletinb-*.txt")))
    stations = _stations(cfg)
    out.mkdir(parents=True, exist_ok=True)
    tdm = write_text(out / "w3b.tdm", tdm_text(rows, [s["name"] for s in stations]))
    toml = write_text(out / "w3b.toml", scenario_text(cfg, rows, eop, stations))
    return tdm, toml


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="folder for w3b.tdm and w3b.toml")
    ap.add_argument("--source", type=Path, default=None, help="Orekit's W3B folder")
    args = ap.parse_args(argv)
    tdm, toml = convert(args.source or _default_source(), args.out)
    print(f"wrote {tdm} and {toml}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
