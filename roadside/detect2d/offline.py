"""Ultralytics in offline mode: set up once, here, before ``ultralytics`` is first imported.

Nothing may be fetched at run time (the machine has no internet, and a user's results must not
depend on a hub), yet a stock ``ultralytics`` reaches for the network in several places: a DNS
probe at import (``is_online``), anonymous usage events (``settings['sync']``), a download of
``Arial.ttf`` the first time it draws a label, pip auto-updates of missing requirements, and on a
GPU a download of ``yolo26n.pt`` for its AMP self-test. :func:`setup` closes each of them:

- ``YOLO_OFFLINE=1`` before import, so ``ultralytics.utils.ONLINE`` is False (no DNS probe,
  no events, no auto-update);
- ``YOLO_CONFIG_DIR`` inside ``build/`` (``build/ultralytics``, as the Makefile sets it), so its
  settings file and fonts live in the repository's ignored build folder, not in ``~/.config``;
- settings ``sync=False``, every experiment-tracker integration off, and its ``runs``/``weights``/
  ``datasets`` folders under that same build folder;
- matplotlib's ``DejaVuSans.ttf`` copied to ``$YOLO_CONFIG_DIR/Ultralytics/Arial.ttf`` and
  ``Arial.Unicode.ttf``, the two fonts ``ultralytics.utils.checks.check_font`` would download.

Importing ultralytics also sets global numpy and torch print options; :func:`setup` puts them back.

Output: :func:`setup` adds a filter to ultralytics' ``LOGGER`` that strips ANSI colour codes from
every record (a notebook or a log file shows them as ``[34m[1m`` noise), and :func:`quiet` raises
that logger to WARNING for a block (training: no argument dump, layer table or per-batch bars,
which ultralytics disables when its logger is above INFO).

Every module of :mod:`roadside.detect2d` that needs ultralytics calls :func:`ultralytics_module`
(or :func:`setup`) first and imports ultralytics inside the function, never at module level.
The AMP self-test is handled where training starts (:mod:`roadside.detect2d.train`).
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import matplotlib
import numpy as np

from roadside.atomic import write_with
from roadside.paths import BUILD_DIR

#: Default ``YOLO_CONFIG_DIR`` (the Makefile exports the same path).
DEFAULT_CONFIG_DIR = BUILD_DIR / "ultralytics"
#: Fonts ultralytics downloads on first use when it cannot find them in its config dir.
FONTS = ("Arial.ttf", "Arial.Unicode.ttf")
#: Settings written to ultralytics' settings.json (besides the folders).
_SETTINGS = {
    "sync": False,
    "clearml": False,
    "comet": False,
    "dvc": False,
    "mlflow": False,
    "raytune": False,
    "tensorboard": False,
    "wandb": False,
    "vscode_msg": False,
    "openvino_msg": False,
}

#: ANSI escape sequences (colours, ``\x1b[K`` line clears) as ultralytics writes them.
ANSI_ESCAPE = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")

_done = False


def strip_ansi(text: str) -> str:
    r"""``text`` without ANSI escape sequences.

    >>> strip_ansi("\x1b[34m\x1b[1mtrain: \x1b[0mScanning")
    'train: Scanning'
    """
    return ANSI_ESCAPE.sub("", text)


class _StripAnsi(logging.Filter):
    """A logging filter that formats the record's message once and removes its colour codes."""

    def filter(self, record: logging.LogRecord) -> bool:
        record.msg, record.args = strip_ansi(record.getMessage()), None
        return True


_STRIP_ANSI = _StripAnsi()


class OfflineSetupError(RuntimeError):
    """Ultralytics could not be put into offline mode (imported too early, or its config dir is unusable)."""


def config_dir() -> Path:
    """The ``YOLO_CONFIG_DIR`` in use: the environment's if set, else ``build/ultralytics``."""
    return Path(os.environ.get("YOLO_CONFIG_DIR", str(DEFAULT_CONFIG_DIR))).expanduser()


def _local_font() -> Path:
    font = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"
    if not font.is_file():
        raise OfflineSetupError(f"{font}: matplotlib's DejaVuSans.ttf is missing; it stands in for Arial.ttf")
    return font


