"""Road study: ISO 8608 classes by speeds; comfort and road holding, PSDs, figures against speed.

The quarter car, or the full car (:class:`qcar.envs.FullCar`) on two-track roads: then the
comfort figures and the acceleration PSD are the driver's seat's, the road-holding figures
and the tyre-load PSDs per corner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
from scipy.signal import welch

from qcar.damper import DamperParameters
from qcar.envs import ISO8608_CLASSES
from qcar.envs.batch import BatchDrive, CarBatch, copies
from qcar.envs.full_car import CORNERS, FullCarParameters
from qcar.envs.full_car_batch import FullCarBatch
from qcar.envs.full_car_simulator import FullCarResult
from qcar.envs.roads import RoadProfile
from qcar.envs.simulator import RunResult
from qcar.envs.two_track import TwoTrackRoad
from qcar.envs.vehicle import VehicleParameters
from qcar.parameter_files import finite_positive

from ._output import StudyWriter
from .bump import (CORNER_FILE, OWN_ROAD, car_figures, comfort_signal, corner_writer, driven_iri, felt_road,
                   is_full_car, make_car, own_road, own_road_time, random_road, road_margin)

__all__ = ["RoadCase", "plot_road_corners", "plot_road_psd", "plot_road_speed", "run_road"]

_SKIP = 2.0  # s left out: the car leaving its static state


@dataclass
class RoadCase:
    """One ISO class at one speed: the ride figures and the PSDs of body acceleration and
    tyre load (one-sided, Welch) [Hz], [(m/s^2)^2/Hz], [N^2/Hz].

    For a full car the figures and the acceleration PSD are the seat surface's (the IRI the
    lane's, each wheel path's in the figures), ``corners`` holds the figures per corner and
    ``tyre_load_psd`` has a row per corner (``(4, n)``, :data:`CORNERS` order).
    """

    road_class: str
    speed: float
    iri: float  # of the driven road [m/km]
    figures: dict
    frequency: np.ndarray = field(repr=False)
    acceleration_psd: np.ndarray = field(repr=False)
    tyre_load_psd: np.ndarray = field(repr=False)
    run: RunResult | FullCarResult | None = field(default=None, repr=False)  # all its time histories
    corners: dict | None = field(default=None, repr=False)

    def _key(self) -> dict:
        return {"road_class": self.road_class, "speed_km_h": round(3.6 * self.speed, 6)}

    def row(self) -> dict:
        f = self.figures
        return {**self._key(), "iri_m_km": self.iri, **{k: v for k, v in f.items() if k != "comfort"},
                "comfort": f["comfort"]}

    def corner_rows(self) -> list[dict]:
        """A full car's rows of corners.csv, one per corner (none for a quarter car)."""
        return [{**self._key(), "corner": c, **f} for c, f in (self.corners or {}).items()]


COLUMNS = ["road_class", "speed_km_h", "iri_m_km", "a_w_m_s2", "vdv_m_s1_75", "mtvv_m_s2", "crest_factor",
           "basic_method_valid",
           "rms_body_acceleration_m_s2", "dlc", "min_tyre_load_N", "lift_off_fraction", "lift_off_count",
           "rms_stroke_m", "mean_stroke_m", "std_stroke_m", "peak_compression_m", "peak_rebound_m", "bump_stop_contacts", "damper_energy_J",
           "damper_mean_power_W", "peak_rebound_force_N", "peak_compression_force_N", "comfort"]

FULL_CAR_COLUMNS = ["road_class", "speed_km_h", "iri_m_km", "iri_left_m_km", "iri_right_m_km", "a_w_m_s2",
                    "vdv_m_s1_75", "mtvv_m_s2", "crest_factor", "basic_method_valid", "a_v_m_s2",
                    "seat_floor_a_w_m_s2", "seat_effective_amplitude_transmissibility", "a_w_x_m_s2", "a_w_y_m_s2",
                    "a_w_pitch_rad_s2", "a_w_roll_rad_s2", "rms_pitch_deg", "peak_pitch_deg", "rms_pitch_rate_deg_s",
                    "rms_roll_deg", "peak_roll_deg", "rms_roll_rate_deg_s", "comfort"]
