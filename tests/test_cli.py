from roadside.cli import main


def test_simulate_into_an_unwritable_folder_is_a_clear_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["simulate", "--out", str(blocker / "ds"), "--frames", "2", "--profile", "smoke"]) == 2
    assert "cannot write the dataset there" in capsys.readouterr().err


def test_bad_profile_value_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("rig:\n  lidar:\n    channels: 0\n")
    assert main(["simulate", "--out", str(tmp_path / "ds"), "--frames", "2", "--profile", str(bad)]) == 2
    assert "rig.lidar.channels: must be in [1, 512]" in capsys.readouterr().err
