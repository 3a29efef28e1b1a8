"""The one place that prepares and imports pyrender: headless EGL, and numpy 2's missing ``np.infty``.

pyrender picks its OpenGL platform from ``PYOPENGL_PLATFORM`` when it is first imported, and
pyrender 0.1.45 still uses ``np.infty`` (removed in numpy 2). Import pyrender as
``from roadside.sensors.gl import pyrender`` and nowhere else, so both happen exactly once,
before any OpenGL import. A platform the user set (``osmesa``) is kept.

Mesa's llvmpipe (the software EGL renderer) and triton (which torch imports the first time an
optimiser or ``torch.compile`` runs) each carry their own LLVM; triton imported *after* a
llvmpipe context exists crashes the process (a segmentation fault, measured here with triton
3.9 and Mesa's llvmpipe: render, then ``torch.optim.AdamW``). Importing triton first, when it
is installed, avoids it, so this module does that before pyrender.
"""

from __future__ import annotations

import importlib.util
import os

import numpy as np

if importlib.util.find_spec("triton") is not None:
    import triton  # noqa: F401  (before any GL context: see the module docstring)

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
if not hasattr(np, "infty"):
    np.infty = np.inf  # type: ignore[attr-defined]

import pyrender  # noqa: E402

__all__ = ["pyrender", "offscreen_context"]


def offscreen_context(width: int, height: int):
    """A current headless OpenGL context (pyrender platform object with ``make_current`` and
    ``delete_context``) for ``PYOPENGL_PLATFORM`` = ``egl`` or ``osmesa``.

    Several contexts may live in one process: unlike pyrender's EGL platform, deleting one does
    not ``eglTerminate`` the display the others share.
    """
    platform = os.environ["PYOPENGL_PLATFORM"]
    if platform == "egl":
        from pyrender.platforms.egl import EGLPlatform, get_device_by_index  # deferred: the platform in use only

        class _SharedDisplayEGL(EGLPlatform):
            def delete_context(self) -> None:
                from OpenGL.EGL import (  # EGL only here
                    EGL_NO_CONTEXT,
                    EGL_NO_SURFACE,
                    eglDestroyContext,
                    eglMakeCurrent,
                )

                if self._egl_display is not None and self._egl_context is not None:
                    eglMakeCurrent(self._egl_display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT)
                    eglDestroyContext(self._egl_display, self._egl_context)
                self._egl_context = None

        ctx = _SharedDisplayEGL(width, height, device=get_device_by_index(int(os.environ.get("EGL_DEVICE_ID", "0"))))
    elif platform == "osmesa":
        from pyrender.platforms.osmesa import OSMesaPlatform  # deferred: the platform in use only

        ctx = OSMesaPlatform(width, height)
    else:
        raise RuntimeError(f"PYOPENGL_PLATFORM={platform!r}: headless rendering needs 'egl' or 'osmesa'")
    ctx.init_context()
    ctx.make_current()
    return ctx
