"""Files of the studies: CSV written as results come, JSON written atomically."""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

__all__ = ["CsvAppender", "StudyWriter", "finite_or_none", "write_json"]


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


class StudyWriter:
    """The files of a study in ``out_dir``: ``results.csv`` a row per finished case (so an
    interrupted run keeps them), then ``summary.json`` and the figures (Agg, never shown).

    Files a previous run left under the study's output names are removed first, so none can
    pass for this run's.
    """

    def __init__(self, out_dir: Path, columns: list[str], figures: tuple[str, ...] = ()) -> None:
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        for name in ("results.csv", "summary.json", *figures):
            (self.out_dir / name).unlink(missing_ok=True)
        self.columns = list(columns)
        self.rows: list[dict] = []
        self._csv = CsvAppender(self.out_dir / "results.csv", self.columns)

    def add(self, row: dict) -> None:
        """Record one finished case (written and flushed at once)."""
        self.rows.append(row)
        self._csv.rows([[row[c] for c in self.columns]])

    def finish(self, summary: dict, figures=(), interrupted: bool = False, error: str | None = None) -> list[Path]:
        """Close the CSV, write ``summary`` (plus ``interrupted`` and ``error``) and each figure.

        ``figures``: (file name, (rows, columns) of axes, figure size in inches, draw(axes)).
        """
        self._csv.close()
        summary = {**summary, "interrupted": interrupted}
        if error is not None:
            summary["error"] = error
        write_json(self.out_dir / "summary.json", summary)
        files = [self._csv.path, self.out_dir / "summary.json"]
        if figures:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            for name, layout, size, draw in figures:
                fig, axes = plt.subplots(*layout, figsize=size)
                draw(axes)
                fig.tight_layout()
                fig.savefig(self.out_dir / name, dpi=110)
                plt.close(fig)
                files.append(self.out_dir / name)
        return files
