"""Small hand-written summaries (as the pipeline builds them: plain dicts, keys in the JSON's
order) for the summary-model tests: one station, one or two filters, one of each row.

The figures are arbitrary but typed as the pipeline writes them (floats where it writes floats,
ints where it writes ints); each builder's options add or leave out the optional sections.
"""

from __future__ import annotations

from typing import Any


def inside(value: float | None = 0.99) -> dict[str, Any]:
    return {"range": value, "az": value, "el": 1.0 if value is not None else None}


def phase_figures() -> dict[str, Any]:
    return {
        "samples": 120,
        "inside_3sigma": inside(0.98),
        "pos_rms_m": 41.5,
        "vel_rms_m_s": 2.25,
        "nis_mean": 3.1,
        "nees_pos_mean": 2.9,
        "rejected": 0,
    }


_ABSENT = object()


def filter_figures(*, polar: bool = False, after_ignition: Any = _ABSENT) -> dict[str, Any]:
    """One filter's figures; ``after_ignition`` left out unless given (a dict or None)."""
    out: dict[str, Any] = {
        "samples": 3595,
        "t_first_s": 1522.2,
        "t_last_s": 1881.6,
        "inside_3sigma": inside(),
        "pos_rms_m": 35.5,
        "pos_rms_cpa_m": None,
        "pos_rms_last10_m": 11.7,
        "vel_rms_m_s": 1.85,
        "frac_vel_under_10": 1.0,
        "los_rms_m": 0.93,
        "cross_rms_m": 35.5,
        "nis_mean": 2.93,
        "nees_pos_mean": 2.1,
        "nees_mean": None if polar else 3.77,
        "nees_dof": None if polar else 6,
        "rejected": 3,
        "rejected_per_run": 3.0,
    }
    if after_ignition is not _ABSENT:
        out["after_ignition"] = after_ignition
    return out


def window(station: str = "SHIP_FIJI") -> dict[str, Any]:
    return {
        "station": station,
        "aos_s": 1479.8873204841045,
        "los_s": 1924.1323284848584,
        "aos_truncated": False,
        "los_truncated": False,
        "max_el_deg": 53.337614664636455,
        "t_max_el_s": 1701.57639320225,
        "min_range_m": 250421.6599001717,
        "t_min_range_s": 1701.5541042070724,
    }


def elements(frame: str | None = None) -> dict[str, Any]:
    out: dict[str, Any] = {
        "perigee_height_km": 201.04852023392635,
        "apogee_height_km": 215.96734353750387,
        "inclination_deg": 19.194830094376535,
        "raan_deg": 125.96052722036623,
        "argp_deg": 254.588856146288,
    }
    if frame is not None:
        out["frame"] = frame
    return out


