"""Entity paths of every recording: the one place they are spelled.

The loggers and the blueprints of :mod:`ops_replay.sinks.rerun` build their paths with these
constants and functions, and blueprint contents with :func:`relative` / :func:`include`, so a
view cannot drift from the data it shows. Other code and the tests rely on the paths: keep
them, add freely. A study's recording uses its own subset; ``/world``, ``/map`` and
``/notes`` are shared roots.

Coast (``pslv_coast``; the 3-D world is ECEF in metres)::

    /world/earth                                   static Ellipsoids3D (WGS-84)
    /world/stations/{ID}                           Points3D, label = name (static unless it moves)
    /world/truth/track                             static LineStrips3D
    /world/truth/vehicle                           Points3D, one row per truth sample
    /world/extrapolation/{chain}/{model}/track     static LineStrips3D
    /map/ground_track                              static GeoLineStrings (split at ±180°)
    /map/coastlines                                static GeoLineStrings: Natural Earth 1:110m
    /map/stations/{ID}                             GeoPoints (static unless it moves)
    /map/vehicle                                   GeoPoints, one row per truth sample
    /series/altitude_km, /series/inertial_speed_m_s          Scalars
    /series/extrapolation_error_m/{chain}/{model}            Scalars
    /series/look_angles/{ID}/el_deg|range_rate_m_s|az_deg|range_km   Scalars
    /series/pointing_error_deg/{ID}/{chain}/{model}          Scalars
    /visibility/{ID}                               StateChange "in view"/"out of view"
    /events                                        TextLog
    /__properties/scenario                         scenario name, hash, seed (recording property)

Radar tracking in the coast recording (``{S}`` a radar station, ``{F}`` a filter)::

    /tracking/{S}/measurements/range_km|az_deg|el_deg|rejected|single_look_cross_m
    /tracking/{S}/{F}/error/{x}, {x}_plus3sigma, {x}_minus3sigma   x: range_m, az_mrad, el_mrad
    /tracking/{S}/{F}/error/pos_m, pos_m_3sigma, vel_m_s, vel_m_s_3sigma, los_m, cross_m
    /tracking/{S}/{F}/consistency/{x}, {x}_lower95, {x}_upper95    x: nis, nees_pos, nees
    /tracking/{S}/{F}/residual/east_m|north_m|up_m   (lkf_ca) or range_m|az_mrad|el_mrad
    /world/tracking/{S}/{F}/track, /world/tracking/{S}/frame, .../frame/{F}/ellipsoid
    /pointing_source/{ID}/{chain}, /series/pointing_err_mrad/{ID}/{chain}
    /covariance/{S}                                static TransformAxes3D: the truth, ENU axes
    /covariance/{S}/{F}/ellipsoid_3sigma, .../estimate       about the truth, ENU metres
    /covariance/{S}/{F}/at_cpa/ellipsoid_3sigma, .../at_cpa/estimate   static, at closest approach

ESSCAN (``kalpana1_window``): ``/cases/{label}/…``, ``/world/earth``, ``/world/{label}/…``,
``/year/…``, ``/notes``. PSLV launch window (``pslv_window``): ``/map/…``, ``/heatmap/{event}``,
``/days/…``, ``/world/…``, ``/notes`` (its map also ``/map/coastlines`` and
``/map/ships/{ship}/box``, the ocean box). Monte Carlo:
``/montecarlo/{S}/{F}/{nis|nees_pos|nees|pos_rms_m}``.
Each study's module docstring says what each entity holds.
"""

from __future__ import annotations

# --- shared roots and blueprint expressions ---------------------------------------------------

WORLD = "/world"
EARTH = "/world/earth"
MAP = "/map"
COASTLINES = "/map/coastlines"
"""Offline map background: Natural Earth 1:110m coastlines (:mod:`.coastlines`)."""
NOTES = "/notes"

SCENARIO_PROPERTY = "scenario"
SCENARIO_PROPERTY_ENTITY = f"/__properties/{SCENARIO_PROPERTY}"
PROPERTIES_PREFIX = "/__properties"

SUBTREE = "+ $origin/**"
"""Blueprint contents: everything under the view's origin."""


def relative(origin: str, path: str) -> str:
    """Blueprint contents ``"+ $origin/…"`` of ``path``, which lies under ``origin``."""
    if not path.startswith(origin + "/"):
        raise ValueError(f"{path} is not under {origin}")
    return f"+ $origin/{path[len(origin) + 1 :]}"


def include(path: str) -> str:
    """Blueprint contents ``"+ {path}"`` (absolute)."""
    return f"+ {path}"


