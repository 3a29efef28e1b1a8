"""The error every configuration check raises, and the check itself.

Its own module so that each section's config (``detect2d.config``, ``evaluate.config``,
``fusion.config``, ``pillars.config``) and :mod:`roadside.config`, which imports them all, share
one ``ConfigError`` without an import cycle.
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
    roadside.config_check.ConfigError: iou: must be in [0.5, 1], got 2
    """
    if not ok:
        raise ConfigError(f"{name}: {message}")
