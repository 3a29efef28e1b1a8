"""ensure_dataset reuses a folder whose data settings match, whatever the detector sections say."""

import json
from dataclasses import replace

import pytest

from roadside.config import load_profile
from roadside.dataset.ensure import ensure_dataset
from roadside.dataset.manifest import ExportError, claim_folder, run_record


def _fake_finished(folder, profile):
    folder.mkdir(parents=True)
    record = run_record(profile, profile.dataset.seed, profile.dataset.frames)
    (folder / "manifest.json").write_text(json.dumps(record))
    return record


def test_detector_settings_do_not_trigger_a_new_simulation(tmp_path, monkeypatch):
    import roadside.dataset.ensure as export

    def no_simulation(*args, **kwargs):
        raise AssertionError("ensure_dataset simulated although the data settings match")

    monkeypatch.setattr(export, "simulate", no_simulation)
    p = load_profile("smoke")
    _fake_finished(tmp_path / "ds", p)
    tuned = replace(p, detect2d=replace(p.detect2d, train=replace(p.detect2d.train, epochs=7)))
    assert ensure_dataset(tuned, tmp_path / "ds") == tmp_path / "ds"


def test_other_data_settings_do_simulate(tmp_path, monkeypatch):
    import roadside.dataset.ensure as export

    calls = []
    monkeypatch.setattr(export, "simulate", lambda *a, **k: calls.append(a))
    p = load_profile("smoke")
    _fake_finished(tmp_path / "ds", p)
    other = replace(p, dataset=replace(p.dataset, seed=p.dataset.seed + 1))
    ensure_dataset(other, tmp_path / "ds")
    assert len(calls) == 1


def test_claim_accepts_a_resume_with_other_detector_settings_only(tmp_path):
    p = load_profile("smoke")
    (tmp_path / "ds").mkdir()
    claim_folder(tmp_path / "ds", run_record(p, 0, 4))
    tuned = replace(p, detect2d=replace(p.detect2d, model="yolov8n"))
    claim_folder(tmp_path / "ds", run_record(tuned, 0, 4))  # same data: resuming is fine
    with pytest.raises(ExportError, match="another configuration"):
        claim_folder(tmp_path / "ds", run_record(p, 0, 5))
