"""Vehicles standing in SUMO's lanes without running SUMO: for previews, tests and sensor benchmarks.

The dataset itself always takes its vehicles from the traffic simulation (``roadside.sim``); this
only fills a :class:`~roadside.sim.state.VehicleStates` with plausible, seeded vehicles queued in the
approach and exit lanes, so the scene and the sensors can be looked at and timed on their own.
"""

from __future__ import annotations

import numpy as np

from roadside.scene.layout import RoadLayout
from roadside.scene.vehicles import BODY_PALETTE
from roadside.sim.state import VehicleStates

#: Per class: probability, (l, w, h) low and high, metres.
CLASS_DIMS = {
    "car": (0.68, (4.0, 1.72, 1.40), (4.9, 1.90, 1.70)),
    "van": (0.16, (4.9, 1.92, 1.95), (5.6, 2.10, 2.50)),
    "truck": (0.09, (7.0, 2.40, 3.00), (10.0, 2.55, 3.80)),
    "bus": (0.07, (11.0, 2.50, 3.00), (13.0, 2.55, 3.30)),
}


def queued_traffic(layout: RoadLayout, count: int, rng: np.random.Generator, max_distance_m: float = 90.0) -> VehicleStates:
    """``count`` vehicles spread over the vehicle lanes, nose to tail with seeded gaps.

    Each vehicle gets a class (by :data:`CLASS_DIMS` probability), dimensions, a vType name
    (``"<class>_<k>"``, a few per class), a palette colour and zero speed.
    """
    lanes = list(layout.vehicle_lanes)
    classes = list(CLASS_DIMS)
    probs = np.array([CLASS_DIMS[c][0] for c in classes])
    cursor = {ln.id: rng.uniform(2.0, 12.0) for ln in lanes}
    rows = []
    for i in range(count):
        lane = lanes[int(rng.integers(len(lanes)))]
        c = classes[int(rng.choice(len(classes), p=probs / probs.sum()))]
        lo, hi = np.array(CLASS_DIMS[c][1]), np.array(CLASS_DIMS[c][2])
        vt = int(rng.integers(3))
        dims = lo + (hi - lo) * (vt + 0.5) / 3  # one size per vType, as in SUMO
        start = cursor[lane.id]
        if start + dims[0] > max_distance_m:
            continue
        # distance from the junction end of the lane
        incoming = lane.to_node == layout.junction_id
        end = lane.shape[-1] if incoming else lane.shape[0]
        t = lane.direction
        centre_from_junction = start + dims[0] / 2
        xy = end - t * centre_from_junction if incoming else end + t * centre_from_junction
        cursor[lane.id] = start + dims[0] + rng.uniform(1.5, 14.0)
        yaw = float(np.arctan2(t[1], t[0]))
        rows.append((c, f"{c}_{vt}", np.array([xy[0], xy[1], dims[2] / 2, *dims, yaw]),
                     BODY_PALETTE[int(rng.integers(len(BODY_PALETTE)))]))
    if not rows:
        return VehicleStates.empty()
    n = len(rows)
    return VehicleStates(
        track_id=np.array([f"veh{i}" for i in range(n)]),
        vtype=np.array([r[1] for r in rows]),
        vclass=np.array([r[0] for r in rows]),
        boxes=np.stack([r[2] for r in rows]),
        color=np.stack([r[3] for r in rows]),
        speed_mps=np.zeros(n),
    )
