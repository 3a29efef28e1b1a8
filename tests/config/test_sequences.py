"""The sequences: section: sizes, the rate as whole SUMO steps, one-line errors, scenarios no frame dataset uses."""

import pytest

from roadside.config import ConfigError, DatasetConfig, SequenceConfig, load_profile
from roadside.config.data import MAX_SCENARIOS
from roadside.config.sequences import FIRST_SEQUENCE_SCENARIO
from roadside.sim.demand import make_scenario


def test_defaults_and_profiles():
    seq = SequenceConfig()
    assert (seq.val_sequences, seq.test_sequences, seq.duration_s, seq.rate_hz) == (2, 4, 60.0, 10.0)
    assert seq.frames_per_sequence == 600 and seq.every_steps(0.05) == 2  # 10 Hz = every 2nd 20 Hz step
    assert [seq.split_of(k) for k in range(6)] == ["val"] * 2 + ["test"] * 4
    smoke = load_profile("smoke").sequences
    assert (smoke.num_sequences, smoke.frames_per_sequence) == (2, 20)
    assert load_profile("cpu").sequences == seq


@pytest.mark.parametrize("values, key", [({"duration_s": 0}, "duration_s"), ({"rate_hz": -1}, "rate_hz"),
                                         ({"val_sequences": 0, "test_sequences": 0}, "val_sequences"),
                                         ({"warmup_s": 5000}, "warmup_s"), ({"warmup_s": 40.05}, "warmup_s")])
def test_bad_values_are_one_line_errors(values, key):
    with pytest.raises(ConfigError, match=f"^{key}") as err:
        SequenceConfig(**values)
    assert "\n" not in str(err.value)


def test_rate_must_be_whole_sumo_steps(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("sequences:\n  rate_hz: 3\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: sequences\.rate_hz: 3.0 Hz is not a whole number of SUMO steps"):
        load_profile(f)


@pytest.mark.parametrize("name", ["smoke", "cpu", "paper"])
def test_sequence_scenarios_are_never_frame_scenarios(name):
    """Frame datasets use scenario indices below num_scenarios <= MAX_SCENARIOS; sequences start there."""
    p = load_profile(name)
    seq_indices = {p.sequences.scenario_index(k) for k in range(p.sequences.num_sequences)}
    assert min(seq_indices) == FIRST_SEQUENCE_SCENARIO >= MAX_SCENARIOS > p.dataset.num_scenarios - 1
    with pytest.raises(ConfigError, match="num_scenarios"):
        DatasetConfig(num_scenarios=MAX_SCENARIOS + 1)
    # and the draws differ: no sequence repeats a frame scenario's SUMO seed or demand
    frames = [make_scenario(p.dataset, p.dataset.seed, i) for i in range(p.dataset.num_scenarios)]
    seqs = [make_scenario(p.dataset, p.dataset.seed, i) for i in sorted(seq_indices)]
    assert not {s.seed for s in frames} & {s.seed for s in seqs}
    assert not {s.demand_veh_h for s in frames} & {s.demand_veh_h for s in seqs}