"""results.csv of a full car, a row per case: the seat's and the body's figures (as
:data:`qcar.studies.ride.FULL_CAR_COLUMNS`)."""

CORNER_COLUMNS = ["road_class", "speed_km_h", "corner", "dlc", "min_tyre_load_N", "lift_off_fraction",
                  "lift_off_count", "rms_stroke_m", "mean_stroke_m", "std_stroke_m", "peak_compression_m",
                  "peak_rebound_m", "bump_stop_contacts", "damper_energy_J", "damper_mean_power_W",
                  "peak_rebound_force_N", "peak_compression_force_N"]
"""corners.csv of a full car: a row per case and corner."""


_DURATION = 20.0  # s per random-road case by default


def _drive(car, felt, speeds: Sequence[float], duration: float) -> list:
    """Runs of ``car`` over ``felt`` at each speed [km/h] for ``duration`` [s], in one batch
    (a car in a batch drives exactly as alone)."""
    if is_full_car(car):
        return FullCarBatch([car] * len(speeds)).run(felt, [s / 3.6 for s in speeds], duration)
    drive = BatchDrive(CarBatch(copies(car, len(speeds))), felt, [s / 3.6 for s in speeds], duration)
    drive.hold(0.0, drive.n_steps)
    return [drive.result(k) for k in range(len(speeds))]


def _case(car, label: str, road, speed_kmh: float, run, duration: float) -> RoadCase:
    """The figures and PSDs of one run over ``road`` (its first 2 s left out)."""
    speed = speed_kmh / 3.6
    keep = run.time >= _SKIP
    f, pa = welch(comfort_signal(run)[keep], fs=1.0 / run.dt, nperseg=min(4096, keep.sum()))
    _, pf = welch(run.tyre_force[..., keep], fs=1.0 / run.dt, nperseg=min(4096, keep.sum()))
    iri = driven_iri(car, road, speed, duration)
    figures, corners = car_figures(car, run, _SKIP)
    if corners is not None:  # each wheel path's IRI beside the lane's
        figures = {**{k: v for k, v in iri.items() if k != "iri_m_km"}, **figures}
    return RoadCase(road_class=label, speed=speed, iri=iri["iri_m_km"], figures=figures,
                    frequency=f, acceleration_psd=pa, tyre_load_psd=pf, run=run, corners=corners)