def include_subtree(path: str) -> str:
    """Blueprint contents ``"+ {path}/**"``: the entity and everything under it."""
    return f"+ {path}/**"


def _join(base: str, leaf: str | None) -> str:
    return base if leaf is None else f"{base}/{leaf}"


# Leaves named by quantity and unit, shared by the studies that use them.
ALT_KM = "alt_km"
AZ_DEG = "az_deg"
EL_DEG = "el_deg"
RANGE_KM = "range_km"
RANGE_RATE_M_S = "range_rate_m_s"
RANGE_M = "range_m"
AZ_MRAD = "az_mrad"
EL_MRAD = "el_mrad"

# --- coast ------------------------------------------------------------------------------------

TRUTH_TRACK = "/world/truth/track"
TRUTH_VEHICLE = "/world/truth/vehicle"
GROUND_TRACK = "/map/ground_track"
MAP_VEHICLE = "/map/vehicle"
ALTITUDE = "/series/altitude_km"
INERTIAL_SPEED = "/series/inertial_speed_m_s"
EXTRAPOLATION_ERRORS = "/series/extrapolation_error_m"
LOOK_ANGLES = "/series/look_angles"
POINTING_ERRORS = "/series/pointing_error_deg"
VISIBILITY = "/visibility"
EVENTS = "/events"


def world_station(station: str) -> str:
    return f"/world/stations/{station}"


def map_station(station: str) -> str:
    return f"/map/stations/{station}"


def extrapolation_track(chain: str, model: str) -> str:
    return f"/world/extrapolation/{chain}/{model}/track"


def extrapolation_error(chain: str, model: str) -> str:
    return f"{EXTRAPOLATION_ERRORS}/{chain}/{model}"


def look_angle(station: str, leaf: str | None = None) -> str:
    """``/series/look_angles/{station}[/{leaf}]``, leaf one of EL_DEG, RANGE_RATE_M_S, AZ_DEG,
    RANGE_KM."""
    return _join(f"{LOOK_ANGLES}/{station}", leaf)


def pointing_error(station: str, chain: str, model: str) -> str:
    return f"{POINTING_ERRORS}/{station}/{chain}/{model}"


def visibility(station: str) -> str:
    return f"{VISIBILITY}/{station}"


# --- radar tracking (the coast recording) ------------------------------------------------------

POINTING_SOURCES = "/pointing_source"
RADAR_POINTING_ERRORS = "/series/pointing_err_mrad"

# measurements/{leaf}: RANGE_KM, AZ_DEG, EL_DEG and these
REJECTED = "rejected"
SINGLE_LOOK_CROSS_M = "single_look_cross_m"
# error/{leaf}: RANGE_M, AZ_MRAD, EL_MRAD and these
POS_M = "pos_m"
VEL_M_S = "vel_m_s"
LOS_M = "los_m"
CROSS_M = "cross_m"
# consistency/{leaf}
NIS = "nis"
NEES_POS = "nees_pos"
NEES = "nees"
# residual/{leaf}: lkf_ca's innovation in ENU metres, the other filters' in R, Az, El
RESIDUALS_ENU = ("east_m", "north_m", "up_m")
RESIDUALS_AER = (RANGE_M, AZ_MRAD, EL_MRAD)
# companions of a value ``{leaf}``: ``{leaf}{suffix}``
PLUS_3SIGMA = "_plus3sigma"
MINUS_3SIGMA = "_minus3sigma"
THREE_SIGMA = "_3sigma"
LOWER_95 = "_lower95"
UPPER_95 = "_upper95"


def tracking(station: str) -> str:
    return f"/tracking/{station}"


def measurements(station: str, leaf: str | None = None) -> str:
    return _join(f"/tracking/{station}/measurements", leaf)


def filter_root(station: str, filter_name: str) -> str:
    return f"/tracking/{station}/{filter_name}"


def filter_error(station: str, filter_name: str, leaf: str | None = None) -> str:
    return _join(f"{filter_root(station, filter_name)}/error", leaf)


def consistency(station: str, filter_name: str, leaf: str | None = None) -> str:
    return _join(f"{filter_root(station, filter_name)}/consistency", leaf)


def residual(station: str, filter_name: str, leaf: str | None = None) -> str:
    return _join(f"{filter_root(station, filter_name)}/residual", leaf)


def estimated_track(station: str, filter_name: str) -> str:
    return f"/world/tracking/{station}/{filter_name}/track"


def station_frame(station: str) -> str:
    """The station's ENU frame in the ECEF world."""
    return f"/world/tracking/{station}/frame"


