"""Rating a measured acceleration recording by the ISO 2631-1 figures of the simulated runs.

A recording (a seat pad, a floor accelerometer) is read from CSV or ASAM MDF, checked (numbers,
uniform sampling, rate, units) and rated per axis by the project's one implementation of the
standard: :func:`qcar.envs.metrics.weighted` (the weightings of Annex A, band limits
included), :func:`qcar.envs.metrics.comfort_figures` (a_w, MTVV, VDV, crest factor, the basic
method's validity) and :func:`qcar.envs.seat.seat_ride_summary` (the multiplying factors and
the vibration total value a_v).

SI units inside: translational accelerations [m/s^2] (x, y, z), angular accelerations
[rad/s^2] (roll, pitch, yaw), times [s], rates [Hz].

Checks
------
* every cell a finite number, the time strictly increasing;
* uniform sampling: no step longer than :data:`GAP_FACTOR` times the median (a gap) and none
  off the median by more than :data:`STEP_TOLERANCE` (the recording is never resampled here:
  interpolation would filter it, and the figures would be those of another signal);
* a rate of at least :data:`MIN_SAMPLING_RATE` (the standard's band);
* units: a vertical channel whose mean is about 1 is taken for g, not m/s^2, and refused
  unless ``units="g"`` says so (then converted with the standard acceleration of gravity).

The static 1 g of an accelerometer needs no option: the band-limiting high-pass of every
weighting (0.4 Hz, ISO 2631-1 Table A.2) takes it out, so a record with gravity and one
without rate alike. What the weighting cannot do is know the record's level before it starts:
:func:`qcar.envs.metrics.weighted` takes it for zero, so a static value would enter as a step
at t = 0 (:func:`rate_recording` takes each channel's mean off first).

References
----------
ISO 2631-1:1997, Mechanical vibration and shock - Evaluation of human exposure to whole-body
vibration - Part 1: General requirements (duration of measurement 5.5; a_w 6.2; crest factor
6.2.1; MTVV and VDV 6.3; weightings 6.4 and Annex A; health 7.2; comfort 8.2 and Annex C).
ISO 80000-3:2019, item 3-9.2 (the standard acceleration of free fall, 9.80665 m/s^2).
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from qcar.envs.metrics import comfort_figures, comfort_reaction, running_rms, weighted
from qcar.envs.seat import AXIS_FACTORS, AXIS_WEIGHTINGS, seat_ride_summary

from ._output import StudyWriter
from ._recordings import GAP_FACTOR, STEP_TOLERANCE, sample_interval

__all__ = ["AXES", "CSV_SUFFIXES", "DURATION_GUIDELINE", "GAP_FACTOR", "MDF_EXTRA", "MDF_SUFFIXES",
           "MIN_SAMPLING_RATE", "MTVV_WINDOW", "RESULT_COLUMNS", "Rating", "Recording", "STANDARD_GRAVITY",
           "STEP_TOLERANCE", "load_recording", "plot_rating", "rate_recording", "write_rating"]

AXES = tuple(AXIS_WEIGHTINGS)
"""The seat-surface axes a channel may be mapped to: x, y, z [m/s^2], roll, pitch, yaw [rad/s^2]."""

TRANSLATIONAL = ("x", "y", "z")

MIN_SAMPLING_RATE = 250.0
"""The lowest sampling rate rated [Hz]. ISO 2631-1 rates the band 0.5-80 Hz (clause 1) and each
weighting ends in a band-limiting low-pass at 100 Hz (Table A.2). The weighting is applied
exactly up to the Nyquist frequency and nothing above it exists in a sampled record, so
Nyquist must lie above that band limit, with room for the recorder's anti-aliasing filter to
roll off between the top of the band and Nyquist: 250 Hz puts Nyquist at 125 Hz, a quarter
above the band limit and 1.4 times the upper edge of the 80 Hz one-third-octave band (89 Hz);
|W_k| is 0.054 there, 0.41 of its value at 80 Hz. At 200 Hz and below the band limit is at
or beyond Nyquist (the causal :class:`qcar.envs.metrics.WeightingFilter` refuses such rates
too)."""


MTVV_WINDOW = 1.0
"""The running RMS's integration time of MTVV [s] (ISO 2631-1 6.3.1, eq. (2)): a record
shorter than this has no MTVV and is refused."""

DURATION_GUIDELINE = 227.0
"""Records rated over less than this [s] carry a note. ISO 2631-1:1997 5.5 asks for a duration
long enough for reasonable statistical precision and typical of the exposure, without a hard
minimum. The figure is this tool's choice: about four minutes holds some hundred cycles of
the band's lowest frequency, 0.5 Hz, so that a_w of a random record is known to a few per
cent. It is a guideline, so a shorter record is rated and noted, never refused."""

STANDARD_GRAVITY = 9.80665
"""g_n [m/s^2]: one g of an accelerometer's scale (ISO 80000-3), not the local gravity of the
vehicle model (:data:`qcar.envs.vehicle.GRAVITY`)."""

MDF_EXTRA = "pip install 'qcar-ride[mdf]'"
"""How to install the optional reader of ASAM MDF files (asammdf)."""

CSV_SUFFIXES = (".csv", ".txt", ".tsv")
MDF_SUFFIXES = (".mf4", ".mdf")

# the z channel's mean that says "g" (a static 1 g, the sensor tilted by up to 45 degrees or
# its scale 30 % off) and the one that says "m/s^2 with gravity" when g is claimed
_G_LIKE_MEAN = (0.7, 1.3)
_MS2_LIKE_MEAN = (0.7 * STANDARD_GRAVITY, 1.3 * STANDARD_GRAVITY)

_TIME_NAMES = ("time", "t", "timestamp", "times")
_UNIT_SUFFIX = re.compile(r"\s*(\[\s*s\s*\]|\(\s*s\s*\)|_s)$")

# declared units (MDF) after _unit_key: to SI (factor), per kind of axis
_TRANSLATIONAL_UNITS = {"m/s2": 1.0, "ms-2": 1.0, "m/s/s": 1.0, "m*s-2": 1.0, "m·s-2": 1.0,
                        "g": STANDARD_GRAVITY, "gn": STANDARD_GRAVITY, "g0": STANDARD_GRAVITY}
_ROTATIONAL_UNITS = {"rad/s2": 1.0, "rads-2": 1.0, "rad/s/s": 1.0, "1/s2": 1.0, "s-2": 1.0,
                     "deg/s2": math.pi / 180.0, "°/s2": math.pi / 180.0, "degs-2": math.pi / 180.0}

RESULT_COLUMNS = ["axis", "channel", "weighting", "unit", "a_w_m_s2_or_rad_s2", "mtvv_m_s2_or_rad_s2",
                  "vdv_m_s1_75_or_rad_s1_75", "crest_factor", "mtvv_over_a_w", "vdv_over_a_w_T_1_4",
                  "basic_method_valid", "factor_k_or_r_m_rad", "k_a_w_m_s2"]
"""The columns of ``results.csv``, a row per axis. Rotational axes are in rad/s^2 (``unit``
says which); ``factor`` is k [-] on x, y, z and r [m/rad] on roll, pitch, yaw, so ``k a_w`` is
in m/s^2 on every axis (empty where the purpose has no factor: rotation for health)."""


# ---- the recording ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Recording:
    """A uniformly sampled acceleration recording, per seat-surface axis, in SI units.

    Attributes
    ----------
    path : Path
    dt : float
        Sample interval [s]: the mean step, ``(t_last - t_first) / (n - 1)``.
    start_time : float
        The first sample's time in the file [s].
    signals : dict
        Axis name: samples [m/s^2] (x, y, z) or [rad/s^2] (roll, pitch, yaw), as recorded (any
        static 1 g included).
    channels : dict
        Axis name: the column or channel it was read from.
    units : dict
        Axis name: the unit the file holds it in (``"m/s^2"``, ``"g"``, ``"rad/s^2"``,
        ``"deg/s^2"``).
    """

    path: Path
    dt: float
    start_time: float
    signals: dict
    channels: dict
    units: dict

    @property
    def samples(self) -> int:
        """Samples per channel."""
        return next(iter(self.signals.values())).size

    @property
    def sampling_rate(self) -> float:
        """[Hz]."""
        return 1.0 / self.dt

    @property
    def duration(self) -> float:
        """``samples * dt`` [s], the T of ISO 2631-1's figures."""
        return self.samples * self.dt


