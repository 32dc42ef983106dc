"""TDM read (and write) speed against polars' CSV read of the same numbers, measured in this run.

    python benchmarks/bench_tdm.py [--n 100000] [--repeat 5] [--cpu]

Data: ``--n`` tracking data records (default 100,000) of a radar pass written by
:func:`~ops_replay.ccsds.tdm.format_tdm`: two segments (two stations, UTC, PATH 1,2,1,
RANGE_UNITS km, ANGLE_TYPE AZEL), 10 Hz, each epoch with RANGE, ANGLE_1, ANGLE_2 and
DOPPLER_INSTANTANEOUS, values with 17 significant digits — in KVN and in XML.

- *KVN*, *XML*: :func:`~ops_replay.ccsds.tdm.read_tdm` of the file (read, decode, split,
  validate every record, timetags to UTC ns, values to SI, the objects built).
- *baseline*: ``polars.read_csv`` of a CSV holding the same records (``keyword,epoch,value``,
  the same texts as the KVN), with the epoch parsed to ``datetime[ns]`` (``str.to_datetime``
  with the format given) — the same typed columns the reader returns, without the checks.
  Also shown: the CSV read with the epoch left as text.

Target (issue #13): KVN within 10× the baseline, XML within 2 s. Best of ``--repeat``; the
machine's other load only ever adds time. ``--cpu`` times by process CPU time instead, which a
loaded shared machine perturbs less (polars' threads count once each: the KVN read and the
baseline both use them).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import polars as pl

from ops_replay.ccsds.tdm import Tdm, TdmObservations, format_tdm, make_segment, read_tdm

T0_UTC_NS = 1_383_642_480_000_000_000  # 2013-11-05T09:08:00 UTC


def synthetic_tdm(n: int, seed: int = 1) -> Tdm:
    rng = np.random.default_rng(seed)
    segments = []
    per_segment = [n // 2, n - n // 2]
    for s, (station, count) in enumerate(zip(("SHIP_FIJI", "OP1"), per_segment, strict=True)):
        epochs = count // 4 + (count % 4 > 0)
        t = T0_UTC_NS + (600 + 1000 * s) * 10**9 + np.arange(epochs) * 100_000_000
        kw = np.tile(["RANGE", "ANGLE_1", "ANGLE_2", "DOPPLER_INSTANTANEOUS"], epochs)[:count]
        tt = np.repeat(t, 4)[:count]
        value = np.select(
            [kw == "RANGE", kw == "DOPPLER_INSTANTANEOUS"],
            [rng.uniform(3e5, 2.5e6, count), rng.uniform(-7e3, 7e3, count)],
            rng.uniform(0.0, 1.5, count),
        )
        unit = np.select([kw == "RANGE", kw == "DOPPLER_INSTANTANEOUS"], ["m", "m/s"], "rad")
        obs = TdmObservations(kw, tt, value, unit, np.zeros(count, np.int32))
        meta = {
            "TIME_SYSTEM": "UTC",
            "PARTICIPANT_1": station,
            "PARTICIPANT_2": "PSLV-C25",
            "MODE": "SEQUENTIAL",
            "PATH": "1,2,1",
            "RANGE_UNITS": "km",
            "ANGLE_TYPE": "AZEL",
        }
        segments.append(make_segment(meta, obs))
    header = {"CREATION_DATE": "2013-11-05T12:00:00", "ORIGINATOR": "OPS-REPLAY"}
    return Tdm("<bench>", "KVN", "2.0", header, [], segments)


def csv_of(kvn: str) -> str:
    rows = ["keyword,epoch,value"]
    in_data = False
    for line in kvn.splitlines():
        if line == "DATA_START":
            in_data = True
        elif line == "DATA_STOP":
            in_data = False
        elif in_data:
            k, _, rest = line.partition(" = ")
            e, v = rest.split()
            rows.append(f"{k},{e},{v}")
    return "\n".join(rows) + "\n"


CLOCK = time.perf_counter


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = CLOCK()
        fn()
        times.append(CLOCK() - t0)
    return min(times)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--cpu", action="store_true", help="time by process CPU time")
    args = ap.parse_args(argv)
    global CLOCK
    CLOCK = time.process_time if args.cpu else time.perf_counter

    tdm = synthetic_tdm(args.n)
    with tempfile.TemporaryDirectory() as tmp:
        kvn_path, xml_path, csv_path = (Path(tmp) / f"bench.{x}" for x in ("tdm", "xml", "csv"))
        t_write_kvn = best(lambda: format_tdm(tdm, "KVN"), 1)
        kvn = format_tdm(tdm, "KVN")
        t_write_xml = best(lambda: format_tdm(tdm, "XML"), 1)
        kvn_path.write_text(kvn)
        xml_path.write_text(format_tdm(tdm, "XML"))
        csv_path.write_text(csv_of(kvn))

        def csv_typed():
            return pl.read_csv(
                csv_path, schema={"keyword": pl.String, "epoch": pl.String, "value": pl.Float64}
            ).with_columns(pl.col("epoch").str.to_datetime("%Y-%m-%dT%H:%M:%S%.f", time_unit="ns"))

        def csv_text():
            return pl.read_csv(
                csv_path, schema={"keyword": pl.String, "epoch": pl.String, "value": pl.Float64}
            )

        back = read_tdm(kvn_path)
        for a, b in zip(tdm.segments, back.segments, strict=True):
            x, y = a.observations, b.observations
            assert np.array_equal(x.epoch_utc_ns, y.epoch_utc_ns), "epochs differ"
            ulps = np.abs(x.value - y.value) / np.spacing(np.abs(x.value))
            assert ulps.max() <= 1 and not ulps[x.unit != "rad"].any(), "values differ"
        assert len(csv_typed()) == args.n

        t_csv = best(csv_typed, args.repeat)
        t_csv_text = best(csv_text, args.repeat)
        t_kvn = best(lambda: read_tdm(kvn_path), args.repeat)
        t_xml = best(lambda: read_tdm(xml_path), max(1, args.repeat // 2))
        sizes = {p.suffix: p.stat().st_size / 2**20 for p in (kvn_path, xml_path, csv_path)}

    print(
        f"{args.n} records ({'CPU' if args.cpu else 'wall'} time); files: "
        f"KVN {sizes['.tdm']:.1f} MiB, XML {sizes['.xml']:.1f} MiB, CSV {sizes['.csv']:.1f} MiB"
    )
    print(f"  baseline polars CSV read, epoch → datetime[ns]: {t_csv * 1e3:8.1f} ms")
    print(f"  polars CSV read, epoch kept as text:           {t_csv_text * 1e3:8.1f} ms")
    print(
        f"  read_tdm KVN: {t_kvn * 1e3:8.1f} ms  = {t_kvn / t_csv:5.1f}× the baseline "
        f"({t_kvn / t_csv_text:.1f}× the text-only read)   target ≤ 10×: "
        f"{'met' if t_kvn <= 10 * t_csv else 'NOT met'}"
    )
    print(
        f"  read_tdm XML: {t_xml * 1e3:8.1f} ms  = {t_xml / t_csv:5.1f}× the baseline   "
        f"target ≤ 2 s: {'met' if t_xml <= 2.0 else 'NOT met'}"
    )
    print(
        f"  format_tdm KVN: {t_write_kvn * 1e3:.0f} ms, XML: {t_write_xml * 1e3:.0f} ms "
        "(one run each)"
    )


if __name__ == "__main__":
    main()
