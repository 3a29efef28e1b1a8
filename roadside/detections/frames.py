"""The fusion's two inputs as data: the LiDAR's 3D boxes and each camera's 2D boxes.

The fusion never calls a detector: it takes detections as arrays, from a live detector
(:mod:`roadside.online`) or from prediction folders written earlier (:func:`read_frame_detections`):

* ``PRED/label_velo/ID.txt``: LiDAR detections, 16 KITTI columns, the 3D box in the reference frame;
* ``PRED/label_K/ID.txt``: camera K's detections, the 2D box and the score (the 3D columns may be
  KITTI's "not estimated" markers; only ``type``, ``bbox`` and ``score`` are read).

:class:`LidarDetections` has the fields of ``roadside.detections.boxes3d.Detections3D`` (``boxes``, ``scores``,
``types``), what every LiDAR detector returns (PointPillars and the classical baseline), so either can be
passed wherever the fusion wants LiDAR detections.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Protocol

import numpy as np

from roadside.evaluate.evaluator import read_predictions
from roadside.kitti.labels import KittiLabels


class LidarDetectionsLike(Protocol):
    """Anything with ``boxes`` ``(N, 7)`` (lidar frame), ``scores`` ``(N,)`` and ``types`` ``(N,)``."""

    boxes: np.ndarray
    scores: np.ndarray
    types: np.ndarray


@dataclass(frozen=True)
class LidarDetections:
    """One sweep's 3D detections.

    Attributes:
        boxes: ``(N, 7)`` ``(x, y, z, l, w, h, yaw)`` lidar frame: centre, metres, radians ccw from +x.
        scores: ``(N,)`` confidence in [0, 1].
        types: ``(N,)`` str class name (``Car``, ``Van``, ``Truck``, ``Bus`` or ``vehicle``).
    """

    boxes: np.ndarray
    scores: np.ndarray
    types: np.ndarray

    def __post_init__(self) -> None:
        n = np.asarray(self.boxes).reshape(-1, 7).shape[0]
        if np.asarray(self.scores).shape != (n,) or np.asarray(self.types).shape != (n,):
            raise ValueError(f"LidarDetections: {n} boxes but scores {np.shape(self.scores)}, types {np.shape(self.types)}")

    def __len__(self) -> int:
        return int(np.asarray(self.boxes).reshape(-1, 7).shape[0])

    @classmethod
    def empty(cls) -> "LidarDetections":
        return cls(np.zeros((0, 7)), np.zeros(0), np.zeros(0, dtype="<U16"))

    @classmethod
    def of(cls, detections: LidarDetectionsLike) -> "LidarDetections":
        """A copy as float64 / str arrays of any object with ``boxes``, ``scores``, ``types``."""
        boxes = np.asarray(detections.boxes, dtype=np.float64).reshape(-1, 7)
        return cls(boxes, np.asarray(detections.scores, dtype=np.float64).reshape(-1),
                   np.asarray(detections.types, dtype=str).reshape(-1))

    @classmethod
    def from_labels(cls, labels: KittiLabels, tr_velo_to_cam: np.ndarray) -> "LidarDetections":
        """From a ``label_velo`` prediction file's labels (scores required)."""
        if labels.score is None:
            raise ValueError("LiDAR detections need scores (16-column prediction labels)")
        return cls(labels.lidar_boxes(tr_velo_to_cam), np.asarray(labels.score, dtype=np.float64),
                   labels.type.astype(str))

    def select(self, mask: np.ndarray) -> "LidarDetections":
        return LidarDetections(self.boxes[mask], self.scores[mask], self.types[mask])


