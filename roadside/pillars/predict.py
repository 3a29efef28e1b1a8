"""Inference: point cloud in, Eq. (10) rows out; KITTI prediction files in the ``label_velo`` form.

Boxes are ``(x, y, z, l, w, h, yaw)`` in the lidar frame (centre, metres, yaw counter-clockwise from
+x) everywhere in the package. The paper's Eq. (10) orders a detection as
``[x, y, z, w, l, h, theta, c, s]`` (width before length), with ``c`` the class (0: "vehicle", the
paper's single class) and ``s`` the confidence; :meth:`Detections.eq10` swaps the two columns at
that interface only.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from roadside.geometry import lidar_boxes_to_kitti, observation_angle
from roadside.kitti.dataset import KittiDataset
from roadside.kitti.labels import KittiLabels, write_labels
from roadside.pillars.anchors import AnchorSet, anchor_grid
from roadside.pillars.coder import apply_direction, decode_boxes
from roadside.pillars.config import InferConfig, PillarsVariant, variant_from_dict
from roadside.pillars.model import PointPillars, prepare_for_inference
from roadside.pillars.ops import Pillars, build_pillars, nms_bev
from roadside.pillars.train import load_torch

#: Column names of :meth:`Detections.eq10` (the paper's Eq. (10)).
EQ10_COLUMNS = ("x", "y", "z", "w", "l", "h", "theta", "c", "s")


@dataclass(frozen=True)
class Detections:
    """The detections of one sweep, best score first.

    Attributes:
        boxes: ``(M, 7)`` ``(x, y, z, l, w, h, yaw)`` lidar frame, centre, metres, radians.
        scores: ``(M,)`` confidence in [0, 1].
        types: ``(M,)`` KITTI type of the anchor each box grew from (``Car``... a size cue; the class is "vehicle").
    """

    boxes: np.ndarray
    scores: np.ndarray
    types: np.ndarray

    def __len__(self) -> int:
        return int(self.boxes.shape[0])

    def eq10(self) -> np.ndarray:
        """``(M, 9)`` rows ``[x, y, z, w, l, h, theta, c, s]`` of Eq. (10); ``c = 0`` (vehicle).

        >>> d = Detections(np.array([[1., 2, -2.4, 4.5, 1.8, 1.5, 0.3]]), np.array([0.9]), np.array(["Car"]))
        >>> d.eq10().tolist()
        [[1.0, 2.0, -2.4, 1.8, 4.5, 1.5, 0.3, 0.0, 0.9]]
        """
        b = self.boxes
        return np.column_stack([b[:, 0:3], b[:, 4], b[:, 3], b[:, 5], b[:, 6], np.zeros(len(self)), self.scores])

    def to_labels(self, tr_velo_to_cam: np.ndarray) -> KittiLabels:
        """KITTI prediction labels (16 columns) in the ``label_velo`` form: 2D box zeros, score appended."""
        location, _, rotation_y = lidar_boxes_to_kitti(self.boxes, tr_velo_to_cam)
        alpha = observation_angle(rotation_y, location)
        return KittiLabels.from_lidar_boxes(self.boxes, tr_velo_to_cam, self.types, score=self.scores, alpha=alpha)


def write_predictions(path: str | Path, detections: Detections, tr_velo_to_cam: np.ndarray) -> None:
    """Write one frame's detections as a KITTI prediction file (15 columns + score), atomically."""
    write_labels(path, detections.to_labels(tr_velo_to_cam))


