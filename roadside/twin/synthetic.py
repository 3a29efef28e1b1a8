"""Synthetic frames and GT-derived pseudo-detections, for tests and benchmarks of the fusion and the twin.

**Never a result.** The simulator (``roadside.dataset.simulate``) and the two detectors are the main
path; this module exists so the fusion, the gain and the views can be exercised end to end
without them (and before they are available):

* :func:`pseudo_detections`: detections made from a frame's ground truth with a seeded
  ``np.random.Generator``: LiDAR boxes dropped more often the fewer LiDAR points the object had,
  jittered more with distance, plus scattered false alarms; camera boxes dropped more often the more
  occluded and the smaller, edges jittered by a pixel or two, plus false alarms near the horizon.
* :func:`write_synthetic_dataset`: a small KITTI folder in the simulator's layout (calib, labels,
  meta, flat-shaded images, point clouds on boxes and road rings) from vehicles moving along the
  lanes of the four arms; occlusion comes from the 2D boxes of nearer vehicles, not from a renderer.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from roadside.atomic import write_text_atomic
from roadside.config import RigConfig
from roadside.detections.frames import (
    CameraDetections,
    FrameDetections,
    LidarDetections,
)
from roadside.fusion.lift import road_yaw_prior
from roadside.geometry import (
    box_corners,
    boxes_to_image_2d,
    observation_angle,
    transform_boxes,
    transform_points,
    wrap_angle,
)
from roadside.kitti.calib import Calib, calib_from_rig, format_calib
from roadside.kitti.labels import KittiLabels, write_labels
from roadside.kitti.meta import FrameMeta
from roadside.kitti.png import write_png
from roadside.kitti.velodyne import write_points
from roadside.rig import world_to_lidar

#: ``(l, w, h)`` metres and mix of the synthetic vehicle classes.
SIZES = {"Car": (4.35, 1.8, 1.55), "Van": (5.5, 2.0, 2.3), "Truck": (8.25, 2.45, 3.4), "Bus": (11.5, 2.52, 3.15)}
MIX = (0.7, 0.15, 0.08, 0.07)


# --------------------------------------------------------------------------- pseudo-detections


def pseudo_lidar(boxes_lidar: np.ndarray, types: np.ndarray, num_points: np.ndarray, rng: np.random.Generator,
                 half_points: float = 15.0, false_alarms: float = 1.5, range_m: float = 100.0) -> LidarDetections:
    """LiDAR detections from ground-truth boxes: found with probability ``n / (n + half_points)`` for ``n``
    points on the object, centre jittered by ``0.1 + 0.004 d`` m, size by 4 %, yaw by 0.05 rad;
    ``Poisson(false_alarms)`` extra boxes anywhere in range at low scores."""
    boxes = np.asarray(boxes_lidar, dtype=np.float64).reshape(-1, 7)
    n = np.asarray(num_points, dtype=np.float64)
    p = n / (n + half_points)
    keep = rng.random(len(boxes)) < p
    det = boxes[keep].copy()
    d = np.hypot(det[:, 0], det[:, 1])
    det[:, :2] += rng.normal(0, 1, (len(det), 2)) * (0.1 + 0.004 * d)[:, None]
    det[:, 3:6] *= rng.normal(1, 0.04, (len(det), 3))
    det[:, 6] = wrap_angle(det[:, 6] + rng.normal(0, 0.05, len(det)))
    score = np.clip(0.3 + 0.65 * p[keep] + rng.normal(0, 0.1, len(det)), 0.01, 0.99)
    nf = rng.poisson(false_alarms)
    r, phi = np.sqrt(rng.uniform(16, range_m**2, nf)), rng.uniform(-math.pi, math.pi, nf)
    fa = np.column_stack([r * np.cos(phi), r * np.sin(phi), np.full(nf, -3.17 + 0.8), np.full(nf, 4.3), np.full(nf, 1.8),
                          np.full(nf, 1.6), rng.uniform(-math.pi, math.pi, nf)])
    return LidarDetections(np.vstack([det, fa]), np.r_[score, rng.uniform(0.05, 0.6, nf)],
                           np.r_[np.asarray(types, dtype="<U16")[keep], np.full(nf, "Car")])


def pseudo_camera(bbox: np.ndarray, occluded: np.ndarray, rng: np.random.Generator, width: int = 640,
                  height: int = 480, false_alarms: float = 0.3) -> CameraDetections:
    """2D detections from ground-truth boxes: found with probability 0.97 / 0.8 / 0.4 for occlusion levels
    0 / 1 / 2, halved below 8 px tall; edges jittered by ``1 + 3 %`` of the size; ``Poisson(false_alarms)``
    extra boxes near the horizon. Class ``vehicle`` (the paper's single class)."""
    bbox = np.asarray(bbox, dtype=np.float64).reshape(-1, 4)
    occ = np.clip(np.asarray(occluded, dtype=np.int64), 0, 2)
    p = np.array([0.97, 0.8, 0.4])[occ] * np.where(bbox[:, 3] - bbox[:, 1] < 8, 0.5, 1.0)
    keep = rng.random(len(bbox)) < p
    b = bbox[keep].copy()
    size = np.repeat(np.stack([b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]], -1), 2, axis=1)[:, [0, 2, 1, 3]]
    b += rng.normal(0, 1, b.shape) * (1.0 + 0.03 * size)
    b[:, [0, 2]] = np.clip(np.sort(b[:, [0, 2]], axis=1), 0, width)
    b[:, [1, 3]] = np.clip(np.sort(b[:, [1, 3]], axis=1), 0, height)
    score = np.clip(0.45 + 0.5 * p[keep] + rng.normal(0, 0.08, len(b)), 0.01, 0.99)
    nf = rng.poisson(false_alarms)
    cx, cy = rng.uniform(20, width - 20, nf), rng.uniform(height * 0.38, height * 0.55, nf)
    w, h = rng.uniform(8, 40, nf), rng.uniform(6, 30, nf)
    fa = np.column_stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2])
    return CameraDetections(np.vstack([b, fa]), np.r_[score, rng.uniform(0.05, 0.55, nf)],
                            np.full(len(b) + nf, "vehicle", dtype="<U16"))


