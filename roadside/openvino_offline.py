"""OpenVINO and NNCF without telemetry: :func:`setup` before either converts or quantises a model, or
:func:`converting` around ``openvino.convert_model`` (which also keeps torch's trace deprecation note out).

Both send usage events to Google Analytics through ``openvino_telemetry`` unless told not to: with no
consent file under ``~/intel`` they take a writable home as consent. ``openvino.convert_model`` and NNCF's
quantisation then fork a process that opens an HTTPS connection. On a machine without internet, a fork
from a process with many threads can stick in ``getaddrinfo`` for good, and the parent waits for that
child at exit: a pytest run that had passed all its tests hung there for 15 minutes (2026-12-22, the
child's stack ending in ``openvino_telemetry/backend/backend_ga4.py``). ``OPENVINO_TELEMETRY_OPTOUT=1``
is the library's own switch; it is read at each event, so setting it before the first conversion is enough.
"""

from __future__ import annotations

import contextlib
import os
import warnings
from collections.abc import Iterator

#: ``openvino_telemetry``'s opt-out variable (``main.Telemetry.opted_out_by_env``).
OPTOUT_VARIABLE = "OPENVINO_TELEMETRY_OPTOUT"

#: torch's deprecation note at each ``torch.jit.trace`` (``openvino.convert_model`` traces): library noise
TRACE_DEPRECATED = r"`torch\.jit\.trace(_method)?` is deprecated"


def setup() -> None:
    """Opt out of OpenVINO's and NNCF's telemetry in this process and its children, unless the environment
    already says otherwise (``OPENVINO_TELEMETRY_OPTOUT=0`` keeps it on).

    >>> setup(); os.environ[OPTOUT_VARIABLE] in ("1", "0")
    True
    """
    os.environ.setdefault(OPTOUT_VARIABLE, "1")


@contextlib.contextmanager
def converting() -> Iterator[None]:
    """:func:`setup`, then inside the block torch's ``torch.jit.trace`` deprecation note (a ``FutureWarning`` at
    each trace of ``openvino.convert_model``) ignored, and only that warning.

    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as caught, converting():
    ...     warnings.simplefilter("always", UserWarning)
    ...     warnings.warn("`torch.jit.trace` is deprecated.", FutureWarning)
    ...     warnings.warn("kept", UserWarning)
    >>> [str(w.message) for w in caught]
    ['kept']
    """
    setup()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=TRACE_DEPRECATED, category=FutureWarning)
        yield
