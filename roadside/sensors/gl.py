"""The one place that prepares and imports pyrender: headless EGL, and numpy 2's missing ``np.infty``.

pyrender picks its OpenGL platform from ``PYOPENGL_PLATFORM`` when it is first imported, and
pyrender 0.1.45 still uses ``np.infty`` (removed in numpy 2). Import pyrender as
``from roadside.sensors.gl import pyrender`` and nowhere else, so both happen exactly once,
before any OpenGL import. A platform the user set (``osmesa``, or none for a desktop) is kept.
"""

from __future__ import annotations

import os

import numpy as np

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
if not hasattr(np, "infty"):
    np.infty = np.inf  # type: ignore[attr-defined]

import pyrender  # noqa: E402

__all__ = ["pyrender"]
