"""Frequency-response study: transmissibility by stepped sine road input, per amplitude.

At each frequency the car drives over a sinusoidal road (fixed amplitude, wavelength
``speed / f``) until the response settles; the fundamental component of body acceleration,
stroke and tyre load is fitted by least squares over whole periods (a describing function:
the hydraulic damper is nonlinear, so the result depends on the amplitude). The linear
reference is the closed-form two-degree-of-freedom quarter car of the same vehicle with a
symmetric linear damper.

The full car (:class:`qcar.envs.FullCar`) drives sine roads with both tracks alike, at two
wavelengths: its wheelbase (``in_phase``: the rear wheels meet the front wheels' road in
phase, so the car heaves) and twice it (``out_of_phase``: in opposition, so it pitches); the
speed is the frequency times the wavelength. Its reference is the closed-form linear 7-DOF
model of the same car (:func:`linear_full_car`, :func:`closed_form_full_car`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from qcar.damper import DamperParameters
from qcar.envs import RoadProfile, TwoTrackRoad
from qcar.envs.full_car import CORNERS, DRIVER_SEAT, FullCarParameters
from qcar.envs.linear import LinearQuarterCar
from qcar.envs.metrics import fundamental
from qcar.envs.vehicle import GRAVITY, VehicleParameters
from qcar.parameter_files import finite_positive

from ._output import StudyWriter
from .bump import CORNER_FILE, corner_writer, is_full_car, make_car

__all__ = ["FULL_CAR_INPUTS", "FreqPoint", "FullCarFreqPoint", "closed_form_full_car", "closed_form_transmissibility",
           "linear_full_car", "plot_freq", "plot_freq_corners", "run_freq"]

_SPEED = 20.0  # m/s: the wavelength follows from it; a linear car does not care

FULL_CAR_INPUTS = {"in_phase": 1.0, "out_of_phase": 2.0}
"""The full car's sine inputs (both tracks alike) and their wavelengths in wheelbases: one
puts the rear wheels in phase with the front ones, two in opposition."""


def closed_form_transmissibility(vehicle: VehicleParameters, damping: float, frequency: float) -> tuple:
    """|body acceleration|, |stroke|, |dynamic tyre load| per unit road amplitude of the linear
    2-DOF quarter car [1/s^2], [-], [N/m] (tyre damping included; :class:`qcar.envs.linear.LinearQuarterCar`)."""
    response = LinearQuarterCar.from_vehicle(vehicle, damping).frequency_response(frequency)
    return tuple(abs(z) for z in response)


def linear_full_car(vehicle: FullCarParameters, damping: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass, damping and stiffness matrices of the linear 7-DOF ride model of a full car.

    The textbook model (Gillespie 1992, ch. 5; Jazar 2008, ch. 15) as
    :mod:`qcar.envs.full_car` builds it, with a symmetric linear damper on each stroke:
    ``M q'' + C q' + K q = f``, ``q = (z, theta, phi, z_fl, z_fr, z_rl, z_rr)`` (heave [m],
    pitch nose down and roll left side up [rad], wheel heaves [m]). Each corner's stroke is
    ``g_i . q`` with ``g_i = (1, -x_i, y_i, -e_i)``; its spring and damper add
    ``k_s g_i g_i^T``, ``c g_i g_i^T``, its tyre ``k_t e_i e_i^T``, ``c_t e_i e_i^T``, each
    anti-roll bar ``k_b (g_l - g_r)(g_l - g_r)^T``. The body rolls about the road, so the roll
    inertia is ``I_x + m_s h^2`` and gravity adds ``-m_s g h`` to the roll stiffness. No bump
    stops, the tyres always in contact.

    Parameters
    ----------
    vehicle : FullCarParameters
    damping : float
        Damper coefficient at each corner [N s/m], rebound and compression alike.

    Returns
    -------
    M, C, K : ndarray (7, 7)
        [kg, kg m^2], [N s/m, N m s/rad], [N/m, N m/rad] (mixed by row and column).
    """
    if not isinstance(vehicle, FullCarParameters):
        raise TypeError(f"vehicle must be a FullCarParameters (see qcar.envs.full_car_preset), got "
                        f"{type(vehicle).__name__}")
    damping = finite_positive("damping", damping, "N s/m")
    b, tyre = vehicle.body, vehicle.tyre
    h = b.cg_height
    mass = np.diag([b.mass, b.pitch_inertia, b.roll_inertia + b.mass * h * h] +
                   [vehicle.axle(c).unsprung_mass for c in CORNERS])
    stiffness, dampers = np.zeros((7, 7)), np.zeros((7, 7))
    strokes = {}
    for i, corner in enumerate(CORNERS):
        g = _stroke_row(vehicle, i)
        strokes[corner] = g
        stiffness += vehicle.axle(corner).spring_rate * np.outer(g, g)
        dampers += damping * np.outer(g, g)
        stiffness[3 + i, 3 + i] += tyre.rate
        dampers[3 + i, 3 + i] += tyre.damping
    for left, right, rate in (("fl", "fr", vehicle.front.anti_roll_bar_rate),
                              ("rl", "rr", vehicle.rear.anti_roll_bar_rate)):
        g = strokes[left] - strokes[right]
        stiffness += rate * np.outer(g, g)
    stiffness[2, 2] -= b.mass * GRAVITY * h
    return mass, dampers, stiffness


