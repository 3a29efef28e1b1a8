"""The twin state: the fused objects of one frame, and its JSON-lines file (one frame per line).

Frame: **world** (x east, y north, z up, metres; the road is z = 0, the pole at the rig's
``pole_xy_m``). Every object has

* ``id``: unique within its frame (0, 1, ...; the paper's twin has no tracker, so ids are not
  track ids across frames: ``track_id`` is, below),
* ``class``: ``Car``, ``Van``, ``Truck``, ``Bus`` or ``vehicle``,
* ``source``: ``matched`` (both sensors, associated), ``camera`` (camera only, lifted to the road)
  or ``lidar`` (LiDAR only),
* ``position`` (box centre), ``size`` (``l, w, h``), ``yaw`` (radians ccw from east), ``score``,
* and where they exist: ``lidar_score``, ``camera_score``, ``camera`` (the camera whose 2D box it
  has), ``bbox`` (that 2D box, pixels), ``lidar_index`` / ``camera_index`` (rows of the inputs).

A state that went through the tracker (:mod:`roadside.track`) also has, per object, the track
columns: ``track_id`` (the same vehicle keeps it across frames; -1 untracked), ``velocity``
(``vx, vy`` m/s, world frame; NaN untracked), ``age`` (seconds since the track began; NaN
untracked) and ``track_status`` (``tentative``, ``confirmed``, ``coasting``, or ``""`` untracked),
with the derived :attr:`TwinState.speed` and :attr:`TwinState.heading`. A ``coasting`` object is a
confirmed track's prediction in a frame that had no detection of it: its ``source`` is that of its
last detection (so Fig. 5's three colours still cover every object), and it has no scores
(``score`` is the last detection's, ``lidar_score``/``camera_score``/``bbox`` absent). The fusion
leaves the track columns at their defaults (untracked).

A file holds one JSON object per line: ``{"frame_id", "time_s", "objects": [...]}``; absent values
are ``null``. Objects of a tracked state also carry ``track_id``, ``velocity``, ``age`` and
``track_status``; they are omitted for untracked objects, and absent keys read as untracked, so
files written before the tracker still read. Files are written atomically; a malformed line raises :class:`TwinStateError` naming
the file, the line and the problem.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from roadside.atomic import write_text_atomic

#: The three sources of the paper's Fig. 5a, in its colour order (red, blue, orange).
SOURCES = ("matched", "camera", "lidar")

#: Track statuses (:mod:`roadside.track`); ``""`` is an untracked object.
TRACK_STATUSES = ("tentative", "confirmed", "coasting", "")
#: The statuses that make up the twin: its confirmed and coasting tracks (a tentative one is not yet believed).
TWIN_STATUSES = ("confirmed", "coasting")

#: The optional track columns and their per-object defaults (untracked).
TRACK_COLUMNS = ("track_id", "velocity", "age", "track_status")


class TwinStateError(ValueError):
    """A twin-state file or line is malformed."""

    def __init__(self, path: str | Path, message: str, line: int | None = None):
        self.path, self.line = Path(path), line
        where = f"{path}:{line}" if line is not None else f"{path}"
        super().__init__(f"{where}: {message}")


@dataclass(frozen=True)
class TwinState:
    """The N objects of one frame, as column arrays (see the module docstring for the fields).

    Attributes:
        frame_id: the frame, e.g. ``"000123"``.
        time_s: simulated time of the frame, seconds (NaN if unknown).
        ids: ``(N,)`` int.
        types: ``(N,)`` str class.
        sources: ``(N,)`` str, one of :data:`SOURCES`.
        boxes: ``(N, 7)`` ``(x, y, z, l, w, h, yaw)`` world frame, metres, radians.
        scores: ``(N,)`` fused confidence.
        lidar_scores: ``(N,)``, NaN for camera-only objects.
        camera_scores: ``(N,)``, NaN for LiDAR-only objects.
        cameras: ``(N,)`` int camera of the 2D box, -1 for none.
        bbox: ``(N, 4)`` 2D box in that camera's image, NaN for none.
        lidar_index: ``(N,)`` int row of the LiDAR detections, -1 for none.
        camera_index: ``(N,)`` int row of that camera's detections, -1 for none.
        track_id: ``(N,)`` int track across frames, -1 untracked (default: all -1).
        velocity: ``(N, 2)`` ``(vx, vy)`` m/s world frame, NaN untracked (default: all NaN).
        age: ``(N,)`` seconds since the track began, NaN untracked (default: all NaN).
        track_status: ``(N,)`` str, one of :data:`TRACK_STATUSES` (default: all ``""``).
    """

    frame_id: str
    time_s: float
    ids: np.ndarray
    types: np.ndarray
    sources: np.ndarray
    boxes: np.ndarray
    scores: np.ndarray
    lidar_scores: np.ndarray
    camera_scores: np.ndarray
    cameras: np.ndarray
    bbox: np.ndarray
    lidar_index: np.ndarray
    camera_index: np.ndarray
    track_id: np.ndarray | None = None
    velocity: np.ndarray | None = None
    age: np.ndarray | None = None
    track_status: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.ids)
        for name, value in untracked_columns(n).items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)
        shapes = {"types": (n,), "sources": (n,), "boxes": (n, 7), "scores": (n,), "lidar_scores": (n,),
                  "camera_scores": (n,), "cameras": (n,), "bbox": (n, 4), "lidar_index": (n,), "camera_index": (n,),
                  "track_id": (n,), "velocity": (n, 2), "age": (n,), "track_status": (n,)}
        for name, shape in shapes.items():
            if np.shape(getattr(self, name)) != shape:
                raise ValueError(f"TwinState.{name}: expected shape {shape}, got {np.shape(getattr(self, name))}")
        bad = sorted(set(np.asarray(self.sources, dtype=str).tolist()) - set(SOURCES))
        if bad:
            raise ValueError(f"TwinState.sources: unknown source {bad[0]!r} (known: {', '.join(SOURCES)})")
        bad = sorted(set(np.asarray(self.track_status, dtype=str).tolist()) - set(TRACK_STATUSES))
        if bad:
            raise ValueError(f"TwinState.track_status: unknown status {bad[0]!r} (known: {TRACK_STATUSES})")

    def __len__(self) -> int:
        return int(len(self.ids))

    @classmethod
    def empty(cls, frame_id: str = "", time_s: float = math.nan) -> "TwinState":
        return cls(frame_id, time_s, np.zeros(0, np.int64), np.zeros(0, "<U16"), np.zeros(0, "<U8"), np.zeros((0, 7)),
                   np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0, np.int64), np.zeros((0, 4)),
                   np.zeros(0, np.int64), np.zeros(0, np.int64))

    @property
    def tracked(self) -> bool:
        """Whether any object has a track (the state went through :mod:`roadside.track`)."""
        return bool(np.any(self.track_id >= 0))

    @property
    def speed(self) -> np.ndarray:
        """``(N,)`` m/s, the norm of :attr:`velocity` (NaN untracked)."""
        return np.hypot(self.velocity[:, 0], self.velocity[:, 1])

    @property
    def heading(self) -> np.ndarray:
        """``(N,)`` direction of travel, radians ccw from east, ``atan2(vy, vx)`` (NaN untracked)."""
        return np.arctan2(self.velocity[:, 1], self.velocity[:, 0])

    def count(self, source: str) -> int:
        """Objects of one source (``matched``, ``camera`` or ``lidar``)."""
        if source not in SOURCES:
            raise ValueError(f"unknown source {source!r} (known: {', '.join(SOURCES)})")
        return int(np.sum(self.sources == source))

    def counts(self) -> dict[str, int]:
        """``{"matched": n, "camera": n, "lidar": n}``."""
        return {s: self.count(s) for s in SOURCES}

    def select(self, mask: np.ndarray) -> "TwinState":
        """The objects ``mask`` selects (ids kept)."""
        return TwinState(self.frame_id, self.time_s,
                         **{f.name: getattr(self, f.name)[mask] for f in fields(self) if f.name not in ("frame_id", "time_s")})


def untracked_columns(n: int) -> dict[str, np.ndarray]:
    """The track columns of ``n`` untracked objects (the defaults)."""
    return {"track_id": np.full(n, -1, dtype=np.int64), "velocity": np.full((n, 2), np.nan),
            "age": np.full(n, np.nan), "track_status": np.full(n, "", dtype="<U10")}


def concat_objects(frame_id: str, time_s: float, parts: Sequence[dict]) -> TwinState:
    """A state from column dicts (each with every array field but ``ids``; the track columns may be
    left out: untracked); ids numbered 0.. in order."""
    names = [f.name for f in fields(TwinState) if f.name not in ("frame_id", "time_s", "ids")]
    cols = {}
    empty = TwinState.empty()
    parts = [{**untracked_columns(len(p["scores"])), **p} for p in parts]
    for name in names:
        arrays = [np.asarray(p[name]) for p in parts] + [getattr(empty, name)]
        cols[name] = np.concatenate(arrays)
    cols["types"] = cols["types"].astype(str)
    cols["sources"] = cols["sources"].astype(str)
    cols["track_status"] = cols["track_status"].astype("<U10")
    return TwinState(frame_id, float(time_s), ids=np.arange(len(cols["scores"]), dtype=np.int64), **cols)


# --------------------------------------------------------------------------- JSON lines


def _num(value: float, digits: int = 4):
    value = float(value)
    return None if math.isnan(value) else round(value, digits)


def state_to_dict(state: TwinState) -> dict:
    """JSON-ready dict of one frame."""
    objects = []
    for i in range(len(state)):
        has_bbox = not np.isnan(state.bbox[i]).any()
        objects.append({
            "id": int(state.ids[i]),
            "class": str(state.types[i]),
            "source": str(state.sources[i]),
            "position": [_num(v, 3) for v in state.boxes[i, :3]],
            "size": [_num(v, 3) for v in state.boxes[i, 3:6]],
            "yaw": _num(state.boxes[i, 6], 5),
            "score": _num(state.scores[i]),
            "lidar_score": _num(state.lidar_scores[i]),
            "camera_score": _num(state.camera_scores[i]),
            "camera": int(state.cameras[i]) if state.cameras[i] >= 0 else None,
            "bbox": [_num(v, 2) for v in state.bbox[i]] if has_bbox else None,
            "lidar_index": int(state.lidar_index[i]) if state.lidar_index[i] >= 0 else None,
            "camera_index": int(state.camera_index[i]) if state.camera_index[i] >= 0 else None,
        })
        if state.track_status[i]:
            objects[-1].update({
                "track_id": int(state.track_id[i]) if state.track_id[i] >= 0 else None,
                "velocity": [_num(v, 3) for v in state.velocity[i]] if np.isfinite(state.velocity[i]).all() else None,
                "age": _num(state.age[i], 3),
                "track_status": str(state.track_status[i]),
            })
    return {"frame_id": state.frame_id, "time_s": _num(state.time_s, 4), "frame": "world", "objects": objects}


def format_state(state: TwinState) -> str:
    """One JSON line (no newline) of a frame's state."""
    return json.dumps(state_to_dict(state), separators=(",", ":"))


