"""Bad input to the orbit-tracking study (issue #14): one line naming it, exit 2 (1 under
``--check`` for a diverging filter), never a traceback. The W3B files are converted at test
time (a short piece of the arc keeps these fast)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from ops_replay.cli import main
from tests.conftest import REPO_ROOT
from tests.external import external


def _tool():
    spec = importlib.util.spec_from_file_location(
        "w3b_to_tdm", REPO_ROOT / "tools" / "w3b_to_tdm.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def short_arc(tmp_path_factory) -> tuple[Path, Path, str, object]:
    """A TDM of W3B's first two hours and its scenario (no per-term table)."""
    tool = _tool()
    src = external("tracking", "orekit_W3B", "W3B.aer").parent
    out = tmp_path_factory.mktemp("w3b_short")
    tool.convert(src, out)
    rows = [r for r in tool.read_measurements(src / "W3B.aer") if r[0] < "2010-11-02T05:00"]
    stations = sorted({r[2] for r in rows})
    tdm = out / "short.tdm"
    tdm.write_text(tool.tdm_text(rows, stations), encoding="utf-8")
    toml = (out / "w3b.toml").read_text(encoding="utf-8")
    toml = toml.replace("[report]\n", "[report]\nterm_table = false\n")
    return tdm, out, toml, tool


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


def test_short_arc_replays(short_arc, tmp_path):
    tdm, _, toml, _ = short_arc
    sc = tmp_path / "w3b.toml"
    sc.write_text(toml, encoding="utf-8")
    assert main(["replay", str(tdm), "--scenario", str(sc), "--out", str(tmp_path), "--quiet"]) == 0
    s = json.loads((tmp_path / "w3b" / "summary.json").read_text(encoding="utf-8"))
    assert s["measurements"]["total"] > 20
    assert [t["term"] for t in s["term_table"]] == ["none"]


def test_station_missing_from_the_scenario(short_arc, tmp_path, capsys):
    tdm, _, toml, _ = short_arc
    i = toml.index('[[stations]]\nname = "Uralla"')
    j = toml.index("[[stations]]", i + 5)
    sc = tmp_path / "no_uralla.toml"
    sc.write_text(toml[:i] + toml[j:], encoding="utf-8")
    assert main(["replay", str(tdm), "--scenario", str(sc), "--out", str(tmp_path), "--quiet"]) == 2
    line = _one_line(capsys)
    assert "'Uralla' is not a station of scenario" in line and "PARTICIPANT" in line


def test_bias_without_an_a_priori_sigma(short_arc, tmp_path, capsys):
    _, _, toml, _ = short_arc
    sc = tmp_path / "no_sigma.toml"
    sc.write_text(toml.replace("range_bias_sigma_m = 500.0\n", "", 1), encoding="utf-8")
    assert main(["validate", str(sc)]) == 2
    line = _one_line(capsys)
    assert "stations[0]" in line and "range_bias_sigma_m" in line


def test_diverging_filter(short_arc, tmp_path, capsys):
    _, _, toml, tool = short_arc
    src = external("tracking", "orekit_W3B", "W3B.aer").parent
    rows = [r for r in tool.read_measurements(src / "W3B.aer") if r[0] < "2010-11-02T05:00"]
    # every azimuth 40° off: no bias state within its a-priori can absorb that
    bad = [(d, k, s, [f"{(float(v[0]) + 40.0) % 360:.4f}", v[1]] if k == "AZ_EL" else v)
           for d, k, s, v in rows]  # fmt: skip
    bad_tdm = tmp_path / "bad.tdm"
    bad_tdm.write_text(tool.tdm_text(bad, sorted({r[2] for r in rows})), encoding="utf-8")
    sc = tmp_path / "w3b.toml"
    text = toml.replace("[report]\n", "[divergence]\ncount = 5\n\n[report]\n")
    sc.write_text(text + '\n[expect]\n"measurements.total" = { min = 1 }\n', encoding="utf-8")
    args = ["replay", str(bad_tdm), "--scenario", str(sc), "--out", str(tmp_path), "--quiet"]
    assert main(args) == 2
    assert "the filter diverged" in _one_line(capsys)
    assert main([*args, "--check"]) == 1
    assert "the filter diverged" in _one_line(capsys)


@pytest.mark.parametrize(
    "model, degree, expected",
    [
        ("egm96", 15, "model.field_degree: expected 2 to 12 (the egm96 field holds degrees 2–12)"),
        ("egm2008", 21, "model.field_degree: expected an integer in [2, 20] (got 21)"),
        ("egm2020", 12, "model.field_model: expected one of 'egm2008', 'egm96'"),
    ],
)
def test_field_beyond_its_model(short_arc, tmp_path, capsys, model, degree, expected):
    _, _, toml, _ = short_arc
    sc = tmp_path / "field.toml"
    text = toml.replace('field_model = "egm2008"', f'field_model = "{model}"')
    sc.write_text(text.replace("field_degree = 20", f"field_degree = {degree}"), encoding="utf-8")
    assert main(["validate", str(sc)]) == 2
    line = _one_line(capsys)
    assert str(sc) in line and expected in line


def test_replay_check_refuses_a_bound_on_a_station_it_lacks(short_arc, tmp_path, capsys):
    """``replay FILE.tdm --check``: a bound naming a station the scenario lacks (Urala for
    Uralla) is one line, exit 2, before the replay writes anything."""
    tdm, _, toml, _ = short_arc
    sc = tmp_path / "typo.toml"
    bound = '"reference.range_bias_difference_m.Urala" = { max = 300.0 }'
    sc.write_text(toml + f"\n[expect]\n{bound}\n", encoding="utf-8")
    out = tmp_path / "out"
    args = ["replay", str(tdm), "--scenario", str(sc), "--out", str(out), "--quiet", "--check"]
    assert main(args) == 2
    line = _one_line(capsys)
    assert "expect.reference.range_bias_difference_m.Urala: expected a station of the " in line
    assert "Uralla" in line and not out.exists()
