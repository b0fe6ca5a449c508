"""Ride study: the car with its damper over a speed hump and over ISO 8608 roads B, C, D.

The main job of the tool (``qcar ride``): for each case, a run of the quarter car from
static equilibrium and its comfort (ISO 2631-1) and road-holding figures
(:func:`qcar.envs.metrics.ride_summary`), with the road described by its IRI. The full car
(:class:`qcar.envs.FullCar`) drives the same cases on two-track roads: its comfort figures
are the driver's seat's, its road-holding and working-space figures are per corner
(:func:`qcar.envs.full_car_simulator.full_car_ride_summary`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from qcar.damper import DamperParameters
from qcar.envs import default_event
from qcar.envs.full_car import CORNERS, FullCarParameters
from qcar.envs.full_car_simulator import FullCarResult
from qcar.envs.metrics import weighted
from qcar.envs.roads import RoadProfile
from qcar.envs.simulator import RunResult
from qcar.envs.two_track import TwoTrackRoad
from qcar.envs.vehicle import VehicleParameters
from qcar.parameter_files import finite_positive

from ._output import StudyWriter
from .bump import (CORNER_FILE, OWN_ROAD, car_figures, comfort_signal, corner_writer, driven_iri, felt_road,
                   make_car, own_road, own_road_time, random_road, road_margin, study_event_road)

__all__ = ["DEFAULT_CASES", "DEFAULT_ROAD_SPEEDS", "RideCase", "RideResult", "plot_ride", "plot_ride_corners",
           "run_ride"]

DEFAULT_CASES = (
    ("speed hump", "speed_hump", 30.0),
    ("class B", "B", 100.0),
    ("class C", "C", 80.0),
    ("class D", "D", 50.0),
)
"""(name, road, speed [km/h]): a traffic hump at town speed, and typical speeds on a
motorway-quality (B), an average (C) and a poor (D) road."""

_SKIP = 2.0  # s left out of the random-road figures: the car leaving its static state


@dataclass
class RideCase:
    """One case of the ride study.

    Attributes
    ----------
    name, road : str
        Case label and the road it drove on.
    speed : float
        [m/s].
    iri : float
        International Roughness Index of the driven road [m/km] (a full car's: the lane's,
        the mean of its two wheel paths).
    figures : dict
        :func:`qcar.envs.metrics.ride_summary` of the run (SI units); a full car's seat and
        body figures (each wheel path's IRI first).
    time, body_acceleration, weighted_acceleration, tyre_force : ndarray
        Time histories for the figures [s], [m/s^2], [m/s^2], [N]; a full car's acceleration
        is the seat surface's, its tyre force has a row per corner.
    corners : dict, optional
        A full car's figures per corner, ``{"fl": {...}, ...}`` (SI units).
    """

    name: str
    road: str
    speed: float
    iri: float
    figures: dict
    time: np.ndarray = field(repr=False)
    body_acceleration: np.ndarray = field(repr=False)
    weighted_acceleration: np.ndarray = field(repr=False)
    tyre_force: np.ndarray = field(repr=False)
    run: RunResult | FullCarResult | None = field(default=None, repr=False)  # all its time histories
    corners: dict | None = field(default=None, repr=False)

    def row(self) -> dict:
        """One tidy CSV row: units in the column names."""
        f = self.figures
        return {"case": self.name, "road": self.road, "speed_km_h": round(3.6 * self.speed, 6),
                "iri_m_km": self.iri, **{k: v for k, v in f.items() if k != "comfort"}, "comfort": f["comfort"]}

    def corner_rows(self) -> list[dict]:
        """A full car's rows of corners.csv, one per corner (none for a quarter car)."""
        return [{"case": self.name, "corner": c, **f} for c, f in (self.corners or {}).items()]


@dataclass
class RideResult:
    """Result of :func:`run_ride`: the cases in order and the settings."""

    cases: list[RideCase]
    settings: dict

    def summary(self) -> dict:
        out = {"settings": self.settings, "cases": [c.row() for c in self.cases]}
        if any(c.corners is not None for c in self.cases):
            out["corners"] = [r for c in self.cases for r in c.corner_rows()]
        return out


def _road_for(car, kind: str, speed: float, duration: float, seed: int):
    length = speed * duration + road_margin(car)
    if kind in "ABCDEFGH" and len(kind) == 1:
        return random_road(car, kind, length, seed)
    # an event across the lane: both tracks of a full car
    return study_event_road(car, 10.0, default_event(kind), max(length, 20.0))


DEFAULT_ROAD_SPEEDS = (50.0, 80.0, 100.0)
"""Speeds [km/h] a road of one's own is rated at by default: those of the default cases on
the poor (D), average (C) and motorway-quality (B) roads."""

_DURATION = 20.0  # s per random-road case by default
_LEAST_OWN = 1.0  # s a road of one's own must last at least: the MTVV's running RMS spans 1 s


def _case(car, name: str, road, felt, speed: float, duration: float, skip: float) -> RideCase:
    """One case: the car's run over ``felt`` (``road`` as the tyres feel it) at ``speed``
    [m/s] for ``duration`` [s], its figures without the first ``skip`` [s]."""
    run = car.run(felt, speed, duration)
    figures, corners = car_figures(car, run, skip)
    iri = driven_iri(car, road, speed, duration)
    if corners is not None:  # each wheel path's IRI beside the lane's
        figures = {**{k: v for k, v in iri.items() if k != "iri_m_km"}, **figures}
    signal = comfort_signal(run)
    return RideCase(name=name, road=road.name, speed=speed, iri=iri["iri_m_km"], figures=figures,
                    time=run.time, body_acceleration=signal, weighted_acceleration=weighted(signal, run.dt),
                    tyre_force=run.tyre_force, run=run, corners=corners)


def run_ride(
    vehicle: VehicleParameters | FullCarParameters | None = None,
    damper_params: DamperParameters | None = None,
    *,
    fidelity: str = "dynamic",
    cases: Sequence[tuple[str, str, float]] = DEFAULT_CASES,
    duration: float | None = None,
    seed: int = 0,
    contact_length: float = 0.2,
    road: RoadProfile | TwoTrackRoad | None = None,
    speeds: Sequence[float] | None = None,
    on_case: Callable[[RideCase], None] | None = None,
) -> RideResult:
    """Run the ride cases, or rate a road of one's own at a few speeds.

    Parameters
    ----------
    vehicle : VehicleParameters or FullCarParameters, optional
        Defaults to the ``passenger_car`` vehicle. A full car drives two-track roads: the
        events across the lane (on both tracks), the ISO 8608 roads at its front track width
        with the left track the quarter car's road of the same seed (up to a wheelbase of 9 m:
        a longer car needs a longer road); its rear wheels start
        where the quarter car's wheel does, its front axle a wheelbase ahead.
    damper_params : DamperParameters, optional
        Hydraulic damper (default ``passenger_car``); ignored for ``fidelity="linear"``,
        which uses 1500 / 600 N s/m.
    fidelity : {"dynamic", "quasi-static", "linear"}
    cases : sequence of (name, road, speed in km/h)
        ``road`` an ISO 8608 class letter or an event kind of :data:`qcar.envs.roads.EVENTS`.
    duration : float, optional
        Seconds per random-road case, 20 s by default (event cases run 4 s past the event)
        [s]. With ``road``, the longest a case drives it (default: all of it).
    seed : int
        Road seed (each case adds its index).
    contact_length : float
        Tyre enveloping: the road is averaged over this length [m] (0: point contact). The
        IRI is computed on the road itself.
    road : RoadProfile or TwoTrackRoad, optional
        A road of one's own (a measured profile or an OpenCRG surface,
        :func:`qcar.studies.bump.read_road_file`) instead of ``cases``: a case per speed of
        ``speeds``, named :data:`qcar.studies.bump.OWN_ROAD`, each driving the whole road
        (or ``duration``) from static equilibrium at its start, its figures over all of it
        (none of it left out: a measured road is a particular road). The car drives it as
        :func:`qcar.studies.bump.own_road` says: a quarter car one track (a two-track
        road's left), a full car both (a one-track road under both wheel tracks), its rear
        wheels from the road's start and its front axle a wheelbase in.
    speeds : sequence of float, optional
        [km/h] for ``road``; default :data:`DEFAULT_ROAD_SPEEDS`.
    on_case : callable, optional
        Called with each finished case (to write results as they come).
    """
    if road is None:
        if speeds is not None:
            raise ValueError(f"speeds = {speeds!r}: speeds are for a road of your own (road=...); the cases have "
                             "their own")
        duration = _DURATION if duration is None else duration
        if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > _SKIP + 1.0):
            raise ValueError(f"duration = {duration!r} s must be finite and > {_SKIP + 1.0} s")
    else:
        if cases is not DEFAULT_CASES:
            raise ValueError("give cases or a road of your own (road=...), not both")
        speeds = tuple(DEFAULT_ROAD_SPEEDS if speeds is None else speeds)
        if not speeds:
            raise ValueError("give at least one speed for the road")
        for s in speeds:
            finite_positive("speed", s, "km/h")
        if duration is not None:
            finite_positive("duration", duration, "s")
    if not (isinstance(contact_length, (int, float)) and math.isfinite(contact_length) and contact_length >= 0.0):
        raise ValueError(f"contact_length = {contact_length!r} m must be finite and >= 0")
    car = make_car(vehicle, damper_params, fidelity)
    vehicle = car.vehicle
    out = []
    if road is not None:
        driven, tracks = own_road(car, road)
        felt = felt_road(driven, contact_length)
        for speed_kmh in speeds:
            speed = speed_kmh / 3.6
            time = own_road_time(car, driven, speed, duration, least=_LEAST_OWN, study="a ride case")
            case = _case(car, OWN_ROAD, driven, felt, speed, time, 0.0)
            out.append(case)
            if on_case is not None:
                on_case(case)
    for i, (name, kind, speed_kmh) in enumerate(cases if road is None else ()):
        finite_positive(f"case {name!r}: speed", speed_kmh, "km/h")
        speed = speed_kmh / 3.6
        random = len(kind) == 1 and kind in "ABCDEFGH"
        length_time = duration if random else (10.0 + 20.0) / speed + 4.0
        case_road = _road_for(car, kind, speed, length_time, seed + i)
        case = _case(car, name, case_road, felt_road(case_road, contact_length), speed, length_time,
                     _SKIP if random else 0.0)
        out.append(case)
        if on_case is not None:
            on_case(case)
    damper = damper_params.name if (damper_params is not None and fidelity != "linear") else (
        "linear 1500/600 N s/m" if fidelity == "linear" else "passenger_car")
    settings = {"vehicle": vehicle.name, "damper": damper, "fidelity": fidelity, "duration_s": duration,
                "seed": seed, "contact_length_m": contact_length}
    if road is None:
        settings["cases"] = [{"name": n, "road": k, "speed_km_h": v} for n, k, v in cases]
    else:
        settings.update({"road": driven.name, "road_tracks": tracks, "speeds_km_h": list(speeds),
                         "cases": [{"name": OWN_ROAD, "road": driven.name, "speed_km_h": v} for v in speeds]})
    return RideResult(cases=out, settings=settings)


