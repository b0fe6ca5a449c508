"""Files of the studies: CSV written as results come, JSON written atomically."""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

__all__ = ["CsvAppender", "finite_or_none", "write_json"]


class CsvAppender:
    """Writes a CSV a row block at a time, flushed, so an interrupted run keeps what it did."""

    def __init__(self, path: Path, header: list[str]) -> None:
        self.path = path
        self._file = open(path, "w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._file)
        self._writer.writerow(header)
        self._file.flush()

    @classmethod
    def reopen(cls, path: Path) -> "CsvAppender":
        """Append to an existing CSV (its header already written)."""
        self = cls.__new__(cls)
        self.path = Path(path)
        self._file = open(path, "a", newline="", encoding="utf-8")
        self._writer = csv.writer(self._file)
        return self

    def rows(self, rows) -> None:
        self._writer.writerows(rows)
        self._file.flush()

    def close(self) -> None:
        self._file.close()



def finite_or_none(value):
    """JSON has no inf or NaN: such values (a valve that never opens) become null."""
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: Path, data: dict) -> None:
    """Write ``data`` to ``path`` through a temporary file, so a reader never sees half a file."""
    tmp = Path(path).with_suffix(".json.tmp")
    tmp.write_text(json.dumps(finite_or_none(data), indent=2, allow_nan=False), encoding="utf-8")
    os.replace(tmp, path)