def run_road(
    vehicle: VehicleParameters | FullCarParameters | None = None,
    damper_params: DamperParameters | None = None,
    *,
    fidelity: str = "dynamic",
    classes: Sequence[str] | None = None,
    speeds: Sequence[float] = (30.0, 60.0, 90.0, 120.0),
    duration: float | None = None,
    seed: int = 0,
    contact_length: float = 0.2,
    road: RoadProfile | TwoTrackRoad | None = None,
    on_case: Callable[[RoadCase], None] | None = None,
) -> list[RoadCase]:
    """Every class (default B, C, D) at every speed [km/h] for ``duration`` [s] (default
    20 s); the same road per class.

    The first 2 s are left out of the figures. ``contact_length`` [m] envelopes the road.
    A :class:`qcar.envs.full_car.FullCarParameters` drives the full car on two-track roads
    at its front track width (the left track the quarter car's road of the same seed).

    ``road``, a road of one's own (a measured profile or an OpenCRG surface,
    :func:`qcar.studies.bump.read_road_file`), is driven at every speed instead of the
    classes: each speed the whole road (or ``duration``, if shorter), which must last more
    than 3 s at it; its cases' class is :data:`qcar.studies.bump.OWN_ROAD`. The car drives
    it as :func:`qcar.studies.bump.own_road` says (a quarter car one track, a full car both).
    """
    if road is not None and classes is not None:
        raise ValueError(f"classes = {classes!r}: give road classes or a road of your own (road=...), not both")
    classes = ("B", "C", "D") if classes is None and road is None else (classes or ())
    for c in classes:
        if str(c).upper() not in ISO8608_CLASSES:
            raise ValueError(f"road class {c!r}: unknown (valid: A-H)")
    for s in speeds:
        finite_positive("speed", s, "km/h")
    if road is None:
        duration = _DURATION if duration is None else duration
    if duration is not None and not (isinstance(duration, (int, float)) and math.isfinite(duration)
                                     and duration > _SKIP + 1.0):
        raise ValueError(f"duration = {duration!r} s must be finite and > {_SKIP + 1.0} s")
    if (not classes and road is None) or not speeds:
        raise ValueError("give at least one road class and one speed")
    car = make_car(vehicle, damper_params, fidelity)
    out = []
    if road is not None:
        driven, _ = own_road(car, road)
        felt = felt_road(driven, contact_length)
        times = [own_road_time(car, driven, s / 3.6, duration, least=_SKIP + 1.0,
                               study=f"the road study (its first {_SKIP:g} s left out)") for s in speeds]
        for speed_kmh, time in zip(speeds, times):  # each speed its own time: a batch of one
            case = _case(car, OWN_ROAD, driven, speed_kmh, _drive(car, felt, [speed_kmh], time)[0], time)
            out.append(case)
            if on_case is not None:
                on_case(case)
    for i, cls in enumerate(classes):
        class_road = random_road(car, str(cls).upper(), max(speeds) / 3.6 * duration + road_margin(car),
                                 seed=seed + i)
        # every speed of a class in one batch (a car in a batch drives exactly as alone)
        runs = _drive(car, felt_road(class_road, contact_length), speeds, duration)
        for speed_kmh, run in zip(speeds, runs):
            case = _case(car, str(cls).upper(), class_road, speed_kmh, run, duration)
            out.append(case)
            if on_case is not None:
                on_case(case)
    return out


def _label(c: RoadCase) -> str:
    """A case in the figures' legends: its class, or a road of one's own."""
    what = f"class {c.road_class}" if c.road_class in ISO8608_CLASSES else c.road_class
    return f"{what}, {3.6 * c.speed:g} km/h"


