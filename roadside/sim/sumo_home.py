"""Locate the SUMO installation the ``eclipse-sumo`` wheel ships (binaries, data, SUMO_HOME)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path


def sumo_home() -> Path:
    """The ``SUMO_HOME`` of the pinned ``eclipse-sumo`` package (also exported to the environment)."""
    import sumo  # deferred: only to locate SUMO_HOME

    home = Path(sumo.SUMO_HOME)
    os.environ.setdefault("SUMO_HOME", str(home))
    return home


def sumo_binary(name: str) -> Path:
    """Path of a SUMO tool (``netconvert``, ``sumo``, ``sumo-gui``) from the package, else from PATH."""
    candidate = sumo_home() / "bin" / name
    if candidate.is_file():
        return candidate
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f"SUMO tool {name!r} not found in {candidate.parent} or on PATH")
    return Path(found)
