"""Fig. 1: the intersection map with the pole, the cameras' fields of view and the LiDAR's range."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import sumolib
from matplotlib.patches import Circle, Polygon, Wedge

from roadside.config import RigConfig

CAMERA_COLORS = ("#1f77b4", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22")


def lane_polygon(shape: np.ndarray, width_m: float) -> np.ndarray:
    """``(2M, 2)`` outline of a lane: its ``(M, 2)`` centre line offset by half its width to each side."""
    shape = np.asarray(shape, dtype=np.float64)
    seg = np.diff(shape, axis=0)
    seg /= np.maximum(np.linalg.norm(seg, axis=1, keepdims=True), 1e-9)
    tangent = np.vstack([seg[:1], (seg[:-1] + seg[1:]) / 2, seg[-1:]])
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-9)
    return np.vstack([shape + normal * width_m / 2, (shape - normal * width_m / 2)[::-1]])


def network_polygons(net_file: str | Path) -> dict[str, list[np.ndarray]]:
    """Outlines of the SUMO network's surfaces, world frame (metres), as ``(M, 2)`` polygons.

    Keys: ``road`` (vehicle lanes), ``sidewalk``, ``crossing``, ``junction``.
    """

    net = sumolib.net.readNet(str(net_file), withInternal=True, withPedestrianConnections=True)
    out: dict[str, list[np.ndarray]] = {"road": [], "sidewalk": [], "crossing": [], "junction": []}
    for edge in net.getEdges(withInternal=True):
        function = edge.getFunction()
        for lane in edge.getLanes():
            shape = lane.getShape()
            if len(shape) < 2:
                continue
            if function == "crossing":
                key = "crossing"
            elif function in ("walkingarea",):
                continue
            elif lane.getPermissions() == {"pedestrian"}:
                key = "sidewalk"
            elif function == "internal":
                continue
            else:
                key = "road"
            out[key].append(lane_polygon(np.asarray(shape)[:, :2], lane.getWidth()))
    for node in net.getNodes():
        if node.getShape() and len(node.getShape()) >= 3:
            out["junction"].append(np.asarray(node.getShape()))
    return out


def plot_coverage(net_file: str | Path, rig: RigConfig, ax=None, fov_length_m: float = 60.0):
    """Draw Fig. 1: the network, the pole, each camera's horizontal FOV wedge and the LiDAR range.

    Returns the matplotlib axes.
    """

    if ax is None:
        _, ax = plt.subplots(figsize=(8, 8))
    polys = network_polygons(net_file)
    style = {"road": ("#555555", 1), "junction": ("#555555", 1), "sidewalk": ("#c8c0b0", 2), "crossing": ("#f2f2f2", 3)}
    for key, (color, z) in style.items():
        for p in polys[key]:
            ax.add_patch(Polygon(p, closed=True, facecolor=color, edgecolor="none", zorder=z))
    px, py = rig.pole_xy_m
    ax.add_patch(Circle((px, py), rig.lidar.range_m, fill=False, linestyle="--", color="#ff7f0e", lw=1.5, zorder=4,
                        label=f"LiDAR range {rig.lidar.range_m:.0f} m"))
    half = rig.camera.hfov_deg / 2
    for k, yaw in enumerate(rig.camera_yaws_deg):
        heading = yaw + rig.lidar_yaw_deg
        color = CAMERA_COLORS[k % len(CAMERA_COLORS)]
        ax.add_patch(Wedge((px, py), fov_length_m, heading - half, heading + half, alpha=0.22, color=color, zorder=5,
                           label=f"camera {k} ({rig.camera.hfov_deg:.0f} deg FOV)"))
        end = (px + fov_length_m * 1.08 * math.cos(math.radians(heading)),
               py + fov_length_m * 1.08 * math.sin(math.radians(heading)))
        ax.text(*end, f"cam {k}", color=color, ha="center", va="center", fontsize=10, weight="bold", zorder=6,
                bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": color})
    ax.plot(px, py, marker="*", color="#ffd700", markeredgecolor="k", markersize=18, zorder=7,
            label=f"pole: LiDAR + {rig.num_cameras} cameras at {rig.height_m} m", linestyle="none")
    extent = rig.lidar.range_m * 1.1
    ax.set_xlim(px - extent, px + extent)
    ax.set_ylim(py - extent, py + extent)
    ax.set_aspect("equal")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.set_facecolor("#dfe8d8")
    ax.legend(loc="lower left", fontsize=8, framealpha=0.9)
    ax.set_title("Roadside rig at the intersection centre (Fig. 1)")
    return ax
