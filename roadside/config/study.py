"""``study:`` studies beyond the paper; ``study.placement``: where to mount the sensors (issue 17).

The paper's future work asks how the sensors' height, pitch, resolution and type change what the rig
perceives. :class:`PlacementConfig` is the grid of that study and the thresholds of "seen": every
combination of ``heights_m`` x ``pitches_deg`` x ``resolutions_px`` x ``lidar_channels`` is one rig
(a *placement*), scored from ground truth alone on the same seeded traffic (``roadside.study``).
The defaults are the issue's grid: 4 x 4 x 3 x 3 = 144 placements, 50 frames each.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from roadside.config.check import check as _check
from roadside.config.conditions import check_condition_names


def _unique(values: tuple, name: str) -> None:
    _check(len(values) >= 1, name, "needs at least one value")
    _check(len(set(values)) == len(values), name, f"has repeated values: {list(values)}")


@dataclass(frozen=True)
class PlacementConfig:
    """The placement grid and the rules of "seen" (KITTI-like thresholds).

    Grid: ``heights_m`` (pole height, metres above the road: the LiDAR and the cameras' shared
    optical centre), ``pitches_deg`` (the cameras' pitch below the horizon), ``resolutions_px``
    (``(width, height)`` pixels at the rig's 90 degree horizontal FOV, principal point at the
    centre: a wider image has a longer focal length, a 16:9 one a narrower vertical FOV) and
    ``lidar_channels``. With ``lidar_points_scale_with_channels`` the LiDAR's points per second grow
    with its channels, keeping the rig's azimuth resolution (390 steps a sweep), as a sensor
    family's 32/64/128-beam models do; without, the rig's 500,000 points/s are spread over more
    beams and fewer azimuths.

    Traffic: ``frames`` per placement spread over ``shards`` SUMO scenarios (one Ray task per
    placement and shard), scenario ``i`` drawn from ``seed`` as a dataset's scenario ``i`` is, and
    recorded as the profile's dataset is (``warmup_s``, ``record_every_steps``).

    Seen: by the LiDAR with at least ``min_lidar_points`` returns; by a camera when its 2D box is
    at least ``min_box_height_px`` high (KITTI's moderate) and at least ``min_visible_fraction`` of
    its camera-facing surface is visible (KITTI's "partly occluded" bound). Vehicles are counted
    within the last of ``distance_bands_m`` (horizontal distance from the pole) in each band.
    """

    heights_m: tuple[float, ...] = (3.17, 5.0, 7.0, 10.0)
    pitches_deg: tuple[float, ...] = (5.0, 10.0, 15.0, 20.0)
    resolutions_px: tuple[tuple[int, int], ...] = ((640, 480), (1280, 960), (1920, 1080))
    lidar_channels: tuple[int, ...] = (32, 64, 128)
    lidar_points_scale_with_channels: bool = True
    frames: int = 50
    shards: int = 5
    seed: int = 17
    min_lidar_points: int = 5
    min_box_height_px: float = 25.0
    min_visible_fraction: float = 0.5
    distance_bands_m: tuple[tuple[float, float], ...] = ((0.0, 30.0), (30.0, 50.0), (50.0, 100.0))

    def __post_init__(self) -> None:
        for name in ("heights_m", "pitches_deg", "resolutions_px", "lidar_channels"):
            _unique(getattr(self, name), name)
        for h in self.heights_m:
            _check(0.5 <= h <= 30, "heights_m", f"each must be in [0.5, 30] m, got {h}")
        for p in self.pitches_deg:
            _check(-89 <= p <= 89, "pitches_deg", f"each must be in [-89, 89], got {p}")
        for w, h in self.resolutions_px:
            _check(16 <= w <= 8192 and 16 <= h <= 8192, "resolutions_px", f"each side must be in [16, 8192], got {w}x{h}")
        for c in self.lidar_channels:
            _check(1 <= c <= 512, "lidar_channels", f"each must be in [1, 512], got {c}")
        _check(1 <= self.frames <= 1_000_000, "frames", f"must be in [1, 1000000], got {self.frames}")
        _check(1 <= self.shards <= self.frames, "shards", f"must be in [1, frames = {self.frames}], got {self.shards}")
        _check(self.seed >= 0, "seed", f"must be >= 0, got {self.seed}")
        _check(1 <= self.min_lidar_points <= 10_000, "min_lidar_points",
               f"must be in [1, 10000], got {self.min_lidar_points}")
        _check(0 < self.min_box_height_px <= 8192, "min_box_height_px",
               f"must be in (0, 8192], got {self.min_box_height_px}")
        _check(0 < self.min_visible_fraction <= 1, "min_visible_fraction",
               f"must be in (0, 1], got {self.min_visible_fraction}")
        bands = self.distance_bands_m
        _check(len(bands) >= 1, "distance_bands_m", "needs at least one band")
        for i, (lo, hi) in enumerate(bands):
            _check(0 <= lo < hi <= 1000, "distance_bands_m", f"need 0 <= low < high <= 1000, got {lo}, {hi}")
            _check(i == 0 or lo == bands[i - 1][1], "distance_bands_m",
                   f"bands must be contiguous: {bands[i - 1][1]} then {lo}")

    @property
    def num_placements(self) -> int:
        return len(self.heights_m) * len(self.pitches_deg) * len(self.resolutions_px) * len(self.lidar_channels)


@dataclass(frozen=True)
class PlacementDetectorsConfig:
    """The placements whose detectors are trained and scored (``study.placement_detectors``), to measure
    how well the ground-truth coverage of :class:`PlacementConfig` predicts AP.

    Each of ``heights_m`` is the profile's rig at that pole height (its cameras' pitch and size and its
    LiDAR as the rig has them): a placement of the grid when the grid holds the rig's pitch, resolution
    and channels. At each, a frame dataset of ``frames`` frames over ``num_scenarios`` scenarios
    (``val_scenarios`` and ``test_scenarios`` of them held out; the profile's traffic seed, so every
    placement sees the same traffic) is recorded, YOLO (the profile's ``detect2d``) is trained for
    ``camera_epochs`` epochs and PointPillars ``roadside360`` (its z range moved with the LiDAR's
    height) for ``lidar_steps`` optimiser steps, both budgets fixed so every machine trains the same
    runs. The paper has no such study; the defaults fit this 2-core CPU (about 1 h for four heights).
    """

    heights_m: tuple[float, ...] = (3.17, 5.0, 7.0, 10.0)
    frames: int = 480
    num_scenarios: int = 8
    val_scenarios: int = 1
    test_scenarios: int = 1
    camera_epochs: int = 6
    lidar_steps: int = 800
    min_test_vehicles: int = 20

    def __post_init__(self) -> None:
        _unique(self.heights_m, "heights_m")
        _check(1 <= self.min_test_vehicles <= 1_000_000, "min_test_vehicles",
               f"must be in [1, 1000000], got {self.min_test_vehicles}")
        for h in self.heights_m:
            _check(0.5 <= h <= 30, "heights_m", f"each must be in [0.5, 30] m, got {h}")
        _check_trained_study(self)


def _check_trained_study(cfg) -> None:
    """The checks of a study that records its own dataset and trains both detectors on it under fixed budgets."""
    _check(1 <= cfg.num_scenarios <= 64, "num_scenarios", f"must be in [1, 64], got {cfg.num_scenarios}")
    _check(cfg.val_scenarios >= 1 and cfg.test_scenarios >= 1
           and cfg.val_scenarios + cfg.test_scenarios < cfg.num_scenarios, "val_scenarios/test_scenarios",
           f"need at least one val, one test and one train scenario of {cfg.num_scenarios}, got "
           f"{cfg.val_scenarios} val + {cfg.test_scenarios} test")
    _check(cfg.num_scenarios <= cfg.frames <= 1_000_000, "frames",
           f"must be in [num_scenarios = {cfg.num_scenarios}, 1000000], got {cfg.frames}")
    _check(1 <= cfg.camera_epochs <= 1000, "camera_epochs", f"must be in [1, 1000], got {cfg.camera_epochs}")
    _check(1 <= cfg.lidar_steps <= 10_000_000, "lidar_steps", f"must be in [1, 10000000], got {cfg.lidar_steps}")


@dataclass(frozen=True)
class RoadUserDetectorsConfig:
    """Detectors of pedestrians and cyclists (``study.road_user_detectors``; beyond the paper).

    A frame dataset of ``frames`` frames over ``num_scenarios`` scenarios (``val_scenarios`` and
    ``test_scenarios`` held out) is recorded with the profile's rig and traffic and road users on
    (``road_users``: pedestrians on the sidewalks and crossings, bicycles on the lanes). On it four runs train
    under fixed budgets: YOLO (the profile's ``detect2d``) with the classes vehicle, Pedestrian and Cyclist and
    PointPillars ``roadside360`` with one anchor class each, and the same two with the paper's vehicle class
    alone, which is what the road-user detectors' vehicle AP is compared with (same frames, same budget).
    YOLO trains ``camera_epochs`` epochs, PointPillars ``lidar_steps`` optimiser steps.

    Two more PointPillars with the road users as classes say where their AP is lost: ``near``, the same
    network on finer pillars over a smaller square (``near_pillar_m`` pillars over +-``near_range_m``: the same
    320 x 320 grid, so the same cost a step, with a pedestrian 4 x 3 pillars instead of 2.5 x 2), at the same
    ``lidar_steps``; and ``long``, ``roadside360`` under ``long_lidar_steps`` (None: not trained), the budget.
    """

    frames: int = 480
    num_scenarios: int = 8
    val_scenarios: int = 1
    test_scenarios: int = 1
    camera_epochs: int = 6
    lidar_steps: int = 800
    near_range_m: float = 32.0
    near_pillar_m: float = 0.2
    long_lidar_steps: int | None = None

    def __post_init__(self) -> None:
        _check_trained_study(self)
        _check(5 <= self.near_range_m <= 100, "near_range_m", f"must be in [5, 100] m, got {self.near_range_m}")
        _check(0.05 <= self.near_pillar_m <= 1, "near_pillar_m", f"must be in [0.05, 1] m, got {self.near_pillar_m}")
        _check(self.long_lidar_steps is None or 1 <= self.long_lidar_steps <= 10_000_000, "long_lidar_steps",
               f"must be in [1, 10000000] or null, got {self.long_lidar_steps}")


@dataclass(frozen=True)
class ConditionDetectorsConfig:
    """Detectors trained on a weather mix (``study.condition_detectors``; beyond the paper, issue 15).

    The placement study's dataset at the rig's own height (``study.placement_detectors``: its frames,
    scenarios and budgets) is recorded a second time with the same seed, every frame under one condition
    of ``train_mix`` in turn (:attr:`roadside.config.conditions.ConditionsConfig.train_mix`), and YOLO and
    PointPillars ``roadside360`` train on it under the same budgets as the clear-weather pair there. The
    default mix holds clear weather and each kind of condition at intensities *between* those of the
    test sets (fog 75 and 250 m, rain 10 and 40 mm/h), so the test conditions are not the ones trained on.
    Both pairs are scored on condition test sets of that dataset's test scenarios, ``test_frames`` frames
    of each (0: all); and tracked, for HOTA per condition, over the first ``track_sequences`` test
    sequences of the profile's sequence set (their first ``track_seconds``, at the sequences' rate) under
    each condition of ``track_conditions``.
    """

    train_mix: tuple[str, ...] = ("clear", "fog_75", "fog_250", "rain_10", "rain_40", "night")
    test_frames: int = 0
    track_conditions: tuple[str, ...] = ("clear", "fog_100", "rain_20", "night")
    track_sequences: int = 1
    track_seconds: float = 20.0

    def __post_init__(self) -> None:
        _check(len(self.train_mix) >= 2, "train_mix", "needs at least two conditions")
        check_condition_names(self.train_mix, "train_mix")
        _check(self.test_frames >= 0, "test_frames", f"must be >= 0, got {self.test_frames}")
        check_condition_names(self.track_conditions, "track_conditions")
        _check(1 <= self.track_sequences <= 1000, "track_sequences", f"must be in [1, 1000], got {self.track_sequences}")
        _check(0 < self.track_seconds <= 3600, "track_seconds", f"must be in (0, 3600], got {self.track_seconds}")


@dataclass(frozen=True)
class StudyConfig:
    """Studies beyond the paper (``study:`` in a profile)."""

    placement: PlacementConfig = field(default_factory=PlacementConfig)
    placement_detectors: PlacementDetectorsConfig = field(default_factory=PlacementDetectorsConfig)
    road_user_detectors: RoadUserDetectorsConfig = field(default_factory=RoadUserDetectorsConfig)
    condition_detectors: ConditionDetectorsConfig = field(default_factory=ConditionDetectorsConfig)
