"""The command line: `validate` and the argument/error handling of `run`."""

from __future__ import annotations

import os
import subprocess
import sys
import types
from pathlib import Path

import pytest

from ops_replay import __version__
from ops_replay.cli import main
from ops_replay.errors import OutputError, ScenarioError
from ops_replay.scenario import load_scenario

REPO_ROOT = Path(__file__).resolve().parents[1]
BAD_FIXTURES = sorted((REPO_ROOT / "scenarios" / "bad").glob("*.toml"))


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "ops_replay", *args],
        cwd=REPO_ROOT,
        env={**os.environ, "CI": "1"},
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def _one_error_line(result: subprocess.CompletedProcess[str]) -> str:
    assert result.returncode == 2, result
    assert "Traceback" not in result.stdout + result.stderr
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("ops-replay: ")
    return lines[0]


# --- acceptance: in a subprocess ------------------------------------------------------------------


def test_fixtures_exist() -> None:
    assert len(BAD_FIXTURES) >= 13


@pytest.mark.parametrize("path", BAD_FIXTURES, ids=lambda p: p.stem)
def test_validate_bad_fixture(path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The CLI prints the loader's message (pinned in test_scenario.py) as its one line. In
    process (a process each would cost the interpreter's start-up); a bad fixture in a
    subprocess, as a user meets it: test_run_bad_fixture."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value).removeprefix(f"{path}: ")
    assert main(["validate", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err == f"ops-replay: {path}: {message}\n"


def test_validate_default() -> None:
    result = _cli("validate", "scenarios/pslv_c25_coast.toml")
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
    assert result.stdout == (
        "scenarios/pslv_c25_coast.toml: valid (schema 1, study pslv_coast, 9 stations)\n"
    )


def test_run_spawn_and_serve_are_exclusive() -> None:
    result = _cli("run", "--spawn", "--serve")
    assert result.returncode == 2
    assert "not allowed with argument" in result.stderr
    assert "Traceback" not in result.stderr


def test_run_bad_fixture() -> None:
    line = _one_error_line(_cli("run", "scenarios/bad/negative_sigma.toml", "--out", "/nonexist"))
    assert "navigation.ins.position_sigma_m: expected a number >= 0" in line


def test_import_is_cheap() -> None:
    code = (
        "import sys, ops_replay.cli; "
        "print(sorted(m for m in ('numpy', 'rerun', 'polars', 'scipy', 'pydantic')"
        " if m in sys.modules))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert result.stdout.strip() == "[]"


# --- in-process -----------------------------------------------------------------------------------


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"ops-replay {__version__}\n"


def test_validate_in_process(capsys: pytest.CaptureFixture[str], scenario_path: Path) -> None:
    assert main(["validate", str(scenario_path)]) == 0
    out = capsys.readouterr().out
    assert out == f"{scenario_path}: valid (schema 1, study pslv_coast, 9 stations)\n"


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["validate"],
        ["bogus"],
        ["run", "--spawn", "--serve"],
        ["run", "--port", "0"],
        ["run", "--port", "http"],
        ["run", "--seed", "x"],
    ],
)
def test_usage_errors_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    assert "usage: ops-replay" in capsys.readouterr().err


def _stderr_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("ops-replay: ")
    return err.strip()


def test_validate_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "missing.toml"
    assert main(["validate", str(path)]) == 2
    assert (
        _stderr_line(capsys)
        == f"ops-replay: {path}: cannot read scenario: No such file or directory"
    )


def test_run_negative_seed(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--seed", "-1"]) == 2
    assert "seed: expected an integer >= 0 (got -1)" in _stderr_line(capsys)


@pytest.fixture
def fake_pipeline(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, object]]:
    """Replace ops_replay.pipeline with a recorder of execute() calls."""
    calls: list[dict[str, object]] = []

    def execute(scenario: object, **kwargs: object) -> int:
        calls.append({"scenario": scenario, **kwargs})
        return 0

    module = types.ModuleType("ops_replay.pipeline")
    module.execute = execute  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "ops_replay.pipeline", module)
    return calls


def test_run_passes_arguments(fake_pipeline: list[dict[str, object]], scenario_path: Path) -> None:
    from ops_replay.scenario import DEFAULT_SCENARIO_PATH

    assert main(["run"]) == 0
    (call,) = fake_pipeline
    assert call["scenario"].path == DEFAULT_SCENARIO_PATH  # type: ignore[attr-defined]
    assert call["scenario"].seed == 20131105  # type: ignore[attr-defined]
    assert call["out_dir"] == Path("recordings")
    assert (call["viewer"], call["port"], call["quiet"]) == (None, 9876, False)

    argv = ["run", str(scenario_path), "--out", "x", "--seed", "3", "--serve", "--port", "9000"]
    assert main([*argv, "--quiet"]) == 0
    call = fake_pipeline[-1]
    assert call["scenario"].seed == 3  # type: ignore[attr-defined]
    assert (call["out_dir"], call["viewer"], call["port"], call["quiet"]) == (
        Path("x"),
        "serve",
        9000,
        True,
    )
    assert main(["run", "--spawn"]) == 0
    assert fake_pipeline[-1]["viewer"] == "spawn"


def test_run_exit_code_of_execute(
    monkeypatch: pytest.MonkeyPatch, fake_pipeline: list[dict[str, object]]
) -> None:
    monkeypatch.setattr(sys.modules["ops_replay.pipeline"], "execute", lambda *a, **k: 3)
    assert main(["run"]) == 3


def test_user_error_inside_run_is_one_line(
    monkeypatch: pytest.MonkeyPatch,
    fake_pipeline: list[dict[str, object]],
    capsys: pytest.CaptureFixture[str],
) -> None:
    def execute(*args: object, **kwargs: object) -> int:
        raise OutputError("recordings: cannot write:\n permission denied")

    monkeypatch.setattr(sys.modules["ops_replay.pipeline"], "execute", execute)
    assert main(["run"]) == 2
    assert _stderr_line(capsys) == "ops-replay: recordings: cannot write: permission denied"


def test_keyboard_interrupt(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], scenario_path: Path
) -> None:
    import ops_replay.scenario

    def interrupted(path: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(ops_replay.scenario, "load_scenario", interrupted)
    assert main(["validate", str(scenario_path)]) == 130
    assert _stderr_line(capsys) == "ops-replay: interrupted"
