"""Identification of the damper from measured dyno data (``qcar fit``).

A dyno recording (time, position, force) is replayed through the damper model: the model is
driven by the measured position (its velocity by central differences) and its force is
compared with the measured force, sample by sample. A chosen set of physical parameters
(dotted names of :class:`qcar.damper.DamperParameters`) is adjusted by
:func:`scipy.optimize.least_squares` (trust-region reflective, bounded), starting from a
preset or a parameter file. A characteristic table (peak velocity, rebound and compression
force) is fitted with the quasi-static model's steady force.

Why ``least_squares``: the problem is a small (a few to a dozen parameters), bounded,
smooth-enough nonlinear least-squares problem whose residuals are cheap to form but whose
Jacobian is only available by finite differences; trust-region reflective handles the bounds
without a penalty and gives the Jacobian at the solution for the parameters' covariance
(Nocedal and Wright, *Numerical Optimization*, 2nd ed., 2006, ch. 10). A global or Bayesian
tool would add a dependency and minutes of runs for a problem that starts near its answer.

Parameters are fitted as ``theta = ln(p / p_start)``: relative changes, always positive
values, and the Jacobian's columns of one scale. At the solution the covariance of theta is
``s^2 (J^T J)^-1`` with ``s^2`` the residual variance (Gauss-Newton; Seber and Wild,
*Nonlinear Regression*, 1989, sec. 2.1); a parameter's relative standard error is the
square root of its diagonal entry, and the correlation matrix shows which parameters the
data cannot tell apart. Each test is weighted by its own noise level (estimated from a first
pass), and counted by its effective number of independent samples: residuals that are
correlated over tau samples (a smooth model error, filtered noise) inform like n / tau
samples, tau the residuals' integrated autocorrelation time (Geyer 1992). A parameter that
ends on its bound is named and left out of the covariance.

The velocity is the measured position's central difference: a position signal with noise
at the sample rate gives a noisy velocity, which a damper's steep low-speed force turns into
force noise. Dyno displacement transducers are smooth at the usual 0.5-5 kHz; filter a
noisy one before the fit.
"""

from __future__ import annotations

import csv
import math
import re
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from qcar.damper import DamperParameters, QuasiStaticDamper, make_damper, preset
from qcar.parameter_files import ParameterError

from ._recordings import sample_interval

__all__ = ["DEFAULT_PARAMETERS", "Characteristic", "DynoRecording", "FitResult", "fit_damper",
           "load_characteristic_csv", "load_dyno_csv", "plot_fit", "synthetic_recording", "write_fit"]

DEFAULT_PARAMETERS = (
    "piston.rebound_valve.spring_preload",
    "piston.rebound_valve.spring_rate",
    "piston.rebound_disc_orifices.diameter",
    "base.compression_valve.preload_pressure",
    "base.compression_valve.thickness",
    "base.compression_disc_orifices.diameter",
    "friction.coulomb_force",
)
"""What a dyno test of a passive damper shows: the rebound valve's preload and rate (its
knee and slope), the compression shim's preload and stiffness (its thickness, ``E h^3``),
the bleed orifices of both strokes (the low-speed forces) and the seal friction."""

DEFAULT_BOUNDS = (0.2, 5.0)
"""Bounds of a parameter without its own: this factor range about its start value."""

MAX_STROKE_PEAK_TO_PEAK = 0.3  # m: more than any passenger-car or truck damper's travel
MIN_SAMPLES = 50
MIN_SAMPLE_RATE = 50.0  # Hz: a dyno records at 0.5-5 kHz; below this the time is likely in ms
SETTLE_SHARE = 0.1  # the first tenth of each test is left out: the model starts at rest


@dataclass
class DynoRecording:
    """One dyno test: its samples [s], [m], [N] (optional temperature [deg C], and a
    semi-active damper's valve command [-], 0 where not given)."""

    name: str
    time: np.ndarray
    position: np.ndarray
    force: np.ndarray
    temperature: np.ndarray | None = None
    command: np.ndarray | None = None  # a semi-active damper's valve command per sample [-]

    @property
    def velocity(self) -> np.ndarray:
        """Stroke velocity by central differences (one-sided at the ends) [m/s]."""
        return np.gradient(self.position, self.time)

    @property
    def peak_force(self) -> float:
        return float(np.abs(self.force).max())


@dataclass
class Characteristic:
    """A damper characteristic: peak velocities [m/s] and the forces there [N] (rebound
    positive, compression negative: tension positive)."""

    name: str
    velocity: np.ndarray
    rebound: np.ndarray
    compression: np.ndarray


