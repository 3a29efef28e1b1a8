"""Condition test sets end to end on a tiny run of the real stack: one frame of the smoke test scenario, rendered
once and written under clear, fog, rain and night; the same traffic and labels, different sensor data."""

import json
from dataclasses import replace

import numpy as np
import pytest

from roadside.config import load_profile
from roadside.dataset.conditions import condition_tasks, default_conditions_dir, ensure_condition_sets
from roadside.kitti.dataset import KittiDataset

pytestmark = pytest.mark.slow

NAMES = ("clear", "fog_50", "rain_20", "night")


@pytest.fixture(scope="module")
def profile():
    p = load_profile("smoke")
    return replace(p, conditions=replace(p.conditions, test=NAMES, test_scenarios=1, frames_per_scenario=1))


@pytest.fixture(scope="module")
def sets(tmp_path_factory, profile):
    return ensure_condition_sets(profile, tmp_path_factory.mktemp("cond"), workers=1, progress=False)


def _files(folder, sub, fid):
    return (folder / "training" / sub / fid).read_bytes()


def test_tasks_are_the_frame_datasets_test_frames(profile, tmp_path):
    tasks = condition_tasks(profile, {c: tmp_path / c.name for c in profile.conditions.conditions})
    assert [(t.scenario_index, t.first_id, t.frames) for t in tasks] == [(2, 12, 1)]  # smoke: test = scenario 2
    assert {c.name for c, _ in tasks[0].targets(0)} == set(NAMES)
    assert default_conditions_dir(profile).name.startswith("smoke-cond-")


def test_same_seed_same_labels_different_sensors(sets):
    clear = sets["clear"]
    for name in NAMES[1:]:
        other = sets[name]
        for sub in ("label_velo", "label_0", "label_3", "calib"):
            assert _files(other, sub, "000012.txt") == _files(clear, sub, "000012.txt")
        meta_c = json.loads(_files(clear, "meta", "000012.json"))
        meta_o = json.loads(_files(other, "meta", "000012.json"))
        assert meta_o.pop("condition")["name"] == name and "condition" not in meta_c
        assert meta_o == meta_c  # the traffic and the truth, object for object
        assert _files(other, "image_0", "000012.png") != _files(clear, "image_0", "000012.png")
    for name in ("fog_50", "rain_20"):
        assert _files(sets[name], "velodyne", "000012.bin") != _files(clear, "velodyne", "000012.bin")
    assert _files(sets["night"], "velodyne", "000012.bin") == _files(clear, "velodyne", "000012.bin")  # LiDAR unaffected
    manifest = json.loads((sets["fog_50"] / "manifest.json").read_text())
    assert manifest["condition"]["name"] == "fog_50" and manifest["splits"] == {"test": 1, "train": 0, "val": 0}


def test_fog_thins_far_returns_and_adds_near_ones(sets):
    clear = np.linalg.norm(KittiDataset(sets["clear"]).points("000012")[:, :3], axis=1)
    fog = np.linalg.norm(KittiDataset(sets["fog_50"]).points("000012")[:, :3], axis=1)
    assert np.sum(fog > 40) < 0.5 * np.sum(clear > 40)
    assert np.sum(fog < 8) > np.sum(clear < 8)
    rain = np.linalg.norm(KittiDataset(sets["rain_20"]).points("000012")[:, :3], axis=1)
    # 20 mm/h attenuates far less than fog of 50 m (a visibility of 2 km): returns may survive, but their ranges jitter
    assert len(rain) <= len(clear) and np.sum(rain > 40) <= np.sum(clear > 40)
    if len(rain) == len(clear):
        assert np.abs(np.sort(rain) - np.sort(clear)).max() > 0.1


def test_fogged_image_tends_to_the_airlight_with_depth(sets, profile):
    airlight = np.asarray(profile.conditions.fog.airlight_rgb) * 255
    clear = KittiDataset(sets["clear"]).image("000012", 0).astype(float)
    fog = KittiDataset(sets["fog_50"]).image("000012", 0).astype(float)
    h = clear.shape[0]
    horizon, road = slice(int(0.30 * h), int(0.40 * h)), slice(int(0.85 * h), h)  # far (near the horizon) / near
    far_gap = np.abs(fog[horizon] - airlight).mean()
    near_gap = np.abs(fog[road] - airlight).mean()
    assert far_gap < near_gap
    assert np.abs(fog - airlight).mean() < np.abs(clear - airlight).mean()


def test_night_is_darker_and_resume_records_nothing(sets, profile, tmp_path_factory):
    day = KittiDataset(sets["clear"]).image("000012", 1).astype(float).mean()
    night = KittiDataset(sets["night"]).image("000012", 1).astype(float).mean()
    assert night < 0.6 * day
    stamp = (sets["night"] / "manifest.json").stat().st_mtime_ns
    again = ensure_condition_sets(profile, sets["night"].parent, workers=1, progress=False)
    assert again == sets and (sets["night"] / "manifest.json").stat().st_mtime_ns == stamp


def test_condition_sequences_are_contiguous_and_share_their_labels(profile, tmp_path):
    """Three frames of the smoke test sequence at 10 Hz under clear and night: the same ids and labels, one
    sequence, the night darker; recording again writes nothing."""
    from roadside.dataset.conditions import ensure_condition_sequences
    from roadside.twin.gain import load_split
    from roadside.twin.tracking import sequences_of

    seqs = ensure_condition_sequences(profile, ("clear", "night"), sequences=1, seconds=0.3, root=tmp_path,
                                      workers=1, progress=False)
    clear, night = KittiDataset(seqs["clear"]), KittiDataset(seqs["night"])
    ids = clear.frame_ids("test")
    assert len(ids) == 3 and ids == night.frame_ids("test") and [int(i) for i in ids] == [0, 1, 2]
    assert all(_files(seqs["clear"], "label_velo", f"{i}.txt") == _files(seqs["night"], "label_velo", f"{i}.txt")
               for i in ids)
    times = [clear.meta(i).time_s for i in ids]
    assert np.allclose(np.diff(times), 1.0 / profile.sequences.rate_hz)
    assert night.image(ids[0], 0).mean() < clear.image(ids[0], 0).mean()
    truths, _, _ = load_split(seqs["clear"], seqs["clear"], "test", profile, missing="empty")
    assert sequences_of(truths) == [[0, 1, 2]]
    stamp = (seqs["night"] / "manifest.json").stat().st_mtime_ns
    again = ensure_condition_sequences(profile, ("clear", "night"), sequences=1, seconds=0.3, root=tmp_path,
                                       workers=1, progress=False)
    assert again == seqs and (seqs["night"] / "manifest.json").stat().st_mtime_ns == stamp