def _stroke_row(vehicle: FullCarParameters, i: int) -> np.ndarray:
    """``g_i``: corner i's stroke (extension positive) over the 7 coordinates."""
    x, y = vehicle.corner_position(CORNERS[i])
    g = np.zeros(7)
    g[:3] = 1.0, -x, y
    g[3 + i] = -1.0
    return g


def closed_form_full_car(vehicle: FullCarParameters, damping: float, frequency: float, wavelength: float) -> dict:
    """Steady-state response of the linear 7-DOF full car (:func:`linear_full_car`) to a sine
    road of ``wavelength`` [m], both tracks alike, at ``frequency`` [Hz], per unit road
    amplitude.

    The front wheels meet the road in phase, the rear wheels a wheelbase later: their input
    lags by ``2 pi L / wavelength``. Each tyre pushes its wheel with ``(k_t + c_t s) z_r``.

    Returns
    -------
    dict
        Magnitudes per metre of road amplitude: ``seat_acceleration`` (vertical, the floor at
        the driver's seat, :data:`qcar.envs.full_car.DRIVER_SEAT`) and ``heave_acceleration``
        [1/s^2], ``pitch_acceleration`` [rad/(m s^2)], per corner (tuples in
        :data:`CORNERS` order) ``stroke`` [-] and the dynamic ``tyre_load`` [N/m].
    """
    finite_positive("frequency", frequency, "Hz")
    finite_positive("wavelength", wavelength, "m")
    mass, dampers, stiffness = linear_full_car(vehicle, damping)
    s = 2j * math.pi * frequency
    lag = 2 * math.pi * vehicle.geometry.wheelbase / wavelength
    road = np.exp(-1j * np.array([0.0 if c[0] == "f" else lag for c in CORNERS]))
    tyre = vehicle.tyre.rate + vehicle.tyre.damping * s
    force = np.zeros(7, dtype=complex)
    force[3:] = tyre * road
    q = np.linalg.solve(mass * s * s + dampers * s + stiffness, force)
    x_seat, y_seat = vehicle.body.cg_to_front_axle - DRIVER_SEAT[0], DRIVER_SEAT[1]
    return {"seat_acceleration": abs(s * s * (q[0] - x_seat * q[1] + y_seat * q[2])),
            "heave_acceleration": abs(s * s * q[0]), "pitch_acceleration": abs(s * s * q[1]),
            "stroke": tuple(abs(_stroke_row(vehicle, i) @ q) for i in range(len(CORNERS))),
            "tyre_load": tuple(abs(tyre * (road[i] - q[3 + i])) for i in range(len(CORNERS)))}


@dataclass(frozen=True)
class FreqPoint:
    """Transmissibility at one frequency and road amplitude."""

    amplitude: float  # road amplitude [m]
    frequency: float  # [Hz]
    body_acceleration: float  # |a_b| / z_r [1/s^2]
    stroke: float  # |x| / z_r [-]
    tyre_load: float  # |dF_t| / z_r [N/m]
    reference: tuple = field(default=())  # the linear closed form, same order


@dataclass(frozen=True)
class FullCarFreqPoint:
    """A full car's transmissibility at one frequency, road amplitude and input, per metre of
    road amplitude.

    Attributes
    ----------
    amplitude : float
        Road amplitude [m].
    frequency : float
        [Hz].
    input : str
        A key of :data:`FULL_CAR_INPUTS`.
    wavelength : float
        Of the road [m].
    seat_acceleration, heave_acceleration : float
        Vertical acceleration of the floor at the driver's seat, and the body's heave
        acceleration at its CG [1/s^2].
    pitch_acceleration : float
        [rad/(m s^2)].
    stroke, tyre_load : tuple of float
        Per corner (:data:`CORNERS` order) [-], [N/m] (dynamic tyre load).
    reference : dict
        :func:`closed_form_full_car` at the same frequency and wavelength.
    """

    amplitude: float
    frequency: float
    input: str
    wavelength: float
    seat_acceleration: float
    heave_acceleration: float
    pitch_acceleration: float
    stroke: tuple
    tyre_load: tuple
    reference: dict = field(default_factory=dict)


