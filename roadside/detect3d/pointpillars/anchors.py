"""Anchors: sizes from the data's vehicles, at road height, laid on the head's feature grid.

Anchor boxes are ``(x, y, z, l, w, h, yaw)`` (lidar frame, centre, metres, radians) like every box.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from roadside.config.detect3d import VEHICLE_CLASS, AnchorConfig, PillarsVariant

#: KITTI's anchor sizes ``l, w, h`` of the road users (OpenPCDet's PointPillars), for a class the labels lack.
KITTI_ROAD_USER_SIZES = {"Pedestrian": (0.8, 0.6, 1.73), "Cyclist": (1.76, 0.6, 1.73)}


@dataclass(frozen=True)
class AnchorSet:
    """The anchor shapes of a model (saved in its checkpoint).

    Attributes:
        types: ``(S,)`` KITTI type each size was measured on (a shape name, not a class).
        sizes: ``(S, 3)`` ``l, w, h`` metres.
        road_z: z of the road in the lidar frame (metres); anchor centres sit at ``road_z + h / 2``.
        rotations: ``(R,)`` yaw of the anchors, radians.
        classes: ``(S,)`` the class each size stands for (``vehicle`` for every vehicle type, a road user's
            type for its own); None: all ``vehicle`` (the paper's single class).
        bottom_z: ``(S,)`` bottom z of each size (road users on the raised sidewalks stand above the road);
            None: ``road_z`` for all.
    """

    types: tuple[str, ...]
    sizes: np.ndarray
    road_z: float
    rotations: np.ndarray
    classes: tuple[str, ...] | None = None
    bottom_z: np.ndarray | None = None

    @property
    def num_per_cell(self) -> int:
        """A = S x R anchors per feature-map cell (size major, rotation minor)."""
        return len(self.types) * len(self.rotations)

    @property
    def size_classes(self) -> tuple[str, ...]:
        """``(S,)`` class of each size."""
        return self.classes if self.classes is not None else (VEHICLE_CLASS,) * len(self.types)

    @property
    def class_names(self) -> tuple[str, ...]:
        """The distinct classes, in the order of their first size (``('vehicle',)`` for the paper's)."""
        return tuple(dict.fromkeys(self.size_classes))

    def boxes(self) -> np.ndarray:
        """``(A, 7)`` the anchors of one cell centred at x = y = 0."""
        bottoms = self.bottom_z if self.bottom_z is not None else np.full(len(self.types), self.road_z)
        out = []
        for (l, w, h), bottom in zip(self.sizes, bottoms):
            for rot in self.rotations:
                out.append([0.0, 0.0, bottom + h / 2, l, w, h, rot])
        return np.asarray(out, dtype=np.float32)

    def cell_types(self) -> tuple[str, ...]:
        """``(A,)`` the type of each anchor of a cell."""
        return tuple(t for t in self.types for _ in self.rotations)

    def cell_classes(self) -> tuple[str, ...]:
        """``(A,)`` the class of each anchor of a cell."""
        return tuple(c for c in self.size_classes for _ in self.rotations)

    def to_dict(self) -> dict:
        """Plain data (for checkpoints loaded with ``weights_only=True``); a vehicle-only set has the keys it
        had before road users existed (its run signatures stay the same)."""
        out = {"types": list(self.types), "sizes": self.sizes.tolist(), "road_z": float(self.road_z),
               "rotations": self.rotations.tolist()}
        if self.classes is not None and set(self.classes) != {VEHICLE_CLASS}:
            out["classes"] = list(self.classes)
            out["bottom_z"] = [float(z) for z in (self.bottom_z if self.bottom_z is not None
                                                  else np.full(len(self.types), self.road_z))]
        return out

    @classmethod
    def from_dict(cls, data: dict) -> "AnchorSet":
        classes = tuple(data["classes"]) if "classes" in data else None
        bottom = np.asarray(data["bottom_z"], dtype=np.float64) if "bottom_z" in data else None
        return cls(types=tuple(data["types"]), sizes=np.asarray(data["sizes"], dtype=np.float64).reshape(-1, 3),
                   road_z=float(data["road_z"]), rotations=np.asarray(data["rotations"], dtype=np.float64),
                   classes=classes, bottom_z=bottom)


def anchor_sizes_from_labels(boxes: np.ndarray, types: np.ndarray, config: AnchorConfig) -> AnchorSet:
    """One anchor size per type of ``config.types`` found in the labels: its median ``l, w, h``; then one per
    road-user type of ``config.road_users``, at its own median bottom z (KITTI's anchor size for it, on the
    road, when the labels hold none of it).

    Args:
        boxes: ``(M, 7)`` training boxes, lidar frame.
        types: ``(M,)`` their KITTI types.
        config: the anchor rules.

    Returns:
        :class:`AnchorSet` at the road height of the data (median bottom z of the vehicle boxes).

    >>> b = np.array([[10, 0, -2.4, 4.4, 1.8, 1.5, 0], [20, 0, -2.4, 4.6, 1.8, 1.5, 0], [9, 9, -1.7, 12, 2.5, 3, 0]])
    >>> a = anchor_sizes_from_labels(b, np.array(["Car", "Car", "Bus"]), AnchorConfig())
    >>> a.types, a.sizes.tolist(), round(a.road_z, 2), a.num_per_cell
    (('Car', 'Bus'), [[4.5, 1.8, 1.5], [12.0, 2.5, 3.0]], -3.15, 4)
    >>> p = np.vstack([b, [[5, 5, -2.1, 0.6, 0.7, 1.7, 0]]])
    >>> a = anchor_sizes_from_labels(p, np.array(["Car", "Car", "Bus", "Pedestrian"]),
    ...                              AnchorConfig(road_users=("Pedestrian", "Cyclist")))
    >>> a.types, a.classes, [round(float(z), 2) for z in a.bottom_z], a.sizes[3].tolist()
    (('Car', 'Bus', 'Pedestrian', 'Cyclist'), ('vehicle', 'vehicle', 'Pedestrian', 'Cyclist'), [-3.15, -3.15, -2.95, -3.15], [1.76, 0.6, 1.73])
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    types = np.asarray(types).reshape(-1)
    if boxes.shape[0] == 0:
        raise ValueError("no training boxes to measure anchor sizes on")
    bottom = boxes[:, 2] - boxes[:, 5] / 2
    found, sizes = [], []
    for t in config.types:
        sel = types == t
        if sel.any():
            found.append(t)
            sizes.append(np.median(boxes[sel, 3:6], axis=0))
    if not found:
        raise ValueError(f"none of the anchor types {config.types} occur in the labels (types: {sorted(set(types))})")
    vehicles = np.isin(types, config.types)
    road_z = float(np.median(bottom[vehicles]))
    if not config.road_users:
        return AnchorSet(types=tuple(found), sizes=np.asarray(sizes), road_z=road_z,
                         rotations=np.asarray(config.rotations_rad, dtype=np.float64))
    classes, bottoms = [VEHICLE_CLASS] * len(found), [road_z] * len(found)
    for t in config.road_users:
        sel = types == t
        found.append(t)
        classes.append(t)
        if sel.any():
            sizes.append(np.median(boxes[sel, 3:6], axis=0))
            bottoms.append(float(np.median(bottom[sel])))
        else:  # none in these frames (a tiny smoke set): KITTI's size on the road
            sizes.append(np.asarray(KITTI_ROAD_USER_SIZES[t], dtype=np.float64))
            bottoms.append(road_z)
    return AnchorSet(types=tuple(found), sizes=np.asarray(sizes), road_z=road_z,
                     rotations=np.asarray(config.rotations_rad, dtype=np.float64), classes=tuple(classes),
                     bottom_z=np.asarray(bottoms))


@dataclass(frozen=True)
class AnchorGrid:
    """Every anchor of a variant: ``A`` anchors on each cell of the ``(ny, nx)`` head feature map.

    Attributes:
        anchors: ``(ny, nx, A, 7)`` float32; flattened row-major it is the order of the head's outputs.
        x_centres: ``(nx,)`` and ``y_centres``: ``(ny,)`` cell centres, metres.
        types: ``(A,)`` type of each anchor of a cell.
        classes: ``(A,)`` class of each anchor of a cell (all ``vehicle`` for the paper's single class).
    """

    anchors: np.ndarray
    x_centres: np.ndarray
    y_centres: np.ndarray
    types: tuple[str, ...]
    classes: tuple[str, ...] = ()

    @property
    def flat(self) -> np.ndarray:
        """``(ny * nx * A, 7)``."""
        return self.anchors.reshape(-1, 7)

    @property
    def num_per_cell(self) -> int:
        return int(self.anchors.shape[2])


def anchor_grid(anchor_set: AnchorSet, variant: PillarsVariant) -> AnchorGrid:
    """Lay ``anchor_set`` on the head's feature map of ``variant`` (one set per cell, at the cell centre).

    >>> from roadside.config.detect3d import PaperVariant
    >>> a = AnchorSet(("Car",), np.array([[4.5, 1.8, 1.5]]), -3.17, np.array([0.0, np.pi / 2]))
    >>> g = anchor_grid(a, PaperVariant())
    >>> g.anchors.shape, g.anchors[0, 0, 0].astype(float).round(2).tolist()
    ((248, 216, 2, 7), [0.16, -39.52, -2.42, 4.5, 1.8, 1.5, 0.0])
    """
    r = variant.point_cloud_range
    nx, ny = variant.feature_size
    xs = r[0] + (np.arange(nx) + 0.5) * (r[3] - r[0]) / nx
    ys = r[1] + (np.arange(ny) + 0.5) * (r[4] - r[1]) / ny
    cell = anchor_set.boxes()
    a = cell.shape[0]
    anchors = np.broadcast_to(cell, (ny, nx, a, 7)).copy()
    anchors[..., 0] = xs[None, :, None]
    anchors[..., 1] = ys[:, None, None]
    return AnchorGrid(anchors=anchors.astype(np.float32), x_centres=xs, y_centres=ys, types=anchor_set.cell_types(),
                      classes=anchor_set.cell_classes())