def load_recording(path: str | Path, axes: Mapping[str, str] | None = None, *, time_column: str | None = None,
                   units: str | None = None) -> Recording:
    """Read and check an acceleration recording: CSV, or ASAM MDF (the ``mdf`` extra).

    Parameters
    ----------
    path : str or Path
        ``.csv``, ``.txt``, ``.tsv``: a header row, then a row per sample, separated by commas
        (or semicolons or tabs), lines starting with ``#`` before the header skipped; a time
        column [s] and one or more acceleration channels. ``.mf4``, ``.mdf``: named channels,
        each with its own time stamps (all of them must be alike).
    axes : mapping, optional
        Axis (x, y, z, roll, pitch, yaw): the column or channel that holds it. Default: the
        columns or channels named after the axes (in either case).
    time_column : str, optional
        CSV only: the time column's name. Default: the column named ``time``, ``t``,
        ``timestamp`` (either case, also with ``_s``, ``[s]`` or ``(s)``).
    units : {None, "m/s2", "g"}
        Of the translational channels. None: m/s^2, or what an MDF channel declares; a z
        channel whose mean is about 1 is then refused as g. ``"g"``: converted with g_n
        (:data:`STANDARD_GRAVITY`); ``"m/s2"``: taken as m/s^2 without the check. Rotational
        channels are in rad/s^2 (an MDF channel declared in deg/s^2 is converted).

    Returns
    -------
    Recording

    Raises
    ------
    ValueError
        One line naming the file (and the line, column or channel) and the value that is wrong.
    """
    path = Path(path)
    if units not in (None, "m/s2", "g"):
        raise ValueError(f"units {units!r}: unknown (valid: m/s2, g)")
    if axes is not None:
        unknown = [a for a in axes if a not in AXES]
        if unknown:
            raise ValueError(f"axis {unknown[0]!r}: unknown (valid: {', '.join(AXES)})")
        if not axes:
            raise ValueError("axes: empty (map at least one channel to an axis)")
    if not path.exists():
        raise ValueError(f"{path}: no such file")
    if not path.is_file():
        raise ValueError(f"{path}: not a file")
    suffix = path.suffix.lower()
    if suffix in MDF_SUFFIXES:
        if time_column is not None:
            raise ValueError(f"{path}: an MDF channel carries its own time stamps (a time column is for CSV only)")
        return _load_mdf(path, axes, units)
    if suffix in CSV_SUFFIXES:
        return _load_csv(path, axes, time_column, units)
    raise ValueError(f"{path}: unknown format {path.suffix or '(no suffix)'!r} (read: "
                     f"{', '.join(CSV_SUFFIXES)} as CSV, {', '.join(MDF_SUFFIXES)} as ASAM MDF)")


