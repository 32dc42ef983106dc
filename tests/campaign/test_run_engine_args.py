"""``run --workers/--scheduler`` (issue #15): only a study over many days takes them; the
others refuse them in one line (exit 2) before any work."""

from ops_replay.cli import main


def test_a_coast_run_refuses_workers_in_one_line(tmp_path, capsys):
    assert main(["run", "--workers", "2", "--quiet", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert "--workers: a pslv_coast run has no campaign work to distribute" in err
    assert "(pslv_window)" in err
    assert not any(tmp_path.iterdir())  # nothing started, nothing written


def test_a_coast_run_refuses_a_scheduler_in_one_line(tmp_path, capsys):
    args = ["run", "--scheduler", "tcp://127.0.0.1:9", "--quiet", "--out", str(tmp_path)]
    assert main(args) == 2
    assert "--scheduler: a pslv_coast run" in capsys.readouterr().err
