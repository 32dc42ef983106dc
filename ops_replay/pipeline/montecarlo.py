"""Monte Carlo of the radar filters (issue #3 §8), in constant memory on the campaign engine
(issue #15): the scenario repeated with seeds derived from its own, the filters batched across
runs, every figure accumulated by mergeable reductions, and the per-step mean NIS/NEES against
the two-sided 95 % χ² bounds for N runs [BLK §5.4.2].

Run i uses seed ``run_seed(seed, i)`` — child i of ``SeedSequence(seed)``, what
``SeedSequence(seed).spawn(N)[i]`` gives — for everything random (navigation errors at
burn-out, radar noise), exactly as ``ops-replay run --seed <that seed>`` would; the truth,
station geometry and nominal trajectory do not depend on the seed and are computed once
(:class:`Context`, shipped to each worker once).

The work is cut by N alone, never by the engine: runs in *batches* of ``batch_runs``
(the filters, vectorised over a batch's runs: a batch's arrays set the memory, ≈ 4 MB a run
for the largest filter), and the TRAJEX initialisation of the filters (the init source's
burn-out state stepped to each pass, vectorised over runs: ≈ 4 s whatever the count) in
*chunks* of ``chunk_runs``. Each batch returns its sums (:class:`FilterSums`: counts, sums and
sums of squares — pooled figures and per-step series); the sums are merged in batch order,
so the figures are the same whatever the number of workers, bit for bit, and equal the
all-runs-at-once computation's to rounding (1e-12 relative) whatever the batch size.
Nothing grows with N but the list of seeds in montecarlo.json.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..core import filters, kalman
from ..core.navigation import chain_generator, perturbed_state
from ..errors import OutputError, ScenarioError
from ..products.montecarlo import ConsistencySeries, FilterConsistency, MonteCarloProducts
from ..products.summary import MonteCarloSummary, non_finite_keys
from ..scenario import Scenario, require_bound_names
from . import check_expectations, run_info
from . import flight as flight_geometry
from .flight import force_model
from .tracking import (
    CPA_HALF_WIDTH_S,
    LAST_S,
    closest_approach_s,
    ecef_acceleration,
    ekf_thrust,
    estimate_errors,
    radar_passes,
    run_filters,
)

DEFAULT_BATCH_RUNS = 50
"""Runs per batch: the per-step loop of the filters costs the same for 1 run or 50 (numpy call
overhead), the arrays ≈ 4 MB a run on the default scenario (≈ 0.2 GB a batch)."""
DEFAULT_CHUNK_RUNS = 500
"""Runs per TRAJEX initialisation chunk (its cost barely depends on the count)."""
MAX_RUNS = 1_000_000
STATISTICS = ("nis", "nees_pos", "nees")
SPREADS = ("pos_rms_m", "pos_sigma_m")


def run_seed(seed: int, i: int) -> int:
    """Run i's seed: child i of ``SeedSequence(seed)`` (what ``spawn`` gives as its i-th child),
    computed alone, so a batch derives its runs' seeds without the list of all."""
    child = np.random.SeedSequence(int(seed), spawn_key=(int(i),))
    return int(child.generate_state(1, dtype=np.uint32)[0])


def derive_seeds(seed: int, n_runs: int, start: int = 0) -> list[int]:
    """The seeds of runs ``start … start + n_runs − 1`` (NumPy SeedSequence spawning:
    independent streams, stable across versions and platforms)."""
    return [run_seed(seed, i) for i in range(start, start + int(n_runs))]


def init_source_states(sc: Scenario, fr, seeds: list[int], at_idx: list[int]):
    """The init source's state (ECEF r, v, a) for every run at each grid index in ``at_idx``:
    the chain's seeded burn-out state stepped by the 4th-order series (TRAJEX), batched over
    runs (the same algebra as :func:`ops_replay.core.extrapolation.trajex`: + − × ÷ and √ only,
    so a run's state is the same bits whatever the other runs of its chunk)."""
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


# --- the run-independent context -------------------------------------------------------------


@dataclass(frozen=True)
class Context:
    """What every run shares: the scenario, the lift-off frame, the truth, what the filters may
    know (the nominal trajectory and burn), the radar stations' tracks and look angles and each
    radar's time of closest approach. Computed once per campaign."""

    sc: Scenario
    fr: Any
    truth: Any
    nominal: Any
    thrust: Any
    tracks: list
    looks: list
    cpa_s: dict[str, float | None]
    heads: list[int]  # the grid index of each radar pass's first measurement