def _normalised(name: str) -> str:
    return name.strip().lower()


def _time_name(name: str) -> bool:
    return _UNIT_SUFFIX.sub("", _normalised(name)) in _TIME_NAMES


def _axes_by_name(names: list[str], where: str) -> dict[str, str]:
    """The channels named after an axis (either case): ``{axis: name}``."""
    found: dict[str, str] = {}
    for name in names:
        axis = _normalised(name)
        if axis in AXES:
            if axis in found:
                raise ValueError(f"{where}: '{found[axis]}' and '{name}' both name axis {axis}: choose one with "
                                 f"--axis {axis}=CHANNEL")
            found[axis] = name
    if not found:
        raise ValueError(f"{where}: no channel named {', '.join(AXES[:-1])} or {AXES[-1]} (its channels: "
                         f"{_listing(names)}): map channels to axes, e.g. --axis z=CHANNEL")
    return found


def _listing(names: list[str], most: int = 12) -> str:
    shown = ", ".join(f"'{n}'" for n in names[:most])
    return shown + (f" and {len(names) - most} more" if len(names) > most else "") if names else "none"


def _load_csv(path: Path, axes: Mapping[str, str] | None, time_column: str | None, units: str | None) -> Recording:
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            header, header_line, rows, lines = _read_csv(fh, path)
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text file (CSV must be UTF-8 or ASCII)") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    names = [h.strip() for h in header]
    for i, name in enumerate(names):
        if not name:
            raise ValueError(f"{path}, line {header_line}: column {i + 1} of the header has no name")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"{path}, line {header_line}: column '{repeated[0]}' named twice in the header")
    if time_column is None:
        candidates = [n for n in names if _time_name(n)]
        if not candidates:
            raise ValueError(f"{path}, line {header_line}: no time column (named time, t or timestamp; its "
                             f"columns: {_listing(names)}): name it with --time COLUMN")
        time_column = candidates[0]
    elif time_column not in names:
        raise ValueError(f"{path}: no column '{time_column}' for the time (its columns: {_listing(names)})")
    others = [n for n in names if n != time_column]
    if axes is None:
        axes = _axes_by_name(others, f"{path}, line {header_line}")
    for axis, name in axes.items():
        if name not in names:
            raise ValueError(f"{path}: no column '{name}' for axis {axis} (its columns: {_listing(names)})")
        if name == time_column:
            raise ValueError(f"{path}: column '{name}' is the time; it cannot be axis {axis}")
    if len(rows) < 2:
        raise ValueError(f"{path}: {len(rows)} data row{'s' if len(rows) != 1 else ''}; a recording needs many")
    lines = np.asarray(lines)

    def column(name: str) -> np.ndarray:
        k = names.index(name)
        cells = [r[k] for r in rows]
        try:
            values = np.array(cells, dtype=float)
        except ValueError:
            for i, cell in enumerate(cells):  # the first cell that is no number, to name it
                try:
                    float(cell)
                except ValueError:
                    what = "an empty cell" if not cell.strip() else f"'{cell.strip()}' is not a number"
                    raise ValueError(f"{path}, line {lines[i]}, column '{name}': {what}") from None
            raise
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"{path}, line {lines[i]}, column '{name}': '{cells[i].strip()}' is not a finite number")
        return values

    time = column(time_column)
    dt = _check_time(time, lambda i: f"{path}, line {lines[i]}", f"{path}: column '{time_column}'")
    signals, declared = {}, {}
    for axis, name in axes.items():
        signals[axis], declared[axis] = column(name), ""
    return _recording(path, dt, float(time[0]), signals, dict(axes), declared, units)


