"""The error every configuration check raises, and the check itself.

Every section of a profile (:mod:`roadside.config.rig`, ``data``, ``detect2d``, ``detect3d``,
``evaluate``, ``fusion``) checks its values with :func:`check` and raises the one ``ConfigError``.
"""

from __future__ import annotations


class ConfigError(ValueError):
    """A configuration value is missing, unknown, of the wrong type or out of range."""


def check(ok: bool, name: str, message: str) -> None:
    """Raise ``ConfigError("name: message")`` unless ``ok``.

    >>> check(0.5 <= 0.7 <= 1.0, "iou", "must be in [0.5, 1]")
    >>> check(False, "iou", "must be in [0.5, 1], got 2")
    Traceback (most recent call last):
    ...
    roadside.config.check.ConfigError: iou: must be in [0.5, 1], got 2
    """
    if not ok:
        raise ConfigError(f"{name}: {message}")
