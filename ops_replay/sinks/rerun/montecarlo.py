"""The Monte Carlo's recording: :class:`~ops_replay.products.montecarlo.MonteCarloProducts` to
``<out>/<name>_montecarlo.rrd``, with its default blueprint.

Stream as every recording (:mod:`.stream`), its id qualified by ``"montecarlo"`` and the number
of runs (a Monte Carlo of N runs is not the run of the scenario's seed), its application id
``ops-replay-<scenario>-montecarlo`` (a blueprint of its own). Entities (:mod:`.paths`), all on
``flight_time`` with a static legend:

- ``/montecarlo/{S}/{F}/{nis|nees_pos|nees}``: three scalars per step — the mean over the
  runs, the lower and the upper 95 % bound of an N-run average [BLK §5.4.2];
- ``/montecarlo/{S}/{F}/pos_rms_m``: two scalars per step — the RMS over the runs of
  |position error| and the filter's own √(mean tr P_pos) (when the products carry them).

Blueprint: one tab per station; in it one column per filter (its colour,
:data:`~.style.FILTER_COLORS`, everywhere), a view per statistic over the station's whole
pass, paused at the pass's first step (the landing time).

``flight_time`` here takes the products' float seconds as Rerun converts them (truncated to the
nanosecond), where the single-run recordings round: 1 ns apart at most.
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ...products.montecarlo import FilterConsistency, MonteCarloProducts
from . import paths, review, style
from .stream import FLIGHT_TIME, new_stream, recording_writer

__all__ = ["STATISTICS", "STAT_TITLES", "blueprint", "send_all", "write_recording"]

STATISTICS = (paths.NIS, paths.NEES_POS, paths.NEES)
STAT_TITLES = {
    paths.NIS: "NIS",
    paths.NEES_POS: "position NEES",
    paths.NEES: "full-state NEES",
}
_SPREAD_KEYS = ("pos_rms_m", "pos_sigma_m")


def _colors(filter_name: str) -> list[style.Rgb]:
    c = style.FILTER_COLORS.get(filter_name, style.FALLBACK_COLORS[0])
    return [c, style.lighter(c), style.lighter(c)]


def send_all(rec: rr.RecordingStream, p: MonteCarloProducts) -> None:
    for fc in p.consistency:
        t = fc.t_s
        colors = _colors(fc.filter)
        for stat in STATISTICS:
            if stat not in fc.stats:
                continue
            c = fc.stats[stat]
            vals = np.stack([c.mean, np.full_like(t, c.lower), np.full_like(t, c.upper)], -1)
            entity = paths.montecarlo(fc.station, fc.filter, stat)
            rec.log(
                entity,
                rr.SeriesLines(
                    names=[f"mean {stat} ({p.runs} runs)", "95% lower", "95% upper"],
                    colors=colors,
                ),
                static=True,
            )
            rec.send_columns(
                entity,
                indexes=[rr.TimeColumn(FLIGHT_TIME, duration=t)],
                columns=rr.Scalars.columns(scalars=vals),
            )
        if all(k in fc.spread for k in _SPREAD_KEYS):
            entity = paths.montecarlo(fc.station, fc.filter, paths.POS_RMS_M)
            rec.log(
                entity,
                rr.SeriesLines(
                    names=[f"RMS |position error| ({p.runs} runs)", "√(mean tr P_pos)"],
                    colors=colors[:2],
                ),
                static=True,
            )
            rec.send_columns(
                entity,
                indexes=[rr.TimeColumn(FLIGHT_TIME, duration=t)],
                columns=rr.Scalars.columns(
                    scalars=np.stack([fc.spread[k] for k in _SPREAD_KEYS], -1)
                ),
            )


# --- blueprint -----------------------------------------------------------------------------


def _view(fc: FilterConsistency, leaf: str, title: str, ys: list[np.ndarray]) -> rrb.View:
    t_range = (float(fc.t_s[0]), float(fc.t_s[-1]))
    corner = review.quiet_corner([fc.t_s] * len(ys), ys, t_range)
    return rrb.TimeSeriesView(
        origin=paths.montecarlo(fc.station, fc.filter, leaf),
        name=title,
        axis_x=review.duration_axis(*t_range),
        plot_legend=review.legend(corner),
    )


def filter_views(fc: FilterConsistency, runs: int) -> list[rrb.View]:
    """One filter at one station: each statistic's mean against its χ² bounds, then the RMS
    position error against the filter's own σ; titles that stand without the legend."""
    label = style.filter_label(fc.filter)
    views = []
    for stat in STATISTICS:
        if stat not in fc.stats:
            continue
        c = fc.stats[stat]
        views.append(
            _view(
                fc,
                stat,
                f"{label}: {STAT_TITLES[stat]}, mean of {runs} runs; light: 95 % χ²({c.dof}) "
                f"bounds [{c.lower:.2f}, {c.upper:.2f}]",
                [c.mean, np.full_like(fc.t_s, c.lower), np.full_like(fc.t_s, c.upper)],
            )
        )
    if all(k in fc.spread for k in _SPREAD_KEYS):
        views.append(
            _view(
                fc,
                paths.POS_RMS_M,
                f"{label}: RMS position error over {runs} runs; light: filter's √(mean tr P) (m)",
                [fc.spread[k] for k in _SPREAD_KEYS],
            )
        )
    return views


def blueprint(p: MonteCarloProducts) -> rrb.Blueprint:
    """A tab per station, a column per filter; paused at the first step on ``flight_time``."""
    stations: dict[str, list[FilterConsistency]] = {}
    for fc in p.consistency:
        stations.setdefault(fc.station, []).append(fc)
    tabs = [
        rrb.Horizontal(
            *(
                rrb.Vertical(*filter_views(fc, p.runs), name=style.filter_label(fc.filter))
                for fc in fcs
            ),
            name=f"{station}: per step over {p.runs} runs",
        )
        for station, fcs in stations.items()
    ]
    return rrb.Blueprint(
        rrb.Tabs(*tabs, active_tab=0),
        rrb.TimePanel(timeline=FLIGHT_TIME, state="collapsed", play_state="paused"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


write_recording = recording_writer(
    send_all,
    blueprint,
    lambda p: new_stream(p.info, "montecarlo", p.runs),
)
"""Write the products to ``rrd_path`` (blueprint embedded) and return the path."""