def _read_csv(fh, path: Path) -> tuple[list[str], int, list[list[str]], list[int]]:
    """The header, its line number, the data rows and their line numbers (1-based)."""
    number, first = 0, None
    for number, text in enumerate(fh, start=1):
        if text.strip() and not text.lstrip().startswith("#"):
            first = text
            break
    if first is None:
        raise ValueError(f"{path}: empty (no header row)")
    delimiter = next((d for d in (",", ";", "\t") if d in first), ",")
    header = next(csv.reader([first], delimiter=delimiter))
    while len(header) > 1 and not header[-1].strip():  # a delimiter at each line's end (spreadsheet exports)
        header.pop()
    if len(header) < 2:
        raise ValueError(f"{path}, line {number}: the header '{first.strip()}' has one column; a recording needs a "
                         "time column and at least one channel (separated by commas, semicolons or tabs)")
    rows, lines = [], []
    reader = csv.reader(fh, delimiter=delimiter)
    for row in reader:
        line = number + reader.line_num
        if not row or (len(row) == 1 and not row[0].strip()):
            continue  # a blank line
        if len(row) > len(header) and not "".join(row[len(header):]).strip():
            row = row[: len(header)]
        if len(row) != len(header):
            raise ValueError(f"{path}, line {line}: {len(row)} cells, the header has {len(header)}")
        rows.append(row)
        lines.append(line)
    return header, number, rows, lines


def _check_time(time: np.ndarray, where: Callable[[int], str], name: str) -> float:
    """The sample interval [s] of strictly increasing, uniformly spaced time stamps
    (:func:`qcar.studies._recordings.sample_interval`), at least :data:`MIN_SAMPLING_RATE`."""
    return sample_interval(time, where, name, MIN_SAMPLING_RATE,
                           "that ISO 2631-1's band needs (to 80 Hz, each weighting band-limited at 100 Hz: Nyquist "
                           "must lie above it)")


def _unit_key(unit: str) -> str:
    return unit.strip().lower().replace(" ", "").replace("^", "").replace("**", "").replace("²", "2")


