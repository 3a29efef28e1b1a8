"""The conditions section: names, ranges, and one-line errors naming the file and key."""

import pytest

from roadside.config import ConfigError, load_profile
from roadside.config.conditions import Condition, ConditionsConfig, parse_condition


def test_names_round_trip():
    for name in ("clear", "night", "fog_100", "fog_2.5", "rain_20"):
        assert parse_condition(name).name == name
    assert parse_condition("fog_100") == Condition("fog", 100.0)


@pytest.mark.parametrize("bad", ["snow", "fog", "fog_-3", "rain_0", "night_2", "FOG_100"])
def test_bad_names_are_one_line_errors(bad):
    with pytest.raises(ConfigError, match="condition|rain|fog"):
        parse_condition(bad)


def test_profiles_load_and_a_bad_condition_names_file_and_key(tmp_path):
    assert "fog_100" in load_profile("smoke").conditions.test
    assert load_profile("paper").conditions == ConditionsConfig()
    path = tmp_path / "p.yaml"
    path.write_text("conditions:\n  test: [clear, haze_3]\n")
    with pytest.raises(ConfigError) as err:
        load_profile(path)
    assert str(path) in str(err.value) and "conditions.test" in str(err.value) and "\n" not in str(err.value)
    path.write_text("conditions:\n  fog:\n    overlap_start_m: 2\n    overlap_full_m: 1\n")
    with pytest.raises(ConfigError, match="conditions.fog.overlap_start_m"):
        load_profile(path)
    path.write_text("conditions:\n  test: [clear, clear]\n")
    with pytest.raises(ConfigError, match="twice"):
        load_profile(path)


def test_train_mix_is_checked_and_parsed(tmp_path):
    assert ConditionsConfig().mix == ()  # clear weather by default
    assert [c.name for c in ConditionsConfig(train_mix=("clear", "fog_75")).mix] == ["clear", "fog_75"]
    path = tmp_path / "p.yaml"
    path.write_text("conditions:\n  train_mix: [clear, snow_3]\n")
    with pytest.raises(ConfigError, match="conditions.train_mix"):
        load_profile(path)
    path.write_text("study:\n  condition_detectors:\n    train_mix: [night]\n")
    with pytest.raises(ConfigError, match="study.condition_detectors.train_mix: needs at least two"):
        load_profile(path)
