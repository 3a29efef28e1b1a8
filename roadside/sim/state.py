"""What the traffic simulation says exists at one instant: the vehicles as boxes in the world frame.

This is the one interface between the traffic simulator (``roadside.sim``) and the 3D world and
sensors (``roadside.scene``, ``roadside.sensors``): they never talk to SUMO themselves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Vehicle classes of the demand, with the KITTI type each is labelled as.
VEHICLE_CLASSES = ("car", "van", "truck", "bus")
KITTI_TYPE = {"car": "Car", "van": "Van", "truck": "Truck", "bus": "Bus"}


@dataclass(frozen=True)
class VehicleStates:
    """The N vehicles of one simulation instant.

    Attributes:
        track_id: ``(N,)`` str, SUMO vehicle id (stable over the vehicle's life).
        vtype: ``(N,)`` str, SUMO vType id (vehicles of one vType share dimensions and mesh).
        vclass: ``(N,)`` str, one of :data:`VEHICLE_CLASSES`.
        boxes: ``(N, 7)`` float64 ``(x, y, z, l, w, h, yaw)`` world frame: box centre (z = h / 2 on
            the road), metres, yaw radians counter-clockwise from east.
        color: ``(N, 3)`` float body colour, RGB in [0, 1].
        speed_mps: ``(N,)`` float, speed in metres per second.
    """

    track_id: np.ndarray
    vtype: np.ndarray
    vclass: np.ndarray
    boxes: np.ndarray
    color: np.ndarray
    speed_mps: np.ndarray

    def __len__(self) -> int:
        return int(self.track_id.shape[0])

    @classmethod
    def empty(cls) -> "VehicleStates":
        return cls(track_id=np.zeros(0, dtype="<U32"), vtype=np.zeros(0, dtype="<U32"),
                   vclass=np.zeros(0, dtype="<U8"), boxes=np.zeros((0, 7)), color=np.zeros((0, 3)),
                   speed_mps=np.zeros(0))

    def select(self, mask: np.ndarray) -> "VehicleStates":
        return VehicleStates(self.track_id[mask], self.vtype[mask], self.vclass[mask], self.boxes[mask],
                             self.color[mask], self.speed_mps[mask])

    def kitti_types(self) -> np.ndarray:
        """``(N,)`` KITTI type name of each vehicle (``Car``, ``Van``, ``Truck``, ``Bus``)."""
        return np.array([KITTI_TYPE[c] for c in self.vclass], dtype="<U16")