def _recording(path: Path, dt: float, start: float, raw: dict, channels: dict, declared: dict,
               units: str | None) -> Recording:
    """Each channel in SI units, its unit checked: by ``units``, else its declared unit, else
    the mean of a z channel (about 1: g, refused)."""
    signals, recorded = {}, {}
    for axis, x in raw.items():
        name, unit = channels[axis], declared.get(axis, "")
        where = f"{path}, {'column' if path.suffix.lower() in CSV_SUFFIXES else 'channel'} '{name}'"
        mean = float(np.mean(x))
        if axis not in TRANSLATIONAL:
            scale = 1.0
            if unit:
                scale = _ROTATIONAL_UNITS.get(_unit_key(unit))
                if scale is None:
                    raise ValueError(f"{where} (axis {axis}): unit '{unit}' is not an angular acceleration "
                                     "(rad/s^2 or deg/s^2)")
            signals[axis] = x * scale if scale != 1.0 else x
            recorded[axis] = "deg/s^2" if scale != 1.0 else "rad/s^2"
            continue
        if units == "g":
            if _MS2_LIKE_MEAN[0] <= abs(mean) <= _MS2_LIKE_MEAN[1]:
                raise ValueError(f"{where} (axis {axis}): its mean {mean:.3f} is about 1 g in m/s^2; with --units g "
                                 "it would be 9.8 g (leave out --units g if it is in m/s^2)")
            scale = STANDARD_GRAVITY
        elif units == "m/s2":
            scale = 1.0
        elif unit:
            scale = _TRANSLATIONAL_UNITS.get(_unit_key(unit))
            if scale is None:
                raise ValueError(f"{where} (axis {axis}): unit '{unit}' is not an acceleration this reads (m/s^2 or "
                                 "g); give --units m/s2 or --units g to say which it is")
        else:
            if axis == "z" and _G_LIKE_MEAN[0] <= abs(mean) <= _G_LIKE_MEAN[1]:
                raise ValueError(f"{where} (axis z): its mean {mean:.3f} looks like a static 1 g in g, not m/s^2: give "
                                 "--units g to convert from g, or --units m/s2 if it is m/s^2")
            scale = 1.0
        signals[axis] = x * scale if scale != 1.0 else x
        recorded[axis] = "g" if scale != 1.0 else "m/s^2"
    return Recording(path, dt, start, signals, channels, recorded)


def _load_mdf(path: Path, axes: Mapping[str, str] | None, units: str | None) -> Recording:
    try:
        from asammdf import MDF
    except ImportError:
        raise ValueError(f"{path}: reading ASAM MDF needs asammdf, not installed: {MDF_EXTRA}") from None
    try:
        mdf = MDF(path)
    except Exception as exc:  # asammdf raises its own and numpy's exceptions on a bad file
        raise ValueError(f"{path}: not an MDF file asammdf can read ({_one_line(exc)})") from None
    try:
        names = list(mdf.channels_db)
        if axes is None:
            axes = _axes_by_name(names, str(path))
        raw, declared, time, dt, reference = {}, {}, None, None, None
        for axis, name in axes.items():
            if name not in mdf.channels_db:
                raise ValueError(f"{path}: no channel '{name}' for axis {axis} (its channels: {_listing(names)})")
            try:
                signal = mdf.get(name)
            except Exception as exc:  # e.g. a name that several channel groups use
                raise ValueError(f"{path}, channel '{name}': {_one_line(exc)}") from None
            x = np.asarray(signal.samples)
            if x.ndim != 1 or x.dtype.kind not in "biuf":
                raise ValueError(f"{path}, channel '{name}': not a numeric signal ({x.dtype}, shape {x.shape})")
            x = x.astype(float)
            t = np.asarray(signal.timestamps, dtype=float)
            where = (lambda n, tt: lambda i: f"{path}, channel '{n}', sample {i} (t = {tt[i]:.9g} s)")(name, t)
            bad = np.flatnonzero(~np.isfinite(x))
            if bad.size:
                raise ValueError(f"{where(int(bad[0]))}: {float(x[bad[0]])!r} is not a finite number")
            bad = np.flatnonzero(~np.isfinite(t))
            if bad.size:
                raise ValueError(f"{path}, channel '{name}', sample {int(bad[0])}: time {float(t[bad[0]])!r} is not finite")
            step = _check_time(t, where, f"{path}, channel '{name}'")
            if time is None:
                time, dt, reference = t, step, name
            elif t.size != time.size or np.max(np.abs(t - time)) > STEP_TOLERANCE * dt:
                raise ValueError(f"{path}: channels '{reference}' ({time.size} samples at {1 / dt:.6g} Hz from "
                                 f"{time[0]:.6g} s) and '{name}' ({t.size} at {1 / step:.6g} Hz from {t[0]:.6g} s) are "
                                 "not sampled alike, and a recording is not resampled here: export them on one time "
                                 "base")
            raw[axis], declared[axis] = x, str(signal.unit or "")
    finally:
        mdf.close()
    return _recording(path, dt, float(time[0]), raw, dict(axes), declared, units)


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