def coast_summary(
    *,
    truth: bool = True,
    burn: bool = False,
    tracking: bool = True,
    priority: bool = True,
    outputs: bool = True,
    replay: bool = False,
) -> dict[str, Any]:
    """A pslv_coast summary.json; each flag adds (or leaves out) what the pipeline adds."""
    ext = {
        "chain": "ins",
        "model": "j2",
        "start_position_error_m": 398.3571787775622,
        "start_velocity_error_m_s": 0.286840227377344,
        "err_at_end_m": 492.4787911581561 if truth else None,
        "max_err_m": 492.4787911581561 if truth else None,
    }
    out: dict[str, Any] = {
        "scenario": "tiny",
        "study": "pslv_coast",
        "scenario_sha256": "ab" * 32,
        "schema_version": 1,
        "seed": 7,
        "liftoff_utc": "2013-11-05T09:08:00.000000Z",
        "sidereal_angle": "gmst",
        "theta0_rad": 3.172338845262535,
        "coast": {"start_s": 405.0, "end_s": 2005.0, "samples": 16001, "sample_rate_hz": 10.0},
        "truth": {
            "model": "j2_drag" if truth else "ins_j2",
            "is_truth": truth,
            "integrator": {"method": "DOP853", "rtol": 1e-12, "atol_m": 1e-06},
            "end": {
                "t_s": 2005.0,
                "r_ecef_m": [-5860168.477205528, -2077634.0454165586, -2151482.193671662],
                "v_ecef_m_s": [2534.5008626737144, -6877.902945350406, -266.0313751380571],
                "lat_deg": -19.202837421573022,
                "lon_deg": -160.47880866290524,
                "alt_m": 203446.34144672472,
            },
            "end_osculating_eci": elements(),
            "model_sensitivity_at_end_m": (
                {"two_body_vs_truth_m": 21634.88804549894, "j2_only_vs_truth_m": 23.24}
                if truth
                else {}
            ),
        },
        "extrapolation": [ext],
        "extrapolation_by_chain": {
            "ins": {"j2": {"err_at_end_m": ext["err_at_end_m"], "max_err_m": ext["max_err_m"]}}
        },
        "visibility": {
            "mask_deg": 0.0,
            "windows": [window()],
            "stations_without_visibility": ["SHAR"],
            "by_station": {"SHIP_FIJI": window()},
        },
        "critical_events": [
            {
                "code": "PS4_IGNITION",
                "t_s": 2005.0,
                "visible_from": [
                    {"station": "OP1", "el_deg": 23.99, "az_deg": 242.3, "range_m": 466337.67}
                ],
            }
        ],
        "pointing": {
            "dish_diameter_m": 4.6,
            "frequency_mhz": 2250.0,
            "half_power_beamwidth_deg": 2.0275818415458935,
            "max_error": [
                {
                    "station": "SHIP_FIJI",
                    "chain": "ins",
                    "model": "j2",
                    "max_error_deg": 0.07552909921169113,
                    "t_max_s": 1705.5,
                    "exceeds_half_power_half_width": False,
                }
            ],
            "max_error_deg": {"SHIP_FIJI": {"ins": {"j2": 0.07552909921169113}}},
        },
        "capture": {
            "simulated": True,
            "has_truth": truth,
            "chains_missing": [],
            "truth_note": None,
            "geometry_from": "truth" if truth else "ins_j2",
        },
    }
    if not truth:
        out["capture"]["note"] = "no truth in this capture: …"
    if burn:
        out["burn"] = {
            "t_ignition_s": 2005.0,
            "t_cutoff_s": 2512.8,
            "t_separation_s": 2625.0,
            "mass_cutoff_kg": 2302.35,
            "cutoff": elements("tod_at_liftoff"),
            "separation": elements("tod_at_liftoff"),
            "reconstruction": "PS4 thrust, Isp, mass and target apogee are reconstructed inputs",
            "truth_thrust_error_fraction": 0.0,
            "truth_isp_error_fraction": 0.0,
        }
    if tracking:
        phase = {"after_ignition": phase_figures()} if burn else {}
        out["filters"] = {
            "SHIP_FIJI": {
                "ekf": filter_figures(**phase),
                "lkf_polar": filter_figures(polar=True, **phase),
            }
        }
        out["primary_filter"] = "ekf" if priority else None
        out["pointing_selection"] = {
            "SHIP_FIJI": {
                "chain1": {
                    "sources_s": {"ins_j2": 42.29999999996153, "radar:SHIP_FIJI:ekf": 359.5},
                    "switches": 1,
                    "err_max_mrad": 0.8325346153584312,
                    "err_rms_mrad": 0.0902747686545854,
                }
            }
        }
        out["within_10m"] = {
            "SHIP_FIJI": {
                "angle_sigma_mrad": 1.0,
                "min_range_m": 250409.90857048545,
                "max_range_m": 1322401.0837732907,
                "single_look_cross_range_sigma_at_cpa_m": 250.40990857048547,
                "single_look_cross_range_sigma_at_pass_end_m": 1322.4010837732908,
                "angle_sigma_for_10m_at_cpa_mrad": 0.03993452198871435,
                "los_rms_m": {"ekf": 0.93, "lkf_polar": None},
                "cross_rms_m": {"ekf": 35.5, "lkf_polar": None},
                "verdict": "at 1 mrad one look fixes cross-range to 250 m at closest approach",
            }
        }
    if outputs:
        out["outputs"] = {"rrd": "out/tiny.rrd", "tables": "out/tiny"}
    if replay:
        out["replay"] = {
            "capture": "out/tiny.mcap",
            "notes": [],
            "damage": {
                "truncated": True,
                "truncated_at_offset": 123456,
                "summary_missing": True,
                "crc_errors": 0,
                "messages_recovered": 9000,
                "skipped": {"unknown_channel": 2},
                "notes": ["stopped at a truncated record"],
                "unknown_records": 0,
                "chunk_index_mismatches": 0,
            },
            "lost": [
                {
                    "channel": "/sim/truth",
                    "reason": "not_read",
                    "count": 12,
                    "t_first_s": 700.0,
                    "t_last_s": 701.1,
                }
            ],
            "unverified": [],
            "not_made": [],
            "damaged": True,
        }
    return out


