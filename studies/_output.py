"""Files of the studies: CSV written as results come, JSON written atomically, and the lock
that keeps two runs out of one output folder."""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import socket
import threading
import time
import uuid
from pathlib import Path

__all__ = ["CsvAppender", "FolderInUse", "FolderLock", "HISTORY_COLUMNS", "LOCK_NAME", "StudyWriter",
           "finite_or_none", "folder_lock", "history_name", "write_history", "write_json"]

LOCK_NAME = ".qcar.lock"
"""The lock file a run keeps in its output folder while it writes there."""


class FolderInUse(ValueError):
    """Another run (a live process) writes into the output folder."""


def _start_ticks(pid: int) -> str:
    """When process ``pid`` started (clock ticks since boot, Linux); empty where unknown.

    With the pid it tells a live holder from a new process that got a dead holder's pid."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as fh:
            return fh.read().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return ""


def _alive(pid: int, ticks: str) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        pass
    except OSError:
        return False
    now = _start_ticks(pid)
    return not (ticks and now and now != ticks)


_HELD: dict[str, list] = {}  # folder -> [FolderLock, count]: this process's locks (re-entrant)
_HELD_GUARD = threading.Lock()


class FolderLock:
    """The lock of an output folder for one run: ``<folder>/.qcar.lock``, created atomically
    (``O_CREAT | O_EXCL``) with the holder's pid, host and a token.

    A lock whose process is gone (same host, pid dead or reused) is stale and taken over;
    a live one refuses with :class:`FolderInUse` naming the folder and the holder. A lock of
    another host is never taken over (its pid cannot be checked from here): the message says
    which file to delete if no run is going on there. Re-entrant within a process (a study
    that locks its folder may call another that locks it too). Released by :meth:`release`,
    also on Ctrl-C when used as a context manager (:func:`folder_lock`).
    """

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self.token = uuid.uuid4().hex
        self._key = ""
        self._pid = os.getpid()
        self._held = False

    def acquire(self) -> "FolderLock":
        if self._held:
            return self
        self.folder.mkdir(parents=True, exist_ok=True)
        self._key = os.path.realpath(self.folder)
        with _HELD_GUARD:
            held = _HELD.get(self._key)
            if held is not None and held[0]._pid == os.getpid() and held[0]._owns():
                held[1] += 1
                self.token, self._held = held[0].token, True
                return self
            with _directory_guard(self.folder):
                for _ in range(2):  # a stale lock is removed once, then created anew
                    try:
                        fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
                    except FileExistsError:
                        self._take_over_or_refuse()
                        continue
                    with os.fdopen(fd, "w", encoding="utf-8") as fh:
                        fh.write(json.dumps({"pid": os.getpid(), "host": socket.gethostname(),
                                             "start": _start_ticks(os.getpid()), "token": self.token,
                                             "since": time.strftime("%Y-%m-%d %H:%M:%S")}) + "\n")
                    self._pid, self._held = os.getpid(), True
                    _HELD[self._key] = [self, 1]
                    return self
            raise FolderInUse(f"--out {self.folder}: cannot take over the lock {self.path} (another run keeps "
                              "creating it)")

    def _read(self) -> dict | None:
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return {}
        except (OSError, ValueError):
            return None
        return data if isinstance(data, dict) else None

    def _owns(self) -> bool:
        data = self._read()
        return bool(data) and data.get("token") == self.token

    def _take_over_or_refuse(self) -> None:
        data = self._read()
        if data == {}:  # removed meanwhile
            return
        if data is None or not isinstance(data.get("pid"), int):
            # unreadable: a holder killed between creating and writing it; give a live one time
            try:
                young = time.time() - self.path.stat().st_mtime < 10.0
            except FileNotFoundError:
                return
            if young:
                raise FolderInUse(f"--out {self.folder}: in use by another run (its lock {self.path} is being "
                                  "written); wait for it to finish or use another --out")
        else:
            pid, host = data["pid"], str(data.get("host", ""))
            if host and host != socket.gethostname():
                raise FolderInUse(f"--out {self.folder}: in use by process {pid} on host {host} since "
                                  f"{data.get('since', '?')}; use another --out, or delete {self.path} if no "
                                  "run is going on there")
            if _alive(pid, str(data.get("start", ""))):
                raise FolderInUse(f"--out {self.folder}: in use by another run (process {pid}, since "
                                  f"{data.get('since', '?')}); wait for it to finish or use another --out")
        self.path.unlink(missing_ok=True)  # stale: its process is gone

    def release(self) -> None:
        if not self._held:
            return
        self._held = False
        with _HELD_GUARD:
            held = _HELD.get(self._key)
            if held is None or held[0].token != self.token or held[0]._pid != os.getpid():
                return  # not held, or a forked child's copy of its parent's lock
            held[1] -= 1
            if held[1] > 0:
                return
            del _HELD[self._key]
            if held[0]._owns():  # never remove a lock another run took over meanwhile
                self.path.unlink(missing_ok=True)

    def __enter__(self) -> "FolderLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def folder_lock(folder: Path) -> FolderLock:
    """``with folder_lock(out):`` the run's lock of ``out`` (:class:`FolderLock`)."""
    return FolderLock(folder)


