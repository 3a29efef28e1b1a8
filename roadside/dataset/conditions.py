"""Condition test sets: the frame dataset's test scenarios recorded again under rain, fog and night.

``ensure_condition_sets(profile)`` fills, for each condition of ``profile.conditions.test``,
``data/<profile>-cond-<fingerprint>/<condition>/`` (beside the frame dataset, which it leaves alone)
with the KITTI layout of :mod:`roadside.dataset.simulate`: the first ``test_scenarios`` test scenarios
of the frame dataset (same seed, same scenario indices, same frame ids), the first
``frames_per_scenario`` frames of each, every frame listed in ``ImageSets/test.txt`` (train and val are
empty: detectors are trained and their thresholds chosen on the clear frame dataset).

Each scenario is simulated and observed exactly as in the frame dataset (same traffic, same clear
sensors, same labels); the condition then changes only the images and the sweep
(:mod:`roadside.sensors.conditions`), so two condition folders differ in ``image_K`` and ``velodyne``
only, and a frame's meta names its condition. The recording is atomic and resumable as ``simulate``'s
(the same process pool, a frame complete when its meta exists, the manifest written last).
"""

from __future__ import annotations

import json
from pathlib import Path

from roadside.config import Profile, fingerprint, to_dict
from roadside.config.conditions import Condition, parse_condition
from roadside.dataset.manifest import DATASET_VERSION, ExportError, road_user_record, run_record, same_data
from roadside.dataset.record import ScenarioTask
from roadside.dataset.simulate import finish_folder, frames_per_scenario, prepare_folder, run_scenarios
from roadside.kitti.dataset import SPLITS
from roadside.paths import DATA_DIR
from roadside.sensors.conditions import MODEL_VERSION

#: The version of the sensor models, in every condition set's record (:data:`roadside.sensors.conditions.MODEL_VERSION`).
CONDITION_VERSION = MODEL_VERSION


def condition_record(profile: Profile, condition: Condition) -> dict:
    """The run record of one condition set (``.run.json``, the manifest): the frame record plus the condition."""
    cond = profile.conditions
    record = run_record(profile, profile.dataset.seed, profile.dataset.frames)
    models = {"fog": cond.fog, "rain": cond.rain, "night": cond.night}
    settings = {"name": condition.name, "test_scenarios": cond.test_scenarios,
                "frames_per_scenario": cond.frames_per_scenario,
                "model": to_dict(models[condition.kind]) if condition.kind in models else None}
    return {**record, "condition_version": CONDITION_VERSION, "condition": settings}


def conditions_fingerprint(profile: Profile) -> str:
    """Hash of what a profile's condition sets depend on: the frame data's sections and the conditions section
    (minus the list of conditions: adding one keeps the others' folders)."""
    cond = profile.conditions
    return fingerprint({"version": DATASET_VERSION, "condition_version": CONDITION_VERSION, "rig": profile.rig,
                        "traffic": profile.traffic, "dataset": profile.dataset, "labels": profile.labels,
                        "scenarios": [cond.test_scenarios, cond.frames_per_scenario], **road_user_record(profile)})


def default_conditions_dir(profile: Profile) -> Path:
    """``data/<profile>-cond-<fingerprint>``: one sub-folder per condition."""
    return DATA_DIR / f"{profile.name}-cond-{conditions_fingerprint(profile)}"


def condition_tasks(profile: Profile, folders: dict[Condition, Path]) -> list[ScenarioTask]:
    """The frame dataset's test scenarios (the first ``test_scenarios``), frame ids as in the frame dataset,
    each frame observed once and written to every condition's folder."""
    ds, cond = profile.dataset, profile.conditions
    counts = frames_per_scenario(ds.frames, ds.num_scenarios)
    firsts = [sum(counts[:i]) for i in range(ds.num_scenarios)]
    test = [i for i in range(ds.num_scenarios) if ds.split_of(i) == "test" and counts[i] > 0]
    if cond.test_scenarios:
        test = test[:cond.test_scenarios]
    if not test:
        raise ExportError(f"profile {profile.name}: the frame dataset has no test scenario to record conditions of")
    n = [counts[i] if not cond.frames_per_scenario else min(counts[i], cond.frames_per_scenario) for i in test]
    outputs = tuple(folders.items())
    return [ScenarioTask(profile, outputs[0][1], ds.seed, i, firsts[i], k, outputs=outputs) for i, k in zip(test, n)]


def _record_folders(profile: Profile, records: dict[Condition, dict], root: Path, tasks_of, workers: int,
                    progress: bool, desc: str) -> dict[str, Path]:
    """Record every condition of ``records`` into ``root/<name>/`` together (each frame rendered once, the tasks
    ``tasks_of(folders)`` writing to every folder), every frame listed as test; ``name -> folder``."""
    if workers < 1:
        raise ExportError(f"--workers must be at least 1, got {workers}")
    folders = {c: root / c.name for c in records}
    for c, folder in folders.items():
        prepare_folder(profile, folder, records[c])
    results = run_scenarios(tasks_of(folders), workers, desc=desc, progress=progress)
    for c, folder in folders.items():
        splits: dict[str, list[str]] = {name: [] for name in SPLITS}
        for ids in results:
            splits["test"].extend(ids)
        finish_folder(folder, records[c], splits)
    return {c.name: folder for c, folder in folders.items()}


