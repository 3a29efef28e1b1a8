"""How far the LiDAR detector's box centres lie from the vehicles, by range: the tracker's measurement noise, fitted.

The tracker weighs a LiDAR box by a standard deviation that grows with the square of the range,
``sigma(r) = lidar_sigma_m (1 + (r / lidar_sigma_range_m)^2)`` per axis (:mod:`roadside.track.noise`),
because fewer beams reach a far vehicle and more of it is hidden. The two numbers are a property of
the detector, so they are measured on the val sequences, not argued: every LiDAR box above the
system's operating point is matched one-to-one to the ground truth within ``radius_m`` (scipy's
``linear_sum_assignment`` on centre distance), its centre error taken on both axes, binned by the
vehicle's range from the pole; the model is fitted to the binned RMS by weighted least squares
(``scipy.optimize.least_squares``, weights the pairs per bin). The bins and the fit are the table
notebook 08 writes (``tables/tracking_lidar_noise``), and :func:`roadside.pipeline.tracked_twin`
tracks with the fitted values.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from roadside.config import RigConfig
from roadside.config.fusion import FusionConfig
from roadside.detections.frames import FrameDetections
from roadside.detections.state import TwinState
from roadside.kitti.calib import Calib
from roadside.twin.errors import centre_matches
from roadside.twin.tracking import fuse_sequences, sequences_of
from roadside.twin.truth import FrameTruth

#: The range bins of the fit, metres from the pole (10 m wide up to the LiDAR's 100 m).
RANGE_BINS_M = tuple((float(lo), float(lo + 10)) for lo in range(0, 100, 10))


def centre_errors(states: Sequence[TwinState], truths: Sequence[FrameTruth], pole_xy: tuple[float, float],
                  radius_m: float = 4.0) -> tuple[np.ndarray, np.ndarray]:
    """``(range_m (P,), error_xy (P, 2))``: each matched box's centre minus its vehicle's, world frame,
    metres, and the vehicle's distance from the pole; boxes and vehicles pair one-to-one per frame
    within ``radius_m`` (beyond it a box is a false alarm, not noise)."""
    if len(states) != len(truths):
        raise ValueError(f"{len(states)} states against {len(truths)} frames of ground truth")
    ranges, errors = [], []
    for state, truth in zip(states, truths):
        gt, out = np.asarray(truth.boxes)[:, :2], np.asarray(state.boxes)[:, :2]
        r, c = centre_matches(gt, out, radius_m)
        if not len(r):
            continue
        ranges.append(np.hypot(gt[r, 0] - pole_xy[0], gt[r, 1] - pole_xy[1]))
        errors.append(out[c] - gt[r])
    if not ranges:
        return np.zeros(0), np.zeros((0, 2))
    return np.concatenate(ranges), np.concatenate(errors)


@dataclass(frozen=True)
class LidarNoiseFit:
    """The fitted ``sigma(r) = sigma_m (1 + (r / sigma_range_m)^2)`` and the bins it was fitted to.

    Attributes:
        sigma_m: per-axis standard deviation near the pole, metres.
        sigma_range_m: range at which it has doubled, metres.
        rows: one per bin with pairs: ``bin``, ``pairs``, ``rms_x_m``, ``rms_y_m``, ``rms_m`` (per axis,
            both pooled) and ``model_m`` (the model at the bin's mean range).
        fitted: False when too few boxes matched and the two numbers are the fallback given.
    """

    sigma_m: float
    sigma_range_m: float
    rows: tuple[dict, ...]
    fitted: bool = True

    def describe(self) -> str:
        """One line: the model and where its numbers come from."""
        model = f"sigma(r) = {self.sigma_m:.3f} m (1 + (r / {self.sigma_range_m:.1f} m)^2) per axis"
        return model + (", fitted" if self.fitted else ", too few matched boxes to fit: the configured values")

    def sigma_at(self, range_m: np.ndarray | float) -> np.ndarray:
        """The fitted per-axis standard deviation (m) at ``range_m`` from the pole."""
        return self.sigma_m * (1.0 + (np.asarray(range_m, dtype=float) / self.sigma_range_m) ** 2)


def fit_lidar_noise(range_m: np.ndarray, error_xy: np.ndarray, bins: Sequence[tuple[float, float]] = RANGE_BINS_M,
                    min_pairs: int = 20, fallback: tuple[float, float] | None = None) -> LidarNoiseFit:
    """Fit the range model to the per-bin RMS of ``error_xy`` (bins with fewer than ``min_pairs`` pairs are
    shown, not fitted). With fewer than two such bins (two numbers need two points) it returns
    ``fallback`` ``(sigma_m, sigma_range_m)`` marked not fitted, or raises ValueError without one."""
    range_m, error_xy = np.asarray(range_m, dtype=float), np.asarray(error_xy, dtype=float).reshape(-1, 2)
    rows, mean_r, rms, weight = [], [], [], []
    for lo, hi in bins:
        m = (range_m >= lo) & (range_m < hi)
        n = int(m.sum())
        if n == 0:
            continue
        e = error_xy[m]
        row = {"bin": f"{lo:g}-{hi:g} m", "pairs": n, "rms_x_m": float(np.sqrt(np.mean(e[:, 0] ** 2))),
               "rms_y_m": float(np.sqrt(np.mean(e[:, 1] ** 2))), "rms_m": float(np.sqrt(np.mean(e ** 2)))}
        rows.append(row)
        if n >= min_pairs:
            mean_r.append(float(range_m[m].mean()))
            rms.append(row["rms_m"])
            weight.append(np.sqrt(n))
    if len(rms) < 2:
        if fallback is None:
            raise ValueError(f"fit_lidar_noise: {len(rms)} range bins with >= {min_pairs} matched boxes; need 2")
        fit = LidarNoiseFit(float(fallback[0]), float(fallback[1]), (), fitted=False)
        return LidarNoiseFit(fit.sigma_m, fit.sigma_range_m, tuple(_with_model(rows, range_m, fit)), fitted=False)
    r, y, w = np.array(mean_r), np.array(rms), np.array(weight)

    def residual(p: np.ndarray) -> np.ndarray:
        return w * (p[0] * (1.0 + (r / p[1]) ** 2) - y)

    sol = least_squares(residual, x0=np.array([max(y[0], 0.05), 40.0]), bounds=([1e-3, 1.0], [10.0, 10000.0]))
    fit = LidarNoiseFit(float(sol.x[0]), float(sol.x[1]), ())
    return LidarNoiseFit(fit.sigma_m, fit.sigma_range_m, tuple(_with_model(rows, range_m, fit)))


def _with_model(rows: list[dict], range_m: np.ndarray, fit: LidarNoiseFit) -> list[dict]:
    """``rows`` with ``model_m``: ``fit``'s sigma at the mean range of each bin's pairs."""
    for row in rows:
        lo, hi = (float(v) for v in row["bin"].removesuffix(" m").split("-"))
        m = (range_m >= lo) & (range_m < hi)
        row["model_m"] = float(fit.sigma_at(range_m[m].mean()))
    return rows


def measure_lidar_noise(truths: Sequence[FrameTruth], detections: Sequence[FrameDetections], calibs: Sequence[Calib],
                        rig: RigConfig, config: FusionConfig, fallback: tuple[float, float] | None = None,
                        radius_m: float = 4.0) -> LidarNoiseFit:
    """:func:`fit_lidar_noise` of the LiDAR system's boxes (fused without cameras at ``config``, a
    :class:`~roadside.config.fusion.FusionConfig`) against ``truths``, frame by frame (``detections``:
    :class:`~roadside.detections.frames.FrameDetections`, ``calibs``: each frame's calibration), fused as the
    tracker sees them (:func:`roadside.twin.tracking.fuse_sequences`: one sensor geometry per sequence)."""
    seqs = sequences_of(truths)
    states = [s for _, fused in fuse_sequences("lidar", seqs, truths, detections, calibs, rig, config) for s in fused]
    ordered = [truths[i] for ix in seqs for i in ix]
    return fit_lidar_noise(*centre_errors(states, ordered, rig.pole_xy_m, radius_m), fallback=fallback)
