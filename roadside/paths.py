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


#: The profile whose run is the committed one at the top of ``results/``; every other profile's run
#: that writes to ``results/`` goes to ``results/<profile>/`` (see :func:`results_paths`).
MAIN_PROFILE = "cpu"


class ResultsPaths:
    """The folders one run writes its tables, figures and metrics to (see :func:`results_paths`)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.tables = self.root / "tables"
        self.figures = self.root / "figures"
        self.metrics = self.root / "metrics"
        for folder in (self.tables, self.figures, self.metrics):
            folder.mkdir(parents=True, exist_ok=True)

    def __repr__(self) -> str:
        return f"ResultsPaths({str(self.root)!r})"


def profile_results_dir(results_dir: str | Path, profile: str) -> Path:
    """Where ``profile``'s run writes when asked to write to ``results_dir`` (relative paths are taken from
    the repository root): the committed ``results/`` holds the :data:`MAIN_PROFILE` run, and any other
    profile asked for it gets ``results/<profile>/``, so one profile's run never overwrites another's.

    >>> profile_results_dir("results", "cpu") == RESULTS_DIR, profile_results_dir("results", "smoke") == RESULTS_DIR / "smoke"
    (True, True)
    >>> profile_results_dir("/tmp/mine", "smoke")
    PosixPath('/tmp/mine')
    """
    path = Path(results_dir)
    path = path if path.is_absolute() else ROOT / path
    if path.resolve() == RESULTS_DIR.resolve() and profile != MAIN_PROFILE:
        return RESULTS_DIR / profile
    return path


def results_paths(results_dir: str | Path | None, profile: str) -> ResultsPaths:
    """``ResultsPaths`` at :func:`profile_results_dir` of ``results_dir``, or by default ``build/results-<profile>``."""
    if results_dir is None or str(results_dir) == "":
        return ResultsPaths(BUILD_DIR / f"results-{profile}")
    return ResultsPaths(profile_results_dir(results_dir, profile))
