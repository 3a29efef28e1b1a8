import pytest

from roadside.config import ConfigError, Profile, load_profile
from roadside.config.evaluate import EvalConfig


def test_defaults_and_names():
    c = Profile().evaluate
    assert c.iou_thresholds == (0.7, 0.5) and c.operating_threshold == 0.5 and not c.per_type
    assert c.band_names == ("0-30m", "30-50m", "50-100m", "overall")
    assert c.points_bin_names == ("1-9", "10-49", "50-199", "200+")
    assert load_profile("paper").evaluate == EvalConfig()


def test_profile_overrides_and_errors(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("evaluate:\n  iou_thresholds: [0.5]\n  distance_bands_m: [[0, 40], [40, 80]]\n  per_type: true\n")
    c = load_profile(f).evaluate
    assert c.iou_thresholds == (0.5,) and c.band_names == ("0-40m", "40-80m", "overall") and c.per_type
    f.write_text("evaluate:\n  iou_thresholds: [0.7, 1.5]\n")
    with pytest.raises(ConfigError, match=r"p\.yaml: evaluate\.iou_thresholds: need one or more values in \(0, 1\)"):
        load_profile(f)
    f.write_text("evaluate:\n  distance_bands_m: [[30, 10]]\n")
    with pytest.raises(ConfigError, match=r"evaluate\.distance_bands_m: each band needs 0 <= min < max"):
        load_profile(f)
    f.write_text("evaluate:\n  points_bins: [0, 10]\n")
    with pytest.raises(ConfigError, match=r"evaluate\.points_bins"):
        load_profile(f)