@contextlib.contextmanager
def _directory_guard(folder: Path):
    """Serialise the lock's check-and-create among this host's processes (``flock`` on the
    folder), so two runs taking over one stale lock cannot both win; a no-op where the file
    system has no ``flock``."""
    try:
        import fcntl

        fd = os.open(folder, os.O_RDONLY)
    except (ImportError, OSError):
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
        except OSError:
            pass
        yield
    finally:
        os.close(fd)  # closing drops the flock

HISTORY_COLUMNS = (
    ("time_s", "time"), ("road_height_m", "road_height"), ("road_velocity_m_s", "road_velocity"),
    ("body_position_m", "body_position"), ("body_velocity_m_s", "body_velocity"),
    ("body_acceleration_m_s2", "body_acceleration"), ("wheel_position_m", "wheel_position"),
    ("wheel_velocity_m_s", "wheel_velocity"), ("wheel_acceleration_m_s2", "wheel_acceleration"),
    ("stroke_m", "stroke"), ("stroke_velocity_m_s", "stroke_velocity"), ("damper_force_N", "damper_force"),
    ("tyre_force_N", "tyre_force"), ("contact", "contact"), ("command", "command"),
)
"""Columns of a time-history file and the :class:`qcar.envs.simulator.RunResult` field of each; the
chamber pressures follow as ``p_rebound_Pa``, ``p_compression_Pa``, ``p_reserve_Pa`` when the
run recorded them."""


def history_name(*parts) -> str:
    """A file name for a case's time history: its parts joined, only letters, digits, ``.``
    and ``_`` kept (``("class C", 80.0)`` -> ``class_C_80.csv``)."""
    text = "_".join(f"{p:g}" if isinstance(p, float) else str(p) for p in parts)
    slug = "".join(c if c.isalnum() or c == "." else "_" for c in text)
    return "_".join(filter(None, slug.split("_"))) + ".csv"


def write_history(run, path: Path) -> Path:
    """One run's time histories as a tidy CSV (a row per physics step, SI units in the column
    names), written through a temporary file so a reader never sees half of it.

    CSV rather than a binary format: it needs no extra dependency and every tool reads it; a
    20 s run at 1 kHz is about 4 MB.
    """
    import numpy as np

    columns = {name: getattr(run, field) for name, field in HISTORY_COLUMNS}
    for chamber in ("rebound", "compression", "reserve"):
        if chamber in run.pressures:
            columns[f"p_{chamber}_Pa"] = run.pressures[chamber]
    return write_columns(path, columns)


def write_columns(path: Path, columns: dict) -> Path:
    """Equal-length signals as a tidy CSV, one column each (``{header: values}``, SI units in
    the headers), written through a temporary file so a reader never sees half of it."""
    import numpy as np

    path = Path(path)
    tmp = path.with_suffix(".csv.tmp")
    data = np.column_stack([np.asarray(v, dtype=float) for v in columns.values()])
    np.savetxt(tmp, data, delimiter=",", header=",".join(columns), comments="", fmt="%.9g")
    os.replace(tmp, path)
    return path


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
    pass for this run's. The folder is locked (:class:`FolderLock`) from here to
    :meth:`finish`: a second run into it refuses with :class:`FolderInUse` before it removes
    anything.
    """

    def __init__(self, out_dir: Path, columns: list[str], figures: tuple[str, ...] = (),
                 histories: bool = False) -> None:
        self.out_dir = Path(out_dir)
        self._lock = FolderLock(self.out_dir).acquire()
        try:
            self._open(columns, figures, histories)
        except BaseException:
            self._lock.release()
            raise

    def _open(self, columns: list[str], figures: tuple[str, ...], histories: bool) -> None:
        for name in ("results.csv", "summary.json", *figures):
            (self.out_dir / name).unlink(missing_ok=True)
        # each case's time histories in histories/; a previous run's are removed either way
        folder = self.out_dir / "histories"
        for old in folder.glob("*.csv"):
            old.unlink()
        self.histories = folder if histories else None
        if self.histories is not None:
            self.histories.mkdir(exist_ok=True)
        self.columns = list(columns)
        self.rows: list[dict] = []
        self._csv = CsvAppender(self.out_dir / "results.csv", self.columns)

    def add(self, row: dict, run=None, *name_parts) -> None:
        """Record one finished case (written and flushed at once), and with ``histories`` its
        run's time histories as ``histories/<name_parts>.csv``."""
        self.rows.append(row)
        self._csv.rows([[row[c] for c in self.columns]])
        if self.histories is not None and run is not None:
            write_history(run, self.histories / history_name(*name_parts))

    def finish(self, summary: dict, figures=(), interrupted: bool = False, error: str | None = None) -> list[Path]:
        """Close the CSV, write ``summary`` (plus ``interrupted`` and ``error``) and each figure.

        ``figures``: (file name, (rows, columns) of axes, figure size in inches, draw(axes)).
        The folder's lock is released at the end, also when this fails.
        """
        try:
            return self._finish(summary, figures, interrupted, error)
        finally:
            self._lock.release()

    def _finish(self, summary: dict, figures, interrupted: bool, error: str | None) -> list[Path]:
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