@dataclass(frozen=True)
class CameraDetections:
    """One image's 2D detections (the paper's Eq. (8) rows, as corner boxes).

    Attributes:
        bbox: ``(M, 4)`` ``(left, top, right, bottom)`` pixels of the image.
        scores: ``(M,)`` confidence in [0, 1].
        types: ``(M,)`` str class name.
    """

    bbox: np.ndarray
    scores: np.ndarray
    types: np.ndarray

    def __post_init__(self) -> None:
        m = np.asarray(self.bbox).reshape(-1, 4).shape[0]
        if np.asarray(self.scores).shape != (m,) or np.asarray(self.types).shape != (m,):
            raise ValueError(f"CameraDetections: {m} boxes but scores {np.shape(self.scores)}, types {np.shape(self.types)}")

    def __len__(self) -> int:
        return int(np.asarray(self.bbox).reshape(-1, 4).shape[0])

    @classmethod
    def empty(cls) -> "CameraDetections":
        return cls(np.zeros((0, 4)), np.zeros(0), np.zeros(0, dtype="<U16"))

    @classmethod
    def from_labels(cls, labels: KittiLabels) -> "CameraDetections":
        """From a ``label_K`` prediction file's labels; ground truth (no score) gets score 1."""
        score = np.ones(len(labels)) if labels.score is None else np.asarray(labels.score, dtype=np.float64)
        return cls(np.asarray(labels.bbox, dtype=np.float64).reshape(-1, 4), score, labels.type.astype(str))

    @classmethod
    def from_eq8(cls, rows: np.ndarray, names: Sequence[str]) -> "CameraDetections":
        """From Eq. (8) rows ``[x, y, l, w, c, s]`` (centre, size in pixels, class id, score).

        >>> d = CameraDetections.from_eq8(np.array([[30.0, 30.0, 40.0, 20.0, 0.0, 0.9]]), ["vehicle"])
        >>> d.bbox.tolist(), d.types.tolist(), d.scores.tolist()
        ([[10.0, 20.0, 50.0, 40.0]], ['vehicle'], [0.9])
        """
        rows = np.asarray(rows, dtype=np.float64).reshape(-1, 6)
        cls_id = rows[:, 4].astype(np.int64)
        if len(rows) and (cls_id.min() < 0 or cls_id.max() >= len(names)):
            raise ValueError(f"class ids {sorted(set(cls_id.tolist()))} outside the class names {list(names)}")
        half = rows[:, 2:4] / 2
        bbox = np.concatenate([rows[:, :2] - half, rows[:, :2] + half], axis=1)
        return cls(bbox, rows[:, 5].copy(), np.array([names[c] for c in cls_id], dtype="<U16"))

    def select(self, mask: np.ndarray) -> "CameraDetections":
        return CameraDetections(self.bbox[mask], self.scores[mask], self.types[mask])


@dataclass(frozen=True)
class FrameDetections:
    """Both sensors' detections of one frame: the sweep's and one :class:`CameraDetections` per camera."""

    lidar: LidarDetections
    cameras: tuple[CameraDetections, ...]


def read_frame_detections(
    pred_root: str | Path,
    frame_ids: Sequence[str],
    tr_velo_to_cam: Sequence[np.ndarray] | np.ndarray,
    num_cameras: int,
    missing: Literal["error", "empty"] = "error",
    lidar_root: str | Path | None = None,
) -> list[FrameDetections]:
    """Detections of the given frames from prediction folders.

    Args:
        pred_root: folder holding ``label_K/`` (camera K's 2D detections) and, unless ``lidar_root``
            is given, ``label_velo/`` (the LiDAR's).
        frame_ids: frames to read.
        tr_velo_to_cam: ``(3, 4)`` lidar -> reference, one for all frames or one per frame.
        num_cameras: cameras to read (``label_0`` .. ``label_{K-1}``).
        missing: ``"error"``: a missing file raises ``KittiFormatError`` naming it; ``"empty"``:
            it means no detections.
        lidar_root: a separate folder holding ``label_velo/`` (the two detectors' predictions are
            often written to different run folders).
    """

    trs = [np.asarray(tr_velo_to_cam)] * len(frame_ids) if np.ndim(tr_velo_to_cam) == 2 else list(tr_velo_to_cam)
    lidar = read_predictions(lidar_root if lidar_root is not None else pred_root, "label_velo", frame_ids, missing)
    cams = [read_predictions(pred_root, f"label_{k}", frame_ids, missing) for k in range(num_cameras)]
    return [FrameDetections(LidarDetections.from_labels(lidar[i], trs[i]),
                            tuple(CameraDetections.from_labels(cams[k][i]) for k in range(num_cameras)))
            for i in range(len(frame_ids))]
