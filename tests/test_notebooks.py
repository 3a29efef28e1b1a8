"""``python -m roadside notebooks`` with a bad profile: one error line, exit status 2, no kernel started."""

import pytest

from roadside.cli import main
from roadside.config import ConfigError
from roadside.notebooks import numbered_notebooks, run_notebooks


def test_unknown_profile_is_one_line_and_starts_nothing(tmp_path, capsys):
    out = tmp_path / "executed"
    assert main(["notebooks", "--profile", "nosuch", "--out", str(out)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("error: ") and "nosuch.yaml: no such profile" in lines[0]
    assert "smoke" in lines[0]  # the available profiles are named
    assert "papermill" not in captured.out  # run_notebooks prints a line before each notebook it executes
    assert not out.exists()


def test_invalid_profile_file_names_the_file_and_key(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("rig:\n  lidar:\n    channels: 0\n")
    out = tmp_path / "executed"
    assert main(["notebooks", "--profile", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(bad) in err and "rig.lidar.channels" in err
    assert not out.exists()


def test_run_notebooks_checks_the_profile_before_the_output_folder(tmp_path):
    assert numbered_notebooks(), "notebooks/NN_*.ipynb are there to run"
    with pytest.raises(ConfigError, match="no such profile"):
        run_notebooks("nosuch", tmp_path / "executed")
    assert not (tmp_path / "executed").exists()