def simulate_conditions(profile: Profile, names: list[str] | tuple[str, ...], root: str | Path, workers: int = 1,
                        progress: bool = True) -> dict[str, Path]:
    """Record the condition sets ``names`` into ``root/<name>/`` together (each frame rendered once),
    resuming what is there; ``name -> folder``."""
    root = Path(root)
    records = {c: condition_record(profile, c) for c in (parse_condition(n) for n in names)}
    return _record_folders(profile, records, root, lambda folders: condition_tasks(profile, folders), workers,
                           progress, f"conditions {root.name}")


def ensure_condition_sets(profile: Profile, root: str | Path | None = None, workers: int = 1,
                          progress: bool = True) -> dict[str, Path]:
    """Every condition set of ``profile.conditions.test``: ``name -> folder``, in the profile's order; the
    sets whose manifest is missing or stale are recorded (together)."""
    root = Path(root if root is not None else default_conditions_dir(profile))
    names = [parse_condition(n).name for n in profile.conditions.test]
    missing = []
    for name in names:
        manifest = root / name / "manifest.json"
        record = condition_record(profile, parse_condition(name))
        if not (manifest.is_file() and same_data(json.loads(manifest.read_text()), record)):
            missing.append(name)
    if missing:
        simulate_conditions(profile, missing, root, workers=workers, progress=progress)
    return {name: root / name for name in names}


def condition_sequence_record(profile: Profile, condition: Condition, sequences: int, seconds: float) -> dict:
    """The run record of one condition sequence set: the condition set's record plus which sequences, how long."""
    seq = {**to_dict(profile.sequences), "test_sequences_recorded": int(sequences), "seconds": float(seconds)}
    return {**condition_record(profile, condition), "sequences": seq}


def condition_sequences_dir(profile: Profile, sequences: int, seconds: float) -> Path:
    """``data/<profile>-condseq-<fingerprint>``: one sub-folder per condition."""
    key = fingerprint({"version": DATASET_VERSION, "condition_version": CONDITION_VERSION, "rig": profile.rig,
                       "traffic": profile.traffic, "dataset": profile.dataset, "labels": profile.labels,
                       "sequences": profile.sequences, "recorded": [int(sequences), float(seconds)],
                       **road_user_record(profile)})
    return DATA_DIR / f"{profile.name}-condseq-{key}"


def condition_sequence_tasks(profile: Profile, folders: dict[Condition, Path], sequences: int,
                             seconds: float) -> list[ScenarioTask]:
    """The first ``sequences`` test sequences of the profile's sequence set (:mod:`roadside.dataset.sequences`:
    the same scenarios, warm-up and rate), their first ``seconds`` each, every frame written to every folder."""
    seq = profile.sequences
    step = profile.traffic.step_length_s
    n = max(1, min(seq.frames_per_sequence, int(round(seconds * seq.rate_hz))))
    test = [k for k in range(seq.num_sequences) if seq.split_of(k) == "test"][:sequences]
    if not test:
        raise ExportError(f"profile {profile.name}: its sequences have no test sequence to record conditions of")
    outputs = tuple(folders.items())
    return [ScenarioTask(profile, outputs[0][1], profile.dataset.seed, seq.scenario_index(k), i * n, n,
                         warmup_s=seq.warmup_s + step, every_steps=seq.every_steps(step), outputs=outputs)
            for i, k in enumerate(test)]


def ensure_condition_sequences(profile: Profile, names: list[str] | tuple[str, ...], sequences: int = 1,
                               seconds: float = 20.0, root: str | Path | None = None, workers: int = 1,
                               progress: bool = True) -> dict[str, Path]:
    """The profile's first ``sequences`` test sequences (their first ``seconds``) under each condition of
    ``names``, for the tracker per condition: ``name -> folder``; missing or stale ones are recorded together.
    Frame ids are contiguous per sequence, so :func:`roadside.twin.tracking.sequences_of` finds them."""
    root = Path(root if root is not None else condition_sequences_dir(profile, sequences, seconds))
    conditions = [parse_condition(n) for n in names]
    records = {c: condition_sequence_record(profile, c, sequences, seconds) for c in conditions}
    missing = {c: r for c, r in records.items()
               if not ((root / c.name / "manifest.json").is_file()
                       and same_data(json.loads((root / c.name / "manifest.json").read_text()), r))}
    if missing:
        _record_folders(profile, missing, root,
                        lambda folders: condition_sequence_tasks(profile, folders, sequences, seconds), workers,
                        progress, f"condition sequences {root.name}")
    return {c.name: root / c.name for c in conditions}