def ellipsoid(station: str, filter_name: str) -> str:
    """A filter's 3σ position ellipsoid, in the station's frame."""
    return f"{station_frame(station)}/{filter_name}/ellipsoid"


COVARIANCE = "/covariance"
ELLIPSOID_3SIGMA = "ellipsoid_3sigma"
ESTIMATE = "estimate"
AT_CPA = "at_cpa"


def covariance(station: str, filter_name: str | None = None, leaf: str | None = None) -> str:
    """``/covariance/{S}[/{F}[/{leaf}]]``: a filter's 3σ position ellipsoid (ELLIPSOID_3SIGMA)
    about its estimate (ESTIMATE), both relative to the truth in the station's ENU axes;
    ``AT_CPA/…`` the same, static, at closest approach."""
    base = f"{COVARIANCE}/{station}"
    return base if filter_name is None else _join(f"{base}/{filter_name}", leaf)


def pointing_source(station: str, chain: str) -> str:
    return f"{POINTING_SOURCES}/{station}/{chain}"


def radar_pointing_error(station: str, chain: str) -> str:
    return f"{RADAR_POINTING_ERRORS}/{station}/{chain}"


# --- ESSCAN (KALPANA-1) ------------------------------------------------------------------------

YEAR = "/year"
OPEN_UTC_H = "/year/open_utc_h"
CLOSE_UTC_H = "/year/close_utc_h"
SUN_ANGLE = "/year/sun_angle_deg"
ECLIPSE_MIN = "/year/eclipse_min"
ES_START_MIN = "/year/es_start_min"
DV_PENALTY = "/year/dv_penalty_m_s"
PROP_PENALTY = "/year/prop_penalty_kg"
DV_PENALTY_BY_MODEL = "/year/dv_penalty_by_model"
NODE_ROTATION = "/year/node_rotation_deg"
CROSSING_FROM_APOGEE = "/year/crossing_from_apogee_deg"
YEAR_PICTURE = "/year/picture"
ES_START_GRID = "/year/es_start_min_grid"
YEAR_CHARTS = "/year/charts"
YEAR_PICTURE_AXES = "/year/picture_axes"
YEAR_PICTURE_KEY = "/year/picture_key"

# /cases/{label}/{leaf}: ALT_KM and these
CHORD_DEG = "chord_deg"
BETA_PLUS_XI_DEG = "beta_plus_xi_deg"
FOV_LIMIT_DEG = "fov_limit_deg"
CASE_VISIBILITY = "visibility"
CASE_ECLIPSE = "eclipse"
AMF = "amf"
# /cases/{label}/amf/{leaf}
ES_ROLL_DEG = "es_roll_deg"
ES_PITCH_DEG = "es_pitch_deg"
DSS_YAW_DEG = "dss_yaw_deg"
DSS_PITCH_DEG = "dss_pitch_deg"
# /world/{label}/{leaf}
ORBIT = "orbit"
SPACECRAFT = "spacecraft"
SUN_DIRECTION = "sun_direction"
BODY_AXES = "body_axes"


def case(label: str, leaf: str | None = None) -> str:
    return _join(f"/cases/{label}", leaf)


def amf(label: str, leaf: str | None = None) -> str:
    return _join(case(label, AMF), leaf)


def case_world(label: str, leaf: str | None = None) -> str:
    return _join(f"{WORLD}/{label}", leaf)


def year_edge(series: str, edge: str) -> str:
    """``{series}/{edge}`` for SUN_ANGLE, ECLIPSE_MIN, ES_START_MIN (edge "open"/"close")."""
    return f"{series}/{edge}"


def per_inclination(series: str, tag: str) -> str:
    """``{series}/{tag}`` for DV_PENALTY, PROP_PENALTY, CROSSING_FROM_APOGEE (tag e.g. "1_5")."""
    return f"{series}/{tag}"


def paper_favourable(tag: str) -> str:
    return f"{DV_PENALTY}/paper_favourable_{tag}"


def dv_penalty_by_model(model: str, tag: str) -> str:
    return f"{DV_PENALTY_BY_MODEL}/{model}/{tag}"


def year_chart(name: str) -> str:
    """A static 2-D chart of the year (:func:`ops_replay.sinks.rerun.review.log_chart`)."""
    return f"{YEAR_CHARTS}/{name}"


# --- PSLV-C25 launch window --------------------------------------------------------------------

DAYS = "/days"
HEATMAP = "/heatmap"
WINDOW_VEHICLE = "/world/vehicle"
THRUST = "/world/thrust"

