import pytest

from roadside.config import ConfigError, DatasetConfig, LidarConfig, Profile, from_dict, load_profile


def test_defaults_are_table_2():
    p = Profile()
    assert p.rig.height_m == 3.17
    lidar = p.rig.lidar
    assert (lidar.channels, lidar.upper_fov_deg, lidar.lower_fov_deg, lidar.range_m) == (64, 5.0, -35.0, 100.0)
    assert (lidar.rotation_hz, lidar.points_per_second, lidar.noise_stddev_m) == (20.0, 500_000, 0.01)
    assert (lidar.dropoff_rate, lidar.dropoff_intensity_limit) == (0.2, 0.8)
    assert lidar.rays_per_sweep == 25_000
    cam = p.rig.camera
    assert (cam.width_px, cam.height_px, cam.hfov_deg, cam.cx_px, cam.cy_px) == (640, 480, 90.0, 320.0, 240.0)
    assert cam.f_px == pytest.approx(320.0)
    assert p.rig.num_cameras == 4


@pytest.mark.parametrize("name", ["smoke", "cpu", "paper"])
def test_profiles_load(name):
    p = load_profile(name)
    assert p.name == name


def test_unknown_key_names_file_and_key(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("rig:\n  lidar:\n    chanels: 32\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: rig\.lidar\.chanels: unknown key"):
        load_profile(f)


def test_out_of_range_value_names_key(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("rig:\n  lidar:\n    dropoff_rate: 1.5\n")
    with pytest.raises(ConfigError, match=r"rig\.lidar\.dropoff_rate: must be in \[0, 1\)"):
        load_profile(f)


def test_wrong_type(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("rig:\n  camera:\n    width_px: 640.5\n")
    with pytest.raises(ConfigError, match="rig.camera.width_px: expected an integer"):
        load_profile(f)


def test_missing_profile_lists_available():
    with pytest.raises(ConfigError, match="no such profile.*smoke"):
        load_profile("nope")


def test_tuple_and_float_coercion():
    lidar = from_dict(LidarConfig, {"range_m": 80})
    assert isinstance(lidar.range_m, float) and lidar.range_m == 80.0
    ds = from_dict(DatasetConfig, {"demand_veh_h_range": [100, 200]})
    assert ds.demand_veh_h_range == (100.0, 200.0)


def test_split_by_scenario():
    ds = DatasetConfig(num_scenarios=5, val_scenarios=1, test_scenarios=1)
    assert [ds.split_of(i) for i in range(5)] == ["train", "train", "train", "val", "test"]
    with pytest.raises(ConfigError):
        DatasetConfig(num_scenarios=2, val_scenarios=1, test_scenarios=1)