def _sine_drive(car, amplitude: float, frequency: float, duration: float, mode: str | None):
    """The sine road of one point and the speed to drive it at [m/s]: the quarter car's at
    20 m/s; a full car's two tracks alike, ``mode`` a key of :data:`FULL_CAR_INPUTS`."""
    h = car.timestep
    if mode is None:
        length = _SPEED * (duration + 2 * h) + 1.0
        dx = min(0.01, _SPEED / frequency / 40.0)
        x = dx * np.arange(int(length / dx) + 2)
        return RoadProfile(x, amplitude * np.sin(2 * math.pi * frequency * x / _SPEED),
                           name=f"sine {1e3 * amplitude:g} mm {frequency:g} Hz"), _SPEED
    wheelbase = car.vehicle.geometry.wheelbase
    wavelength = FULL_CAR_INPUTS[mode] * wheelbase
    speed = frequency * wavelength
    length = wheelbase + speed * (duration + 2 * h) + 1.0
    # dx: the linear interpolation of the sampled sine loses (pi dx / wavelength)^2 / 6 = 4e-5
    dx = wavelength / 200.0
    x = dx * np.arange(int(length / dx) + 2)
    profile = RoadProfile(x, amplitude * np.sin(2 * math.pi * x / wavelength),
                          name=f"sine {1e3 * amplitude:g} mm {frequency:g} Hz {mode}")
    return TwoTrackRoad(profile, profile, name=profile.name), speed


def _point(car, run, keep: np.ndarray, amplitude: float, frequency: float, mode: str | None, damping: float):
    """The fitted fundamentals of one run per unit road amplitude, beside the closed form."""
    t = run.time[keep]
    a, f = amplitude, frequency

    def fit(signal):
        return abs(fundamental(t, signal[keep], f)) / a

    if mode is None:
        return FreqPoint(amplitude=a, frequency=f, body_acceleration=fit(run.body_acceleration),
                         stroke=fit(run.stroke), tyre_load=fit(run.tyre_force),
                         reference=closed_form_transmissibility(car.vehicle, damping, f))
    wavelength = FULL_CAR_INPUTS[mode] * car.vehicle.geometry.wheelbase
    return FullCarFreqPoint(
        amplitude=a, frequency=f, input=mode, wavelength=wavelength,
        seat_acceleration=fit(run.seat_floor_acceleration(tilt=False)["z"]),
        heave_acceleration=fit(run.heave_acceleration), pitch_acceleration=fit(run.pitch_acceleration),
        stroke=tuple(fit(run.stroke[i]) for i in range(len(CORNERS))),
        tyre_load=tuple(fit(run.tyre_force[i]) for i in range(len(CORNERS))),
        reference=closed_form_full_car(car.vehicle, damping, f, wavelength))