# ---- the rating ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Rating:
    """The ISO 2631-1 figures of a recording.

    Attributes
    ----------
    recording : Recording
    purpose : {"comfort", "health"}
    skip : float
        Seconds at the start left out of every figure [s] (after weighting the whole record).
    axes : dict
        Axis: ``{"channel", "weighting", "unit", "a_w", "mtvv", "vdv", "crest_factor",
        "mtvv_over_a_w", "vdv_over_a_w_T_1_4", "basic_method_valid", "factor", "k_a_w_m_s2"}``;
        a_w and MTVV in ``unit`` (m/s^2 or rad/s^2), VDV in m/s^1.75 or rad/s^1.75, the
        factor k [-] or r [m/rad] (None where the purpose has none: rotation for health).
    vibration_total_value : float
        a_v [m/s^2] (ISO 2631-1 8.2.3 / 7.2.3) over the axes with a factor.
    reaction : str or None
        Comfort only: the likely reaction to a_v (Annex C), with "(a_w understates: see VDV,
        MTVV)" where an axis fails the basic method's criteria (6.2.1, 6.3.3).
    notes : tuple of str
    weighted : dict
        Axis: the weighted signal over the rated span [m/s^2 or rad/s^2].
    running : dict
        Axis: its 1 s running RMS (eq. (2)) [m/s^2 or rad/s^2]; its maximum is the MTVV.
    """

    recording: Recording
    purpose: str
    skip: float
    axes: dict
    vibration_total_value: float
    reaction: str | None
    notes: tuple = ()
    weighted: dict = field(default_factory=dict, repr=False)
    running: dict = field(default_factory=dict, repr=False)

    @property
    def rated_duration(self) -> float:
        """The span the figures cover [s]."""
        return next(iter(self.weighted.values())).size * self.recording.dt

    @property
    def highest_axis(self) -> str:
        """The axis with the highest ``k a_w`` (health is assessed on it, ISO 2631-1 7.2.3)."""
        return max((a for a in self.axes if self.axes[a]["factor"] is not None),
                   key=lambda a: self.axes[a]["k_a_w_m_s2"])  # rate_recording makes sure there is one

    @property
    def basic_method_valid(self) -> bool:
        """Every axis within the basic method's criteria (6.2.1, 6.3.3)."""
        return all(f["basic_method_valid"] for f in self.axes.values())

    def as_dict(self) -> dict:
        """The figures as plain data (JSON), SI units in the names."""
        rec = self.recording
        return {
            "recording": {"file": str(rec.path), "channels": dict(rec.channels), "units": dict(rec.units),
                          "sampling_rate_Hz": rec.sampling_rate, "samples": rec.samples, "duration_s": rec.duration,
                          "start_time_s": rec.start_time},
            "purpose": self.purpose, "skip_s": self.skip, "rated_duration_s": self.rated_duration,
            "axes": {a: dict(f) for a, f in self.axes.items()},
            "vibration_total_value_m_s2": self.vibration_total_value, "highest_axis": self.highest_axis,
            "basic_method_valid": self.basic_method_valid, "reaction": self.reaction, "notes": list(self.notes),
        }

    def rows(self) -> list[dict]:
        """A row per axis under :data:`RESULT_COLUMNS`."""
        return [dict(zip(RESULT_COLUMNS, [a, f["channel"], f["weighting"], f["unit"], f["a_w"], f["mtvv"], f["vdv"],
                                          f["crest_factor"], f["mtvv_over_a_w"], f["vdv_over_a_w_T_1_4"],
                                          f["basic_method_valid"], f["factor"], f["k_a_w_m_s2"]]))
                for a, f in self.axes.items()]