def pseudo_detections(dataset, frame_id: str, rng: np.random.Generator) -> FrameDetections:
    """Pseudo-detections of a dataset frame (any ``KittiDataset``, simulated or synthetic) from its ground truth."""
    calib = dataset.calib(frame_id)
    velo = dataset.labels(frame_id, "velo")
    meta = dataset.meta(frame_id)
    lidar = pseudo_lidar(velo.lidar_boxes(calib.Tr_velo_to_cam), velo.type, meta.num_lidar_points, rng)
    cams = []
    for k in range(len(meta.camera_rows)):
        lab = dataset.labels(frame_id, k)
        cams.append(pseudo_camera(lab.bbox, lab.occluded, rng))
    return FrameDetections(lidar, tuple(cams))


# --------------------------------------------------------------------------- a synthetic dataset


def _spawn(rng: np.random.Generator, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``count`` vehicles in the world on the lanes: boxes ``(M, 7)``, types, speeds (m/s along the heading)."""
    names = list(SIZES)
    boxes, types, speeds = [], [], []
    for _ in range(count * 6):
        if len(boxes) == count:
            break
        t = names[rng.choice(4, p=MIX)]
        l, w, h = SIZES[t]
        arm = rng.integers(4)
        lane = rng.choice([-5.25, -1.75, 1.75, 5.25])
        along = rng.uniform(6.0, 98.0)
        c, s = math.cos(arm * math.pi / 2), math.sin(arm * math.pi / 2)
        xy = np.array([along * c - lane * s, along * s + lane * c])
        box = np.array([xy[0], xy[1], h / 2, l, w, h, float(road_yaw_prior(xy))])
        if any(np.hypot(*(b[:2] - box[:2])) < (b[3] + box[3]) / 2 + 1.0 for b in boxes):
            continue
        boxes.append(box)
        types.append(t)
        speeds.append(rng.uniform(0.0, 12.0) if rng.random() < 0.8 else 0.0)
    return np.asarray(boxes).reshape(-1, 7), np.asarray(types, dtype="<U16"), np.asarray(speeds)


def _camera_view(boxes_lidar: np.ndarray, calib: Calib, k: int, width: int, height: int):
    """2D boxes, truncation, visible fraction (nearer 2D boxes cover farther ones) and depth order of camera K."""
    cam = transform_points(calib.lidar_to_camera(k), box_corners(boxes_lidar))
    bbox, trunc, in_front = boxes_to_image_2d(cam, calib.intrinsics(k), width, height)
    depth = np.linalg.norm(cam.mean(1), axis=1)
    ok = in_front & (trunc < 1.0) & ((bbox[:, 2] - bbox[:, 0]) >= 2) & ((bbox[:, 3] - bbox[:, 1]) >= 2)
    visible = np.zeros(len(bbox))
    order = np.flatnonzero(ok)[np.argsort(depth[ok])]
    grid_u = np.linspace(0, 1, 12)
    for rank, i in enumerate(order):
        l, t, r, b = bbox[i]
        us, vs = np.meshgrid(l + grid_u * (r - l), t + grid_u * (b - t))
        covered = np.zeros(us.shape, dtype=bool)
        for j in order[:rank]:
            covered |= (us >= bbox[j, 0]) & (us <= bbox[j, 2]) & (vs >= bbox[j, 1]) & (vs <= bbox[j, 3])
        visible[i] = 1.0 - covered.mean()
    return bbox, trunc, visible, ok & (visible >= 0.05), depth


def _image(bbox: np.ndarray, rows: np.ndarray, depth: np.ndarray, colors: np.ndarray, width: int, height: int,
           horizon_v: float) -> np.ndarray:
    img = np.empty((height, width, 3), dtype=np.uint8)
    hv = int(np.clip(horizon_v, 0, height))
    img[:hv] = (150, 190, 230)
    img[hv:] = (90, 90, 95)
    for i in rows[np.argsort(-depth[rows])]:
        l, t, r, b = np.round(bbox[i]).astype(int)
        img[max(t, 0):max(b, 0), max(l, 0):max(r, 0)] = (np.asarray(colors[i]) * 255).astype(np.uint8)
    return img


def _points(boxes_lidar: np.ndarray, counts: np.ndarray, rig: RigConfig, rng: np.random.Generator) -> np.ndarray:
    """Road rings of the lower beams plus ``counts[i]`` points on each box's top and pole-facing sides."""
    lidar = rig.lidar
    el = np.radians(np.linspace(lidar.upper_fov_deg, lidar.lower_fov_deg, lidar.channels))
    el = el[el < -math.atan(rig.height_m / lidar.range_m)]
    az = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    r = rig.height_m / np.tan(-el)
    rr, aa = np.meshgrid(r, az)
    road = np.column_stack([(rr * np.cos(aa)).ravel(), (rr * np.sin(aa)).ravel(), np.full(rr.size, -rig.height_m),
                            np.full(rr.size, 0.2)])
    parts = [road]
    for box, n in zip(boxes_lidar, counts):
        if n <= 0:
            continue
        local = rng.uniform(-0.5, 0.5, (n, 3)) * box[3:6]
        face = rng.integers(0, 3, n)  # 0: top, 1: side along x, 2: side along y (the pole-facing ones)
        toward = -np.sign((np.array([[math.cos(box[6]), math.sin(box[6])], [-math.sin(box[6]), math.cos(box[6])]])
                           @ box[:2]))
        local[face == 0, 2] = box[5] / 2
        local[face == 1, 0] = toward[0] * box[3] / 2
        local[face == 2, 1] = toward[1] * box[4] / 2
        c, s = math.cos(box[6]), math.sin(box[6])
        xyz = local @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) + box[:3]
        parts.append(np.column_stack([xyz, np.full(n, 0.6)]))
    return np.vstack(parts).astype(np.float32)


