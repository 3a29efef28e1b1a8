"""The one writer of metrics JSON: plain data out of numpy and dataclass results, one rounding rule.

Every metrics file of the package (evaluator, detectors' reports, the fusion gain) goes through
:func:`json_ready`: NaN and infinities become ``null`` (JSON has no NaN), numpy scalars and arrays
become Python numbers and lists, tuples become lists, keys become strings, and every float is
rounded to :data:`DIGITS` decimals (1e-6 of an AP point is below anything a result depends on, and
the files stay readable and diff well).

>>> json_ready({"ap": np.float32(0.5), "none": float("nan"), 1: (np.int64(2), 1 / 3)})
{'ap': 0.5, 'none': None, '1': [2, 0.333333]}
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from roadside.atomic import write_text_atomic

#: Decimals every float of a metrics file keeps.
DIGITS = 6


def json_ready(value: Any) -> Any:
    """``value`` as plain JSON data under the package's one rule (see the module docstring)."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return [json_ready(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return round(float(value), DIGITS) if math.isfinite(value) else None
    return value


def dumps(value: Any) -> str:
    """JSON text of ``value`` (indent 1, keys in their order, a final newline)."""
    return json.dumps(json_ready(value), indent=1) + "\n"


def write_json(path: str | Path, value: Any) -> Path:
    """Write ``value`` as a metrics file, atomically, creating the folder; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, dumps(value))
    return path