def _vector(obj: dict, key: str, length: int, where: str, optional: bool = False) -> list[float]:
    value = obj.get(key)
    if value is None and optional:
        return [math.nan] * length
    if not isinstance(value, list) or len(value) != length:
        raise ValueError(f"{where}: '{key}' must be a list of {length} numbers, got {value!r}")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{where}: '{key}' must hold finite numbers, got {value!r}")
        out.append(float(v))
    return out


def _scalar(obj: dict, key: str, where: str, optional: bool = False, integer: bool = False):
    value = obj.get(key)
    if value is None:
        if optional:
            return -1 if integer else math.nan
        raise ValueError(f"{where}: missing '{key}'")
    if isinstance(value, bool) or not isinstance(value, int if integer else (int, float)):
        raise ValueError(f"{where}: '{key}' must be {'an integer' if integer else 'a number'}, got {value!r}")
    return int(value) if integer else float(value)


def parse_state(line: str, path: str | Path = "<twin>", lineno: int | None = None) -> TwinState:
    """Parse one JSON line; raises :class:`TwinStateError` naming ``path:lineno`` and the problem."""
    try:
        data = json.loads(line)
    except json.JSONDecodeError as err:
        raise TwinStateError(path, f"not valid JSON: {err.msg} (column {err.colno})", lineno) from None
    try:
        if not isinstance(data, dict):
            raise ValueError("expected a JSON object per line")
        if not isinstance(data.get("frame_id"), str):
            raise ValueError(f"'frame_id' must be a string, got {data.get('frame_id')!r}")
        objects = data.get("objects")
        if not isinstance(objects, list):
            raise ValueError(f"'objects' must be a list, got {objects!r}")
        time_s = _scalar(data, "time_s", "frame", optional=True)
        rows = {n: [] for n in ("types", "sources", "boxes", "scores", "lidar_scores", "camera_scores", "cameras",
                                "bbox", "lidar_index", "camera_index", "ids",
                                *TRACK_COLUMNS)}
        for i, obj in enumerate(objects):
            where = f"object {i}"
            if not isinstance(obj, dict):
                raise ValueError(f"{where}: expected an object, got {obj!r}")
            source = obj.get("source")
            if source not in SOURCES:
                raise ValueError(f"{where}: 'source' must be one of {', '.join(SOURCES)}, got {source!r}")
            if not isinstance(obj.get("class"), str):
                raise ValueError(f"{where}: 'class' must be a string, got {obj.get('class')!r}")
            rows["ids"].append(_scalar(obj, "id", where, integer=True))
            rows["types"].append(obj["class"])
            rows["sources"].append(source)
            rows["boxes"].append(_vector(obj, "position", 3, where) + _vector(obj, "size", 3, where)
                                 + [_scalar(obj, "yaw", where)])
            rows["scores"].append(_scalar(obj, "score", where))
            rows["lidar_scores"].append(_scalar(obj, "lidar_score", where, optional=True))
            rows["camera_scores"].append(_scalar(obj, "camera_score", where, optional=True))
            rows["cameras"].append(_scalar(obj, "camera", where, optional=True, integer=True))
            rows["bbox"].append(_vector(obj, "bbox", 4, where, optional=True))
            rows["lidar_index"].append(_scalar(obj, "lidar_index", where, optional=True, integer=True))
            rows["camera_index"].append(_scalar(obj, "camera_index", where, optional=True, integer=True))
            status = obj.get("track_status") or ""
            if status not in TRACK_STATUSES:
                raise ValueError(f"{where}: 'track_status' must be one of {', '.join(TRACK_STATUSES[:3])} or null, "
                                 f"got {status!r}")
            rows["track_status"].append(status)
            rows["track_id"].append(_scalar(obj, "track_id", where, optional=True, integer=True))
            rows["velocity"].append(_vector(obj, "velocity", 2, where, optional=True))
            rows["age"].append(_scalar(obj, "age", where, optional=True))
        ids = np.asarray(rows["ids"], dtype=np.int64)
        if len(set(ids.tolist())) != len(ids):
            raise ValueError("object ids must be unique within a frame")
        n = len(ids)
        return TwinState(
            frame_id=data["frame_id"], time_s=time_s, ids=ids,
            types=np.asarray(rows["types"], dtype="<U16").reshape(n),
            sources=np.asarray(rows["sources"], dtype="<U8").reshape(n),
            boxes=np.asarray(rows["boxes"], dtype=np.float64).reshape(n, 7),
            scores=np.asarray(rows["scores"], dtype=np.float64).reshape(n),
            lidar_scores=np.asarray(rows["lidar_scores"], dtype=np.float64).reshape(n),
            camera_scores=np.asarray(rows["camera_scores"], dtype=np.float64).reshape(n),
            cameras=np.asarray(rows["cameras"], dtype=np.int64).reshape(n),
            bbox=np.asarray(rows["bbox"], dtype=np.float64).reshape(n, 4),
            lidar_index=np.asarray(rows["lidar_index"], dtype=np.int64).reshape(n),
            camera_index=np.asarray(rows["camera_index"], dtype=np.int64).reshape(n),
            track_id=np.asarray(rows["track_id"], dtype=np.int64).reshape(n),
            velocity=np.asarray(rows["velocity"], dtype=np.float64).reshape(n, 2),
            age=np.asarray(rows["age"], dtype=np.float64).reshape(n),
            track_status=np.asarray(rows["track_status"], dtype="<U10").reshape(n),
        )
    except ValueError as err:
        raise TwinStateError(path, str(err), lineno) from None


def write_states(path: str | Path, states: Iterable[TwinState]) -> Path:
    """Write states as JSON lines, one frame per line, atomically. Returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, "".join(format_state(s) + "\n" for s in states))
    return path


def read_states(path: str | Path) -> list[TwinState]:
    """Read a JSON-lines twin-state file (blank lines skipped); errors name the file and line."""
    path = Path(path)
    if not path.is_file():
        raise TwinStateError(path, "twin-state file does not exist")
    out = []
    for lineno, line in enumerate(path.read_text().splitlines(), 1):
        if line.strip():
            out.append(parse_state(line, path, lineno))
    return out