def montecarlo_summary() -> dict[str, Any]:
    def consistency(dof: int) -> dict[str, Any]:
        return {"dof": dof, "bounds": [2.0240874021420914, 4.16488374385866], "frac_inside": 0.96}

    ekf = filter_figures() | {
        "consistency": {"nis": consistency(3), "nees_pos": consistency(3), "nees": consistency(6)}
    }
    polar = filter_figures(polar=True) | {
        "consistency": {"nis": consistency(3), "nees_pos": consistency(3)}
    }
    return {
        "scenario": "tiny",
        "scenario_sha256": "ab" * 32,
        "seed": 7,
        "runs": 2,
        "seeds": [3029809552, 1714967846],
        "filters": {"SHIP_FIJI": {"ekf": ekf, "lkf_polar": polar}},
    }


def _window_day(date: str, width: float | None) -> dict[str, Any]:
    return {
        "date": date,
        "open_utc": "2002-03-21T10:39:52.500Z" if width is not None else "",
        "close_utc": "2002-03-21T11:22:48.750Z" if width is not None else "",
        "width_min": width,
        "binding_open": "open_es_start_by_140",
        "binding_close": "close_es_start_from_105",
    }


def _model_row() -> dict[str, Any]:
    return {
        "target_inc_deg": 0.5,
        "max_dv_penalty_m_s": 10.78,
        "max_at": "2002-06-25",
        "node_rotation_at_max_deg": 115.7,
        "crossing_from_apogee_at_max_deg": 2.16,
        "dv_penalty_per_deg_m_s": 26.94,
        "max_prop_penalty_kg": 2.187,
        "favourable_periods": [["2002-12-24", "2003-04-10"]],
        "favourable_days": 108,
    }