_TIME, _POSITION, _FORCE = ("time", "t", "time_s"), ("position", "x", "position_m", "displacement"), \
    ("force", "f", "force_n")
_TEMPERATURE, _TEST = ("temperature", "temperature_c", "temp"), ("test",)
_COMMAND = ("command", "valve_command", "u")


_UNIT = re.compile(r"^(.*?)\s*[\[(]\s*([^\])]*)\s*[\])]\s*$")
_SCALE = {"s": 1.0, "ms": 1e-3, "m": 1.0, "mm": 1e-3, "n": 1.0, "kn": 1e3, "m/s": 1.0, "c": 1.0, "degc": 1.0, "°c": 1.0}
"""Units a header may name in brackets, ``force [kN]``, with their factor to SI."""


def _split_unit(header: str) -> tuple[str, str | None]:
    """``'force [kN]'`` -> ``('force', 'kn')``; a header without a bracketed unit -> (header, None)."""
    m = _UNIT.match(header.strip())
    return (m.group(1).strip().lower(), m.group(2).strip().lower()) if m else (header.strip().lower(), None)


def _column(header: list[str], names: tuple[str, ...], path: Path, what: str, required: bool = True) -> int | None:
    lower = [_split_unit(h)[0] for h in header]
    for name in names:
        if name in lower:
            return lower.index(name)
    if required:
        raise ValueError(f"{path}: no {what} column (the header has {', '.join(header)}; name it "
                         f"{' or '.join(names[:2])})")
    return None


def _read_rows(path: Path, what: str) -> tuple[list[str], list[tuple[int, list[str]]]]:
    if not path.is_file():
        raise ValueError(f"{path}: no such {what} file")
    try:  # utf-8-sig: a spreadsheet's "CSV UTF-8" starts with a byte-order mark
        with open(path, newline="", encoding="utf-8-sig") as f:
            rows = [(i + 1, row) for i, row in enumerate(csv.reader(f)) if row and any(c.strip() for c in row)]
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a UTF-8 text file (byte {exc.start}): save it as CSV (UTF-8)") from None
    if len(rows) < 2:
        raise ValueError(f"{path}: a header row and data rows expected, found {len(rows)} row(s)")
    return [c.strip() for c in rows[0][1]], rows[1:]


