"""Results of the LiDAR detectors on a held-out split: AP in and beyond their field, speed, metrics JSON, Tables 4-5.

Every LiDAR detector (a PointPillars variant, the classical baseline) is a callable sweep ->
:class:`~roadside.detections.boxes3d.Detections3D`. Its prediction files are written once per split by
:func:`roadside.detect3d.predict.predict_split` into a cache folder keyed by the model file and the
inference settings, then scored with the one evaluator (``roadside.evaluate``):

* **in coverage** (the headline): only inside the detector's own x-y range (ground truth and
  detections centred outside are ignored, as KITTI and OpenPCDet score a detector within its field):
  ``roadside360`` the +-51.2 m square, ``range100`` the +-102.4 m square, the ``paper`` and
  ``paper_zfixed`` variants x in [0, 69.12), |y| < 39.68 m;
* **whole 100 m**: every ``label_velo`` vehicle within the LiDAR's 100 m, so what lies outside a
  detector's range counts as missed.

Both ignore vehicles without a LiDAR return (the evaluator's default). Figures are percent per
distance band (``0-30``, ``30-50``, ``50-100`` m from the pole) and ``overall``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from roadside.config import Profile, fingerprint
from roadside.config.detect3d import VARIANTS
from roadside.config.evaluate import EvalConfig
from roadside.detect3d.baseline import Baseline3dConfig, detect
from roadside.detect3d.pointpillars.data import frame_boxes
from roadside.detect3d.pointpillars.ops import pillar_statistics
from roadside.detect3d.predict import (
    PillarsDetector,
    cached_predictions,
    pillars_prediction_dir,
)
from roadside.detect3d.speed import time_detector, torch_threads
from roadside.detect3d.train import load_torch
from roadside.detections.boxes3d import Detections3D
from roadside.evaluate.evaluator import evaluate_dataset
from roadside.geometry import points_in_boxes
from roadside.jsonio import write_json
from roadside.kitti.dataset import KittiDataset
from roadside.paper import RESULTS, TABLE_5

#: Evaluator band names -> the names of ``detect3d.json``.
BANDS = {"0-30m": "0-30", "30-50m": "30-50", "50-100m": "50-100", "overall": "overall"}
#: What ``overall`` and the bands of the headline figures are computed over.
REGION_NOTE = ("in coverage: ground truth and detections whose centre lies outside the detector's own x-y range "
               "(xy_range, lidar frame, metres) are ignored; vehicles without a LiDAR return are ignored; "
               "the whole_100m block scores every vehicle of label_velo (LiDAR range 100 m)")


def xy_range_of(point_cloud_range: Sequence[float]) -> tuple[float, float, float, float]:
    """``(x_min, y_min, x_max, y_max)`` of a ``(x_min, y_min, z_min, x_max, y_max, z_max)`` point-cloud range.

    >>> xy_range_of((0.0, -39.68, -3.0, 69.12, 39.68, 1.0))
    (0.0, -39.68, 69.12, 39.68)
    """
    r = tuple(float(v) for v in point_cloud_range)
    return (r[0], r[1], r[3], r[4])


def _bands(values: dict) -> dict:
    return {BANDS.get(k, k): (None if v is None or (isinstance(v, float) and math.isnan(v)) else round(float(v), 2))
            for k, v in values.items()}


def score_predictions(data_root: str | Path, pred_dir: str | Path, split: str, config: EvalConfig,
                      xy_range: Sequence[float] | None = None) -> dict:
    """The figures of one prediction folder on a split, percent per band.

    Args:
        data_root: dataset folder. pred_dir: holds ``label_velo/ID.txt``. split: e.g. ``"test"``.
        config: the profile's ``evaluate`` section; its IoU thresholds must include 0.7 and 0.5.
        xy_range: score only inside this region (``None``: everything within the LiDAR's range).

    Returns:
        ``ap3d_r40_iou07``, ``apbev_r40_iou07``, ``ap3d_r11_iou07``, ``ap3d_r40_iou05``,
        ``apbev_r40_iou05`` (band -> percent), ``recall`` and ``precision`` (3D, IoU 0.7, at the
        operating score threshold, band -> percent), ``num_gt`` (counted vehicles per band),
        ``operating_threshold`` and ``xy_range``.
    """

    have = {round(t, 6) for t in config.iou_thresholds}
    if not {0.7, 0.5} <= have:
        raise ValueError(f"the evaluate config needs IoU thresholds 0.7 and 0.5, has {sorted(have)}")
    ev3 = evaluate_dataset(data_root, pred_dir, split, "3d", config=config, xy_range=xy_range)
    evb = evaluate_dataset(data_root, pred_dir, split, "bev", config=config, xy_range=xy_range)
    num_gt = {BANDS.get(k, k): int(v) for k, v in ev3.to_dict()["num_gt"].items()}
    return {"ap3d_r40_iou07": _bands(ev3.ap_r40(0.7)), "apbev_r40_iou07": _bands(evb.ap_r40(0.7)),
            "ap3d_r11_iou07": _bands(ev3.ap_r11(0.7)), "ap3d_r40_iou05": _bands(ev3.ap_r40(0.5)),
            "apbev_r40_iou05": _bands(evb.ap_r40(0.5)), "recall": _bands(ev3.recall(0.7)),
            "precision": _bands(ev3.precision(0.7)), "num_gt": num_gt,
            "operating_threshold": config.operating_threshold,
            "xy_range": None if xy_range is None else [float(v) for v in xy_range]}












def pillars_results(profile: Profile, variant_name: str, data_root: str | Path, model_path: str | Path,
                    train_result=None, split: str = "test", speed_sweeps: int = 20, threads: int = 1,
                    progress: bool = True) -> dict:
    """The ``detect3d.json`` entry of one trained PointPillars variant on a held-out split.

    The headline figures (``ap3d_r40_iou07`` ... ``recall``) are in coverage (the variant's own x-y
    range); ``whole_100m`` holds the same figures over every vehicle within the LiDAR's range.
    ``fps_cpu`` is the median of the first ``speed_sweeps`` sweeps of the split, on ``threads``
    torch threads (the predictions run on as many), with the profile's inference settings. ``epochs``, ``train_frames``,
    ``train_minutes`` come from the run (``train_result``, a :class:`~roadside.detect3d.train.TrainResult`,
    or the checkpoint's record).
    """

    infer = profile.detect3d.infer
    detector = PillarsDetector.from_checkpoint(model_path, infer)
    xy = xy_range_of(detector.variant.point_cloud_range)
    with torch_threads(threads):
        pred = cached_predictions(detector, data_root, split, pillars_prediction_dir(model_path, infer, split, data_root),
                                  progress)
    inside = score_predictions(data_root, pred, split, profile.evaluate, xy)
    whole = score_predictions(data_root, pred, split, profile.evaluate, None)
    ds = KittiDataset(data_root)
    speed = time_detector(detector, [ds.points(f) for f in ds.frame_ids(split)[:speed_sweeps]], threads=threads)
    record = load_torch(model_path)
    entry = {k: inside[k] for k in ("ap3d_r40_iou07", "apbev_r40_iou07", "ap3d_r11_iou07", "ap3d_r40_iou05",
                                    "apbev_r40_iou05", "recall", "precision", "num_gt")}
    entry.update({
        "fps_cpu": speed["fps"],
        "epochs": int(train_result.epochs_done if train_result is not None else record["epochs"]),
        "train_frames": int(train_result.train_frames if train_result is not None else record["train_frames"]),
        "train_minutes": round(float(train_result.train_minutes if train_result is not None
                                     else record["train_minutes"]), 2),
        "train_steps": int(train_result.steps_done if train_result is not None else record.get("steps", 0)),
        "variant": variant_name, "profile": profile.name, "split": split,
        "overall_over": "in_coverage", "xy_range": list(xy), "region": REGION_NOTE,
        "point_cloud_range": [float(v) for v in detector.variant.point_cloud_range],
        "voxel_size": [float(v) for v in detector.variant.voxel_size],
        "speed": speed, "operating_threshold": inside["operating_threshold"],
        "whole_100m": {k: whole[k] for k in ("ap3d_r40_iou07", "apbev_r40_iou07", "ap3d_r11_iou07",
                                              "ap3d_r40_iou05", "apbev_r40_iou05", "recall", "num_gt")},
        "model": str(model_path),
    })
    return entry


def baseline_results(profile: Profile, data_root: str | Path, cache_dir: str | Path, config=None,
                     split: str = "test", speed_sweeps: int = 20, progress: bool = True) -> dict:
    """The figures of the classical detector (``roadside.detect3d.baseline``) on a split, in the same form.

    Its field is the square it searches (``half_extent_m``); ``cache_dir`` is keyed here by its settings.
    """

    config = config or Baseline3dConfig(road_z=-profile.rig.height_m)
    h = config.half_extent_m
    xy = (-h, -h, h, h)
    detector = functools.partial(detect, config=config)
    pred = cached_predictions(detector, data_root, split, Path(cache_dir) / f"{split}-{fingerprint(config)}", progress)
    inside = score_predictions(data_root, pred, split, profile.evaluate, xy)
    whole = score_predictions(data_root, pred, split, profile.evaluate, None)
    ds = KittiDataset(data_root)
    speed = time_detector(detector, [ds.points(f) for f in ds.frame_ids(split)[:speed_sweeps]], threads=1)
    entry = {k: inside[k] for k in ("ap3d_r40_iou07", "apbev_r40_iou07", "ap3d_r11_iou07", "ap3d_r40_iou05",
                                    "apbev_r40_iou05", "recall", "precision", "num_gt")}
    entry.update({"fps_cpu": speed["fps"], "speed": speed, "split": split, "overall_over": "in_coverage",
                  "xy_range": list(xy), "region": REGION_NOTE, "config": dataclasses.asdict(config),
                  "whole_100m": {k: whole[k] for k in ("ap3d_r40_iou07", "apbev_r40_iou07", "ap3d_r11_iou07",
                                                        "ap3d_r40_iou05", "apbev_r40_iou05", "recall", "num_gt")}})
    return entry


def write_metrics(results_dir, name: str, entries: dict) -> Path:
    """Write ``entries`` (name -> figures) to ``<results_dir>/metrics/<name>.json`` atomically.

    ``results_dir`` is a :class:`roadside.paths.ResultsPaths` (or a folder). NaN becomes null.
    """
    metrics = Path(results_dir.metrics) if hasattr(results_dir, "metrics") else Path(results_dir) / "metrics"
    metrics.mkdir(parents=True, exist_ok=True)
    path = metrics / f"{name}.json"
    write_json(path, entries)
    return path


# --------------------------------------------------------------------------- tables

#: The paper's PointPillars figures, for the tables' "paper" column (roadside.paper.RESULTS).
def _paper_pointpillars() -> str:
    return (f"about {RESULTS['pointpillars_map_percent']:.0f} % mAP; "
            f"{RESULTS['pointpillars_fps_gpu_tensorrt']:.0f} FPS on GPU/TensorRT")


def _fmt_range(xy) -> str:
    x0, y0, x1, y1 = xy
    return f"x [{x0:g}, {x1:g}), y [{y0:g}, {y1:g}) m"


def table4_rows(entries: dict, baseline: dict | None = None) -> list[dict]:
    """Table 4 remade: one row per LiDAR detector on the held-out split (``entries``: name ->
    :func:`pillars_results`, ``baseline``: :func:`baseline_results`); AP in percent, in coverage unless
    the column says ``100 m``; frames/s on the CPU (one torch thread, one sweep at a time)."""
    rows = []
    named = [(f"PointPillars ({name})", e) for name, e in entries.items()]
    if baseline is not None:
        named.append(("classical: ground removal + clustering + L-shape fit", baseline))
    for label, e in named:
        w = e["whole_100m"]
        rows.append({
            "detector": label,
            "trained": (f"{e['profile']} budget: {e.get('train_steps', 0):,} steps ({e['epochs']} epochs x "
                        f"{e['train_frames']} frames), {e['train_minutes']:.0f} min" if "train_minutes" in e
                        else "no training"),
            "coverage": _fmt_range(e["xy_range"]),
            "AP3D R40 0.7": e["ap3d_r40_iou07"]["overall"],
            "AP3D 0-30 m": e["ap3d_r40_iou07"]["0-30"],
            "AP3D 30-50 m": e["ap3d_r40_iou07"]["30-50"],
            "AP3D 50-100 m": e["ap3d_r40_iou07"]["50-100"],
            "APBEV R40 0.7": e["apbev_r40_iou07"]["overall"],
            "AP3D R11 0.7": e["ap3d_r11_iou07"]["overall"],
            "AP3D R40 0.5": e["ap3d_r40_iou05"]["overall"],
            "AP3D R40 0.7, 100 m": w["ap3d_r40_iou07"]["overall"],
            "APBEV R40 0.7, 100 m": w["apbev_r40_iou07"]["overall"],
            "CPU frames/s": e["fps_cpu"],
            "paper": _paper_pointpillars() if label.startswith("PointPillars") else "",
        })
    return rows


#: Column order of :func:`table5_rows`.
TABLE5_COLUMNS = ("detector", "parameter", "paper (Table 5)", "ours, paper profile",
                  *(f"ours, cpu profile, {v} variant" for v in VARIANTS), "ours, cpu profile (camera)")


def table5_rows(paper_profile: Profile, cpu_profile: Profile, cpu_runs: dict | None = None) -> list[dict]:
    """Table 5 (hyper-parameters) from the configs beside the paper's values (``roadside.paper.TABLE_5``).

    Columns: the paper's value, ours under the ``paper`` profile (its Table 5 setting), and under the
    ``cpu`` profile for each PointPillars variant (step budgets; ``cpu_runs``, name -> ``TrainResult``,
    adds the epochs and steps the budget held) and for the camera detector.
    """

    pp, yolo = TABLE_5["PointPillars"], TABLE_5["YOLOv5"]
    rows = []

    def pillars_row(parameter: str, paper_value, get):
        row = {"detector": "PointPillars", "parameter": parameter, "paper (Table 5)": paper_value,
               "ours, paper profile": get(paper_profile, "paper")}
        for v in VARIANTS:
            row[f"ours, cpu profile, {v} variant"] = get(cpu_profile, v)
        row["ours, cpu profile (camera)"] = ""
        rows.append(row)

    def epochs(profile: Profile, v: str):
        steps = profile.detect3d.train.steps_for(v)
        if steps is None:
            return profile.detect3d.train.epochs
        text = f"{steps:,} steps budget"
        run = (cpu_runs or {}).get(v) if profile is cpu_profile else None
        if run is not None:
            text += f": {run.epochs_done} epochs, {run.steps_done} steps"
        return text

    pillars_row("point cloud range [m]", pp["range_m"], lambda p, v: p.detect3d.variant(v).point_cloud_range)
    pillars_row("voxel size [m]", pp["voxel_size_m"], lambda p, v: p.detect3d.variant(v).voxel_size)
    pillars_row("classes", pp["num_classes"], lambda p, v: p.detect3d.variant(v).num_classes)
    pillars_row("learning rate", pp["lr"], lambda p, v: p.detect3d.train.lr)
    pillars_row("batch size", pp["batch_size"], lambda p, v: p.detect3d.train.batch_size)
    pillars_row("epochs", pp["epochs"], epochs)
    d2p, d2c = paper_profile.detect2d, cpu_profile.detect2d

    def yolo_row(parameter: str, paper_value, get):
        rows.append({"detector": "YOLOv5", "parameter": parameter, "paper (Table 5)": paper_value,
                     "ours, paper profile": get(d2p), **{f"ours, cpu profile, {v} variant": "" for v in VARIANTS},
                     "ours, cpu profile (camera)": get(d2c)})

    yolo_row("model", "YOLOv5 (size not stated)", lambda d: d.model)
    yolo_row("classes", yolo["num_classes"], lambda d: 1 if d.single_class else 4)
    yolo_row("learning rate", yolo["lr"], lambda d: d.train.lr0)
    yolo_row("batch size", yolo["batch_size"], lambda d: d.train.batch)
    yolo_row("epochs", yolo["epochs"], lambda d: (f"{d.train.time_hours:g} h budget (cap {d.train.epochs} epochs)"
                                                  if d.train.time_hours else d.train.epochs))
    return rows




def pillar_statistics_rows(sweeps: Sequence[np.ndarray], variants: dict,
                           boxes: Sequence[np.ndarray] | None = None) -> list[dict]:
    """Per variant (name -> ``PillarsVariant``): what its range and pillars keep of the sweeps, means
    over the sweeps of :func:`roadside.detect3d.pointpillars.ops.pillar_statistics` (fractions as percent). With the
    sweeps' vehicle ``boxes`` (``(M, 7)`` each), also the share of the returns on vehicles (inside
    their x-y range) that fall below the z floor or above the ceiling."""

    rows = []
    on_vehicle = None if boxes is None else [points_in_boxes(p, b) for p, b in zip(sweeps, boxes)]
    for name, v in variants.items():
        stats = [pillar_statistics(p, v.point_cloud_range, v.voxel_size, v.max_points_per_pillar) for p in sweeps]
        mean = {k: float(np.mean([s[k] for s in stats])) for k in stats[0]}
        nx, ny = v.grid_size
        row = {"variant": name, "grid (nx x ny)": f"{nx} x {ny}", "points per sweep": round(mean["points"]),
               "in x-y range %": 100 * mean["frac_in_xy"], "below z floor %": 100 * mean["frac_below_z"],
               "above z ceiling %": 100 * mean["frac_above_z"], "kept %": 100 * mean["frac_kept"],
               "pillars": round(mean["pillars"]), "grid occupied %": 100 * mean["frac_grid_occupied"],
               "points per pillar": mean["mean_points_per_pillar"],
               f"pillars over N={v.max_points_per_pillar} %": 100 * mean["frac_pillars_full"]}
        if on_vehicle is not None:
            r = v.point_cloud_range
            veh = np.concatenate([p[m, :3] for p, m in zip(sweeps, on_vehicle)] + [np.zeros((0, 3))])
            veh = veh[(veh[:, 0] >= r[0]) & (veh[:, 0] < r[3]) & (veh[:, 1] >= r[1]) & (veh[:, 1] < r[4])]
            n = max(len(veh), 1)
            row["vehicle returns below floor %"] = 100 * float(np.sum(veh[:, 2] < r[2])) / n
            row["vehicle returns above ceiling %"] = 100 * float(np.sum(veh[:, 2] >= r[5])) / n
        rows.append(row)
    return rows


def eq10_rows(detections: Detections3D, limit: int = 5) -> list[dict]:
    """The first ``limit`` detections twice: our box layout ``(x, y, z, l, w, h, yaw)`` and the paper's
    Eq. (10) row ``[x, y, z, w, l, h, theta, c, s]`` (``Detections3D.eq10``), rounded for a table."""
    rows = []
    ours = detections.boxes[:limit]
    eq10 = detections.eq10()[:limit]
    for b, e in zip(ours, eq10):
        rows.append({"ours (x, y, z, l, w, h, yaw)": tuple(round(float(v), 2) for v in b),
                     "Eq. (10) [x, y, z, w, l, h, theta, c, s]": tuple(round(float(v), 2) for v in e)})
    return rows


#: The figures :func:`band_rows` shows, with their labels.
BAND_METRICS = {"ap3d_r40_iou07": "AP3D R40 IoU 0.7", "apbev_r40_iou07": "APBEV R40 IoU 0.7",
                "ap3d_r11_iou07": "AP3D R11 IoU 0.7", "ap3d_r40_iou05": "AP3D R40 IoU 0.5",
                "recall": "recall (3D IoU 0.7, score >= threshold)", "num_gt": "vehicles counted"}


def band_rows(entries: dict) -> list[dict]:
    """One row per detector, figure and region (in coverage / whole 100 m), one column per band:
    the AP tables of the notebook (``entries``: name -> figures of this module)."""
    rows = []
    for name, e in entries.items():
        for key, label in BAND_METRICS.items():
            for region, block in (("in coverage", e), ("whole 100 m", e["whole_100m"])):
                if key in block:
                    rows.append({"detector": name, "figure": label, "region": region,
                                 **{f"{b} m" if b != "overall" else b: block[key].get(b) for b in
                                    ("0-30", "30-50", "50-100", "overall")}})
    return rows


def busiest_frame(dataset, frame_ids: Sequence[str], min_points: int = 1) -> str:
    """The frame of ``frame_ids`` with the most vehicles having at least ``min_points`` LiDAR returns
    (the first such frame on a tie), for the bird's-eye views."""

    if not len(frame_ids):
        raise ValueError("busiest_frame needs at least one frame id")
    counts = [len(frame_boxes(dataset, f, min_points).boxes) for f in frame_ids]
    return frame_ids[int(np.argmax(counts))]