def run_freq(
    vehicle: VehicleParameters | FullCarParameters | None = None,
    damper_params: DamperParameters | None = None,
    *,
    fidelity: str = "dynamic",
    frequencies: Sequence[float] = tuple(np.round(np.geomspace(0.5, 25.0, 22), 3)),
    amplitudes: Sequence[float] = (0.002, 0.01),
    reference_damping: float = 1500.0,
    on_point: Callable[[FreqPoint | FullCarFreqPoint], None] | None = None,
) -> list[FreqPoint] | list[FullCarFreqPoint]:
    """Stepped-sine transmissibility at every frequency [Hz] and road amplitude [m].

    Amplitudes that would lift the wheel or reach the bump stops give distorted (but still
    reported) values; at 10 mm the default car stays in contact up to about 15 Hz.

    A :class:`qcar.envs.full_car.FullCarParameters` drives the full car at every input of
    :data:`FULL_CAR_INPUTS` too (amplitude, then input, then frequency): its points are
    :class:`FullCarFreqPoint`, their reference :func:`closed_form_full_car` with
    ``reference_damping`` at each corner (the linear fidelity is that damper itself).
    """
    freqs = [float(f) for f in frequencies]
    amps = [float(a) for a in amplitudes]
    if not freqs or not amps:
        raise ValueError("give at least one frequency and one amplitude")
    for f in freqs:
        if not (math.isfinite(f) and 0.1 <= f <= 50.0):
            raise ValueError(f"frequency {f!r} Hz must be in [0.1, 50] Hz")
    for a in amps:
        if not (math.isfinite(a) and 0.0 < a <= 0.05):
            raise ValueError(f"amplitude {a!r} m must be in (0, 0.05] m")
    finite_positive("reference_damping", reference_damping, "N s/m")
    # the linear fidelity is the reference damper itself (symmetric), so it must match the
    # closed form; the hydraulic ones are compared with it
    car = make_car(vehicle, damper_params, fidelity, linear=(reference_damping, reference_damping))
    modes = tuple(FULL_CAR_INPUTS) if is_full_car(car) else (None,)
    out = []
    for a in amps:
        for mode in modes:
            for f in freqs:
                periods = max(3, int(round(2.0 * f)))
                settle = max(3.0, 6.0 / f)
                duration = settle + periods / f
                road, speed = _sine_drive(car, a, f, duration, mode)
                run = car.run(road, speed, duration, record_pressures=False)
                keep = run.time >= duration - periods / f
                point = _point(car, run, keep, a, f, mode, reference_damping)
                out.append(point)
                if on_point is not None:
                    on_point(point)
    return out


def plot_freq(points: list[FreqPoint] | list[FullCarFreqPoint], axes=None):
    """Three panels of transmissibility against frequency, a line per amplitude, the linear
    reference dashed; for a full car the seat's vertical, the heave and the pitch
    acceleration, a line per input and amplitude (its corners: :func:`plot_freq_corners`)."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    if isinstance(points[0], FullCarFreqPoint):
        names = [("seat_acceleration", "seat floor vertical acceleration / road [1/s$^2$]"),
                 ("heave_acceleration", "heave acceleration / road [1/s$^2$]"),
                 ("pitch_acceleration", "pitch acceleration / road [rad/(m s$^2$)]")]
        for ax, (name, label) in zip(axes, names):
            _full_car_lines(ax, points, lambda p, n=name: getattr(p, n), lambda p, n=name: p.reference[n])
            ax.set_ylabel(label)
        axes[0].legend(fontsize=7)
        return axes
    names = [("body_acceleration", "body acceleration / road [1/s$^2$]"), ("stroke", "stroke / road [-]"),
             ("tyre_load", "dynamic tyre load / road [N/m]")]
    for amp in sorted({p.amplitude for p in points}):
        mine = sorted((p for p in points if p.amplitude == amp), key=lambda p: p.frequency)
        f = [p.frequency for p in mine]
        for ax, (attr, _) in zip(axes, names):
            ax.loglog(f, [getattr(p, attr) for p in mine], "o-", ms=3, label=f"road {1e3 * amp:g} mm")
    ref = sorted({p.frequency: p.reference for p in points}.items())
    for i, ax in enumerate(axes):
        ax.loglog([f for f, _ in ref], [r[i] for _, r in ref], "k--", lw=1, label="linear reference")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel(names[i][1])
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    return axes


def _full_car_lines(ax, points: list[FullCarFreqPoint], value: Callable, reference: Callable) -> None:
    """One full-car quantity against frequency: a line per input and amplitude, each input's
    linear reference in black. Values below 1e-6 of the panel's largest are the wheelbase
    filter's zeros (no pitch in phase, no heave in opposition for a symmetric car): left out,
    as a log axis cannot show them."""
    top = max(max(value(p), reference(p)) for p in points)

    def shown(values):
        return [v if v > 1e-6 * top else math.nan for v in values]

    amplitudes = sorted({p.amplitude for p in points})
    for k, mode in enumerate(FULL_CAR_INPUTS):
        for j, amp in enumerate(amplitudes):
            mine = sorted((p for p in points if p.amplitude == amp and p.input == mode), key=lambda p: p.frequency)
            if mine:
                ax.loglog([p.frequency for p in mine], shown([value(p) for p in mine]), "o-", ms=3,
                          color=f"C{(k * len(amplitudes) + j) % 10}",
                          label=f"{mode.replace('_', ' ')}, road {1e3 * amp:g} mm")
        ref = sorted({p.frequency: reference(p) for p in points if p.input == mode}.items())
        if ref:
            ax.loglog([f for f, _ in ref], shown([r for _, r in ref]), "k--" if k == 0 else "k:", lw=1,
                      label=f"{mode.replace('_', ' ')}, linear 7-DOF")
    ax.set_xlabel("frequency [Hz]")
    ax.grid(True, which="both", alpha=0.3)


def plot_freq_corners(points: list[FullCarFreqPoint], axes=None):
    """A full car's stroke (top) and dynamic tyre load (bottom) per unit road amplitude
    against frequency, a column per corner, as :func:`plot_freq`."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(2, 4, figsize=(16, 6.5))
    for i, corner in enumerate(CORNERS):
        _full_car_lines(axes[0][i], points, lambda p, i=i: p.stroke[i], lambda p, i=i: p.reference["stroke"][i])
        _full_car_lines(axes[1][i], points, lambda p, i=i: p.tyre_load[i],
                        lambda p, i=i: p.reference["tyre_load"][i])
        axes[0][i].set_title(f"corner {corner}", fontsize=9)
    axes[0][0].set_ylabel("stroke / road [-]")
    axes[1][0].set_ylabel("dynamic tyre load / road [N/m]")
    axes[0][0].legend(fontsize=6)
    return axes


