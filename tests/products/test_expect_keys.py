"""``[expect]`` keys checked against the summary models without running anything."""

from __future__ import annotations

from pathlib import Path

import pytest

from ops_replay.errors import ScenarioError
from ops_replay.products.schema import SCHEMAS
from ops_replay.products.summary import (
    CoastSummary,
    EsscanSummary,
    MonteCarloSummary,
    WindowSummary,
    check_expect_keys,
    require_expect_keys,
)
from ops_replay.scenario import load_scenario, require_bound_names

REPO = Path(__file__).resolve().parents[2]
BUNDLED = sorted([*REPO.glob("scenarios/*.toml"), *REPO.glob("scenarios/training/*.toml")])


def test_the_bundled_scenarios_have_expectations_to_check() -> None:
    loaded = [load_scenario(p) for p in BUNDLED]
    assert sum(len(getattr(sc, "expect", {})) for sc in loaded) > 100
    assert sum(len(getattr(sc, "expect_montecarlo", {})) for sc in loaded) > 50


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.name)
def test_every_bundled_expect_key_names_a_figure(path: Path) -> None:
    sc = load_scenario(path)
    expect = getattr(sc, "expect", {})
    montecarlo = getattr(sc, "expect_montecarlo", {})
    names = sc.expect_names()
    if expect:
        model = SCHEMAS[f"{sc.study}.summary"]
        assert check_expect_keys(model, expect, str(path), names=names) == []
    if montecarlo:
        model = SCHEMAS[f"{sc.study}.montecarlo"]
        assert check_expect_keys(model, montecarlo, str(path), "expect_montecarlo", names) == []


@pytest.mark.parametrize(
    ("key", "message"),
    [
        ("filters.SHIP_FIJI.ekf.pos_rms_mm", "(no key 'pos_rms_mm' there)"),
        ("filter.SHIP_FIJI.ekf.pos_rms_m", "(no key 'filter' there)"),
        ("truth.end.alt_m.max", "(no key 'max' there)"),  # past a number
        ("truth.end.r_ecef_m.0", "(no key '0' there)"),  # into a list
        ("visibility.by_station.OP1.aos", "(no key 'aos' there)"),
        ("filters.SHIP_FIJI.ekf.consistency.nis.frac_inside", "(no key 'consistency' there)"),
    ],
)
def test_a_typo_names_the_key_and_the_missing_segment(key: str, message: str) -> None:
    (got,) = check_expect_keys(CoastSummary, [key], "scenarios/x.toml")
    assert got == f"scenarios/x.toml: expect.{key}: expected a figure of the summary {message}"


@pytest.mark.parametrize(
    ("key", "kind"),
    [
        ("truth.end", "dict"),
        ("filters.SHIP_FIJI", "dict"),
        ("truth.end.r_ecef_m", "list"),
        ("capture.has_truth", "bool"),
        ("visibility.by_station.OP1.aos_truncated", "bool"),
        ("scenario", "str"),
        ("primary_filter", "str"),
        ("burn.cutoff.frame", "str"),
    ],
)
def test_a_key_that_names_no_number_says_what_it_is(key: str, kind: str) -> None:
    (got,) = check_expect_keys(CoastSummary, [key], "s.toml", "expect")
    assert got == f"s.toml: expect.{key}: expected a numeric figure of the summary (it is {kind})"


def test_dict_keys_take_any_name_and_sections_are_walked_into() -> None:
    keys = [
        "filters.ANY_STATION.any_filter.after_ignition.inside_3sigma.az",  # nullable section
        "pointing_selection.OP2.chain2.sources_s.radar:OP1:ekf",
        "within_10m.OP1.los_rms_m.ekf",  # dict[str, float | None]
        "extrapolation_by_chain.gains.j2.max_err_m",
        "filters.OP1.ekf.nees_dof",  # int | None
        "filters.OP1.ekf.rejected",  # int
        "burn.truth_isp_error_fraction",  # optional section
        "replay.damage.crc_errors",
    ]
    assert check_expect_keys(CoastSummary, keys, "s.toml") == []


def test_each_table_is_checked_against_its_own_model() -> None:
    key = "filters.SHIP_FIJI.ekf.consistency.nees.frac_inside"
    assert check_expect_keys(MonteCarloSummary, [key], "s.toml", "expect_montecarlo") == []
    (got,) = check_expect_keys(
        MonteCarloSummary, ["truth.end.alt_m"], "s.toml", "expect_montecarlo"
    )
    assert got.startswith("s.toml: expect_montecarlo.truth.end.alt_m: ")
    assert check_expect_keys(EsscanSummary, ["orbit.calibration_deadline_grid_min"], "k") == []
    assert check_expect_keys(WindowSummary, ["ships.chosen_separation_km"], "w") == []
    (got,) = check_expect_keys(EsscanSummary, ["cases.0.sun_angle_deg"], "k")
    assert "(no key '0' there)" in got  # lists are not addressable, as at run time


def test_every_bad_key_is_reported_and_require_raises_a_scenario_error() -> None:
    keys = ["truth.end.alt_m", "truth.end.alt", "capture.simulated", "seed"]
    problems = check_expect_keys(CoastSummary, keys, "s.toml")
    assert [p.split(":")[1].strip() for p in problems] == [
        "expect.truth.end.alt",
        "expect.capture.simulated",
    ]
    with pytest.raises(ScenarioError) as err:
        require_expect_keys(CoastSummary, keys, "s.toml")
    assert str(err.value) == "; ".join(problems)
    assert err.value.exit_code == 2
    require_expect_keys(CoastSummary, ["seed"], "s.toml")  # a good key raises nothing