def _number(path: Path, line: int, column: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{path}, line {line}: {column} = {text.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{path}, line {line}: {column} = {text.strip()} is not finite")
    return value


def _unit_scale(path: Path, header: str) -> float:
    """The factor to SI of a column whose header names its unit in brackets (1 without)."""
    _, unit = _split_unit(header)
    if unit is None:
        return 1.0
    if unit not in _SCALE:
        raise ValueError(f"{path}: column {header!r}: unit {unit!r} unknown (give s or ms, m or mm, N or kN)")
    return _SCALE[unit]


def load_dyno_csv(path: str | Path) -> list[DynoRecording]:
    """Read a dyno recording: a CSV with a header row and columns ``time`` [s], ``position``
    [m] and ``force`` [N] (tension positive; a header may name its unit in brackets,
    ``force [kN]``, ``position [mm]``, ``time [ms]``), optionally ``command`` (a semi-active
    damper's valve command in [0, 1], replayed by the model), ``temperature`` [deg C] and ``test``
    (a label: the rows of one test are contiguous, and each becomes a recording). The
    temperature is kept with the recording but not fitted: the model's oil has no
    temperature dependence.

    Raises
    ------
    ValueError
        Naming the file, line and value for a missing column, text or NaN in a cell, time
        that does not increase, a gap in the sampling, positions that look like millimetres,
        or a test too short to fit.
    """
    path = Path(path)
    header, rows = _read_rows(path, "dyno recording")
    columns = {"time": _column(header, _TIME, path, "time [s]"),
               "position": _column(header, _POSITION, path, "position [m]"),
               "force": _column(header, _FORCE, path, "force [N]"),
               "temperature": _column(header, _TEMPERATURE, path, "temperature", required=False),
               "command": _column(header, _COMMAND, path, "command", required=False)}
    test_column = _column(header, _TEST, path, "test", required=False)
    scales = {key: _unit_scale(path, header[index]) for key, index in columns.items() if index is not None}
    tests: dict[str, list] = {}
    order: list[str] = []
    for line, row in rows:
        label = row[test_column].strip() if test_column is not None and test_column < len(row) else path.stem
        if not order or label != order[-1]:
            if label in tests:
                raise ValueError(f"{path}, line {line}: test {label!r} continues after another test; keep each "
                                 "test's rows together")
            tests[label] = []
            order.append(label)
        values = {}
        for key, index in columns.items():
            if index is None:
                continue
            if index >= len(row):
                raise ValueError(f"{path}, line {line}: {len(row)} cells, no {header[index]} value")
            values[key] = _number(path, line, header[index], row[index]) * scales[key]
        values["line"] = line
        tests[label].append(values)
    return [_recording(path, label, tests[label], columns["temperature"] is not None, columns["command"] is not None)
            for label in order]


def _recording(path: Path, label: str, samples: list[dict], with_temperature: bool,
               with_command: bool = False) -> DynoRecording:
    where = f"{path}, test {label!r}" if label != path.stem else str(path)
    if len(samples) < MIN_SAMPLES:
        raise ValueError(f"{where}: {len(samples)} samples; at least {MIN_SAMPLES} are needed to fit")
    t = np.array([s["time"] for s in samples])
    sample_interval(t, lambda i: f"{path}, line {samples[i]['line']}", where, MIN_SAMPLE_RATE,
                    "of any dyno (0.5-5 kHz): is the time in ms? give seconds (or name the unit: 'time [ms]')")
    x = np.array([s["position"] for s in samples])
    if np.ptp(x) > MAX_STROKE_PEAK_TO_PEAK:
        raise ValueError(f"{where}: the position spans {np.ptp(x):.4g} (peak to peak), more than any damper's "
                         f"travel of {MAX_STROKE_PEAK_TO_PEAK} m: it looks like millimetres; give metres")
    temperature = np.array([s["temperature"] for s in samples]) if with_temperature else None
    command = None
    if with_command:
        command = np.array([s["command"] for s in samples])
        bad = np.flatnonzero(~((command >= 0.0) & (command <= 1.0)))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"{path}, line {samples[i]['line']}: command = {command[i]:.6g} must be in [0, 1] "
                             "(0 the valve's hardest setting, 1 its softest)")
    return DynoRecording(label, t, x, np.array([s["force"] for s in samples]), temperature, command)


def load_characteristic_csv(path: str | Path) -> Characteristic:
    """Read a characteristic table: columns ``velocity`` [m/s] (peak velocity, > 0),
    ``rebound`` [N] and ``compression`` [N]; compression forces may be given as magnitudes
    (all >= 0) or signed (all <= 0), rebound forces positive.

    Raises
    ------
    ValueError
        Naming the file, line and value for a missing column, text or NaN, a velocity that
        is not positive or repeats, or mixed signs of the compression forces.
    """
    path = Path(path)
    header, rows = _read_rows(path, "characteristic")
    iv = _column(header, ("velocity", "peak_velocity", "velocity_m_s", "v"), path, "velocity [m/s]")
    ir = _column(header, ("rebound", "rebound_n", "rebound_force"), path, "rebound [N]")
    ic = _column(header, ("compression", "compression_n", "compression_force"), path, "compression [N]")
    scales = [_unit_scale(path, header[i]) for i in (iv, ir, ic)]
    v, r, c = [], [], []
    for line, row in rows:
        values = [_number(path, line, header[i], row[i]) * k if i < len(row) else None
                  for i, k in zip((iv, ir, ic), scales)]
        if None in values:
            raise ValueError(f"{path}, line {line}: {len(row)} cells; velocity, rebound and compression expected")
        if values[0] <= 0.0:
            raise ValueError(f"{path}, line {line}: velocity = {values[0]!r} m/s must be > 0 (a peak velocity)")
        if values[1] <= 0.0:
            raise ValueError(f"{path}, line {line}: rebound = {values[1]!r} N must be > 0 (tension positive)")
        v.append(values[0])
        r.append(values[1])
        c.append(values[2])
    v, r, c = np.array(v), np.array(r), np.array(c)
    if np.any(np.diff(np.sort(v)) == 0.0):
        raise ValueError(f"{path}: a velocity appears twice; give each peak velocity once")
    if np.all(c >= 0.0):
        c = -c  # magnitudes: compression pushes
    elif not np.all(c <= 0.0):
        raise ValueError(f"{path}: compression forces of both signs; give all as magnitudes (>= 0) or all signed "
                         "(<= 0, tension positive)")
    order = np.argsort(v)
    return Characteristic(path.stem, v[order], r[order], c[order])


def synthetic_recording(params: DamperParameters, amplitude: float, frequency: float, *, cycles: float = 2.0,
                        sample_rate: float = 1000.0, noise: float = 0.0, seed: int = 0,
                        fidelity: str = "dynamic", name: str | None = None, command: float | None = None
                        ) -> DynoRecording:
    """A dyno test made by the model itself: ``x = A sin(2 pi f t)`` through ``params`` (a
    semi-active damper's valve held at ``command``), with Gaussian force noise of ``noise``
    times the peak force (the benchmark's recording)."""
    t = np.arange(int(round(cycles * sample_rate / frequency)) + 1) / sample_rate
    x = amplitude * np.sin(2 * math.pi * frequency * t)
    label = name or f"{1e3 * amplitude:g} mm {frequency:g} Hz" + ("" if command is None else f" u={command:g}")
    rec = DynoRecording(label, t, x, np.zeros_like(t), command=None if command is None else np.full(t.size, command))
    force = _model_forces(make_damper(fidelity, params), rec)
    rng = np.random.default_rng(seed)
    rec.force = force + noise * np.abs(force).max() * rng.standard_normal(force.size)
    return rec


def _kept(rec: DynoRecording, settle: float) -> np.ndarray:
    """The samples of a test after its first ``settle`` share of time (the model starts at rest)."""
    return rec.time >= rec.time[0] + settle * (rec.time[-1] - rec.time[0])


def _model_forces(damper, rec: DynoRecording) -> np.ndarray:
    """The model's rod force [N] along a recording's measured position and velocity."""
    x, v, t = rec.position, rec.velocity, rec.time
    u = (np.zeros(x.size) if rec.command is None else rec.command).tolist()
    damper.reset(float(x[0]), float(v[0]), u[0])
    force = np.empty(x.size)
    force[0] = damper.force
    step = damper.step
    xs, vs, dts = x.tolist(), v.tolist(), np.diff(t).tolist()
    for i in range(1, x.size):
        force[i] = step(xs[i], vs[i], dts[i - 1], u[i])
    return force


def _steady_forces(params: DamperParameters, velocities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The quasi-static model's steady rebound and compression force at mid-stroke [N]."""
    model = QuasiStaticDamper(params)
    out = []
    for sign in (1.0, -1.0):
        forces = []
        for v in velocities:
            model.reset(0.0, sign * float(v), 0.0)
            forces.append(model.step(0.0, sign * float(v), 1e-3, 0.0))
        out.append(np.array(forces))
    return out[0], out[1]


@dataclass
class FitResult:
    """What :func:`fit_damper` found.

    Attributes
    ----------
    params : DamperParameters
        The fitted damper (every other field as the start).
    names : tuple of str
        The fitted parameters (dotted names).
    start, fitted : ndarray
        Their values before and after [SI].
    lower, upper : ndarray
        Their bounds [SI].
    relative_standard_error : ndarray
        Each fitted value's standard error over the value (inf where the data do not
        determine it, NaN for a parameter on a bound).
    correlation : ndarray
        The parameters' correlation matrix (from the Gauss-Newton covariance).
    tests : list of dict
        Per test: name, peak force [N], RMS residual [N] and as a share of the peak force.
    forces : dict
        Per test name: the fitted model's force along the test [N] (for the figure).
    evaluations : int
        Model runs of the residual (the Jacobian's included).
    seconds : float
        Wall time of the fit [s].
    success : bool
    message : str
        The solver's.
    settle : float
        The share of each test left out at its start.
    at_bound : tuple of bool
        Per parameter: the fit ended on its bound (the data would move it further).
    """

    params: DamperParameters
    names: tuple[str, ...]
    start: np.ndarray
    fitted: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    relative_standard_error: np.ndarray
    correlation: np.ndarray
    tests: list[dict]
    forces: dict = field(default_factory=dict)
    evaluations: int = 0
    seconds: float = 0.0
    success: bool = False
    message: str = ""
    settle: float = SETTLE_SHARE
    at_bound: tuple = ()

    def kept(self, rec: DynoRecording) -> np.ndarray:
        """The samples of a test the fit compares (the first :attr:`settle` share left out)."""
        return _kept(rec, self.settle)

    def poorly_determined(self, relative_error: float = 0.1, correlation: float = 0.95) -> list[str]:
        """Parameters the data cannot pin down: a relative standard error above
        ``relative_error``, or a correlation with another above ``correlation`` in magnitude
        (the pair named)."""
        out = []
        for i, name in enumerate(self.names):
            if self.at_bound and self.at_bound[i]:
                bound = self.lower[i] if math.isclose(self.fitted[i], self.lower[i], rel_tol=1e-6) else self.upper[i]
                out.append(f"{name} (on its bound {bound:.6g}: the data push it further; widen its bounds or check "
                           "the data's units)")
            elif not self.relative_standard_error[i] <= relative_error:
                out.append(f"{name} (standard error {100 * self.relative_standard_error[i]:.3g} %)")
        n = len(self.names)
        for i in range(n):
            for j in range(i + 1, n):
                if abs(self.correlation[i, j]) > correlation:
                    out.append(f"{self.names[i]} with {self.names[j]} (correlation {self.correlation[i, j]:+.3f})")
        return out

    def poor_tests(self, share: float = 0.1) -> list[str]:
        """Tests the fitted model misses by more than ``share`` of their peak force (RMS): the
        model cannot be that damper with these parameters free, or the data's units are off."""
        return [f"{t['test']} (RMS residual {100 * t['rms_residual_share']:.3g} % of its peak force)"
                for t in self.tests if t["rms_residual_share"] > share]

    def summary(self) -> dict:
        """The fit as plain data (SI units) for ``summary.json``."""
        return {
            "damper": self.params.name, "success": self.success, "message": self.message,
            "evaluations": self.evaluations, "seconds": self.seconds,
            "parameters": [{"name": n, "start": float(s), "fitted": float(f), "lower": float(lo), "upper": float(hi),
                            "relative_standard_error": float(e), "change_pct": 100.0 * (f / s - 1.0),
                            "at_bound": bool(self.at_bound[i]) if self.at_bound else False}
                           for i, (n, s, f, lo, hi, e) in enumerate(zip(self.names, self.start, self.fitted, self.lower,
                                                                        self.upper, self.relative_standard_error))],
            "correlation": {"names": list(self.names), "matrix": self.correlation.tolist()},
            "tests": self.tests, "poorly_determined": self.poorly_determined(), "poorly_fitted": self.poor_tests(),
        }


def _value(params: DamperParameters, name: str) -> float:
    obj = params
    for part in name.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"parameter {name!r}: unknown (a dotted name of the damper's parameter file, "
                             "e.g. piston.rebound_valve.spring_preload)")
        obj = getattr(obj, part)
    if isinstance(obj, bool) or not isinstance(obj, (int, float)):
        raise ValueError(f"parameter {name!r} is not a number and cannot be fitted")
    if isinstance(obj, int):
        raise ValueError(f"parameter {name!r} is a count ({obj}) and cannot be fitted: fit the size instead")
    return float(obj)


def _feasible_bounds(base: DamperParameters, names: tuple[str, ...], start: np.ndarray, lower: np.ndarray,
                     upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each bound moved toward the start value until the damper's rules accept it, the other
    parameters at their start (e.g. a shim no thinner than twice its largest deflection, the
    limit of small-deflection plate theory)."""
    lower, upper = lower.copy(), upper.copy()
    for i, name in enumerate(names):
        for bound in (lower, upper):
            def valid(value: float) -> bool:
                try:
                    base.replace(**{name: float(value)})
                    return True
                except ParameterError:
                    return False

            if valid(bound[i]):
                continue
            inside, outside = start[i], bound[i]  # the start is valid
            for _ in range(40):
                mid = math.sqrt(inside * outside)
                inside, outside = (mid, outside) if valid(mid) else (inside, mid)
            bound[i] = inside
    return lower, upper


def fit_damper(base: DamperParameters | None = None, recordings: Sequence[DynoRecording] = (),
               characteristic: Characteristic | None = None, *, names: Sequence[str] = DEFAULT_PARAMETERS,
               bounds: dict[str, tuple[float, float]] | None = None, fidelity: str = "dynamic",
               settle: float = SETTLE_SHARE, max_evaluations: int = 400) -> FitResult:
    """Fit the damper's parameters ``names`` to dyno ``recordings`` (the model at
    ``fidelity``, driven by each measured position) and/or a ``characteristic`` (the
    quasi-static model's steady force).

    Parameters
    ----------
    base : DamperParameters, optional
        The start (default: the ``passenger_car`` preset); every other parameter stays as here.
    recordings : sequence of DynoRecording
    characteristic : Characteristic, optional
    names : sequence of str
        Dotted parameter names (default :data:`DEFAULT_PARAMETERS`).
    bounds : dict, optional
        ``{name: (low, high)}`` in SI units; a name without is bounded to
        :data:`DEFAULT_BOUNDS` times its start value.
    fidelity : {"dynamic", "quasi-static"}
        The model the recordings are replayed through.
    settle : float
        Share of each test's duration left out at its start (the model starts at rest), in
        [0, 0.9].
    max_evaluations : int
        The most model runs of the residual.

    Each test's residuals (and the characteristic's) are weighted by the inverse of its own
    noise level: a first pass weights them by the inverse of the test's peak force (relative
    errors), then each test's RMS residual there is its noise estimate for a second pass
    (inverse-variance weighting, the maximum-likelihood choice for Gaussian noise of a level
    per test).

    Raises
    ------
    ValueError
        For no data, an unknown, repeated or non-numeric parameter name, bounds that do not
        hold the start value, or a start the damper's rules refuse.
    """
    base = preset() if base is None else base
    if not recordings and characteristic is None:
        raise ValueError("fit_damper: give dyno recordings, a characteristic, or both")
    names = tuple(names)
    if not names:
        raise ValueError("fit_damper: give at least one parameter to fit")
    for i, name in enumerate(names):
        if name in names[:i]:
            raise ValueError(f"parameter {name!r} is given twice")
    if fidelity not in ("dynamic", "quasi-static"):
        raise ValueError(f"fidelity {fidelity!r}: fit with 'dynamic' or 'quasi-static'")
    if not 0.0 <= settle <= 0.9:
        raise ValueError(f"settle = {settle!r}: the share of each test left out must be in [0, 0.9]")
    start = np.array([_value(base, n) for n in names])
    if np.any(start <= 0.0):
        bad = names[int(np.flatnonzero(start <= 0.0)[0])]
        raise ValueError(f"parameter {bad!r} starts at {start[names.index(bad)]:.6g}: only positive values are fitted")
    lower, upper = start * DEFAULT_BOUNDS[0], start * DEFAULT_BOUNDS[1]
    for name, (lo, hi) in (bounds or {}).items():
        if name not in names:
            raise ValueError(f"bounds for {name!r}, which is not fitted (fitted: {', '.join(names)})")
        i = names.index(name)
        if not (0.0 < lo < hi and math.isfinite(hi)):
            raise ValueError(f"bounds of {name!r}: {lo:.6g} ... {hi:.6g} must be positive, finite and increasing")
        if not lo <= start[i] <= hi:
            raise ValueError(f"bounds of {name!r}: {lo:.6g} ... {hi:.6g} do not hold its start value {start[i]:.6g}")
        lower[i], upper[i] = lo, hi
    lower, upper = _feasible_bounds(base, names, start, lower, upper)
    keeps = [_kept(rec, settle) for rec in recordings]
    peaks = [rec.peak_force for rec in recordings]
    char_scale = float(max(np.abs(characteristic.rebound).max(), np.abs(characteristic.compression).max())) \
        if characteristic is not None else 1.0
    # one group of residuals per test (and the characteristic); first each over its peak force
    weights = np.array(peaks + ([char_scale] if characteristic is not None else []), dtype=float) ** -1
    evaluations = 0
    sizes = [int(k.sum()) for k in keeps] + ([2 * characteristic.velocity.size] if characteristic is not None else [])
    size = sum(sizes)
    lo, hi = QuasiStaticDamper(base).position_limits if recordings else (-math.inf, math.inf)
    for rec in recordings:
        if not (lo <= rec.position.min() and rec.position.max() <= hi):
            raise ValueError(f"test {rec.name!r}: positions {rec.position.min():.4g} ... {rec.position.max():.4g} m "
                             f"leave the damper's travel {lo:.4g} ... {hi:.4g} m: give positions from mid-stroke on "
                             "the damper the recording was made on")

    def params_of(theta: np.ndarray) -> DamperParameters:
        return base.replace(**{n: float(v) for n, v in zip(names, start * np.exp(theta))})

    def errors(theta: np.ndarray) -> list[np.ndarray]:
        """Each group's force errors [N] at ``theta``."""
        p = params_of(theta)
        parts = []
        if recordings:
            model = make_damper(fidelity, p)
            for rec, keep in zip(recordings, keeps):
                parts.append(_model_forces(model, rec)[keep] - rec.force[keep])
        if characteristic is not None:
            rebound, compression = _steady_forces(p, characteristic.velocity)
            parts.append(np.concatenate([rebound - characteristic.rebound, compression - characteristic.compression]))
        return parts

    def residual(theta: np.ndarray) -> np.ndarray:
        nonlocal evaluations
        evaluations += 1
        try:
            out = np.concatenate([e * w for e, w in zip(errors(theta), weights)])
        except (ParameterError, RuntimeError, ValueError):
            return np.full(size, 10.0)  # a set the damper's rules refuse, or a failed run: far off
        return out if np.all(np.isfinite(out)) else np.full(size, 10.0)

    from scipy.optimize import least_squares

    try:
        params_of(np.zeros(len(names)))
    except ParameterError as exc:
        raise ValueError(f"the start damper is not valid: {exc}") from None
    began = _time.perf_counter()
    box = (np.log(lower / start), np.log(upper / start))
    solution = least_squares(residual, np.zeros(len(names)), bounds=box, method="trf", diff_step=1e-4,
                             max_nfev=max_evaluations)
    if len(sizes) > 1 and evaluations < max_evaluations:
        # inverse-variance weights: each group over its own noise level, estimated from the first
        # pass's residuals (a load cell's noise is nearer a constant in N than a share of the peak)
        noise = np.array([max(float(np.sqrt(np.mean(e**2))), 1e-12) for e in errors(solution.x)])
        weights = 1.0 / noise
        solution = least_squares(residual, solution.x, bounds=box, method="trf", diff_step=1e-4,
                                 max_nfev=max(1, max_evaluations - evaluations))
    seconds = _time.perf_counter() - began
    theta = solution.x
    params = params_of(theta).replace(name=f"{base.name}_fitted")
    rse, corr, at_bound = _covariance(solution, sizes, len(names))
    tests, forces = [], {}
    if recordings:
        model = make_damper(fidelity, params)
        for rec, keep, peak in zip(recordings, keeps, peaks):
            f = _model_forces(model, rec)
            forces[rec.name] = f
            rms = float(np.sqrt(np.mean((f[keep] - rec.force[keep]) ** 2)))
            tests.append({"test": rec.name, "peak_force_N": peak, "rms_residual_N": rms,
                          "rms_residual_share": rms / peak, "samples": int(keep.sum())})
    if characteristic is not None:
        rebound, compression = _steady_forces(params, characteristic.velocity)
        forces["characteristic"] = (rebound, compression)
        err = np.concatenate([rebound - characteristic.rebound, compression - characteristic.compression])
        rms = float(np.sqrt(np.mean(err**2)))
        tests.append({"test": f"characteristic {characteristic.name}", "peak_force_N": char_scale,
                      "rms_residual_N": rms, "rms_residual_share": rms / char_scale,
                      "samples": int(2 * characteristic.velocity.size)})
    return FitResult(params=params, names=names, start=start, fitted=start * np.exp(theta), lower=lower, upper=upper,
                     relative_standard_error=rse, correlation=corr, tests=tests, forces=forces,
                     evaluations=evaluations, seconds=seconds, success=bool(solution.success),
                     message=str(solution.message), settle=settle, at_bound=at_bound)


