"""Ground truth of one frame as the twin sees it: every vehicle in the LiDAR's range, in the world frame,
with which sensor could see it.

``label_velo`` holds every vehicle whose centre lies within the LiDAR's range; ``meta`` says how
many LiDAR returns each had and which ``label_K`` rows (the vehicles camera K sees, depth-tested
against the rendered image) are which ``label_velo`` rows.

Counting rule of the gain (:mod:`roadside.twin.gain`): an object is **counted** when at least one
sensor could see it -- it has a LiDAR return (``num_lidar_points > 0``) or it is in some camera's
``label_K``. An object neither sensor saw (hidden behind others, below the lowest beam and out of
every image) is **ignored**: not a miss, and a detection on it is neither a hit nor a false alarm.
All three systems (LiDAR only, camera only, fused) are scored against the same counted set, so the
LiDAR is charged for the vehicles only a camera saw and the other way round: that is the
complementarity the fusion is meant to exploit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from roadside.config import RigConfig
from roadside.geometry import transform_boxes
from roadside.kitti.dataset import KittiDataset
from roadside.kitti.errors import KittiFormatError
from roadside.rig import lidar_to_world


@dataclass(frozen=True)
class FrameTruth:
    """The ``label_velo`` objects of one frame.

    Attributes:
        frame_id: the frame.
        boxes: ``(G, 7)`` ``(x, y, z, l, w, h, yaw)`` world frame, metres, radians.
        types: ``(G,)`` KITTI type.
        lidar_points: ``(G,)`` LiDAR returns on the object.
        camera_rows: ``(K, G)`` int: row of the object in ``label_K``, -1 when camera K does not see it.
        camera_bbox: ``(K, G, 4)`` its 2D box in image K (NaN where not seen).
        camera_occluded: ``(K, G)`` int KITTI occlusion level in ``label_K`` (0-2; 3 where not seen).
        track_id: ``(G,)`` SUMO vehicle id.
        time_s: simulated time, seconds; scenario: the scenario index.
    """

    frame_id: str
    boxes: np.ndarray
    types: np.ndarray
    lidar_points: np.ndarray
    camera_rows: np.ndarray
    camera_bbox: np.ndarray
    camera_occluded: np.ndarray
    track_id: np.ndarray
    time_s: float
    scenario: int

    def __len__(self) -> int:
        return int(len(self.boxes))

    @property
    def lidar_seen(self) -> np.ndarray:
        """``(G,)`` bool: at least one LiDAR return."""
        return self.lidar_points > 0

    @property
    def camera_seen(self) -> np.ndarray:
        """``(G,)`` bool: in at least one camera's ``label_K``."""
        return (self.camera_rows >= 0).any(axis=0) if self.camera_rows.size else np.zeros(len(self), dtype=bool)

    @property
    def counted(self) -> np.ndarray:
        """``(G,)`` bool: some sensor could see it (the module's counting rule)."""
        return self.lidar_seen | self.camera_seen

    def visibility(self) -> np.ndarray:
        """``(G,)`` str: ``both``, ``lidar_only``, ``camera_only`` or ``neither``."""
        lid, cam = self.lidar_seen, self.camera_seen
        return np.where(lid & cam, "both", np.where(lid, "lidar_only", np.where(cam, "camera_only", "neither")))

    def distance_m(self, rig: RigConfig) -> np.ndarray:
        """``(G,)`` horizontal distance of each centre from the pole, metres."""
        return self.distance_m_from(rig.pole_xy_m)

    def distance_m_from(self, xy) -> np.ndarray:
        """``(G,)`` horizontal distance of each centre from the world point ``xy``, metres."""
        return np.hypot(self.boxes[:, 0] - xy[0], self.boxes[:, 1] - xy[1])


def frame_truth(dataset: KittiDataset, frame_id: str, rig: RigConfig) -> FrameTruth:
    """Read one frame's ground truth (``label_velo``, ``label_K``, ``meta``, ``calib``) into the world frame."""
    calib = dataset.calib(frame_id)
    velo = dataset.labels(frame_id, "velo")
    meta = dataset.meta(frame_id)
    path = dataset.training / "meta" / f"{frame_id}.json"
    g = len(velo)
    if len(meta.num_lidar_points) != g:
        raise KittiFormatError(path, f"{len(meta.num_lidar_points)} objects listed but label_velo/{frame_id}.txt has {g} rows")
    boxes = transform_boxes(velo.lidar_boxes(calib.Tr_velo_to_cam), lidar_to_world(rig)) if g else np.zeros((0, 7))
    k_cams = len(meta.camera_rows)
    rows = np.full((k_cams, g), -1, dtype=np.int64)
    bbox = np.full((k_cams, g, 4), np.nan)
    occluded = np.full((k_cams, g), 3, dtype=np.int64)
    for k in range(k_cams):
        cam_labels = dataset.labels(frame_id, k)
        r = meta.camera_rows[k]
        if len(r) != len(cam_labels):
            raise KittiFormatError(path, f"camera {k}: {len(r)} rows listed but label_{k}/{frame_id}.txt has {len(cam_labels)}")
        if np.any(r >= g):
            raise KittiFormatError(path, f"camera {k}: row index {int(r.max())} beyond the {g} label_velo rows")
        inside = np.flatnonzero(r >= 0)  # -1: a vehicle beyond the LiDAR's range, not in label_velo
        rows[k, r[inside]] = inside
        bbox[k, r[inside]] = cam_labels.bbox[inside]
        occluded[k, r[inside]] = cam_labels.occluded[inside]
    return FrameTruth(frame_id=frame_id, boxes=boxes, types=velo.type.astype(str),
                      lidar_points=np.asarray(meta.num_lidar_points, dtype=np.int64), camera_rows=rows,
                      camera_bbox=bbox, camera_occluded=occluded, track_id=np.asarray(meta.track_id, dtype=str), time_s=float(meta.time_s),
                      scenario=int(meta.scenario))