COLUMNS = ["amplitude_mm", "frequency_Hz", "body_acceleration_per_m_1_s2", "stroke_per_m", "tyre_load_per_m_N_m",
           "reference_body_acceleration_per_m_1_s2", "reference_stroke_per_m", "reference_tyre_load_per_m_N_m"]

FULL_CAR_COLUMNS = ["amplitude_mm", "input", "wavelength_m", "frequency_Hz", "seat_acceleration_per_m_1_s2",
                    "heave_acceleration_per_m_1_s2", "pitch_acceleration_per_m_rad_m_s2",
                    "reference_seat_acceleration_per_m_1_s2", "reference_heave_acceleration_per_m_1_s2",
                    "reference_pitch_acceleration_per_m_rad_m_s2"]
"""results.csv of a full car, a row per point: the seat floor's vertical, the heave and the
pitch acceleration per metre of road amplitude, beside the linear 7-DOF model's."""

CORNER_COLUMNS = ["amplitude_mm", "input", "frequency_Hz", "corner", "stroke_per_m", "tyre_load_per_m_N_m",
                  "reference_stroke_per_m", "reference_tyre_load_per_m_N_m"]
"""corners.csv of a full car: a row per point and corner."""

_SEAT = ("seat_acceleration", "heave_acceleration", "pitch_acceleration")


class FreqWriter(StudyWriter):
    """``results.csv`` a row per finished point; ``summary.json`` and ``freq.png`` at the end.
    A full car's (``full_car``) also ``corners.csv`` a row per point and corner and
    ``freq_corners.png``."""

    OUTPUTS = ("freq.png", "freq_corners.png", CORNER_FILE)
    """Every file of either car beside results.csv and summary.json: a previous run's are removed."""

    def __init__(self, out_dir: Path, full_car: bool = False) -> None:
        super().__init__(out_dir, FULL_CAR_COLUMNS if full_car else COLUMNS, self.OUTPUTS)
        self.corners = corner_writer(self, CORNER_COLUMNS) if full_car else None

    def point(self, p: FreqPoint | FullCarFreqPoint) -> None:
        if not isinstance(p, FullCarFreqPoint):
            self.add(dict(zip(COLUMNS, [1e3 * p.amplitude, p.frequency, p.body_acceleration, p.stroke, p.tyre_load,
                                         *p.reference])))
            return
        key = [1e3 * p.amplitude, p.input]
        self.add(dict(zip(FULL_CAR_COLUMNS, [*key, p.wavelength, p.frequency, *(getattr(p, n) for n in _SEAT),
                                              *(p.reference[n] for n in _SEAT)])))
        self.corners.add([dict(zip(CORNER_COLUMNS, [*key, p.frequency, c, p.stroke[i], p.tyre_load[i],
                                                    p.reference["stroke"][i], p.reference["tyre_load"][i]]))
                          for i, c in enumerate(CORNERS)], None)

    def finish(self, points: list[FreqPoint] | None, settings: dict, interrupted: bool = False,
               error: str | None = None) -> list[Path]:
        summary = {"settings": settings, "points": self.rows}
        figures = [("freq.png", (1, 3), (15, 4.2), lambda axes: plot_freq(points, axes))] if points else []
        files = []
        if self.corners is not None:
            self.corners.close()
            summary["corners"] = self.corners.rows
            files.append(self.corners.path)
            if points:
                figures.append(("freq_corners.png", (2, 4), (16, 6.5), lambda axes: plot_freq_corners(points, axes)))
        return files + super().finish(summary, figures, interrupted, error)
