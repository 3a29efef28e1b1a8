"""Dataset statistics: objects per frame, their distances, LiDAR points per object, 2D box sizes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from roadside.kitti.dataset import KittiDataset


@dataclass(frozen=True)
class DatasetStats:
    """Statistics over the frames of some splits.

    Attributes:
        frame_ids: ``(F,)`` frames counted.
        objects_per_frame: ``(F,)`` objects within LiDAR range (``label_velo`` rows).
        objects_per_camera: ``(F, K)`` ``label_K`` rows.
        distance_m: ``(O,)`` horizontal distance from the pole of every ``label_velo`` object.
        lidar_points: ``(O,)`` LiDAR returns on each of those objects.
        kitti_type: ``(O,)`` their KITTI types.
        box_height_px: ``(B,)`` heights of all camera 2D boxes.
        occlusion: ``(B,)`` their KITTI occlusion levels.
    """

    frame_ids: np.ndarray
    objects_per_frame: np.ndarray
    objects_per_camera: np.ndarray
    distance_m: np.ndarray
    lidar_points: np.ndarray
    kitti_type: np.ndarray
    box_height_px: np.ndarray
    occlusion: np.ndarray

    def summary(self) -> dict:
        """Headline numbers (plain floats) for tables and tests."""
        return {
            "frames": int(len(self.frame_ids)),
            "objects_per_frame_median": float(np.median(self.objects_per_frame)) if len(self.frame_ids) else 0.0,
            "objects_per_frame_min": int(self.objects_per_frame.min()) if len(self.frame_ids) else 0,
            "objects_per_frame_max": int(self.objects_per_frame.max()) if len(self.frame_ids) else 0,
            "camera_boxes_per_frame": float(self.objects_per_camera.sum(1).mean()) if len(self.frame_ids) else 0.0,
            "objects_without_lidar_return_percent": float(100 * np.mean(self.lidar_points == 0)) if len(self.lidar_points) else 0.0,
        }


def dataset_statistics(ds: KittiDataset, splits: tuple[str, ...] = ("train", "val", "test"),
                       progress: bool = True) -> DatasetStats:
    """Read every frame of ``splits`` (labels and meta only) and collect :class:`DatasetStats`."""
    ids = [fid for split in splits for fid in ds.frame_ids(split)]
    k_cams = ds.num_cameras()
    per_frame, per_cam, dist, pts, types, heights, occl = [], [], [], [], [], [], []
    for fid in tqdm(ids, desc="dataset statistics", disable=not progress):
        velo = ds.labels(fid, "velo")
        meta = ds.meta(fid)
        per_frame.append(len(velo))
        dist.append(meta.distance_m)
        pts.append(meta.num_lidar_points)
        types.append(velo.type)
        counts = []
        for k in range(k_cams):
            cam = ds.labels(fid, k)
            counts.append(len(cam))
            heights.append(cam.bbox[:, 3] - cam.bbox[:, 1])
            occl.append(cam.occluded)
        per_cam.append(counts)
    cat = lambda xs, dtype: np.concatenate(xs).astype(dtype) if xs else np.zeros(0, dtype=dtype)  # noqa: E731
    return DatasetStats(
        frame_ids=np.array(ids), objects_per_frame=np.array(per_frame, dtype=np.int64),
        objects_per_camera=np.array(per_cam, dtype=np.int64).reshape(len(ids), k_cams),
        distance_m=cat(dist, np.float64), lidar_points=cat(pts, np.int64), kitti_type=cat(types, str),
        box_height_px=cat(heights, np.float64), occlusion=cat(occl, np.int64),
    )
