"""Configuration: frozen dataclasses with the paper's values as defaults, and YAML profiles.

A profile (``configs/<name>.yaml``) overrides only what differs from the defaults; the
defaults are the paper's (Table 2 for the rig, Table 5 for the detectors). Every value is
checked when the dataclass is built, and a bad value names the file, the key and the
problem::

    >>> from roadside.config import load_profile
    >>> p = load_profile("paper")
    >>> p.rig.height_m, p.rig.lidar.channels, p.rig.camera.width_px
    (3.17, 64, 640)
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from roadside.config_check import ConfigError, check as _check  # noqa: F401  (ConfigError is re-exported)
from roadside.detect2d.config import Detect2DConfig
from roadside.evaluate.config import EvalConfig
from roadside.fusion.config import FusionConfig
from roadside.paths import CONFIGS_DIR
from roadside.pillars.config import PillarsConfig




# --------------------------------------------------------------------------- rig (Table 2)


@dataclass(frozen=True)
class LidarConfig:
    """The roadside LiDAR (Table 2 of the paper; CARLA's ray-cast LiDAR model).

    Rays: ``channels`` beams spread evenly from ``upper_fov_deg`` to ``lower_fov_deg``;
    one sweep per rotation holds ``points_per_second / rotation_hz`` rays (25,000).
    Range noise: Gaussian along the ray with ``noise_stddev_m``.
    Intensity: ``reflectivity * exp(-attenuation_per_m * range_m)`` (CARLA's atmospheric
    attenuation model with a per-material reflectivity in [0, 1]).
    Drop-off: ``dropoff_rate`` of the returns are removed at random, except those with
    intensity above ``dropoff_intensity_limit``.
    """

    channels: int = 64
    upper_fov_deg: float = 5.0
    lower_fov_deg: float = -35.0
    range_m: float = 100.0
    rotation_hz: float = 20.0
    points_per_second: int = 500_000
    noise_stddev_m: float = 0.01
    dropoff_rate: float = 0.20
    dropoff_intensity_limit: float = 0.8
    attenuation_per_m: float = 0.004

    def __post_init__(self) -> None:
        _check(1 <= self.channels <= 512, "channels", f"must be in [1, 512], got {self.channels}")
        _check(-90 <= self.lower_fov_deg < self.upper_fov_deg <= 90, "lower_fov_deg/upper_fov_deg",
               f"need -90 <= lower < upper <= 90, got {self.lower_fov_deg}, {self.upper_fov_deg}")
        _check(0 < self.range_m <= 1000, "range_m", f"must be in (0, 1000], got {self.range_m}")
        _check(0 < self.rotation_hz <= 100, "rotation_hz", f"must be in (0, 100], got {self.rotation_hz}")
        _check(self.points_per_second >= self.channels * self.rotation_hz, "points_per_second",
               f"too small for {self.channels} channels at {self.rotation_hz} Hz")
        _check(0 <= self.noise_stddev_m <= 1, "noise_stddev_m", f"must be in [0, 1], got {self.noise_stddev_m}")
        _check(0 <= self.dropoff_rate < 1, "dropoff_rate", f"must be in [0, 1), got {self.dropoff_rate}")
        _check(0 <= self.dropoff_intensity_limit <= 1, "dropoff_intensity_limit",
               f"must be in [0, 1], got {self.dropoff_intensity_limit}")
        _check(0 <= self.attenuation_per_m < 1, "attenuation_per_m",
               f"must be in [0, 1), got {self.attenuation_per_m}")

    @property
    def rays_per_sweep(self) -> int:
        """Rays cast in one rotation (500,000 / 20 = 25,000 with the paper's values)."""
        return int(round(self.points_per_second / self.rotation_hz))

    @property
    def azimuth_steps(self) -> int:
        """Horizontal firing positions per channel and sweep (25,000 / 64 -> 390)."""
        return max(1, self.rays_per_sweep // self.channels)


@dataclass(frozen=True)
class CameraConfig:
    """One pinhole camera (Table 2): 640x480, 90 degree horizontal FOV, principal point (320, 240).

    Focal length: Table 2 lists both a 90 degree FOV and a focal length of 360. Over a 640 px
    wide image a 90 degree horizontal FOV means ``f = 320 / tan(45 deg) = 320`` px, the formula
    CARLA itself uses to build its camera intrinsics from the FOV. We keep the FOV and derive
    ``f = 320`` from it, because the FOV is the parameter the simulator is driven by; a focal
    length of 360 px would give a 83.3 degree FOV. Set ``focal_px`` to override.
    """

    width_px: int = 640
    height_px: int = 480
    hfov_deg: float = 90.0
    cx_px: float = 320.0
    cy_px: float = 240.0
    focal_px: float | None = None
    pitch_deg: float = 10.0

    def __post_init__(self) -> None:
        _check(16 <= self.width_px <= 8192, "width_px", f"must be in [16, 8192], got {self.width_px}")
        _check(16 <= self.height_px <= 8192, "height_px", f"must be in [16, 8192], got {self.height_px}")
        _check(1 <= self.hfov_deg < 179, "hfov_deg", f"must be in [1, 179), got {self.hfov_deg}")
        _check(0 <= self.cx_px <= self.width_px, "cx_px", f"must lie inside the image, got {self.cx_px}")
        _check(0 <= self.cy_px <= self.height_px, "cy_px", f"must lie inside the image, got {self.cy_px}")
        _check(self.focal_px is None or self.focal_px > 0, "focal_px", f"must be > 0, got {self.focal_px}")
        _check(-89 <= self.pitch_deg <= 89, "pitch_deg", f"must be in [-89, 89], got {self.pitch_deg}")

    @property
    def f_px(self) -> float:
        """Focal length in pixels (320 for the paper's 90 degree FOV over 640 px)."""
        if self.focal_px is not None:
            return float(self.focal_px)
        return (self.width_px / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)


@dataclass(frozen=True)
class RigConfig:
    """The roadside pole (Table 2): one LiDAR and four cameras at ``height_m`` above the road.

    The pole stands at ``pole_xy_m`` in the world frame (x east, y north, z up, metres), which
    is the centre of the intersection. The LiDAR frame has its origin at the LiDAR, z up and x
    along world east rotated by ``lidar_yaw_deg``. Camera K looks along ``camera_yaws_deg[K]``
    (counter-clockwise from the LiDAR's +x, degrees), pitched down by ``camera.pitch_deg``.
    The default order puts camera 2 along the LiDAR's +x, the KITTI convention, so camera 2's
    files work with stock KITTI loaders.
    """

    height_m: float = 3.17
    pole_xy_m: tuple[float, float] = (0.0, 0.0)
    lidar_yaw_deg: float = 0.0
    camera_yaws_deg: tuple[float, ...] = (180.0, 270.0, 0.0, 90.0)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)

    def __post_init__(self) -> None:
        _check(0.5 <= self.height_m <= 30, "height_m", f"must be in [0.5, 30], got {self.height_m}")
        _check(1 <= len(self.camera_yaws_deg) <= 8, "camera_yaws_deg",
               f"need 1 to 8 cameras, got {len(self.camera_yaws_deg)}")

    @property
    def num_cameras(self) -> int:
        return len(self.camera_yaws_deg)


# --------------------------------------------------------------------------- traffic (SUMO)


@dataclass(frozen=True)
class TrafficConfig:
    """The SUMO intersection and how it is stepped.

    A 4-arm signalised junction at the world origin, ``arm_length_m`` per arm, ``lanes_per_direction``
    lanes each way, sidewalks of ``sidewalk_width_m`` and pedestrian crossings. SUMO steps at
    ``step_length_s`` (0.05 s = the LiDAR's 20 Hz).
    """

    arm_length_m: float = 150.0
    lanes_per_direction: int = 2
    lane_width_m: float = 3.5
    sidewalk_width_m: float = 3.0
    speed_limit_kmh: float = 50.0
    step_length_s: float = 0.05

    def __post_init__(self) -> None:
        _check(120 <= self.arm_length_m <= 1000, "arm_length_m", f"must be in [120, 1000], got {self.arm_length_m}")
        _check(2 <= self.lanes_per_direction <= 4, "lanes_per_direction",
               f"must be in [2, 4], got {self.lanes_per_direction}")
        _check(2.5 <= self.lane_width_m <= 5, "lane_width_m", f"must be in [2.5, 5], got {self.lane_width_m}")
        _check(1 <= self.sidewalk_width_m <= 8, "sidewalk_width_m",
               f"must be in [1, 8], got {self.sidewalk_width_m}")
        _check(10 <= self.speed_limit_kmh <= 130, "speed_limit_kmh",
               f"must be in [10, 130], got {self.speed_limit_kmh}")
        _check(0.01 <= self.step_length_s <= 1, "step_length_s",
               f"must be in [0.01, 1], got {self.step_length_s}")


@dataclass(frozen=True)
class VehicleMix:
    """Fractions of each vehicle class in the demand (normalised when used)."""

    car: float = 0.70
    van: float = 0.15
    truck: float = 0.08
    bus: float = 0.07

    def __post_init__(self) -> None:
        values = (self.car, self.van, self.truck, self.bus)
        _check(all(v >= 0 for v in values) and sum(values) > 0, "car/van/truck/bus",
               f"fractions must be >= 0 and not all zero, got {values}")

    def normalised(self) -> dict[str, float]:
        total = self.car + self.van + self.truck + self.bus
        return {"car": self.car / total, "van": self.van / total, "truck": self.truck / total, "bus": self.bus / total}


@dataclass(frozen=True)
class DatasetConfig:
    """How a dataset is recorded: scenarios (one seed and one libsumo process each), warm-up, sampling.

    ``frames`` and ``seed`` are the profile's dataset (``python -m roadside simulate`` may override them);
    the frames are spread evenly over ``num_scenarios`` scenarios.

    Each scenario draws its demand (vehicles per hour per arm, uniform in ``demand_veh_h_range``),
    its vehicle mix (``mix`` jittered by ``mix_jitter``) and its signal timing (green per phase,
    uniform in ``green_s_range``) from its own seed. Frames are recorded every ``record_every_steps``
    SUMO steps after ``warmup_s`` of simulated time. Splits are whole scenarios: the last
    ``test_scenarios`` go to test, the ``val_scenarios`` before them to val, the rest to train, so
    no two neighbouring frames ever fall in different splits.
    """

    frames: int = 2000
    seed: int = 0
    num_scenarios: int = 12
    val_scenarios: int = 2
    test_scenarios: int = 2
    warmup_s: float = 120.0
    record_every_steps: int = 10
    demand_veh_h_range: tuple[float, float] = (350.0, 900.0)
    green_s_range: tuple[float, float] = (20.0, 40.0)
    mix: VehicleMix = field(default_factory=VehicleMix)
    mix_jitter: float = 0.5

    def __post_init__(self) -> None:
        _check(1 <= self.frames <= 10_000_000, "frames", f"must be in [1, 10000000], got {self.frames}")
        _check(self.seed >= 0, "seed", f"must be >= 0, got {self.seed}")
        _check(1 <= self.num_scenarios <= 10_000, "num_scenarios",
               f"must be in [1, 10000], got {self.num_scenarios}")
        _check(self.val_scenarios >= 0 and self.test_scenarios >= 0, "val_scenarios/test_scenarios",
               "must be >= 0")
        _check(self.val_scenarios + self.test_scenarios < self.num_scenarios, "num_scenarios",
               f"{self.num_scenarios} scenarios leave none for training after "
               f"{self.val_scenarios} val + {self.test_scenarios} test")
        _check(0 <= self.warmup_s <= 3600, "warmup_s", f"must be in [0, 3600], got {self.warmup_s}")
        _check(1 <= self.record_every_steps <= 10_000, "record_every_steps",
               f"must be in [1, 10000], got {self.record_every_steps}")
        lo, hi = self.demand_veh_h_range
        _check(0 < lo <= hi <= 5000, "demand_veh_h_range", f"need 0 < low <= high <= 5000, got {lo}, {hi}")
        lo, hi = self.green_s_range
        _check(5 <= lo <= hi <= 120, "green_s_range", f"need 5 <= low <= high <= 120, got {lo}, {hi}")
        _check(0 <= self.mix_jitter <= 1, "mix_jitter", f"must be in [0, 1], got {self.mix_jitter}")

    def split_of(self, scenario: int) -> str:
        """``'train'``, ``'val'`` or ``'test'`` for scenario index ``scenario``."""
        n = self.num_scenarios
        if scenario >= n - self.test_scenarios:
            return "test"
        if scenario >= n - self.test_scenarios - self.val_scenarios:
            return "val"
        return "train"


@dataclass(frozen=True)
class LabelConfig:
    """How ground truth is cut from the simulation.

    An object is in ``label_K`` when some part of its 2D box is inside image K, at least
    ``min_box_px`` wide and high, and at least ``min_visible_fraction`` of its camera-facing
    surface passes the depth test against the rendered depth map. KITTI's occlusion level is
    0 for a visible fraction >= ``occlusion_fractions[0]``, 1 for >= ``occlusion_fractions[1]``,
    else 2. ``label_velo`` holds every vehicle whose centre lies within the LiDAR range.
    """

    min_visible_fraction: float = 0.05
    min_box_px: float = 2.0
    occlusion_fractions: tuple[float, float] = (0.8, 0.4)
    surface_samples: int = 400

    def __post_init__(self) -> None:
        _check(0 <= self.min_visible_fraction < 1, "min_visible_fraction",
               f"must be in [0, 1), got {self.min_visible_fraction}")
        _check(0 <= self.min_box_px <= 100, "min_box_px", f"must be in [0, 100], got {self.min_box_px}")
        hi, lo = self.occlusion_fractions
        _check(0 < lo < hi <= 1, "occlusion_fractions", f"need 0 < second < first <= 1, got {hi}, {lo}")
        _check(20 <= self.surface_samples <= 100_000, "surface_samples",
               f"must be in [20, 100000], got {self.surface_samples}")


# --------------------------------------------------------------------------- profile


@dataclass(frozen=True)
class Profile:
    """Everything one run of the pipeline is configured by (``configs/<name>.yaml``)."""

    name: str = "paper"
    rig: RigConfig = field(default_factory=RigConfig)
    traffic: TrafficConfig = field(default_factory=TrafficConfig)
    dataset: DatasetConfig = field(default_factory=DatasetConfig)
    labels: LabelConfig = field(default_factory=LabelConfig)
    evaluate: EvalConfig = field(default_factory=EvalConfig)
    detect2d: Detect2DConfig = field(default_factory=Detect2DConfig)
    fusion: FusionConfig = field(default_factory=FusionConfig)
    pillars: PillarsConfig = field(default_factory=PillarsConfig)


# --------------------------------------------------------------------------- loading


def _convert(tp: Any, value: Any, name: str) -> Any:
    """Convert a YAML value to the annotated type ``tp``, or raise ConfigError naming ``name``."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{name}: expected a mapping, got {value!r}")
        return from_dict(tp, value, name)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _convert(inner[0], value, name)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{name}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{name}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{name}: expected {len(args)} values, got {len(value)}")
        return tuple(_convert(a, v, f"{name}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{name}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{name}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{name}: expected a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name}: expected a string, got {value!r}")
        return value
    raise ConfigError(f"{name}: unsupported config type {tp!r}")


def from_dict(cls: type, data: dict, name: str = "") -> Any:
    """Build the frozen dataclass ``cls`` from a (possibly partial) mapping; missing keys keep defaults."""
    hints = typing.get_type_hints(cls)
    known = {f.name for f in dataclasses.fields(cls)}
    prefix = f"{name}." if name else ""
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(f"{prefix}{unknown[0]}: unknown key (known: {', '.join(sorted(known))})")
    kwargs = {key: _convert(hints[key], value, f"{prefix}{key}") for key, value in data.items()}
    try:
        return cls(**kwargs)
    except ConfigError as err:  # __post_init__ names the field; add where it sits in the profile
        raise ConfigError(f"{prefix}{err}") from None


def to_dict(obj: Any) -> Any:
    """A config as plain data (for manifests and tables): dataclasses to dicts, tuples to lists."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (tuple, list)):
        return [to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    return obj


def fingerprint(obj: Any, length: int = 10) -> str:
    """A short stable hash of a config (or any plain data): same values, same hash, across runs and machines.

    >>> fingerprint(LidarConfig()) == fingerprint(LidarConfig())
    True
    """
    import hashlib
    import json

    text = json.dumps(to_dict(obj), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:length]


def profile_path(name_or_path: str | Path) -> Path:
    """``configs/<name>.yaml`` for a profile name, or the path itself if it names a file."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml"):
        return path
    return CONFIGS_DIR / f"{name_or_path}.yaml"


def load_profile(name_or_path: str | Path) -> Profile:
    """Load a profile by name (``smoke``, ``cpu``, ``paper``) or from a YAML file path.

    Raises ConfigError naming the file and the offending key for a missing file, bad YAML,
    an unknown key, a value of the wrong type or a value out of range.
    """
    path = profile_path(name_or_path)
    if not path.is_file():
        available = ", ".join(sorted(p.stem for p in CONFIGS_DIR.glob("*.yaml")))
        raise ConfigError(f"{path}: no such profile (available: {available})")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML: {err}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    data.setdefault("name", path.stem)
    try:
        return from_dict(Profile, data)
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from None
