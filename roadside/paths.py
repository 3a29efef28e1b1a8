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