def plot_ride(result: RideResult, axes=None):
    """Three panels: body acceleration over the first event case, a_w and DLC per case; for a
    full car the seat surface's acceleration, a_w beside the vibration total value a_v, and
    the DLC of each corner."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    full = result.cases[0].corners is not None
    event = next((c for c in result.cases if not c.name.startswith("class")), result.cases[0])
    axes[0].plot(event.time, event.body_acceleration, lw=0.9,
                 label="seat-surface acceleration" if full else "body acceleration")
    axes[0].plot(event.time, event.weighted_acceleration, lw=0.9, label="Wk-weighted")
    axes[0].set_xlabel("time [s]")
    axes[0].set_ylabel("acceleration [m/s$^2$]")
    axes[0].set_title(f"{event.name} at {3.6 * event.speed:g} km/h", fontsize=9)
    axes[0].legend(fontsize=8)
    labels = [f"{c.name}\n{3.6 * c.speed:g} km/h" for c in result.cases]
    x = np.arange(len(result.cases))
    if full:
        axes[1].bar(x - 0.2, [c.figures["a_w_m_s2"] for c in result.cases], 0.4, color="C0",
                    label="a$_w$ (seat, vertical)")
        axes[1].bar(x + 0.2, [c.figures["a_v_m_s2"] for c in result.cases], 0.4, color="C2",
                    label="a$_v$ (x, y, z, pitch, roll)")
        axes[1].legend(fontsize=7)
        width = 0.8 / len(CORNERS)
        for k, corner in enumerate(CORNERS):
            axes[2].bar(x + (k - 1.5) * width, [c.corners[corner]["dlc"] for c in result.cases], width,
                        color=f"C{k + 1}", label=corner)
        axes[2].legend(fontsize=7, ncol=4)
    else:
        axes[1].bar(x, [c.figures["a_w_m_s2"] for c in result.cases], color="C0")
        axes[2].bar(x, [c.figures["dlc"] for c in result.cases], color="C1")
    axes[1].set_ylabel("weighted RMS acceleration a$_w$ [m/s$^2$]")
    for limit in (0.315, 0.63, 1.0):
        axes[1].axhline(limit, color="0.6", lw=0.6, ls=":")
    axes[2].set_ylabel("dynamic load coefficient DLC [-]")
    for ax in axes[1:]:
        ax.set_xticks(x, labels, fontsize=8)
    axes[1].set_title("comfort at the seat (dotted: ISO 2631-1 Annex C bands)" if full else
                      "comfort (dotted: ISO 2631-1 Annex C bands)", fontsize=9)
    axes[2].set_title("road holding per corner" if full else "road holding", fontsize=9)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return axes


def plot_ride_corners(result: RideResult, axes=None):
    """A full car over the first event case, a column per corner: stroke (top) and tyre load
    (bottom) against time."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(2, 4, figsize=(16, 6.0), sharex=True)
    event = next((c for c in result.cases if not c.name.startswith("class")), result.cases[0])
    run = event.run
    for i, corner in enumerate(CORNERS):
        axes[0][i].plot(run.time, 1e3 * run.stroke[i], lw=0.9, color="C0")
        axes[0][i].set_title(f"{corner}: {event.name} at {3.6 * event.speed:g} km/h", fontsize=9)
        axes[1][i].plot(run.time, 1e-3 * run.tyre_force[i], lw=0.9, color="C1")
        axes[1][i].axhline(1e-3 * run.static_tyre_force[i], color="0.5", lw=0.7, ls="--")
        axes[1][i].set_xlabel("time [s]")
    axes[0][0].set_ylabel("stroke, extension positive [mm]")
    axes[1][0].set_ylabel("tyre load (dashed: static) [kN]")
    for ax in np.ravel(axes):
        ax.grid(True, alpha=0.3)
    return axes