# /days/{leaf}
REQUIRED_AOP_DEG = "required_aop_deg"
CUTOFF_ARGP_DEG = "cutoff_argp_deg"
T_IGNITION_S = "t_ignition_s"
T_CUTOFF_S = "t_cutoff_s"
T_SEPARATION_S = "t_separation_s"
COAST_S = "coast_s"
CUTOFF_PERIGEE_HEIGHT_KM = "cutoff_perigee_height_km"
CUTOFF_INCLINATION_DEG = "cutoff_inclination_deg"
CUTOFF_RAAN_DEG = "cutoff_raan_deg"
# /days/ships/{ship}/{event}/{leaf}: EL_DEG, RANGE_KM and these
MARGIN_BEFORE_S = "margin_before_s"
MARGIN_AFTER_S = "margin_after_s"


def day_ground_track(date: str) -> str:
    return f"{GROUND_TRACK}/{date}"


def event_points(event: str) -> str:
    """Every day's point of ``event`` (static)."""
    return f"{MAP}/{event}_points"


def event_point_today(event: str) -> str:
    """The point of ``event`` on the launch_day timeline."""
    return f"{event_points(event)}/today"


def ship(name: str) -> str:
    return f"{MAP}/ships/{name}"


def ship_track(name: str) -> str:
    return f"{ship(name)}/track"


def ship_box(name: str) -> str:
    """The ocean box the ship may sit in (closed GeoLineStrings)."""
    return f"{ship(name)}/box"


def ship_coverage(name: str, event: str) -> str:
    return f"{ship(name)}/coverage_{event}"


def heatmap(event: str) -> str:
    return f"{HEATMAP}/{event}"


def heatmap_values(event: str) -> str:
    return f"{heatmap(event)}/worst_el_deg"


def heatmap_axes(event: str) -> str:
    """Axes and tick labels beside the heat map (:func:`~.review.image_axes`)."""
    return f"{heatmap(event)}/axes"


def heatmap_key(event: str) -> str:
    """The heat map's colour key (:func:`~.review.colour_bar`)."""
    return f"{heatmap(event)}/key"


def day_series(leaf: str) -> str:
    return f"{DAYS}/{leaf}"


def ship_day(name: str, event: str, leaf: str | None = None) -> str:
    return _join(f"{DAYS}/ships/{name}/{event}", leaf)


def burn(date: str) -> str:
    return f"{WORLD}/burns/{date}"


# --- Monte Carlo -------------------------------------------------------------------------------


MONTECARLO = "/montecarlo"
POS_RMS_M = "pos_rms_m"


def montecarlo(station: str, filter_name: str, stat: str | None = None) -> str:
    """Per-step mean of ``stat`` (NIS, NEES_POS, NEES) over the runs, with its bounds; or
    (POS_RMS_M) the RMS position error over the runs with the filter's √(mean tr P_pos)."""
    return _join(f"{MONTECARLO}/{station}/{filter_name}", stat)


# --- Sweeps (issue #15) ------------------------------------------------------------------------


SWEEP = "/sweep"


def sweep_over(key_slug: str) -> str:
    """The swept values of one key, per combination."""
    return f"{SWEEP}/over/{key_slug}"


def sweep_figures(group_slug: str) -> str:
    """One group of key figures, per combination."""
    return f"{SWEEP}/figures/{group_slug}"


SWEEP_TABLE = f"{SWEEP}/table"


# --- Orbit tracking (issue #14) ----------------------------------------------------------------


ORBIT = "/orbit"
ORBIT_TRAJECTORY = f"{ORBIT}/trajectory"
ORBIT_EARTH = f"{ORBIT}/earth"
ORBIT_SATELLITE = f"{ORBIT}/satellite"
ORBIT_SUMMARY = "/summary"
ORBIT_PASSES = "/passes"
ORBIT_NIS = "/nis"
ORBIT_RESIDUALS = "/residuals"
ORBIT_BIASES = "/biases"


def orbit_station(station: str) -> str:
    return f"{ORBIT}/stations/{station}"


def orbit_passes(station: str) -> str:
    return f"{ORBIT_PASSES}/{station}"


def orbit_nis(label: str, leaf: str | None = None) -> str:
    """NIS of one measurement kind (``leaf``: nis, upper, lower)."""
    return _join(f"{ORBIT_NIS}/{label}", leaf)


def orbit_residuals(station: str, kind: str) -> str:
    return f"{ORBIT_RESIDUALS}/{station}/{kind}"


def orbit_bias(station: str, kind: str, leaf: str | None = None) -> str:
    """A station's bias estimate of one kind (``leaf``: estimate, plus3sigma, minus3sigma;
    reference: the scenario's reference solution, range only)."""
    return _join(f"{ORBIT_BIASES}/{station}/{kind}", leaf)
