"""The ``evaluate:`` section of a profile: how detections are scored.

KITTI's own constants (difficulty limits, 41 recall positions) are not configuration; they live
in :mod:`roadside.evaluate.kitti_ap` so numbers stay comparable with published ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from roadside.config.check import check as _check


@dataclass(frozen=True)
class EvalConfig:
    """How detections are scored (paper defaults).

    Attributes:
        iou_thresholds: minimum IoU for a match, the first reported as the main number
            (KITTI's 0.7 for vehicles), then variants (0.5).
        distance_bands_m: LiDAR difficulty bands ``[min, max)`` of the horizontal distance of the
            box centre from the LiDAR, metres; an ``overall`` band of every distance is added.
        points_bins: lower edges of the LiDAR-points-on-object bins for the recall breakdown
            (``(1, 10, 50, 200)`` gives 1-9, 10-49, 50-199, 200+).
        operating_threshold: score threshold of the reported operating point (recall, precision).
        ignore_zero_points: in BEV / 3D, ground truth with no LiDAR return is ignored (neither
            found nor missed) rather than counted as a miss. Turn off to score a fusion that can
            find such objects from the cameras.
        per_type: score Car, Van, Truck and Bus separately instead of the paper's one class.
    """

    iou_thresholds: tuple[float, ...] = (0.7, 0.5)
    distance_bands_m: tuple[tuple[float, float], ...] = ((0.0, 30.0), (30.0, 50.0), (50.0, 100.0))
    points_bins: tuple[int, ...] = (1, 10, 50, 200)
    operating_threshold: float = 0.5
    ignore_zero_points: bool = True
    per_type: bool = False

    def __post_init__(self) -> None:
        _check(len(self.iou_thresholds) >= 1 and all(0 < t < 1 for t in self.iou_thresholds), "iou_thresholds",
               f"need one or more values in (0, 1), got {list(self.iou_thresholds)}")
        _check(len(set(self.iou_thresholds)) == len(self.iou_thresholds), "iou_thresholds",
               f"values must be distinct, got {list(self.iou_thresholds)}")
        _check(len(self.distance_bands_m) >= 1, "distance_bands_m", "need at least one band")
        for lo, hi in self.distance_bands_m:
            _check(0 <= lo < hi and not math.isnan(hi), "distance_bands_m",
                   f"each band needs 0 <= min < max, got [{lo}, {hi}]")
        edges = list(self.points_bins)
        _check(len(edges) >= 1 and edges[0] >= 1 and all(a < b for a, b in zip(edges, edges[1:])), "points_bins",
               f"need increasing lower edges starting at >= 1, got {edges}")
        _check(math.isfinite(self.operating_threshold), "operating_threshold",
               f"must be a finite score, got {self.operating_threshold}")

    @property
    def band_names(self) -> tuple[str, ...]:
        """``('0-30m', '30-50m', '50-100m', 'overall')`` for the default bands."""
        return tuple(f"{lo:g}-{hi:g}m" for lo, hi in self.distance_bands_m) + ("overall",)

    @property
    def points_bin_names(self) -> tuple[str, ...]:
        """``('1-9', '10-49', '50-199', '200+')`` for the default edges."""
        e = list(self.points_bins)
        return tuple(f"{a}-{b - 1}" for a, b in zip(e, e[1:])) + (f"{e[-1]}+",)
