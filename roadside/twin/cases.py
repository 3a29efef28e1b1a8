"""Frames that show the two sensors covering for each other (Fig. 6), found automatically, and Fig. 5's frame.

Two kinds of case, per ground-truth object and camera K (``T`` the two thresholds of the fusion):

* ``lidar_miss``: the 3D detector misses the object -- no LiDAR detection with score >= T within
  the centre distance -- while camera K's detector finds it: a 2D detection with score >= T and 2D
  IoU >= 0.5 with the object's ``label_K`` box (Fig. 6a/b: sparse points, the camera recovers it).
  Ranked by fewest LiDAR points, then by the larger 2D box.
* ``camera_miss``: the object's centre projects into image K but camera K's detector misses it --
  no 2D detection with score >= T and IoU >= 0.5 with its ``label_K`` box, or, when it is not in
  ``label_K`` at all (fully hidden), none containing its projected centre -- while the LiDAR finds it
  (Fig. 6c/d: occluded in the image, the projected LiDAR result is the hint). Ranked by occlusion
  (hidden, then largely, partly, not occluded), then by distance (nearer first).

:func:`choose_figure5_frame` picks the frame whose fused counts are nearest the paper's Fig. 5a
(13 vehicles: 11 matched, 2 camera-only, 0 LiDAR-only).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from roadside.config.fusion import FusionConfig
from roadside.detections.frames import FrameDetections
from roadside.detections.state import TwinState
from roadside.evaluate.iou import iou_2d
from roadside.fusion.associate import project_centres
from roadside.fusion.sensors import SensorGeometry
from roadside.geometry import box_corners, boxes_to_image_2d, transform_boxes, transform_points
from roadside.twin.truth import FrameTruth

KINDS = ("lidar_miss", "camera_miss")
#: The paper's Fig. 5a counts: vehicles, matched, camera-only, LiDAR-only.
PAPER_FIG5_COUNTS = (13, 11, 2, 0)


@dataclass(frozen=True)
class Case:
    """One object where one sensor missed and the other found it.

    Attributes:
        kind: ``lidar_miss`` or ``camera_miss``.
        frame: index of the frame in the lists given to :func:`find_cases`; frame_id: its id.
        object: row of the object in the frame's ground truth; camera: the camera K of the crop.
        bbox: ``(4,)`` the object's 2D box in image K (projected from its 3D box: also for hidden objects).
        lidar_points: LiDAR returns on it; occlusion: 0-2 from ``label_K``, 3 when not in ``label_K``.
        distance_m: from the pole; rank: sort key (smaller first).
    """

    kind: str
    frame: int
    frame_id: str
    object: int
    camera: int
    bbox: np.ndarray
    lidar_points: int
    occlusion: int
    distance_m: float
    rank: tuple


def _projected_bbox(boxes_world: np.ndarray, geometry: SensorGeometry, k: int, width: int, height: int):
    lidar = transform_boxes(boxes_world, np.linalg.inv(geometry.lidar_to_world))
    cam = transform_points(geometry.cameras[k].lidar_to_camera, box_corners(lidar))
    return boxes_to_image_2d(cam, geometry.cameras[k].intrinsics, width, height), lidar


def find_cases(truths: Sequence[FrameTruth], detections: Sequence[FrameDetections], geometries: Sequence[SensorGeometry],
               config: FusionConfig = FusionConfig(), width: int = 640, height: int = 480, min_box_px: float = 12.0) -> dict[str, list[Case]]:
    """All cases of both kinds over the frames, each list sorted best first (module docstring).

    Args:
        truths, detections, geometries: per frame, aligned.
        config: the thresholds (``lidar_threshold``, ``camera_threshold``) and the centre distance.
        width, height: image size; min_box_px: only objects whose projected box is at least this tall.
    """
    out: dict[str, list[Case]] = {k: [] for k in KINDS}
    radius = config.gain.centre_distance_m
    for f, (truth, det, geom) in enumerate(zip(truths, detections, geometries)):
        g = len(truth)
        if g == 0:
            continue
        lid = det.lidar.select(np.asarray(det.lidar.scores) >= config.lidar_threshold)
        lid_world = transform_boxes(lid.boxes, geom.lidar_to_world) if len(lid) else np.zeros((0, 7))
        d = np.hypot(truth.boxes[:, None, 0] - lid_world[None, :, 0], truth.boxes[:, None, 1] - lid_world[None, :, 1])
        lidar_found = (d <= radius).any(axis=1) if len(lid) else np.zeros(g, dtype=bool)
        dist = truth.distance_m_from(geom.pole_xy)
        for k in range(min(geom.num_cameras, len(det.cameras))):
            cam = det.cameras[k]
            sel = np.asarray(cam.scores) >= config.camera_threshold
            cam_boxes = cam.bbox[sel]
            (proj, trunc, in_front), lidar_boxes = _projected_bbox(truth.boxes, geom, k, width, height)
            uv, depth = project_centres(lidar_boxes, geom.cameras[k])
            centre_in = (depth > 0.1) & (uv[:, 0] >= 0) & (uv[:, 0] < width) & (uv[:, 1] >= 0) & (uv[:, 1] < height)
            tall = (proj[:, 3] - proj[:, 1]) >= min_box_px
            in_label = truth.camera_rows[k] >= 0
            gt2d = np.where(in_label[:, None], truth.camera_bbox[k], proj)
            if len(cam_boxes):
                iou = iou_2d(gt2d, cam_boxes)
                contains = ((uv[:, None, 0] >= cam_boxes[None, :, 0]) & (uv[:, None, 0] <= cam_boxes[None, :, 2])
                            & (uv[:, None, 1] >= cam_boxes[None, :, 1]) & (uv[:, None, 1] <= cam_boxes[None, :, 3]))
                camera_found = np.where(in_label, (iou >= 0.5).any(axis=1), contains.any(axis=1))
            else:
                camera_found = np.zeros(g, dtype=bool)
            occ = truth.camera_occluded[k]
            for i in np.flatnonzero(truth.counted & centre_in & tall & in_front):
                common = dict(frame=f, frame_id=truth.frame_id, object=int(i), camera=k, bbox=proj[i].copy(),
                              lidar_points=int(truth.lidar_points[i]), occlusion=int(occ[i]), distance_m=float(dist[i]))
                if in_label[i] and camera_found[i] and not lidar_found[i]:
                    height_px = float(proj[i, 3] - proj[i, 1])
                    out["lidar_miss"].append(Case("lidar_miss", rank=(int(truth.lidar_points[i]), -height_px), **common))
                if lidar_found[i] and not camera_found[i]:
                    out["camera_miss"].append(Case("camera_miss", rank=(-int(occ[i]), float(dist[i])), **common))
    for kind in KINDS:
        out[kind].sort(key=lambda c: c.rank)
    return out


def choose_figure5_frame(states: Sequence[TwinState], target: tuple[int, int, int, int] = PAPER_FIG5_COUNTS) -> int:
    """Index of the state whose (vehicles, matched, camera-only, LiDAR-only) counts are nearest ``target``
    (L1 distance; ties: the earlier frame).

    >>> from roadside.detections.state import TwinState
    >>> choose_figure5_frame([TwinState.empty()])
    0
    """
    if not states:
        raise ValueError("no states to choose from")
    target_arr = np.asarray(target)
    cost = [np.abs(np.array([len(s), s.count("matched"), s.count("camera"), s.count("lidar")]) - target_arr).sum()
            for s in states]
    return int(np.argmin(cost))