def campaign_context(sc: Scenario) -> Context:
    if sc.tracking is None:
        raise OutputError(f"{sc.path}: montecarlo needs a [tracking] table")
    fr = flight_geometry.liftoff_frame(sc)
    truth = flight_geometry.truth_trajectory(sc, fr)
    # what the filters may know, as in a single run: the nominal trajectory (model
    # compensation) and the nominal burn (the EKF's thrust model) — not the truth's dispersions
    nominal, flight = flight_geometry.nominal_trajectory(sc, fr)
    geometry = flight_geometry.station_geometry(sc, fr, truth)
    radars = set(sc.tracking.radars)
    keep = [i for i, t in enumerate(geometry.tracks) if t.id in radars]
    tracks = [geometry.tracks[i] for i in keep]
    looks = [geometry.looks[i] for i in keep]
    # the passes' times do not depend on the runs: one run's passes name them
    heads = [int(rp.idx[0]) for rp in radar_passes(sc, tracks, looks, n_runs=1, seeds=[0])]
    return Context(
        sc=sc,
        fr=fr,
        truth=truth,
        nominal=nominal,
        thrust=ekf_thrust(sc, flight),
        tracks=tracks,
        looks=looks,
        cpa_s={r: closest_approach_s(geometry.windows, r) for r in sc.tracking.radars},
        heads=heads,
    )


# --- mergeable sums ---------------------------------------------------------------------------


def _zeros() -> np.ndarray:
    return np.zeros(2)


@dataclass
class FilterSums:
    """One station × filter over a set of runs, as sums that add: ``pooled[name]`` is
    ``[Σ value, count]`` for each pooled figure (a fraction's count of True, a mean's sum, an
    RMS's sum of squares; the count of what was summed), ``per_step[name]`` is
    ``(Σ over runs, count)`` per step for each per-step series; plus the pass's
    run-independent description (``meta``) and the OR of the flags."""

    meta: dict[str, Any]
    pooled: dict[str, np.ndarray] = field(default_factory=dict)
    phase: dict[str, np.ndarray] | None = None  # after PS4 ignition, with a burn
    per_step: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    rejected: int = 0
    phase_rejected: int = 0
    has_truth: bool = False
    has_nees: bool = False
    runs: int = 0

    def add(self, other: FilterSums) -> None:
        """Merge ``other`` (runs disjoint from this one's) into this."""
        for k, v in other.pooled.items():
            self.pooled[k] = self.pooled[k] + v if k in self.pooled else v.copy()
        if other.phase is not None:
            if self.phase is None:
                self.phase = {k: v.copy() for k, v in other.phase.items()}
            else:
                for k, v in other.phase.items():
                    self.phase[k] = self.phase[k] + v
        for k, (s, n) in other.per_step.items():
            if k in self.per_step:
                s0, n0 = self.per_step[k]
                self.per_step[k] = (s0 + s, n0 + n)
            else:
                self.per_step[k] = (s.copy(), n.copy())
        self.rejected += other.rejected
        self.phase_rejected += other.phase_rejected
        self.has_truth |= other.has_truth
        self.has_nees |= other.has_nees
        self.runs += other.runs


def _sum_count(x: np.ndarray) -> np.ndarray:
    return np.array([float(np.sum(x)), float(x.size)])


def _nan_sum_count(x: np.ndarray) -> np.ndarray:
    ok = np.isfinite(x)
    return np.array([float(np.sum(x[ok])), float(ok.sum())])


