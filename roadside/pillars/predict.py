"""PointPillars inference: point cloud in, :class:`~roadside.detections3d.Detections3D` out (Eq. (10) rows
through ``.eq10()``); ``roadside.detections3d.predict_split`` writes a split's KITTI prediction files.

Boxes are ``(x, y, z, l, w, h, yaw)`` in the lidar frame; Eq. (10)'s ``[x, y, z, w, l, h, theta, c, s]``
order is made only by ``Detections3D.eq10`` (see ``roadside.detections3d``).
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np
import torch

from roadside.detections3d import Detections3D
from roadside.pillars.anchors import AnchorSet, anchor_grid
from roadside.pillars.coder import apply_direction, decode_boxes
from roadside.pillars.config import InferConfig, PillarsVariant, variant_from_dict
from roadside.pillars.model import PointPillars, prepare_for_inference
from roadside.pillars.ops import Pillars, build_pillars, nms_bev
from roadside.pillars.train import load_torch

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
        if infer.compile:
            self._compile()
        grid = anchor_grid(anchors, variant)
        self.anchor_boxes = torch.from_numpy(grid.flat).to(self.device)
        self.anchor_types = np.asarray(grid.types)
        self.last_stage_ms: dict[str, float] = {}

    def _compile(self) -> None:
        """``torch.compile`` backbone and head for the one input they ever see; eager again if that fails."""
        backbone, head = self.model.backbone, self.model.head
        weight = backbone.blocks[0][0].weight
        nx, ny = self.variant.grid_size
        memory = torch.channels_last if self.infer.channels_last and self.device.type == "cpu" else torch.contiguous_format
        image = torch.zeros(1, weight.shape[1], ny, nx, dtype=weight.dtype, device=self.device)
        try:
            self.model.backbone = torch.compile(backbone, dynamic=False)
            self.model.head = torch.compile(head, dynamic=False)
            with torch.inference_mode():
                self.model.head(self.model.backbone(image.contiguous(memory_format=memory)))
        except (RuntimeError, OSError) as err:  # no C++ compiler, unsupported op...: stay eager
            warnings.warn(f"torch.compile failed, running eager: {type(err).__name__}: {str(err)[:200]}")
            self.model.backbone, self.model.head = backbone, head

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
    def postprocess(self, scores: torch.Tensor, box: torch.Tensor, direction: torch.Tensor) -> Detections3D:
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
        return Detections3D(boxes=boxes_np[keep], scores=s_np[keep], types=types)

    def __call__(self, points: np.ndarray) -> Detections3D:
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