def esscan_summary(*, published: bool = True, outputs: bool = True) -> dict[str, Any]:
    row = _model_row()
    inclination: dict[str, Any] = {
        "model": "crossing_then_circularise",
        "targets": [
            row
            | {
                "life_extension_months": 5.5,
                "net_life_extension_months": 3.31,
                "plane_angle_only_favourable_half_width_deg": 89.06,
            }
        ],
        "model_comparison": {"crossing_then_circularise": [row], "single_apogee_burn": [row]},
        "node_geometry": {
            "target_node_deg": 270.0,
            "max_node_rotation_at": "2002-09-01",
            "min_node_rotation_at": "2002-03-02",
            "raan_at_window_mid_deg": {"2002-03-21": 289.3, "2002-06-21": None},
        },
    }
    if published:
        inclination["published"] = {
            "source": "paper, Tables 2-3",
            "rows": [
                {
                    "target_inc_deg": 0.5,
                    "figure": "max_dv_penalty_m_s",
                    "paper": 10.0,
                    "tolerance": "±20%",
                    "computed": {"crossing_then_circularise": 10.78, "single_apogee_burn": None},
                    "holds": {"crossing_then_circularise": True, "single_apogee_burn": False},
                },
                {
                    "target_inc_deg": 0.5,
                    "figure": "max_at_month",
                    "paper": [6, 7],
                    "tolerance": "one of the paper's months",
                    "computed": {"crossing_then_circularise": "2002-06-25"},
                    "holds": {"crossing_then_circularise": True},
                },
                {
                    "target_inc_deg": 0.5,
                    "figure": "favourable_start",
                    "paper": "12-20",
                    "tolerance": "±10 days; one period",
                    "computed": {"single_apogee_burn": [["2002-01-10", "2002-02-01"]]},
                    "holds": {"single_apogee_burn": False},
                },
            ],
        }
    case = {
        "case": "mar21_open",
        "kind": "explicit",
        "injection_utc": "2002-03-21T10:38:00.000Z",
        "es_start_min": 141.79,
        "es_end_min": 348.19,
        "chord_start_deg": 18.753,
        "chord_end_deg": 12.636,
        "alt_at_es_start_km": 26542.6,
        "es_data_min": 98.0,
        "es_data_continuous_min": 96.96,
        "eclipse_min": 32.21,
        "eclipse_entry_before_injection_min": 1.43,
        "sun_angle_deg": 77.138,
        "raan_deg": 283.449,
        "dss_yaw_deg": 18.06,
        "dss_pitch_deg": -12.16,
        "dss_in_fov": True,
        "es_pitch_in_range_before_t_ref_min": 47.3,
        "es_roll_in_range_before_t_ref_min": 29.75,
        "dss_in_range_before_t_ref_min": None,
        "amf1_burn_duration_min": 25.94,
        "es_pitch_in_range_before_burn_start_min": 34.32,
        "es_roll_in_range_before_burn_start_min": 16.78,
        "t_ref_min": 945.82,
        "es_roll_at_burn_start_deg": -0.98,
        "es_pitch_at_burn_start_deg": 1.39,
        "dss_yaw_at_burn_start_deg": 18.06,
        "dss_pitch_at_burn_start_deg": -12.17,
    }
    out: dict[str, Any] = {
        "scenario": "tiny_window",
        "scenario_sha256": "cd" * 32,
        "seed": 20020912,
        "study": "kalpana1_window",
        "shadow_model": "cylindrical",
        "orbit": {
            "a_km": 24397.069,
            "e": 0.72824,
            "period_min": 632.071,
            "first_apogee_min": 313.753,
            "calibration_deadline_grid_min": 239.0,
        },
        "half_fov_deg": 22.5,
        "cases": [case],
        "window": {
            "constraints": ["min_es_data"],
            "days": 2,
            "days_with_window": 1,
            "seasons": [_window_day("2002-03-21", 42.94), _window_day("2002-06-21", None)],
        },
        "alternative_windows": [
            {
                "name": "stated_rules_only",
                "text": "the paper's stated rules alone",
                "seasons": [_window_day("2002-03-21", 105.19)],
            }
        ],
        "inclination": inclination,
    }
    if outputs:
        out["outputs"] = {"rrd": "out/tiny_window.rrd", "tables": "out/tiny_window"}
    return out


def _elements_row(frame: str = "tod") -> dict[str, Any]:
    return {
        "frame": frame,
        "perigee_height_km": 249.8521,
        "apogee_height_km": 23500.0,
        "inclination_deg": 19.198175,
        "raan_deg": 118.009425,
        "argp_deg": None,
    }


