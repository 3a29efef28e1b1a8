"""Where the repository's folders live: one place for every path the package uses.

``ROADSIDE_ROOT`` overrides the repository root (default: the folder holding ``roadside/``).
Datasets, training runs and checkpoints go to ``data/`` and ``build/`` (ignored by git);
tables, figures and metrics go to ``results/`` (committed).
"""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(os.environ.get("ROADSIDE_ROOT", Path(__file__).resolve().parents[1]))
CONFIGS_DIR = ROOT / "configs"
DATA_DIR = ROOT / "data"
BUILD_DIR = ROOT / "build"
RESULTS_DIR = ROOT / "results"
FIGURES_DIR = RESULTS_DIR / "figures"
TABLES_DIR = RESULTS_DIR / "tables"
METRICS_DIR = RESULTS_DIR / "metrics"
NOTEBOOKS_DIR = ROOT / "notebooks"
NETWORK_DIR = ROOT / "roadside" / "sim" / "network"


def dataset_dir(profile: str) -> Path:
    """Default location of the simulated KITTI dataset of a profile: ``data/<profile>``."""
    return DATA_DIR / profile


class ResultsPaths:
    """The folders one run writes its tables, figures and metrics to (``results/`` for ``make reproduce``,
    ``build/results-<profile>`` for other runs, so a smoke run never overwrites the committed results)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.tables = self.root / "tables"
        self.figures = self.root / "figures"
        self.metrics = self.root / "metrics"
        for folder in (self.tables, self.figures, self.metrics):
            folder.mkdir(parents=True, exist_ok=True)

    def __repr__(self) -> str:
        return f"ResultsPaths({str(self.root)!r})"


def results_paths(results_dir: str | Path | None, profile: str) -> ResultsPaths:
    """``ResultsPaths`` at ``results_dir`` (relative paths are taken from the repository root), or by default
    ``build/results-<profile>``."""
    if results_dir is None or str(results_dir) == "":
        return ResultsPaths(BUILD_DIR / f"results-{profile}")
    path = Path(results_dir)
    return ResultsPaths(path if path.is_absolute() else ROOT / path)
