"""SHA-256 of a file, read in chunks: the identity of datasets, weights and model files in caches
and manifests."""

from __future__ import annotations

import hashlib
from pathlib import Path


def file_sha256(path: str | Path, length: int | None = None) -> str:
    """Hex SHA-256 of the file at ``path``, or its first ``length`` hex digits.

    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> _ = p.write_bytes(b"abc")
    >>> file_sha256(p, 12)
    'ba7816bf8f01'
    """
    h = hashlib.sha256()
    with Path(path).open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    digest = h.hexdigest()
    return digest if length is None else digest[:length]
