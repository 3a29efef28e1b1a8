"""Anchors: sizes from the data's vehicles, at road height, laid on the head's feature grid.

Anchor boxes are ``(x, y, z, l, w, h, yaw)`` (lidar frame, centre, metres, radians) like every box.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from roadside.config.detect3d import AnchorConfig, PillarsVariant


@dataclass(frozen=True)
class AnchorSet:
    """The anchor shapes of a model (saved in its checkpoint).

    Attributes:
        types: ``(S,)`` KITTI type each size was measured on (a shape name, not a class).
        sizes: ``(S, 3)`` ``l, w, h`` metres.
        road_z: z of the road in the lidar frame (metres); anchor centres sit at ``road_z + h / 2``.
        rotations: ``(R,)`` yaw of the anchors, radians.
    """

    types: tuple[str, ...]
    sizes: np.ndarray
    road_z: float
    rotations: np.ndarray

    @property
    def num_per_cell(self) -> int:
        """A = S x R anchors per feature-map cell (size major, rotation minor)."""
        return len(self.types) * len(self.rotations)

    def boxes(self) -> np.ndarray:
        """``(A, 7)`` the anchors of one cell centred at x = y = 0."""
        out = []
        for (l, w, h) in self.sizes:
            for rot in self.rotations:
                out.append([0.0, 0.0, self.road_z + h / 2, l, w, h, rot])
        return np.asarray(out, dtype=np.float32)

    def cell_types(self) -> tuple[str, ...]:
        """``(A,)`` the type of each anchor of a cell."""
        return tuple(t for t in self.types for _ in self.rotations)

    def to_dict(self) -> dict:
        """Plain data (for checkpoints loaded with ``weights_only=True``)."""
        return {"types": list(self.types), "sizes": self.sizes.tolist(), "road_z": float(self.road_z),
                "rotations": self.rotations.tolist()}

    @classmethod
    def from_dict(cls, data: dict) -> "AnchorSet":
        return cls(types=tuple(data["types"]), sizes=np.asarray(data["sizes"], dtype=np.float64).reshape(-1, 3),
                   road_z=float(data["road_z"]), rotations=np.asarray(data["rotations"], dtype=np.float64))


def anchor_sizes_from_labels(boxes: np.ndarray, types: np.ndarray, config: AnchorConfig) -> AnchorSet:
    """One anchor size per type of ``config.types`` found in the labels: its median ``l, w, h``.

    Args:
        boxes: ``(M, 7)`` training boxes, lidar frame.
        types: ``(M,)`` their KITTI types.
        config: the anchor rules.

    Returns:
        :class:`AnchorSet` at the road height of the data (median bottom z of the boxes).

    >>> b = np.array([[10, 0, -2.4, 4.4, 1.8, 1.5, 0], [20, 0, -2.4, 4.6, 1.8, 1.5, 0], [9, 9, -1.7, 12, 2.5, 3, 0]])
    >>> a = anchor_sizes_from_labels(b, np.array(["Car", "Car", "Bus"]), AnchorConfig())
    >>> a.types, a.sizes.tolist(), round(a.road_z, 2), a.num_per_cell
    (('Car', 'Bus'), [[4.5, 1.8, 1.5], [12.0, 2.5, 3.0]], -3.15, 4)
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    types = np.asarray(types).reshape(-1)
    if boxes.shape[0] == 0:
        raise ValueError("no training boxes to measure anchor sizes on")
    found, sizes = [], []
    for t in config.types:
        sel = types == t
        if sel.any():
            found.append(t)
            sizes.append(np.median(boxes[sel, 3:6], axis=0))
    if not found:
        raise ValueError(f"none of the anchor types {config.types} occur in the labels (types: {sorted(set(types))})")
    road_z = float(np.median(boxes[:, 2] - boxes[:, 5] / 2))
    return AnchorSet(types=tuple(found), sizes=np.asarray(sizes), road_z=road_z,
                     rotations=np.asarray(config.rotations_rad, dtype=np.float64))


@dataclass(frozen=True)
class AnchorGrid:
    """Every anchor of a variant: ``A`` anchors on each cell of the ``(ny, nx)`` head feature map.

    Attributes:
        anchors: ``(ny, nx, A, 7)`` float32; flattened row-major it is the order of the head's outputs.
        x_centres: ``(nx,)`` and ``y_centres``: ``(ny,)`` cell centres, metres.
        types: ``(A,)`` type of each anchor of a cell.
    """

    anchors: np.ndarray
    x_centres: np.ndarray
    y_centres: np.ndarray
    types: tuple[str, ...]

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
    return AnchorGrid(anchors=anchors.astype(np.float32), x_centres=xs, y_centres=ys, types=anchor_set.cell_types())