def _correlation_time(e: np.ndarray) -> float:
    """The integrated autocorrelation time of a residual series [samples]: ``1 + 2 sum rho_k``
    over the initial lags whose autocorrelation stands above the noise of its estimate,
    ``2 / sqrt(n)`` (after Geyer, Statistical Science 7(4), 1992), at most a fifth of the
    series; 1 for white noise."""
    x = np.asarray(e, dtype=float) - np.mean(e)
    n = x.size
    if n < 8 or not np.any(x):
        return 1.0
    spectrum = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(spectrum * np.conj(spectrum))[:n]
    rho = acf / acf[0]
    tau, floor = 1.0, 2.0 / math.sqrt(n)
    for k in range(1, max(2, n // 5)):
        if rho[k] <= floor:
            break
        tau += 2.0 * rho[k]
    return tau


def _covariance(solution, sizes: list[int], p: int) -> tuple[np.ndarray, np.ndarray, tuple[bool, ...]]:
    """Relative standard errors, correlations and the parameters at a bound, from the
    weighted residuals and Jacobian at the solution.

    Gauss-Newton, ``s^2 (J^T J)^-1``, with each group's rows counted by its effective number
    of independent samples (``n / tau``, tau its residuals' correlation time): a smooth model
    error spans many samples, and counting them as independent would understate the errors.
    A parameter on a bound is left out (its standard error is NaN: the data push it past
    the bound).
    """
    at_bound = tuple(bool(a) for a in solution.active_mask != 0)
    free = np.flatnonzero(~np.array(at_bound, dtype=bool))
    rse = np.full(p, math.nan)
    corr = np.full((p, p), math.nan)
    if free.size == 0:
        return rse, corr, at_bound
    jac, fun = np.asarray(solution.jac)[:, free], np.asarray(solution.fun)
    info = np.zeros((free.size, free.size))
    s2_sum, dof = 0.0, 0.0
    start = 0
    for n in sizes:
        rows = slice(start, start + n)
        tau = _correlation_time(fun[rows])
        info += jac[rows].T @ jac[rows] / tau
        s2_sum += float(np.sum(fun[rows] ** 2)) / tau
        dof += n / tau
        start += n
    s2 = s2_sum / max(1.0, dof - free.size)
    try:
        cov = s2 * np.linalg.inv(info)
    except np.linalg.LinAlgError:
        rse[free] = math.inf
        return rse, corr, at_bound
    err = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    rse[free] = err
    scale = np.where(err > 0, err, 1.0)
    corr[np.ix_(free, free)] = cov / np.outer(scale, scale)
    return rse, corr, at_bound


def plot_fit(result: FitResult, recordings: Sequence[DynoRecording], characteristic: Characteristic | None = None):
    """Measured against fitted: each test's force over position and over velocity, and the
    characteristic; returns the figure."""
    import matplotlib.pyplot as plt

    panels = len(recordings) + (characteristic is not None)
    fig, axes = plt.subplots(panels, 2, figsize=(10, 3.2 * panels), squeeze=False)
    for row, rec in zip(axes, recordings):
        keep = result.kept(rec)
        fitted = result.forces[rec.name][keep]
        for ax, x, label in ((row[0], 1e3 * rec.position[keep], "position [mm]"),
                             (row[1], rec.velocity[keep], "velocity [m/s]")):
            ax.plot(x, rec.force[keep], ".", ms=1.5, color="0.55", label="measured")
            ax.plot(x, fitted, lw=1.0, color="C3", label="fitted")
            ax.set_xlabel(label)
            ax.set_ylabel("force [N]")
            ax.grid(True, alpha=0.3)
        row[0].set_title(rec.name, fontsize=9)
        row[0].legend(fontsize=7)
    if characteristic is not None:
        rebound, compression = result.forces["characteristic"]
        ax = axes[-1][0]
        ax.plot(characteristic.velocity, characteristic.rebound, "o", color="0.4", label="measured")
        ax.plot(-characteristic.velocity, characteristic.compression, "o", color="0.4")
        ax.plot(characteristic.velocity, rebound, "-", color="C3", label="fitted")
        ax.plot(-characteristic.velocity, compression, "-", color="C3")
        ax.set_xlabel("peak velocity [m/s]")
        ax.set_ylabel("force [N]")
        ax.set_title(f"characteristic {characteristic.name}", fontsize=9)
        ax.legend(fontsize=7)
        ax.grid(True, alpha=0.3)
        axes[-1][1].axis("off")
    fig.tight_layout()
    return fig


def write_fit(result: FitResult, recordings: Sequence[DynoRecording], characteristic: Characteristic | None,
              out_dir: str | Path) -> list[Path]:
    """The fit's files in ``out_dir`` (locked while written: :func:`qcar.studies._output.folder_lock`):
    the fitted damper as a parameter file every study accepts (``damper_fitted.toml``),
    ``summary.json``, ``parameters.csv`` (start, fitted, bounds, standard error),
    ``correlation.csv``, ``tests.csv`` (residual per test) and ``fit.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from qcar.damper import save_parameters

    from ._output import folder_lock, write_json

    out = Path(out_dir)
    with folder_lock(out):
        files = [save_parameters(result.params, out / "damper_fitted.toml")]
        write_json(out / "summary.json", result.summary())
        files.append(out / "summary.json")
        with open(out / "parameters.csv", "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(["parameter", "start", "fitted", "lower", "upper", "relative_standard_error", "change_pct"])
            for row in result.summary()["parameters"]:
                w.writerow([row["name"], repr(row["start"]), repr(row["fitted"]), repr(row["lower"]),
                            repr(row["upper"]), repr(row["relative_standard_error"]), f"{row['change_pct']:.6g}"])
        with open(out / "correlation.csv", "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(["parameter", *result.names])
            for name, row in zip(result.names, result.correlation):
                w.writerow([name, *[f"{v:.6f}" for v in row]])
        with open(out / "tests.csv", "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(["test", "samples", "peak_force_N", "rms_residual_N", "rms_residual_share"])
            for t in result.tests:
                w.writerow([t["test"], t["samples"], f"{t['peak_force_N']:.6g}", f"{t['rms_residual_N']:.6g}",
                            f"{t['rms_residual_share']:.6g}"])
        files += [out / "parameters.csv", out / "correlation.csv", out / "tests.csv"]
        fig = plot_fit(result, recordings, characteristic)
        fig.savefig(out / "fit.png", dpi=110)
        plt.close(fig)
        files.append(out / "fit.png")
    return files
