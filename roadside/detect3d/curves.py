"""Learning curves of PointPillars: AP on the val split after each epoch of a run, from its snapshots.

A run folder keeps the model after every epoch (``snapshots/model-step<steps>.pt``,
:func:`roadside.detect3d.train.save_epoch`). :func:`learning_curve` scores each snapshot on a split
(predictions cached per snapshot file, as for any model) with the one evaluator, in the variant's own
field and over the whole 100 m, per distance band. A run trained before snapshots existed has one
point, its final ``model.pt``.

The curve says whether a budget has run out before the network has: under a one-cycle schedule the
learning rate falls to zero at the planned step, so a curve still rising steeply at its end means
"more steps", a flat one means the setting (range, pillars, z floor) is what limits the AP. The
curves are scored on ``val``; the test split stays for Table 4 alone.
"""

from __future__ import annotations

from pathlib import Path

from roadside.config import Profile
from roadside.detect3d.predict import PillarsDetector, cached_predictions, pillars_prediction_dir
from roadside.detect3d.report import score_predictions, xy_range_of
from roadside.detect3d.speed import torch_threads
from roadside.detect3d.train import load_torch, snapshots

#: The columns of a learning-curve row after ``variant``, ``steps`` and ``epochs``.
CURVE_FIGURES = ("ap3d_r40_iou07", "apbev_r40_iou07", "ap3d_r40_iou05")


def curve_models(run_dir: str | Path) -> list[Path]:
    """The model files of a run's curve: its snapshots by steps, or its ``model.pt`` when it has none."""
    snaps = snapshots(run_dir)
    if snaps:
        return snaps
    final = Path(run_dir) / "model.pt"
    if not final.is_file():
        raise FileNotFoundError(f"{run_dir}: no snapshots/ and no model.pt (not a finished PointPillars run)")
    return [final]


def learning_curve(profile: Profile, run_dir: str | Path, data_root: str | Path, split: str = "val",
                   threads: int = 1, progress: bool = True) -> list[dict]:
    """One row per model of :func:`curve_models`: ``variant``, ``steps``, ``epochs``, then for each of
    :data:`CURVE_FIGURES` the overall and per-band percent in the variant's field (``ap3d_r40_iou07`` ...,
    ``ap3d_r40_iou07_50-100`` ...) and ``ap3d_r40_iou07_100m`` (every vehicle within the LiDAR's range).

    Predictions run on ``threads`` torch threads with the profile's ``detect3d.infer`` settings and are
    cached per snapshot (``RUN/snapshots/pred/<split>-<key>``), so a second call only re-scores.
    """

    infer = profile.detect3d.infer
    rows = []
    for model_path in curve_models(run_dir):
        record = load_torch(model_path)
        detector = PillarsDetector.from_checkpoint(model_path, infer)
        xy = xy_range_of(detector.variant.point_cloud_range)
        with torch_threads(threads):
            pred = cached_predictions(detector, data_root, split,
                                      pillars_prediction_dir(model_path, infer, split, data_root), progress)
        inside = score_predictions(data_root, pred, split, profile.evaluate, xy)
        whole = score_predictions(data_root, pred, split, profile.evaluate, None)
        row = {"variant": str(record["variant_name"]), "steps": int(record.get("steps", 0)),
               "epochs": int(record["epochs"])}
        for key in CURVE_FIGURES:
            row[key] = inside[key]["overall"]
            for band in ("0-30", "30-50", "50-100"):
                row[f"{key}_{band}"] = inside[key].get(band)
        row["ap3d_r40_iou07_100m"] = whole["ap3d_r40_iou07"]["overall"]
        rows.append(row)
    return rows
