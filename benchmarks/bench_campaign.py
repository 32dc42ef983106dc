"""Campaign throughput and memory (issue #15 §4): ``ops-replay montecarlo`` of the default
scenario for 100 / 1,000 / 10,000 runs, serial (``--workers 1``) and on the local dask cluster,
against a plain filterpy loop per run measured in the same run.

    python benchmarks/bench_campaign.py [--sizes 100,1000,10000] [--workers 2]
                                        [--serial-up-to 1000] [--json FILE]

Each campaign is the command line itself (a subprocess, so its memory is its own), timed by
wall clock; its peak memory is the summed RSS of its whole process tree — the command and
every worker process (and nanny) of its cluster — sampled every 50 ms with psutil.

- *curve*: runs/s and peak memory against N, serial and cluster (serial only up to
  ``--serial-up-to``: at ≈ 0.1 s a run it adds nothing the cluster's curve does not show);
- *speed-up per added worker*: the N = 1,000 campaign's wall time at 1 worker over that at W,
  per worker added (the cluster's start-up cost, measured alone, included);
- *start-up*: a LocalCluster of W workers started and a first task run on it (median of 3);
- *baseline*: a plain ``filterpy.kalman.KalmanFilter`` predict/update loop (bench_filters.py's)
  over the SHIP_FIJI pass, scaled to a run's filter steps (3 filters on each radar pass); the
  campaign's runs/s against the runs/s of such loops, one run after another.

On this shared 2-core machine the other engineers' load adds time: ratios measured in the same
run are what to read, not the seconds alone. The serial path's batched filters use OpenBLAS,
which threads over the cores: for the speed-up against one core, run the benchmark with
``OPENBLAS_NUM_THREADS=1`` (session 6: 1,000 runs serial 157.9 s against 136.5 s threaded;
2 workers 116.6 s).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def peak_tree(argv: list[str]) -> tuple[float, float]:
    """Wall time (s) and peak summed RSS (bytes) of the process tree of ``argv``."""
    import psutil

    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL)
    root = psutil.Process(proc.pid)
    peak = 0
    while proc.poll() is None:
        total = 0
        try:
            for p in [root, *root.children(recursive=True)]:
                try:
                    total += p.memory_info().rss
                except psutil.NoSuchProcess:
                    pass
        except psutil.NoSuchProcess:
            break
        peak = max(peak, total)
        time.sleep(0.05)
    if proc.wait() != 0:
        raise SystemExit(f"failed: {' '.join(argv)}")
    return time.perf_counter() - t0, float(peak)


def campaign(n: int, workers: int, out: Path) -> dict:
    argv = [sys.executable, "-m", "ops_replay", "montecarlo", "--runs", str(n), "--quiet"]
    argv += ["--workers", str(workers), "--out", str(out)]
    wall, peak = peak_tree(argv)
    row = {"runs": n, "workers": workers, "wall_s": wall, "runs_per_s": n / wall}
    row["peak_gb"] = peak / 1e9
    print(
        f"  N = {n:>6,}  workers {workers}: {wall:8.1f} s  {n / wall:6.2f} runs/s  "
        f"peak {peak / 1e9:.2f} GB",
        flush=True,
    )
    return row


def startup(workers: int) -> float:
    """A LocalCluster of ``workers`` started and one task run on it (s), median of 3."""
    code = (
        "import time; t0 = time.perf_counter()\n"
        "from ops_replay.pipeline.engine import DaskEngine\n"
        f"e = DaskEngine({workers}); e.submit(abs, -1).result()\n"
        "print(time.perf_counter() - t0); e.close()\n"
    )
    runs = []
    for _ in range(3):
        res = subprocess.run(
            [sys.executable, "-c", f"if __name__ == '__main__':\n    exec({code!r})"],
            capture_output=True,
            text=True,
            check=True,
        )
        runs.append(float(res.stdout.split()[-1]))
    return statistics.median(runs)


def filterpy_run_s() -> tuple[float, int]:
    """Seconds of plain filterpy loops for one run's filter steps (3 filters × each radar
    pass of the default scenario), and the run's filter steps."""
    from bench_filters import SIG, build_pass, plain_filterpy_loop

    from ops_replay.core import filters, kalman, radar
    from ops_replay.pipeline import montecarlo as mc
    from ops_replay.scenario import DEFAULT_SCENARIO_PATH, load_scenario

    sc = load_scenario(DEFAULT_SCENARIO_PATH)
    ctx = mc.campaign_context(sc)
    passes = mc.radar_passes(sc, ctx.tracks, ctx.looks, n_runs=1, seeds=[1])
    steps = len(sc.tracking.filters) * sum(rp.t_s.size for rp in passes)
    d = build_pass()
    rng = np.random.default_rng(1)
    aer = d["aer"] + rng.normal(0.0, SIG, d["aer"].shape)
    zenu = radar.enu_from_aer(aer[:, 0], aer[:, 1], aer[:, 2])
    renu = radar.measurement_covariance_enu(aer[:, 0], aer[:, 1], aer[:, 2], *SIG)
    x0, p0 = filters.init_ca(aer[None, 0], SIG, d["venu"][0], d["aenu"][0], 10.0, 0.02)
    q = kalman.model_compensation_q(d["jerk"], 100.0)
    q_all = kalman.ca_process_noise(np.diff(d["t"]), q[1:])
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        plain_filterpy_loop(d["t"], zenu, renu, x0[0], p0[0], q_all)
        best = min(best, time.perf_counter() - t0)
    return best / d["t"].size * steps, steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="100,1000,10000")
    ap.add_argument("--workers", type=int, default=2, help="the local cluster's size")
    ap.add_argument("--serial-up-to", type=int, default=1000)
    ap.add_argument("--json", default=None, help="also write the results here")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]

    base_s, steps = filterpy_run_s()
    print(
        f"baseline: plain filterpy loops for one run's {steps:,} filter steps: "
        f"{base_s:.3f} s ({1 / base_s:.2f} runs/s)",
        flush=True,
    )
    up = startup(args.workers)
    print(f"start-up: a local cluster of {args.workers} workers, first task done: {up:.1f} s")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            if n <= args.serial_up_to:
                rows.append(campaign(n, 1, Path(tmp)))
            rows.append(campaign(n, args.workers, Path(tmp)))
    print("\ncurve (peak = summed RSS of the process tree):")
    print("      runs  workers   wall s   runs/s  peak GB  × filterpy loops")
    for r in rows:
        r["vs_filterpy"] = r["runs_per_s"] * base_s
        print(
            f"  {r['runs']:>8,}  {r['workers']:>7}  {r['wall_s']:7.1f}  {r['runs_per_s']:7.2f}  "
            f"{r['peak_gb']:7.2f}  {r['vs_filterpy']:6.2f}×"
        )
    by = {(r["runs"], r["workers"]): r for r in rows}
    speedups = {}
    for n in sizes:
        if (n, 1) in by and (n, args.workers) in by and args.workers > 1:
            s = by[(n, 1)]["wall_s"] / by[(n, args.workers)]["wall_s"]
            speedups[n] = s
            print(
                f"speed-up at N = {n:,}: {s:.2f}× with {args.workers} workers over serial, "
                f"{(s - 1) / (args.workers - 1):+.2f} per added worker"
            )
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                {
                    "baseline_run_s": base_s,
                    "startup_s": up,
                    "rows": rows,
                    "speedup": speedups,
                },
                indent=2,
            )
        )


if __name__ == "__main__":
    main()
