"""The one error type of KITTI readers: it names the file, the line and the field."""

from __future__ import annotations

from pathlib import Path


class KittiFormatError(ValueError):
    """A KITTI file is missing, truncated or malformed."""

    def __init__(self, path: str | Path, problem: str, line: int | None = None, field: str | None = None):
        where = f"{path}"
        if line is not None:
            where += f":{line}"
        if field is not None:
            where += f" (field {field})"
        super().__init__(f"{where}: {problem}")
        self.path, self.line, self.field, self.problem = Path(path), line, field, problem