COLUMNS = ["case", "road", "speed_km_h", "iri_m_km", "a_w_m_s2", "vdv_m_s1_75", "mtvv_m_s2", "crest_factor",
           "basic_method_valid",
           "rms_body_acceleration_m_s2", "dlc", "min_tyre_load_N", "lift_off_fraction", "lift_off_count",
           "rms_stroke_m", "mean_stroke_m", "std_stroke_m", "peak_compression_m", "peak_rebound_m", "bump_stop_contacts", "damper_energy_J",
           "damper_mean_power_W", "peak_rebound_force_N", "peak_compression_force_N", "comfort"]

FULL_CAR_COLUMNS = ["case", "road", "speed_km_h", "iri_m_km", "iri_left_m_km", "iri_right_m_km", "a_w_m_s2",
                    "vdv_m_s1_75", "mtvv_m_s2", "crest_factor", "basic_method_valid", "a_v_m_s2",
                    "seat_floor_a_w_m_s2", "seat_effective_amplitude_transmissibility", "a_w_x_m_s2", "a_w_y_m_s2",
                    "a_w_pitch_rad_s2", "a_w_roll_rad_s2", "rms_pitch_deg", "peak_pitch_deg", "rms_pitch_rate_deg_s",
                    "rms_roll_deg", "peak_roll_deg", "rms_roll_rate_deg_s", "comfort"]