def rate_recording(recording: Recording, purpose: str = "comfort", skip: float = 0.0) -> Rating:
    """ISO 2631-1 figures of a recording, per axis and combined.

    Each channel, its mean taken off, is weighted over the whole record (Wk on z, Wd on
    x and y, We on roll, pitch and yaw: :data:`qcar.envs.seat.AXIS_WEIGHTINGS`); the first
    ``skip`` seconds are then left out and the rest gives a_w, MTVV, VDV, the crest factor and
    the basic method's validity (:func:`qcar.envs.metrics.comfort_figures`) and the
    multiplying factors and a_v (:func:`qcar.envs.seat.seat_ride_summary`).

    Taking the mean off changes no figure of a steady record (the weighting is zero at 0 Hz)
    but its start: the weighting takes the record for zero before it begins, so a static value
    (1 g, a sensor's offset) would enter as a step at t = 0, whose start-up alone rates,
    through Wk, as an MTVV of 2.0 m/s^2 and a crest factor of 30 on a 60 s record at rest.
    With the mean off, the record is taken to have stood at its mean level before it began and
    only its vibration starts at t = 0 (not its first sample: one sample of a random vibration
    is no estimate of the level, and taking it off would leave a step of its own). The
    weighting's own start-up on that vibration (its 0.4 Hz band limit settles in about 2 s)
    remains: ``skip`` leaves it out.

    Parameters
    ----------
    recording : Recording
    purpose : {"comfort", "health"}
        The multiplying factors (ISO 2631-1 8.2.2 or 7.2.3); health leaves the rotational axes
        out of a_v (their factor is None) and the Annex C reaction out.
    skip : float
        Seconds at the start left out of every figure [s], >= 0.

    Returns
    -------
    Rating

    Raises
    ------
    ValueError
        An unknown purpose, a bad ``skip``, or a rated span shorter than MTVV's 1 s window.
    """
    if purpose not in AXIS_FACTORS:
        raise ValueError(f"purpose {purpose!r}: unknown (valid: {', '.join(AXIS_FACTORS)})")
    if not (isinstance(skip, (int, float)) and math.isfinite(skip) and skip >= 0.0):
        raise ValueError(f"skip = {skip!r} s must be finite and >= 0")
    if not any(axis in AXIS_FACTORS[purpose] for axis in recording.signals):
        raise ValueError(f"{recording.path}: {', '.join(recording.signals)} only: {purpose} is assessed on the "
                         "translational axes x, y, z (ISO 2631-1 7.2): give one")
    dt = recording.dt
    start = int(round(skip / dt))  # as seat_ride_summary leaves it out
    rated = (recording.samples - start) * dt
    if rated < MTVV_WINDOW:
        after = f" ({rated:.4g} s after a skip of {skip:g} s)" if skip else ""
        raise ValueError(f"{recording.path}: a record of {recording.duration:.4g} s{after} is shorter than the "
                         f"{MTVV_WINDOW:g} s window of MTVV (ISO 2631-1 6.3.1): no figure can be given")
    # the static 1 g needs no removal (the band-limiting high-pass takes it out); its step at t = 0 does
    signals = {axis: x - np.mean(x) for axis, x in recording.signals.items()}
    combined = seat_ride_summary(dt, purpose=purpose, skip=skip, **signals)
    axes, weighted_signals, running = {}, {}, {}
    for axis, x in signals.items():
        kind = AXIS_WEIGHTINGS[axis]
        aw_signal = weighted(x, dt, kind)[start:]
        figures = comfort_figures(aw_signal, dt)
        aw = figures["a_w_m_s2"]
        seat = combined["axes"][axis]
        axes[axis] = {
            "channel": recording.channels[axis], "weighting": kind,
            "unit": "m/s^2" if axis in TRANSLATIONAL else "rad/s^2",
            "a_w": aw, "mtvv": figures["mtvv_m_s2"], "vdv": figures["vdv_m_s1_75"],
            "crest_factor": figures["crest_factor"],
            # the ratios of ISO 2631-1 6.3.3: above 1.5 and 1.75 a_w understates (a shock, a burst)
            "mtvv_over_a_w": figures["mtvv_m_s2"] / aw if aw > 0.0 else math.nan,
            "vdv_over_a_w_T_1_4": figures["vdv_m_s1_75"] / (aw * rated**0.25) if aw > 0.0 else math.nan,
            "basic_method_valid": bool(figures["basic_method_valid"]),
            "factor": seat["factor"], "k_a_w_m_s2": seat["k_a_w"],
        }
        weighted_signals[axis] = aw_signal
        running[axis] = running_rms(aw_signal, dt, MTVV_WINDOW)
    a_v = combined["vibration_total_value_m_s2"]
    notes = []
    reaction = None
    if purpose == "comfort":
        reaction = comfort_reaction(a_v)
        if not all(f["basic_method_valid"] for f in axes.values()):
            reaction += " (a_w understates: see VDV, MTVV)"
    else:
        left_out = [a for a in axes if axes[a]["factor"] is None]
        if left_out:
            notes.append(f"health is assessed on the translational axes only (ISO 2631-1 7.2): {', '.join(left_out)} "
                         "left out of a_v")
        notes.append("compare with the health guidance caution zones of ISO 2631-1 Annex B for the daily exposure "
                     "time, which the recording does not give")
    if rated < DURATION_GUIDELINE:
        notes.append(f"rated over {rated:.4g} s: shorter than this tool's {DURATION_GUIDELINE:g} s guideline for "
                     "a_w's statistical precision down to 0.5 Hz (ISO 2631-1 5.5 asks for a sufficient duration); a "
                     "short record rates its own stretch of road, not the ride")
    if all(f["a_w"] == 0.0 for f in axes.values()):
        notes.append("no weighted vibration on any axis (constant channels)")
    return Rating(recording, purpose, float(skip), axes, a_v, reaction, tuple(notes), weighted_signals, running)


