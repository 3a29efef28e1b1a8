"""Plots of dataset statistics (notebook 02)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from roadside.kitti.stats import DatasetStats


def plot_dataset_statistics(stats: DatasetStats):
    """Three panels: objects per frame, distance histogram, LiDAR points per object against distance."""

    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    ax = axes[0]
    top = max(int(stats.objects_per_frame.max(initial=1)), 1)
    ax.hist(stats.objects_per_frame, bins=np.arange(0, top + 2) - 0.5, color="#4c72b0")
    ax.set_xlabel("vehicles within 100 m of the pole")
    ax.set_ylabel("frames")
    ax.set_title(f"objects per frame (median {np.median(stats.objects_per_frame):.0f})")
    ax = axes[1]
    for t in np.unique(stats.kitti_type):
        ax.hist(stats.distance_m[stats.kitti_type == t], bins=np.arange(0, 105, 5), alpha=0.6, label=t)
    ax.set_xlabel("distance from the pole [m]")
    ax.set_ylabel("objects")
    ax.legend()
    ax.set_title("distance of the labelled objects")
    ax = axes[2]
    ax.scatter(stats.distance_m, np.maximum(stats.lidar_points, 0.8), s=4, alpha=0.4, c="#dd8452")
    ax.set_yscale("log")
    ax.set_xlabel("distance from the pole [m]")
    ax.set_ylabel("LiDAR points on the object (0 shown at 0.8)")
    ax.set_title("LiDAR points per object")
    fig.tight_layout()
    return fig
