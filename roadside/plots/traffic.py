"""Plots of the traffic measures (notebook 09): movement counts, queues over time, speed histograms.

``plots`` sits below ``traffic`` in :data:`roadside.LAYERS`, so these take plain arrays and dicts
(what :class:`roadside.traffic.report.TrafficReport` holds), never the report itself.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

#: Twin and SUMO colours of every traffic figure.
TWIN_COLOR, SUMO_COLOR = "tab:blue", "0.35"


def plot_movement_counts(twin: np.ndarray, sumo: np.ndarray, approaches: Sequence[str], movements: Sequence[str],
                         title: str = "turning-movement counts (test sequences)"):
    """Two count matrices side by side, the twin's and SUMO's: ``(A, M)`` ints, rows ``approaches``,
    columns ``movements``, each cell annotated. Returns the figure."""
    import matplotlib.pyplot as plt

    twin, sumo = np.asarray(twin, dtype=np.float64), np.asarray(sumo, dtype=np.float64)
    vmax = max(1.0, float(np.nanmax(np.concatenate([twin.ravel(), sumo.ravel(), [0.0]]))))
    fig, axes = plt.subplots(1, 2, figsize=(9, 4), sharey=True)
    for ax, counts, name in zip(axes, (twin, sumo), ("twin", "SUMO")):
        im = ax.imshow(counts, cmap="Blues", vmin=0, vmax=vmax)
        for i in range(counts.shape[0]):
            for j in range(counts.shape[1]):
                ax.text(j, i, f"{counts[i, j]:.0f}", ha="center", va="center",
                        color="white" if counts[i, j] > vmax / 2 else "black")
        ax.set_xticks(range(len(movements)), movements)
        ax.set_yticks(range(len(approaches)), [f"from {a}" for a in approaches])
        ax.set_title(name)
    fig.colorbar(im, ax=axes, shrink=0.8, label="vehicles")
    fig.suptitle(title)
    return fig


def plot_queues(time_s: np.ndarray, twin_m: np.ndarray, sumo_m: np.ndarray, approaches: Sequence[str],
                title: str = "queue length per approach: twin vs SUMO's E2 detectors"):
    """Queue length over time, one panel per approach: ``time_s`` ``(T,)`` s, ``twin_m`` and ``sumo_m``
    ``(T, A)`` metres (an empty series gives empty panels). Returns the figure."""
    import matplotlib.pyplot as plt

    time_s = np.asarray(time_s, dtype=np.float64).reshape(-1)
    twin_m = np.asarray(twin_m, dtype=np.float64).reshape(len(time_s), len(approaches))
    sumo_m = np.asarray(sumo_m, dtype=np.float64).reshape(len(time_s), len(approaches))
    fig, axes = plt.subplots(len(approaches), 1, figsize=(8, 1.8 * len(approaches) + 0.8), sharex=True, squeeze=False)
    for a, (ax, arm) in enumerate(zip(axes[:, 0], approaches)):
        ax.plot(time_s, sumo_m[:, a], color=SUMO_COLOR, lw=2.2, label="SUMO (E2)")
        ax.plot(time_s, twin_m[:, a], color=TWIN_COLOR, lw=1.2, label="twin")
        ax.set_ylabel(f"from {arm} [m]")
        ax.set_ylim(bottom=0)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("SUMO time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_speed_histograms(twin: Mapping[str, np.ndarray], sumo: Mapping[str, np.ndarray], bin_mps: float = 1.0,
                          title: str = "speeds on each approach: twin vs SUMO"):
    """One histogram panel per approach (keys of ``sumo``): speeds ``(S,)`` m/s of the twin and of SUMO,
    as densities. Returns the figure."""
    import matplotlib.pyplot as plt

    arms = list(sumo)
    values = [np.asarray(v, dtype=np.float64) for d in (twin, sumo) for v in d.values()]
    top = max([1.0] + [float(np.nanmax(v)) for v in values if v.size])
    bins = np.arange(0.0, top + bin_mps, bin_mps)
    fig, axes = plt.subplots(1, len(arms), figsize=(3 * len(arms) + 0.5, 3), sharey=True, squeeze=False)
    for ax, arm in zip(axes[0], arms):
        for data, color, name in ((sumo[arm], SUMO_COLOR, "SUMO"), (twin.get(arm, np.zeros(0)), TWIN_COLOR, "twin")):
            data = np.asarray(data, dtype=np.float64)
            if data.size:
                ax.hist(data, bins=bins, density=True, histtype="step", lw=1.8, color=color,
                        label=f"{name} ({data.size})")
        ax.set_title(f"from {arm}")
        ax.set_xlabel("speed [m/s]")
        if ax.patches:
            ax.legend(fontsize=7)
    axes[0, 0].set_ylabel("density")
    fig.suptitle(title)
    fig.tight_layout()
    return fig
