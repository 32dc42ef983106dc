"""Monte Carlo of the radar filters (issue #3 §8): the scenario repeated with seeds derived from
its own, the filters batched across runs, statistics pooled over runs, and the per-step mean
NIS/NEES against the two-sided 95 % χ² bounds for N runs [BLK §5.4.2].

Run i uses seed ``derive_seeds(seed, N)[i]`` for everything random (navigation errors at
burn-out, radar noise), exactly as ``ops-replay run --seed <that seed>`` would; the truth,
station geometry and nominal trajectory do not depend on the seed and are computed once.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core import filters, kalman
from ..core.navigation import chain_generator, perturbed_state
from ..errors import OutputError, ScenarioError
from ..products.montecarlo import ConsistencySeries, FilterConsistency, MonteCarloProducts
from ..products.summary import MonteCarloSummary, non_finite_keys
from ..scenario import Scenario
from . import check_expectations, run_info
from . import flight as flight_geometry
from .flight import force_model
from .tracking import (
    closest_approach_s,
    ecef_acceleration,
    ekf_thrust,
    estimate_errors,
    pooled_statistics,
    radar_passes,
    run_filters,
)


def derive_seeds(seed: int, n_runs: int) -> list[int]:
    """Per-run seeds from the scenario's seed (NumPy SeedSequence spawning: independent
    streams, stable across versions and platforms)."""
    children = np.random.SeedSequence(int(seed)).spawn(int(n_runs))
    return [int(c.generate_state(1, dtype=np.uint32)[0]) for c in children]


def init_source_states(sc: Scenario, fr, seeds: list[int], at_idx: list[int]):
    """The init source's state (ECEF r, v, a) for every run at each grid index in ``at_idx``:
    the chain's seeded burn-out state stepped by the 4th-order series (TRAJEX), batched over
    runs (the same algebra as :func:`ops_replay.core.extrapolation.trajex`)."""
    source = sc.tracking.init_source
    model = next(m for m in ("two_body", "j2") if source.endswith("_" + m))
    chain = source.removesuffix("_" + model)
    starts = []
    for s in seeds:
        if chain == "truth_start":
            starts.append((fr.r0_eci_m, fr.v0_eci_m_s))
        else:
            nav = sc.navigation[chain]
            starts.append(
                perturbed_state(
                    fr.r0_eci_m,
                    fr.v0_eci_m_s,
                    nav.position_sigma_m,
                    nav.velocity_sigma_m_s,
                    chain_generator(s, chain),
                )
            )
    r = np.array([a for a, _ in starts])
    v = np.array([b for _, b in starts])
    step = sc.extrapolation.step_s
    dt_grid = 1.0 / sc.coast.sample_rate_hz
    if abs(step - dt_grid) > 1e-12:
        raise OutputError(
            f"{sc.path}: montecarlo needs extrapolation.step_s equal to the "
            f"tracking interval {dt_grid} s (got {step})"
        )
    mu, j2, re = fr.earth.mu_m3_s2, fr.earth.j2, fr.earth.a_m
    k = -1.5 * j2 * mu * re * re if model == "j2" else 0.0
    wanted = sorted(set(at_idx))
    got = {}
    i = 0
    for target in wanted:
        while i < target:
            r, v = filters.taylor4_step(r, v, step, mu, k)
            i += 1
        got[target] = (r.copy(), v.copy())
    force = force_model(fr.earth)
    out = {}
    for idx, (ri, vi) in got.items():
        t = fr.t_s[idx]
        r_e, v_e = fr.to_ecef(t, ri, vi)
        out[idx] = (r_e, v_e, ecef_acceleration(fr, t, ri, vi, force))
    return out


def per_step_consistency(values: np.ndarray, dof: int, n_runs: int) -> ConsistencySeries:
    """Per-step mean over runs of a χ²(dof) statistic against the two-sided 95 % bounds of an
    N-run average; the fraction of steps inside them."""
    lo, hi = kalman.chi2_bounds(dof, n_runs, 0.95)
    count = np.isfinite(values).sum(axis=0)
    total = np.nansum(values, axis=0)
    mean = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    ok = count > 0
    inside = (mean[ok] >= lo) & (mean[ok] <= hi)
    return ConsistencySeries(
        dof=dof,
        lower=lo,
        upper=hi,
        frac_inside=float(inside.mean()) if ok.any() else None,
        mean=mean,
    )


def _rms_over_runs(values: np.ndarray) -> np.ndarray:
    """√ of the per-step mean of ``values``² over the runs (axis 0), NaN-skipping."""
    count = np.isfinite(values).sum(axis=0)
    total = np.nansum(values**2, axis=0)
    return np.where(count > 0, np.sqrt(total / np.maximum(count, 1)), np.nan)


def run_montecarlo(sc: Scenario, n_runs: int, progress=None) -> MonteCarloProducts:
    """Pooled figures per station × filter (the same keys as a run's ``filters``) in the
    summary, and the per-step consistency series (for the recording)."""
    if sc.tracking is None:
        raise OutputError(f"{sc.path}: montecarlo needs a [tracking] table")
    tick = progress or (lambda _label: None)
    fr = flight_geometry.liftoff_frame(sc)
    truth = flight_geometry.truth_trajectory(sc, fr)
    # what the filters may know, as in a single run: the nominal trajectory (model
    # compensation) and the nominal burn (the EKF's thrust model) — not the truth's dispersions
    nominal, flight = flight_geometry.nominal_trajectory(sc, fr)
    geometry = flight_geometry.station_geometry(sc, fr, truth)
    tracks, looks, windows = geometry.tracks, geometry.looks, geometry.windows
    tick("geometry")
    seeds = derive_seeds(sc.seed, n_runs)
    passes = radar_passes(sc, tracks, looks, n_runs=n_runs, seeds=seeds)
    src = init_source_states(sc, fr, seeds, [int(rp.idx[0]) for rp in passes])
    tick("measurements")
    pooled: dict = {}
    consistency: list[FilterConsistency] = []
    for rp in passes:
        res = run_filters(
            sc,
            fr,
            rp,
            nominal,
            src[int(rp.idx[0])],
            sc.tracking.filters,
            use_filterpy=False,
            thrust=ekf_thrust(sc, flight),
        )
        geom = res.get("ekf_geometry")
        cpa = closest_approach_s(windows, rp.station)
        for name in sc.tracking.filters:
            fp = res[name]
            err = estimate_errors(name, fp, rp, fr, truth, geom if name == "ekf" else None)
            stats = pooled_statistics(sc, rp, fp, err, cpa)
            upd = fp.accepted & fp.updated[None, :]
            nis = np.where(upd, fp.nis, np.nan)
            nees_pos = np.where(upd, err["nees_pos"], np.nan)
            cons = {
                "nis": per_step_consistency(nis, 3, n_runs),
                "nees_pos": per_step_consistency(nees_pos, 3, n_runs),
            }
            if np.isfinite(err["nees"]).any():
                cons["nees"] = per_step_consistency(
                    np.where(upd, err["nees"], np.nan), int(fp.x_post.shape[-1]), n_runs
                )
            stats["consistency"] = {
                k: {"dof": c.dof, "bounds": [c.lower, c.upper], "frac_inside": c.frac_inside}
                for k, c in cons.items()
            }
            pooled.setdefault(rp.station, {})[name] = stats
            spread = {
                "pos_rms_m": _rms_over_runs(np.where(upd, err["pos_err"], np.nan)),
                "pos_sigma_m": _rms_over_runs(np.where(upd, err["pos_sigma"], np.nan)),
            }
            consistency.append(FilterConsistency(rp.station, name, rp.t_s, cons, spread))
            tick(f"{rp.station} {name}")
    summary = {
        "scenario": sc.name,
        "scenario_sha256": sc.sha256,
        "seed": sc.seed,
        "runs": n_runs,
        "seeds": seeds,
        "filters": pooled,
    }
    info = run_info(sc, fr.liftoff_utc_ns)
    return MonteCarloProducts(
        info, n_runs, tuple(consistency), MonteCarloSummary.model_validate(summary)
    )


def execute(
    sc: Scenario, out_dir: Path, runs: int = 100, quiet: bool = False, check: bool = False
) -> int:
    from ..report.montecarlo import print_summary
    from ..report.progress import progress_bar
    from ..sinks.atomic import atomic_group
    from ..sinks.json_file import write_montecarlo
    from ..sinks.rerun.montecarlo import write_recording
    from . import numeric_failures

    out_dir = Path(out_dir)
    n_steps = 2 + len(sc.tracking.radars if sc.tracking else []) * len(
        sc.tracking.filters if sc.tracking else []
    )
    with progress_bar(n_steps, quiet=quiet) as advance, numeric_failures(sc):
        products = run_montecarlo(sc, runs, progress=advance)
    bad = non_finite_keys(products.summary)
    if bad:  # nothing is written: a NaN or inf would pass for a result (as in run_study)
        more = f" (+{len(bad) - 1} more)" if len(bad) > 1 else ""
        raise ScenarioError(
            f"{sc.path}: the Monte Carlo gave a non-finite number for {bad[0]}{more} in "
            "montecarlo.json; nothing was written (an input outside what the models hold?)"
        )
    rrd_path = out_dir / f"{sc.name}_montecarlo.rrd"
    try:  # one atomic group: a failure in either leaves neither (numeric ones: one line)
        with numeric_failures(sc, "while writing the outputs; nothing was written"):
            with atomic_group():
                path = write_montecarlo(products, out_dir / sc.name)
                write_recording(products, rrd_path)
    except OSError as err:
        raise OutputError(
            f"{out_dir}: cannot write the Monte Carlo results: {err.strerror or err}"
        ) from err
    summary = products.summary.model_dump()
    if not quiet:
        print_summary(summary)
        print(f"wrote {path} and {rrd_path}")
    return check_expectations(sc, summary, quiet, table="expect_montecarlo") if check else 0