COAST_NAMES = {
    "station": frozenset({"SHIP_FIJI", "OP1", "OP2"}),
    "filter": frozenset({"ekf", "lkf_ca"}),
    "chain": frozenset({"ins", "truth_start"}),
    "model": frozenset({"two_body", "j2"}),
}


@pytest.mark.parametrize(
    ("key", "domain", "got"),
    [
        ("visibility.by_station.SHIP_FJI.aos_s", "station", "SHIP_FJI"),
        ("pointing.max_error_deg.OP3.truth_start.j2", "station", "OP3"),
        ("filters.SHIP_FIJI.ekff.pos_rms_m", "filter", "ekff"),
        ("filters.OP1.lkf_polar.pos_rms_m", "filter", "lkf_polar"),  # a filter not configured
        ("within_10m.op1.los_rms_m.ekf", "station", "op1"),  # ids are case-sensitive
        ("extrapolation_by_chain.gains.j2.max_err_m", "chain", "gains"),  # not extrapolated
        ("pointing.max_error_deg.OP1.ins.J2", "model", "J2"),
    ],
)
def test_a_station_or_filter_the_scenario_lacks_is_named_before_the_run(key, domain, got) -> None:
    """With the scenario's names (``expect_names``), a station or filter it does not declare is
    refused statically, the allowed names listed."""
    (msg,) = check_expect_keys(CoastSummary, [key], "s.toml", names=COAST_NAMES)
    allowed = ", ".join(sorted(COAST_NAMES[domain]))
    assert msg == f"s.toml: expect.{key}: expected a {domain} of the scenario, one of {allowed} " \
        f"(got {got!r})"  # fmt: skip


def test_declared_names_pass_and_unmarked_dicts_still_take_any_name() -> None:
    keys = [
        "visibility.by_station.SHIP_FIJI.aos_s",
        "filters.OP1.ekf.rejected",
        "pointing.max_error_deg.OP2.truth_start.j2",
        "extrapolation_by_chain.ins.two_body.max_err_m",
        "pointing_selection.OP2.chain2.sources_s.radar:OP1:ekf",  # real-time chains: at run time
    ]
    assert check_expect_keys(CoastSummary, keys, "s.toml", names=COAST_NAMES) == []
    # a domain the scenario does not declare is not checked before the run
    only_stations = {"station": COAST_NAMES["station"]}
    assert check_expect_keys(CoastSummary, ["filters.OP1.anything.rejected"], "s.toml",
                             names=only_stations) == []  # fmt: skip
    mc = "filters.OP1.ekff.consistency.nees.frac_inside"
    (msg,) = check_expect_keys(MonteCarloSummary, [mc], "s.toml", "expect_montecarlo", COAST_NAMES)
    assert "expected a filter of the scenario" in msg


def test_validate_refuses_an_expect_key_with_a_station_typo(tmp_path, capsys) -> None:
    from ops_replay.cli import main

    text = (REPO / "scenarios" / "pslv_c25_coast.toml").read_text(encoding="utf-8")
    bad = text.replace(
        '"visibility.by_station.SHIP_FIJI.aos_s"', '"visibility.by_station.SHIP_FJI.aos_s"'
    )
    assert bad != text
    sc = tmp_path / "typo.toml"
    sc.write_text(bad, encoding="utf-8")
    assert main(["validate", str(sc)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "expect.visibility.by_station.SHIP_FJI.aos_s: expected a station of the scenario" in line
    assert "SHIP_FIJI" in line and str(sc) in line


def test_names_are_checked_only_where_the_bounds_will_be(tmp_path, capsys) -> None:
    """A scenario that ``extends`` the coast with only the EKF inherits bounds on the LKFs that
    it cannot delete: a plain run loads it; ``validate`` and ``run --check`` (whose bounds they
    are) refuse it in one line before running anything."""
    from ops_replay.cli import main

    child = tmp_path / "ekf_only.toml"
    child.write_text(
        f'extends = "{REPO / "scenarios" / "pslv_c25_coast.toml"}"\nname = "ekf_only"\n\n'
        '[tracking]\nfilters = ["ekf"]\n',
        encoding="utf-8",
    )
    assert load_scenario(child).tracking.filters == ["ekf"]
    sc = load_scenario(child)
    with pytest.raises(ScenarioError, match="expected a filter of the scenario, one of ekf"):
        require_bound_names(sc, ("expect",))
    with pytest.raises(ScenarioError, match=r"expect_montecarlo\.filters\.SHIP_FIJI\.lkf_ca"):
        require_bound_names(sc, ("expect_montecarlo",))
    assert main(["run", str(child), "--check", "--quiet", "--out", str(tmp_path / "o")]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "expected a filter of the scenario, one of ekf (got 'lkf_ca')" in line
    assert not (tmp_path / "o").exists()  # refused before the run wrote anything
    mc = [
        "montecarlo",
        str(child),
        "--runs",
        "2",
        "--check",
        "--quiet",
        "--out",
        str(tmp_path / "m"),
    ]
    assert main(mc) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "expect_montecarlo.filters.SHIP_FIJI.lkf_ca" in line and "one of ekf" in line
    assert not (tmp_path / "m").exists()