def plot_road_psd(cases: list[RoadCase], axes=None):
    """PSDs of body acceleration and tyre load, 0.5-30 Hz, per case; for a full car (one
    panel) the seat surface's acceleration (its tyre loads: :func:`plot_road_corners`)."""
    import matplotlib.pyplot as plt

    full = cases[0].corners is not None
    if axes is None:
        _, axes = plt.subplots(1, 1 if full else 2, figsize=(6, 4.2) if full else (12, 4.2))
    axes = np.atleast_1d(axes)
    for c in cases:
        band = (c.frequency >= 0.5) & (c.frequency <= 30.0)
        label = _label(c)
        axes[0].loglog(c.frequency[band], c.acceleration_psd[band], lw=0.9, label=label)
        if not full:
            axes[1].loglog(c.frequency[band], c.tyre_load_psd[band], lw=0.9, label=label)
    if full:
        axes[0].set_ylabel("seat-surface acceleration PSD [(m/s$^2$)$^2$/Hz]")
    else:
        axes[0].set_ylabel("body acceleration PSD [(m/s$^2$)$^2$/Hz]")
        axes[1].set_ylabel("tyre load PSD [N$^2$/Hz]")
    for ax in axes:
        ax.set_xlabel("frequency [Hz]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=6, ncol=2)
    return axes


def plot_road_corners(cases: list[RoadCase], axes=None):
    """A full car's tyre-load PSD, 0.5-30 Hz, a panel per corner (2 x 2), a line per case."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(2, 2, figsize=(12, 7.0), sharex=True, sharey=True)
    panels = np.ravel(axes)
    for c in cases:
        band = (c.frequency >= 0.5) & (c.frequency <= 30.0)
        for i, ax in enumerate(panels):
            ax.loglog(c.frequency[band], c.tyre_load_psd[i][band], lw=0.9, label=_label(c))
    for ax, corner in zip(panels, CORNERS):
        ax.set_title(f"corner {corner}", fontsize=9)
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("tyre load PSD [N$^2$/Hz]")
        ax.grid(True, which="both", alpha=0.3)
    panels[0].legend(fontsize=6, ncol=2)
    return axes


def plot_road_speed(cases: list[RoadCase], axes=None):
    """a_w and DLC against speed, a line per class; for a full car a_w at the seat and the
    DLC of each corner (a line style per corner)."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    full = cases[0].corners is not None
    styles = ("o-", "s--", "^-.", "v:")
    for k, cls in enumerate(sorted({c.road_class for c in cases})):
        mine = sorted((c for c in cases if c.road_class == cls), key=lambda c: c.speed)
        v = [3.6 * c.speed for c in mine]
        what = f"class {cls}" if cls in ISO8608_CLASSES else cls
        axes[0].plot(v, [c.figures["a_w_m_s2"] for c in mine], "o-", label=what)
        if full:
            for style, corner in zip(styles, CORNERS):
                axes[1].plot(v, [c.corners[corner]["dlc"] for c in mine], style, color=f"C{k}", ms=4,
                             label=f"{what}, {corner}")
        else:
            axes[1].plot(v, [c.figures["dlc"] for c in mine], "o-", label=what)
    axes[0].set_ylabel("weighted RMS acceleration at the seat a$_w$ [m/s$^2$]" if full else
                       "weighted RMS acceleration a$_w$ [m/s$^2$]")
    axes[1].set_ylabel("dynamic load coefficient DLC [-]")
    for ax in axes:
        ax.set_xlabel("speed [km/h]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6 if full else 8, ncol=2 if full and ax is axes[1] else 1)
    return axes


class RoadWriter(StudyWriter):
    """``results.csv`` a row per finished case; ``summary.json``, ``road_psd.png`` and
    ``road_speed.png`` at the end. A full car's (``full_car``) also ``corners.csv`` a row per
    case and corner and ``road_corners.png``."""

    OUTPUTS = ("road_psd.png", "road_speed.png", "road_corners.png", CORNER_FILE)
    """Every file of either car beside results.csv and summary.json: a previous run's are removed."""

    def __init__(self, out_dir: Path, histories: bool = False, full_car: bool = False) -> None:
        super().__init__(out_dir, FULL_CAR_COLUMNS if full_car else COLUMNS, self.OUTPUTS, histories)
        self.corners = corner_writer(self, CORNER_COLUMNS) if full_car else None

    def case(self, case: RoadCase) -> None:
        name = (("class", case.road_class) if case.road_class in ISO8608_CLASSES else (case.road_class,)) + (
            3.6 * case.speed, "km_h")
        self.add(case.row(), None if self.corners else case.run, *name)
        if self.corners is not None:
            self.corners.add(case.corner_rows(), case.run, *name)

    def finish(self, cases: list[RoadCase] | None, settings: dict, interrupted: bool = False,
               error: str | None = None) -> list[Path]:
        summary = {"settings": settings, "cases": self.rows}
        files = []
        # a full car's PSD panel is the seat's alone, its tyre loads a panel per corner
        figures = [("road_psd.png", (1, 1), (6, 4.2)) if self.corners else ("road_psd.png", (1, 2), (12, 4.2)),
                   ("road_speed.png", (1, 2), (12, 4.2))]
        draw = [lambda axes: plot_road_psd(cases, axes), lambda axes: plot_road_speed(cases, axes)]
        if self.corners is not None:
            self.corners.close()
            summary["corners"] = self.corners.rows
            files.append(self.corners.path)
            figures.append(("road_corners.png", (2, 2), (12, 7.0)))
            draw.append(lambda axes: plot_road_corners(cases, axes))
        figures = [(*f, d) for f, d in zip(figures, draw)] if cases else []
        return files + super().finish(summary, figures, interrupted, error)