def window_summary(*, reference: bool = True, reposition: bool = False) -> dict[str, Any]:
    """A pslv_window summary.json: two ships; the second misses its constraints (shortfall);
    with ``reposition`` the first has a track."""
    per_day = {
        "date": "2013-10-28",
        "elevation_deg": 8.405,
        "margin_elevation_deg": 3.405,
        "slant_range_km": 939.379,
        "margin_before_s": 31.18,
        "margin_after_s": None,
        "before_saturated": False,
        "after_saturated": True,
    }
    coverage = {
        "worst_day_elevation_deg": 8.405,
        "tightest_elevation_day": "2013-10-28",
        "all_days_above_mask": True,
        "days_below_mask": [],
        "worst_day_slant_range_km": 939.379,
        "margin_before_min_s": 31.18,
        "tightest_margin_before_day": "2013-10-28",
        "margin_after_min_s": None,
        "tightest_margin_after_day": "2013-10-28",
        "per_day": [per_day],
    }

    def ship(name: str, meets: bool) -> dict[str, Any]:
        row: dict[str, Any] = {
            "ship": name,
            "events": ["ignition"],
            "criterion": "elevation",
            "lat_deg": -19.0,
            "lon_deg": -158.0,
            "height_m": 20.0,
            "candidates": 13534,
            "feasible_candidates": 4514 if meets else 0,
            "sees_every_event_every_day": meets,
            "meets_constraints": meets,
            "events_coverage": {"ignition": coverage},
        }
        if reposition and meets:
            row["track"] = [
                {"date": "2013-10-28", "lat_deg": -19.0, "lon_deg": -158.0, "move_km": 0.0}
            ]
            row["transit_speed_kn"] = 12.0
        if not meets:
            row["shortfall"] = {
                "reason": f"no candidate in {name}'s box sees ignition above 5° on every day",
                "best_worst_day_elevation_deg": {"ignition": 3.5, "separation": None},
                "shortfall_deg": {"ignition": 1.5},
            }
        return row

    day = {
        "date": "2013-10-28",
        "required_aop_deg": 276.4,
        "t_ignition_s": 1914.5239,
        "coast_s": 1509.5239,
        "t_cutoff_s": 2422.3497,
        "t_separation_s": 2534.5321,
        "burn_s": 507.8258,
        "cutoff": _elements_row(),
        "separation": _elements_row(),
        "perigee_in_tolerance": True,
        "ignition_point": [-18.8666, None],
        "separation_point": [-15.7058, -150.1],
    }
    ref = {
        "date": "2013-11-05",
        "t_ignition_s": 2005.0,
        "t_cutoff_s": 2512.8176,
        "t_separation_s": 2625.0,
        "cutoff": _elements_row(),
        "cutoff_other_frame": _elements_row("gcrs"),
        "mass_cutoff_kg": 2302.352,
        "ideal_dv_m_s": 2191.897,
        "passes": [
            {
                "station": "OP1",
                "aos_s": 1834.125,
                "los_s": 2276.249,
                "aos_truncated": False,
                "los_truncated": False,
                "max_el_deg": 44.405,
                "t_max_el_s": 2055.528,
                "el_at_ignition_deg": 23.991,
                "el_at_separation_deg": None,
            }
        ],
    }
    return {
        "scenario": "tiny_pslv_window",
        "study": "pslv_window",
        "scenario_sha256": "ef" * 32,
        "seed": 20131105,
        "assumptions": ["perigee height is an outcome of the burn"],
        "elements_frame": "tod",
        "days": [day],
        "reference_day": ref if reference else None,
        "coast_vs_aop": {
            "slope_s_per_deg": None,
            "monotonic": True,
            "step_s_per_deg_min": None,
            "step_s_per_deg_max": None,
        },
        "perigee": {
            "target_km": 250.0,
            "tolerance_km": 0.5,
            "min_km": 249.8521,
            "max_km": 250.1472,
            "days_out_of_tolerance": [],
            "note": "perigee is not a free variable here",
        },
        "ships": {
            "min_elevation_deg": 5.0,
            "max_separation_km": None,
            "chosen_separation_km": 3499.33,
            "separation_km_per_day": [3499.33],
            "reposition": reposition,
            "all_constraints_met": False,
            "positions": [ship("OP1", True), ship("OP2", False)],
        },
        "outputs": {"rrd": "out/tiny_pslv_window.rrd", "tables": "out/tiny_pslv_window"},
    }
