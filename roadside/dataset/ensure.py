"""A profile's dataset folder (``data/<profile>-<fingerprint>``), recorded only when it is missing or unfinished."""

from __future__ import annotations

import json
from pathlib import Path

from roadside.config import Profile
from roadside.dataset.manifest import dataset_record_fingerprint, run_record, same_data
from roadside.dataset.simulate import simulate
from roadside.paths import DATA_DIR


def default_dataset_dir(profile: Profile) -> Path:
    """``data/<profile>-<fingerprint>``: a new folder whenever a setting the data depends on changes."""

    return DATA_DIR / f"{profile.name}-{dataset_record_fingerprint(profile)}"


def ensure_dataset(profile: Profile, out_dir: str | Path | None = None, workers: int = 2) -> Path:
    """The profile's dataset folder, simulated (or finished, if interrupted) only when its manifest is missing.

    Returns the folder; ``KittiDataset(folder)`` reads it.
    """
    out_dir = Path(out_dir) if out_dir is not None else default_dataset_dir(profile)
    manifest = out_dir / "manifest.json"
    if manifest.is_file():
        record = run_record(profile, profile.dataset.seed, profile.dataset.frames)
        if same_data(json.loads(manifest.read_text()), record):
            return out_dir
    simulate(profile, out_dir, profile.dataset.frames, profile.dataset.seed, workers=workers)
    return out_dir