class PillarsDetector:
    """A trained PointPillars ready for inference on one sweep at a time.

    ``detector(points)`` runs the three stages and keeps their times in ``last_stage_ms``
    (``pillars``, ``network``, ``postprocess``). On the CPU the network runs the fast path of
    :func:`~roadside.pillars.model.prepare_for_inference` when ``infer.bf16`` / ``infer.channels_last``.
    """

    def __init__(self, model: PointPillars, variant: PillarsVariant, anchors: AnchorSet, infer: InferConfig,
                 device: str = "cpu"):
        self.device = torch.device(device)
        self.variant, self.anchors, self.infer = variant, anchors, infer
        self.model = prepare_for_inference(model.to(self.device), bf16=infer.bf16,
                                           channels_last=infer.channels_last and self.device.type == "cpu")
        grid = anchor_grid(anchors, variant)
        self.anchor_boxes = torch.from_numpy(grid.flat).to(self.device)
        self.anchor_types = np.asarray(grid.types)
        self.last_stage_ms: dict[str, float] = {}

    @classmethod
    def from_checkpoint(cls, path: str | Path, infer: InferConfig | None = None, device: str = "cpu") -> "PillarsDetector":
        """Load ``model.pt`` (or ``checkpoint.pt``'s sibling) written by :func:`roadside.pillars.train.train`."""
        ckpt = load_torch(path, "cpu")
        variant = variant_from_dict(ckpt["variant_name"], ckpt["variant"])
        anchors = AnchorSet.from_dict(ckpt["anchors"])
        model = PointPillars(variant, anchors.num_per_cell)
        model.load_state_dict(ckpt["model"])
        return cls(model, variant, anchors, infer or InferConfig(), device)

    def pillars(self, points: np.ndarray) -> Pillars:
        v = self.variant
        return build_pillars(points, v.point_cloud_range, v.voxel_size, v.max_points_per_pillar, v.max_pillars_infer)

    @torch.inference_mode()
    def network(self, pillars: Pillars) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Scores ``(K_a,)``, box deltas ``(K_a, 7)`` and direction logits ``(K_a, 2)`` of every anchor."""
        coords = np.concatenate([np.zeros((len(pillars), 1), np.int64), pillars.coords], 1)
        cls, box, direction = self.model(torch.from_numpy(pillars.points).to(self.device),
                                         torch.from_numpy(pillars.num_points.astype(np.int64)).to(self.device),
                                         torch.from_numpy(coords).to(self.device), 1)
        return torch.sigmoid(cls[0]), box[0], direction[0]

    @torch.inference_mode()
    def postprocess(self, scores: torch.Tensor, box: torch.Tensor, direction: torch.Tensor) -> Detections:
        """Top-k anchors above the score threshold, decoded, direction applied, rotated BEV NMS."""
        cfg = self.infer
        top = torch.topk(scores, min(cfg.pre_nms_top_k, scores.numel()))
        sel = top.values > cfg.score_threshold
        idx, s = top.indices[sel], top.values[sel]
        boxes = decode_boxes(box[idx].double(), self.anchor_boxes[idx].double())
        boxes[:, 6] = apply_direction(boxes[:, 6], direction[idx].argmax(-1), self.variant.dir_offset_rad)
        boxes_np, s_np, idx_np = boxes.cpu().numpy(), s.double().cpu().numpy(), idx.cpu().numpy()
        keep = nms_bev(boxes_np, s_np, cfg.nms_iou, cfg.max_detections)
        types = self.anchor_types[idx_np[keep] % len(self.anchor_types)]
        return Detections(boxes=boxes_np[keep], scores=s_np[keep], types=types)

    def __call__(self, points: np.ndarray) -> Detections:
        """Detect vehicles in one ``(N, 4)`` sweep (lidar frame)."""
        t0 = time.perf_counter()
        pillars = self.pillars(points)
        t1 = time.perf_counter()
        out = self.network(pillars)
        if self.device.type == "cuda":
            torch.cuda.synchronize(self.device)
        t2 = time.perf_counter()
        det = self.postprocess(*out)
        t3 = time.perf_counter()
        self.last_stage_ms = {"pillars": 1e3 * (t1 - t0), "network": 1e3 * (t2 - t1), "postprocess": 1e3 * (t3 - t2)}
        return det

    def eq10(self, points: np.ndarray) -> np.ndarray:
        """``(M, 9)`` Eq. (10) rows ``[x, y, z, w, l, h, theta, c, s]`` for one sweep."""
        return self(points).eq10()


def predict_split(detector: PillarsDetector, data_root: str | Path, split: str, out_dir: str | Path,
                  progress: bool = True, resume: bool = False) -> list[Path]:
    """Write ``out_dir/ID.txt`` prediction files for every frame of a split (``label_velo`` form).

    With ``resume``, frames whose file exists are skipped (files are written atomically, so an
    existing file is complete). Returns the files of the split.
    """
    dataset = KittiDataset(data_root)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for frame_id in tqdm(dataset.frame_ids(split), desc=f"predict3d {split}", disable=not progress):
        path = out_dir / f"{frame_id}.txt"
        paths.append(path)
        if resume and path.is_file():
            continue
        write_predictions(path, detector(dataset.points(frame_id)), dataset.calib(frame_id).Tr_velo_to_cam)
    return paths