def _per_step(values: np.ndarray, square: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(Σ over runs, count) per step of the finite entries of ``values`` (R, M) (squared)."""
    ok = np.isfinite(values)
    v = np.where(ok, values, 0.0)
    return (v * v if square else v).sum(axis=0), ok.sum(axis=0).astype(np.int64)


def filter_sums(sc: Scenario, rp, fp, err: dict, cpa_t_s: float | None) -> FilterSums:
    """The sums of one filter on one pass over a batch's runs: what
    :func:`ops_replay.pipeline.tracking.pooled_statistics` pools (the same selections) and the
    per-step series, in a form that merges (:meth:`FilterSums.add`)."""
    t = rp.t_s
    sel = (t >= t[1] + sc.tracking.pool_after_s) & fp.updated
    acc = fp.accepted & sel[None, :]
    inside = np.abs(err["aer_err"]) <= 3.0 * err["aer_sigma"]
    cpa_ok = (
        cpa_t_s is not None
        and cpa_t_s - CPA_HALF_WIDTH_S >= t[0]
        and cpa_t_s + CPA_HALF_WIDTH_S <= t[-1]
    )
    win = sel & (np.abs(t - cpa_t_s) <= CPA_HALF_WIDTH_S) if cpa_t_s is not None else None
    last = sel & (t >= t[-1] - LAST_S)
    sq = {k: err[k] ** 2 for k in ("pos_err", "vel_err", "los", "cross")}
    pooled = {
        "inside.range": _sum_count(inside[..., 0][:, sel]),
        "inside.az": _sum_count(inside[..., 1][:, sel]),
        "inside.el": _sum_count(inside[..., 2][:, sel]),
        "pos_rms_m": _sum_count(sq["pos_err"][:, sel]),
        "pos_rms_last10_m": _sum_count(sq["pos_err"][:, last]),
        "vel_rms_m_s": _sum_count(sq["vel_err"][:, sel]),
        "frac_vel_under_10": _sum_count((err["vel_err"] < 10.0)[:, sel]),
        "los_rms_m": _sum_count(sq["los"][:, sel]),
        "cross_rms_m": _sum_count(sq["cross"][:, sel]),
        "nis_mean": _sum_count(fp.nis[acc]),
        "nees_pos_mean": _nan_sum_count(err["nees_pos"][acc]),
        "nees_mean": _nan_sum_count(err["nees"][acc]),
    }
    if cpa_ok:
        pooled["pos_rms_cpa_m"] = _sum_count(sq["pos_err"][:, win])
    phase = None
    phase_rejected = 0
    if sc.burn is not None:
        ph = sel & (t >= sc.burn.ignition_s)
        if ph.any():
            pacc = fp.accepted & ph[None, :]
            phase = {
                "inside.range": _sum_count(inside[..., 0][:, ph]),
                "inside.az": _sum_count(inside[..., 1][:, ph]),
                "inside.el": _sum_count(inside[..., 2][:, ph]),
                "pos_rms_m": _sum_count(sq["pos_err"][:, ph]),
                "vel_rms_m_s": _sum_count(sq["vel_err"][:, ph]),
                "nis_mean": _sum_count(fp.nis[pacc]),
                "nees_pos_mean": _nan_sum_count(err["nees_pos"][pacc]),
            }
            phase_rejected = int((fp.rejected & ph[None, :]).sum())
    upd = fp.accepted & fp.updated[None, :]
    per_step = {
        "nis": _per_step(np.where(upd, fp.nis, np.nan)),
        "nees_pos": _per_step(np.where(upd, err["nees_pos"], np.nan)),
        "nees": _per_step(np.where(upd, err["nees"], np.nan)),
        "pos_rms_m": _per_step(np.where(upd, err["pos_err"], np.nan), square=True),
        "pos_sigma_m": _per_step(np.where(upd, err["pos_sigma"], np.nan), square=True),
    }
    meta = {
        "station": rp.station,
        "t_s": rp.t_s,
        "samples": int(rp.t_s.size),
        "t_first_s": float(t[0]),
        "t_last_s": float(t[-1]),
        "cpa_ok": bool(cpa_ok),
        "burn": sc.burn is not None,
        "phase_samples": int((sel & (t >= sc.burn.ignition_s)).sum()) if sc.burn else 0,
        "dof_state": int(fp.x_post.shape[-1]),
        "polar": fp.frame == "polar",
    }
    return FilterSums(
        meta=meta,
        pooled=pooled,
        phase=phase,
        per_step=per_step,
        rejected=int(fp.rejected.sum()),
        phase_rejected=phase_rejected,
        has_truth=bool(np.isfinite(err["pos_err"]).any()),
        has_nees=bool(np.isfinite(err["nees"]).any()),
        runs=int(fp.nis.shape[0]),
    )


def _mean(s: np.ndarray) -> float | None:
    return float(s[0] / s[1]) if s[1] else None


def _rms(s: np.ndarray) -> float | None:
    return float(math.sqrt(s[0] / s[1])) if s[1] else None


def pooled_figures(fs: FilterSums) -> dict:
    """The summary figures of one station × filter from its merged sums: the keys and the
    None rules of :func:`~ops_replay.pipeline.tracking.pooled_statistics`."""
    p, truth, m = fs.pooled, fs.has_truth, fs.meta

    def frac(key):
        return _mean(p[key]) if truth else None

    def rms(key):
        return _rms(p[key]) if truth else None

    def nan_mean(key, need_truth=True):
        s = p[key]
        if not p["nis_mean"][1] or (need_truth and not truth):  # no accepted update
            return None
        return float(s[0] / s[1]) if s[1] else float("nan")

    out = {
        "samples": m["samples"],
        "t_first_s": m["t_first_s"],
        "t_last_s": m["t_last_s"],
        "inside_3sigma": {c: frac(f"inside.{c}") for c in ("range", "az", "el")},
        "pos_rms_m": rms("pos_rms_m"),
        "pos_rms_cpa_m": rms("pos_rms_cpa_m") if m["cpa_ok"] else None,
        "pos_rms_last10_m": rms("pos_rms_last10_m"),
        "vel_rms_m_s": rms("vel_rms_m_s"),
        "frac_vel_under_10": frac("frac_vel_under_10"),
        "los_rms_m": rms("los_rms_m"),
        "cross_rms_m": rms("cross_rms_m"),
        "nis_mean": _mean(p["nis_mean"]),
        "nees_pos_mean": nan_mean("nees_pos_mean"),
        "nees_mean": _mean(p["nees_mean"]) if p["nis_mean"][1] else None,
        "nees_dof": None if m["polar"] else m["dof_state"],
        "rejected": fs.rejected,
        "rejected_per_run": float(fs.rejected / fs.runs),
    }
    if m["burn"]:  # as a run's: the key with a burn, None when no pooled sample follows ignition
        out["after_ignition"] = _phase_figures(fs) if fs.phase is not None else None
    return out


def _phase_figures(fs: FilterSums) -> dict:
    """The figures pooled from PS4 ignition on (``_phase_statistics`` of a run)."""
    ph, truth = fs.phase, fs.has_truth
    accepted = bool(ph["nis_mean"][1])
    nees = ph["nees_pos_mean"]
    return {
        "samples": fs.meta["phase_samples"],
        "inside_3sigma": {
            c: (_mean(ph[f"inside.{c}"]) if truth else None) for c in ("range", "az", "el")
        },
        "pos_rms_m": _rms(ph["pos_rms_m"]) if truth else None,
        "vel_rms_m_s": _rms(ph["vel_rms_m_s"]) if truth else None,
        "nis_mean": _mean(ph["nis_mean"]),
        "nees_pos_mean": (
            (float(nees[0] / nees[1]) if nees[1] else float("nan")) if accepted and truth else None
        ),
        "rejected": fs.phase_rejected,
    }


def per_step_consistency(total: np.ndarray, count: np.ndarray, dof: int, n_runs: int):
    """Per-step mean over runs of a χ²(dof) statistic (from its per-step sum and count) against
    the two-sided 95 % bounds of an N-run average; the fraction of steps inside them."""
    lo, hi = kalman.chi2_bounds(dof, n_runs, 0.95)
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


def _rms_per_step(total: np.ndarray, count: np.ndarray) -> np.ndarray:
    """√ of the per-step mean of the squares (NaN where no run contributes)."""
    return np.where(count > 0, np.sqrt(total / np.maximum(count, 1)), np.nan)


def finish(ctx_sc: Scenario, merged: dict[tuple[str, str], FilterSums], n_runs: int, info):
    """The products of N runs from their merged sums."""
    sc = ctx_sc
    pooled: dict = {}
    consistency = []
    for (station, name), fs in merged.items():
        stats = pooled_figures(fs)
        cons = {
            "nis": per_step_consistency(*fs.per_step["nis"], 3, n_runs),
            "nees_pos": per_step_consistency(*fs.per_step["nees_pos"], 3, n_runs),
        }
        if fs.has_nees:
            cons["nees"] = per_step_consistency(*fs.per_step["nees"], fs.meta["dof_state"], n_runs)
        stats["consistency"] = {
            k: {"dof": c.dof, "bounds": [c.lower, c.upper], "frac_inside": c.frac_inside}
            for k, c in cons.items()
        }
        pooled.setdefault(station, {})[name] = stats
        spread = {k: _rms_per_step(*fs.per_step[k]) for k in SPREADS}
        consistency.append(FilterConsistency(station, name, fs.meta["t_s"], cons, spread))
    summary = {
        "scenario": sc.name,
        "scenario_sha256": sc.sha256,
        "seed": sc.seed,
        "runs": n_runs,
        "seeds": derive_seeds(sc.seed, n_runs),
        "filters": pooled,
    }
    return MonteCarloProducts(
        info, n_runs, tuple(consistency), MonteCarloSummary.model_validate(summary)
    )


# --- the units of work ------------------------------------------------------------------------


def init_chunk(ctx: Context, start: int, stop: int) -> dict:
    """The filters' initial source states of runs ``start … stop − 1`` at each pass's head."""
    seeds = derive_seeds(ctx.sc.seed, stop - start, start)
    return init_source_states(ctx.sc, ctx.fr, seeds, ctx.heads)


def run_batch(ctx: Context, init: dict, chunk_start: int, start: int, stop: int) -> dict:
    """Runs ``start … stop − 1``: their measurements, every filter on every pass (one filter at
    a time, so only one filter's arrays are held), and their sums per station × filter.

    The filters run on an even number of runs: an odd batch is padded with a copy of its last
    run, computed and dropped. A run's numbers then do not depend on the batch it falls in, bit
    for bit: the batched filters multiply the stacked rows of all runs in one BLAS GEMM, whose
    kernel treats a lone last row (an odd count of 9-row runs) in another order of operations
    than the pairs before it (measured with this machine's OpenBLAS: only the last run of an odd
    batch differs, by ≈ 1e-9 relative in the full-state NEES of lkf_ca)."""
    sc = ctx.sc
    seeds = derive_seeds(sc.seed, stop - start, start)
    n = len(seeds)
    pad = n % 2
    rows = slice(start - chunk_start, stop - chunk_start)
    out = {}
    for rp in radar_passes(sc, ctx.tracks, ctx.looks, n_runs=n, seeds=seeds):
        src = tuple(a[rows] for a in init[int(rp.idx[0])])
        if pad:
            rp = replace(rp, z=np.concatenate([rp.z, rp.z[-1:]]))
            src = tuple(np.concatenate([a, a[-1:]]) for a in src)
        for name in sc.tracking.filters:
            res = run_filters(
                sc, ctx.fr, rp, ctx.nominal, src, [name], use_filterpy=False, thrust=ctx.thrust
            )
            fp = res[name]
            err = estimate_errors(
                name, fp, rp, ctx.fr, ctx.truth, res.get("ekf_geometry") if name == "ekf" else None
            )
            if pad:
                fp, err = _first_runs(fp, n), {k: v[:n] for k, v in err.items()}
            out[(rp.station, name)] = filter_sums(sc, rp, fp, err, ctx.cpa_s[rp.station])
            del res, fp, err
    return out


def _first_runs(fp, n: int):
    """A filter pass cut to its first ``n`` runs (the per-run arrays: (R, M, …))."""
    cut = {
        f.name: getattr(fp, f.name)[:n]
        for f in fields(fp)
        if isinstance(getattr(fp, f.name), np.ndarray) and getattr(fp, f.name).ndim >= 2
    }
    return replace(fp, **cut)


def partition(n: int, size: int) -> list[tuple[int, int]]:
    """``[0, n)`` cut into consecutive ranges of ``size`` (the last one shorter)."""
    return [(a, min(a + size, n)) for a in range(0, n, size)]


def run_campaign(
    sc: Scenario,
    n_runs: int,
    engine=None,
    batch_runs: int = DEFAULT_BATCH_RUNS,
    chunk_runs: int = DEFAULT_CHUNK_RUNS,
    progress: Callable[[int], None] | None = None,
    ctx: Context | None = None,
) -> MonteCarloProducts:
    """N runs on ``engine`` (default: serial, here) in batches merged in order; ``progress(k)``
    after each batch of k runs merged."""
    from .engine import SerialEngine

    engine = engine or SerialEngine()
    ctx = ctx or campaign_context(sc)
    batch_runs = max(1, int(batch_runs))
    chunk_runs = max(batch_runs, int(chunk_runs) // batch_runs * batch_runs)
    batches = partition(n_runs, batch_runs)
    shared = engine.share(ctx)
    window = 2 * max(engine.workers, 1) + 1
    chunks: dict[int, Any] = {}
    pending: dict[Any, int] = {}  # handle → batch index
    finished: dict[int, dict] = {}
    merged: dict[tuple[str, str], FilterSums] = {}
    next_merge = 0

    def what(handle) -> str:
        a, b = batches[pending[handle]]
        return f"runs {a}-{b - 1}"

    def collect(handles) -> None:
        nonlocal next_merge
        for h in handles:
            i = pending.pop(h)
            a, b = batches[i]
            finished[i] = engine.result(h, f"batch {i + 1} of {len(batches)} (runs {a}-{b - 1})")
            engine.release(h)
        while next_merge in finished:
            part = finished.pop(next_merge)
            for key, fs in part.items():
                if key in merged:
                    merged[key].add(fs)
                else:
                    merged[key] = fs
            a, b = batches[next_merge]
            next_merge += 1
            if progress is not None:
                progress(b - a)

    for i, (a, b) in enumerate(batches):
        c = a // chunk_runs
        if c not in chunks:
            c0 = c * chunk_runs
            chunks[c] = engine.submit(
                init_chunk, shared, c0, min(c0 + chunk_runs, n_runs), label="init"
            )
            for old in [k for k in chunks if k < c]:  # its batches are all submitted
                engine.release(chunks.pop(old))
        h = engine.submit(run_batch, shared, chunks[c], c * chunk_runs, a, b, label="batch")
        pending[h] = i
        while len(pending) >= window or (len(finished) > window and pending):
            collect(engine.wait_any(list(pending), what))
        collect([h for h in list(pending) if _done(h)])
    while pending:
        collect(engine.wait_any(list(pending), what))
    for h in chunks.values():
        engine.release(h)
    if next_merge != len(batches):  # every batch is merged or the campaign failed above
        raise RuntimeError(f"merged {next_merge} of {len(batches)} batches")
    total = sum(fs.runs for fs in merged.values()) // max(len(merged), 1)
    if total != n_runs:
        raise RuntimeError(f"the merged sums hold {total} runs, not {n_runs}")
    return finish(sc, merged, n_runs, run_info(sc, ctx.fr.liftoff_utc_ns))


def _done(handle) -> bool:
    done = getattr(handle, "done", None)
    return bool(done()) if callable(done) else True


def run_montecarlo(
    sc: Scenario, n_runs: int, progress=None, engine=None, batch_runs: int = DEFAULT_BATCH_RUNS
) -> MonteCarloProducts:
    """Pooled figures per station × filter (the same keys as a run's ``filters``) in the
    summary, and the per-step consistency series (for the recording); ``progress(label)``
    once per batch merged."""
    tick = progress or (lambda _label: None)
    return run_campaign(
        sc, n_runs, engine=engine, batch_runs=batch_runs, progress=lambda k: tick("runs")
    )


def execute(
    sc: Scenario,
    out_dir: Path,
    runs: int = 100,
    quiet: bool = False,
    check: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    batch_runs: int | None = None,
) -> int:
    from ..report.montecarlo import print_summary
    from ..report.progress import progress_bar, say
    from ..sinks.atomic import atomic_group, check_output_folder, check_output_path
    from ..sinks.json_file import write_montecarlo
    from ..sinks.rerun.montecarlo import write_recording
    from . import numeric_failures
    from .engine import open_engine

    if not 1 <= runs <= MAX_RUNS:
        raise ScenarioError(f"--runs: expected 1 to {MAX_RUNS:,} runs (got {runs:,})")
    if sc.tracking is None:
        raise OutputError(f"{sc.path}: montecarlo needs a [tracking] table")
    if check:
        require_bound_names(sc, ("expect_montecarlo",))
    out_dir = Path(out_dir)
    rrd_path = out_dir / f"{sc.name}_montecarlo.rrd"
    check_output_path(rrd_path)  # a symlink there: one line, exit 2, before any work
    check_output_folder(out_dir / sc.name)
    ctx = campaign_context(sc)
    with open_engine(workers, scheduler, say=None if quiet else say) as engine:
        with progress_bar(runs, quiet=quiet, unit="runs") as advance, numeric_failures(sc):
            products = run_campaign(
                sc,
                runs,
                engine=engine,
                batch_runs=batch_runs or DEFAULT_BATCH_RUNS,
                progress=lambda k: advance("runs", k),
                ctx=ctx,
            )
    bad = non_finite_keys(products.summary)
    if bad:  # nothing is written: a NaN or inf would pass for a result (as in run_study)
        more = f" (+{len(bad) - 1} more)" if len(bad) > 1 else ""
        raise ScenarioError(
            f"{sc.path}: the Monte Carlo gave a non-finite number for {bad[0]}{more} in "
            "montecarlo.json; nothing was written (an input outside what the models hold?)"
        )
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