"""results.csv of a full car, a row per case: at the seat surface (a_w, VDV, MTVV, crest
factor: Wk), the vibration total value a_v, the floor's a_w and SEAT, each axis' a_w (x, y in
m/s^2, pitch and roll in rad/s^2) and the body's pitch and roll."""

CORNER_COLUMNS = ["case", "corner", "dlc", "min_tyre_load_N", "lift_off_fraction", "lift_off_count", "rms_stroke_m",
                  "mean_stroke_m", "std_stroke_m", "peak_compression_m", "peak_rebound_m", "bump_stop_contacts",
                  "damper_energy_J", "damper_mean_power_W", "peak_rebound_force_N", "peak_compression_force_N"]
"""corners.csv of a full car: a row per case and corner."""


class RideWriter(StudyWriter):
    """``results.csv`` a row per finished case; ``summary.json`` and ``ride.png`` at the end.
    A full car's (``full_car``) also ``corners.csv`` a row per case and corner and
    ``ride_corners.png``."""

    OUTPUTS = ("ride.png", "ride_corners.png", CORNER_FILE)
    """Every file of either car beside results.csv and summary.json: a previous run's are removed."""

    def __init__(self, out_dir: Path, histories: bool = False, full_car: bool = False) -> None:
        super().__init__(out_dir, FULL_CAR_COLUMNS if full_car else COLUMNS, self.OUTPUTS, histories)
        self.corners = corner_writer(self, CORNER_COLUMNS) if full_car else None

    def case(self, case: RideCase) -> None:
        name = (case.name, 3.6 * case.speed, "km_h")
        self.add(case.row(), None if self.corners else case.run, *name)
        if self.corners is not None:
            self.corners.add(case.corner_rows(), case.run, *name)

    def finish(self, result: RideResult | None, interrupted: bool = False, error: str | None = None) -> list[Path]:
        summary = result.summary() if result is not None else {"cases": self.rows}
        figures = [("ride.png", (1, 3), (15, 4.2), lambda axes: plot_ride(result, axes))] if result else []
        files = []
        if self.corners is not None:
            self.corners.close()
            summary.setdefault("corners", self.corners.rows)
            files.append(self.corners.path)
            if result:
                figures.append(("ride_corners.png", (2, 4), (16, 6.0), lambda axes: plot_ride_corners(result, axes)))
        return files + super().finish(summary, figures, interrupted, error)