def install_fonts(user_dir: Path) -> list[Path]:
    """Copy matplotlib's DejaVuSans.ttf to ``user_dir / name`` for each of :data:`FONTS` (atomic, once)."""
    user_dir.mkdir(parents=True, exist_ok=True)
    source = _local_font()
    out = []
    for name in FONTS:
        target = user_dir / name
        if not target.is_file() or target.stat().st_size != source.stat().st_size:
            write_with(target, lambda tmp: shutil.copyfile(source, tmp))
        out.append(target)
    return out


@contextlib.contextmanager
def _keep_print_options() -> Iterator[None]:
    """Undo the global numpy/torch print options ``import ultralytics`` sets (they change every array's repr)."""
    import torch  # deferred: what ultralytics changed is undone after it was imported
    from torch._tensor_str import PRINT_OPTS

    numpy_opts = np.get_printoptions()
    torch_opts = {k: getattr(PRINT_OPTS, k) for k in ("precision", "threshold", "edgeitems", "linewidth", "sci_mode")}
    try:
        yield
    finally:
        np.set_printoptions(**numpy_opts)
        torch.set_printoptions(**torch_opts)


def setup() -> Path:
    """Put ultralytics into offline mode (idempotent); returns its settings folder.

    Raises:
        OfflineSetupError: ultralytics was already imported online (import :mod:`roadside.detect2d`
            modules first, or export ``YOLO_OFFLINE=1``), or it fell back to another config folder
            because ``YOLO_CONFIG_DIR`` is not writable.
    """
    global _done
    user_dir = config_dir() / "Ultralytics"
    if _done:
        return user_dir
    if "ultralytics.utils" in sys.modules and sys.modules["ultralytics.utils"].ONLINE:
        raise OfflineSetupError(
            "ultralytics was imported before roadside.detect2d.offline.setup() and is in online mode; "
            "call setup() before importing ultralytics (or export YOLO_OFFLINE=1)")
    os.environ["YOLO_OFFLINE"] = "1"
    os.environ.setdefault("YOLO_CONFIG_DIR", str(DEFAULT_CONFIG_DIR))
    install_fonts(user_dir)

    with _keep_print_options():
        import ultralytics.utils as uu  # deferred: ultralytics only after its offline settings

    if uu.ONLINE:
        raise OfflineSetupError("ultralytics.utils.ONLINE is True although YOLO_OFFLINE=1 was set")
    if Path(uu.USER_CONFIG_DIR).resolve() != user_dir.resolve():
        raise OfflineSetupError(f"ultralytics uses {uu.USER_CONFIG_DIR} instead of {user_dir}: "
                                f"is {config_dir()} writable?")
    base = config_dir()
    wanted = {**_SETTINGS, "runs_dir": str(base / "runs"), "weights_dir": str(base / "weights"),
              "datasets_dir": str(base / "datasets")}
    if any(uu.SETTINGS.get(k) != v for k, v in wanted.items()):
        uu.SETTINGS.update(wanted)
    if _STRIP_ANSI not in uu.LOGGER.filters:
        uu.LOGGER.addFilter(_STRIP_ANSI)
    _done = True
    return user_dir


@contextlib.contextmanager
def quiet(enabled: bool = True) -> Iterator[None]:
    """Ultralytics' ``LOGGER`` at WARNING inside the block (warnings and errors still show), its level restored after.

    With the logger above INFO, ultralytics' progress bars (``ultralytics.utils.tqdm.TQDM``) made
    inside the block are disabled too. ``enabled=False``: a no-op (its usual output).
    """
    setup()
    if not enabled:
        yield
        return
    import ultralytics.utils as uu  # deferred: ultralytics only after its offline settings

    before = uu.LOGGER.level
    uu.LOGGER.setLevel(max(before, logging.WARNING))
    try:
        yield
    finally:
        uu.LOGGER.setLevel(before)


def ultralytics_module() -> ModuleType:
    """``import ultralytics`` after :func:`setup` (the one way this package imports it)."""
    setup()
    import ultralytics  # deferred: ultralytics only after its offline settings (this function sets them)

    return ultralytics