# ---- files -----------------------------------------------------------------------------------


def plot_rating(rating: Rating, axes=None):
    """A panel per axis: the weighted signal, its 1 s running RMS with the MTVV marked, and
    a_w, against the recording's time [s]."""
    import matplotlib.pyplot as plt

    names = list(rating.axes)
    if axes is None:
        _, axes = plt.subplots(len(names), 1, figsize=(11, 2.6 * len(names) + 0.6), squeeze=False)
    axes = np.atleast_1d(np.asarray(axes, dtype=object)).ravel()
    dt = rating.recording.dt
    t0 = rating.recording.start_time + int(round(rating.skip / dt)) * dt
    for ax, axis in zip(axes, names):
        f = rating.axes[axis]
        aw_signal, rms = rating.weighted[axis], rating.running[axis]
        t = t0 + dt * np.arange(aw_signal.size)
        _envelope(ax, t, aw_signal, color="0.5", lw=0.6, label=f"weighted ({f['weighting']})")
        ax.plot(t, rms, color="C0", lw=1.4, label=f"running RMS, {MTVV_WINDOW:g} s")
        peak = int(np.argmax(rms))
        ax.plot(t[peak], rms[peak], "o", color="C3", ms=6, label=f"MTVV {f['mtvv']:.3g} {f['unit']}")
        ax.axhline(f["a_w"], color="k", ls="--", lw=1, label=f"a_w {f['a_w']:.3g} {f['unit']}")
        ax.set_ylabel(f"{axis} [{f['unit'].replace('^2', '$^2$')}]")
        ax.set_title(f"{axis}: '{f['channel']}', VDV {f['vdv']:.3g}, crest factor {f['crest_factor']:.3g}"
                     + ("" if f["basic_method_valid"] else " (a_w understates)"), fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper right", ncol=4, framealpha=0.9)
    axes[len(names) - 1].set_xlabel("time [s]")
    return axes


def _envelope(ax, t: np.ndarray, x: np.ndarray, most: int = 20000, **style) -> None:
    """``x`` against ``t``; a long record as the band between each bin's min and max (about
    ``most / 2`` bins: every peak drawn, a fraction of the points)."""
    if x.size <= most:
        ax.plot(t, x, **style)
        return
    width = int(math.ceil(x.size / (most // 2)))
    n = x.size // width * width
    tb = t[:n].reshape(-1, width)[:, 0]
    block = x[:n].reshape(-1, width)
    label = style.pop("label", None)
    ax.fill_between(tb, block.min(axis=1), block.max(axis=1), color=style.get("color"), lw=0, label=label)


def write_rating(rating: Rating, out_dir: Path, settings: dict | None = None) -> list[Path]:
    """``results.csv`` (a row per axis), ``summary.json`` and ``rate.png`` in ``out_dir``
    (locked while written; a previous run's files removed first: :class:`StudyWriter`)."""
    summary = {"settings": settings or {}, **rating.as_dict()}
    writer = StudyWriter(Path(out_dir), RESULT_COLUMNS, ("rate.png",))
    try:
        for row in rating.rows():
            writer.add(row)
    except BaseException as exc:  # the folder's lock is released, the summary says what happened
        writer.finish(summary, interrupted=isinstance(exc, KeyboardInterrupt), error=_one_line(exc) or None)
        raise
    n = len(rating.axes)
    return writer.finish(summary, [("rate.png", (n, 1), (11, 2.6 * n + 0.6), lambda ax: plot_rating(rating, ax))])