def write_synthetic_dataset(root: str | Path, frames_per_scenario: int = 12, scenarios: int = 3, seed: int = 0,
                            rig: RigConfig = RigConfig(), vehicles: int = 18, dt_s: float = 1.0) -> Path:
    """Write a synthetic dataset in the simulator's layout (module docstring); the last scenario is ``test``,
    the one before ``val`` (with three or more scenarios), the rest ``train``. Returns ``root``."""
    root = Path(root)
    t = root / "training"
    k_cams = rig.num_cameras
    for sub in ["velodyne", "calib", "label_velo", "meta"] + [f"{p}_{k}" for k in range(k_cams) for p in ("image", "label")]:
        (t / sub).mkdir(parents=True, exist_ok=True)
    calib = calib_from_rig(rig)
    cam = rig.camera
    horizon_v = cam.cy_px - cam.f_px * math.tan(math.radians(cam.pitch_deg))
    to_lidar = world_to_lidar(rig)
    splits = {"train": [], "val": [], "test": []}
    index = 0
    for sc in range(scenarios):
        rng = np.random.default_rng([seed, sc])
        world, types, speed = _spawn(rng, vehicles)
        colors = rng.uniform(0.1, 0.95, (len(world), 3))
        ids = np.array([f"s{sc}v{i}" for i in range(len(world))])
        split = "test" if sc == scenarios - 1 else ("val" if sc == scenarios - 2 and scenarios >= 3 else "train")
        for j in range(frames_per_scenario):
            fid = f"{index:06d}"
            index += 1
            moved = world.copy()
            moved[:, 0] += np.cos(world[:, 6]) * speed * dt_s * j
            moved[:, 1] += np.sin(world[:, 6]) * speed * dt_s * j
            in_range = np.hypot(moved[:, 0], moved[:, 1]) <= rig.lidar.range_m
            rows = np.flatnonzero(in_range)
            lidar_boxes = transform_boxes(moved[rows], to_lidar)
            dist = np.hypot(lidar_boxes[:, 0], lidar_boxes[:, 1])
            views = [_camera_view(lidar_boxes, calib, k, cam.width_px, cam.height_px) for k in range(k_cams)]
            best_vis = np.max([np.where(v[3], v[2], 0.0) for v in views], axis=0) if len(rows) else np.zeros(0)
            seen_any = np.any([v[3] for v in views], axis=0) if len(rows) else np.zeros(0, bool)
            pts = np.floor(6000.0 / np.maximum(dist, 3.0) ** 1.4 * np.where(seen_any, np.maximum(best_vis, 0.3), 1.0))
            pts[rng.random(len(rows)) < 0.08] = 0  # LiDAR-occluded (e.g. behind a bus) or between beams
            pts = pts.astype(np.int64)
            velo = KittiLabels.from_lidar_boxes(lidar_boxes, calib.Tr_velo_to_cam, types[rows])
            velo = replace(velo, alpha=observation_angle(velo.rotation_y, velo.location))
            write_labels(t / "label_velo" / f"{fid}.txt", velo)
            cam_ids, cam_rows, cam_vis = [], [], []
            for k, (bbox, trunc, vis, keep, depth) in enumerate(views):
                sel = np.flatnonzero(keep)
                sel = sel[np.argsort(depth[sel])]
                occ = np.where(vis[sel] >= 0.8, 0, np.where(vis[sel] >= 0.4, 1, 2))
                lab = KittiLabels.from_lidar_boxes(lidar_boxes[sel], calib.Tr_velo_to_cam, types[rows][sel],
                                                   bbox=bbox[sel], truncated=np.round(trunc[sel], 2), occluded=occ)
                write_labels(t / f"label_{k}" / f"{fid}.txt", lab)
                img = _image(bbox, sel, depth, colors[rows], cam.width_px, cam.height_px, horizon_v)
                write_png(t / f"image_{k}" / f"{fid}.png", img)
                cam_ids.append(ids[rows][sel])
                cam_rows.append(sel.astype(np.int64))
                cam_vis.append(vis[sel])
            write_points(t / "velodyne" / f"{fid}.bin", _points(lidar_boxes, pts, rig, rng))
            write_text_atomic(t / "calib" / f"{fid}.txt", format_calib(calib))
            meta = FrameMeta(frame_id=fid, scenario=sc, time_s=60.0 + j * dt_s, track_id=ids[rows],
                             vtype=np.array([f"{x.lower()}_0" for x in types[rows]]), num_lidar_points=pts,
                             distance_m=dist, camera_track_id=tuple(cam_ids), camera_rows=tuple(cam_rows),
                             camera_visible=tuple(cam_vis))
            write_text_atomic(t / "meta" / f"{fid}.json", meta.to_json())
            splits[split].append(fid)
    (root / "ImageSets").mkdir(exist_ok=True)
    for name, fids in splits.items():
        write_text_atomic(root / "ImageSets" / f"{name}.txt", "".join(f"{f}\n" for f in fids))
    write_text_atomic(root / "manifest.json", json.dumps({"synthetic": True, "seed": seed, "note": "roadside.twin.synthetic: "
                                                    "not the simulator; for tests and benchmarks only"}, indent=1))
    return root
