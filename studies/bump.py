"""Bump study: chosen road events at chosen speeds; time histories and event figures.

The quarter car or the full car (:class:`qcar.envs.FullCar`): what the studies share to take
either, by the vehicle's type (the car, its roads, its figures, the per-corner files), is here
beside :func:`make_car`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from qcar.damper import DamperParameters, make_damper
from qcar.envs import EVENTS, QuarterCar, default_event, envelope, event_road, iso8608_road, vehicle_preset
from qcar.envs.full_car import CORNERS, FullCarParameters
from qcar.envs.full_car_simulator import FullCar, FullCarResult, full_car_ride_summary
from qcar.envs.metrics import (event_metrics, international_roughness_index, lift_off, ride_summary, vdv, weighted,
                               working_space)
from qcar.envs.roads import RoadProfile, read_profile_columns
from qcar.envs.seat import seat_response
from qcar.envs.simulator import RunResult
from qcar.envs.two_track import (TRACKS, TwoTrackRoad, envelope_two_track, event_two_track, iso8608_two_track,
                                 load_two_track_csv)
from qcar.envs.vehicle import VehicleParameters
from qcar.parameter_files import finite_positive

from ._output import CsvAppender, StudyWriter, history_name, write_columns, write_history

__all__ = ["BumpCase", "CORNER_FILE", "CornerWriter", "OWN_ROAD", "car_figures", "comfort_signal", "corner_writer",
           "driven_iri", "felt_road", "is_full_car", "make_car", "own_road", "own_road_time", "plot_bump",
           "plot_bump_corners", "random_road", "read_road_file", "road_margin", "run_bump", "split_corners",
           "study_event_road"]

_LEAD = 5.0  # m of flat road before the event
_AFTER = 3.0  # s of running after the event
MIN_EVENT_LENGTH, MAX_EVENT_LENGTH = 0.02, 20.0
"""Event lengths the bump study takes [m]: its road is sampled every 5 mm, so a shorter event is
not resolved; a longer one is a stretch of road, no event (speed humps and tables are at most
about 10 m)."""


def make_car(vehicle: VehicleParameters | FullCarParameters | None, damper_params: DamperParameters | None,
             fidelity: str, linear: tuple[float, float] = (1500.0, 600.0),
             soft_ratio: float = 1.0) -> QuarterCar | FullCar:
    """The car of a study: the vehicle with a damper of the given fidelity (the linear one with
    the rebound and compression coefficients ``linear`` [N s/m] and, semi-active, the
    ``soft_ratio`` of its softest command).

    A :class:`qcar.envs.full_car.FullCarParameters` gives the full car, a copy of the damper
    at each corner; anything else the quarter car (None: the ``passenger_car`` preset).
    """
    if fidelity == "linear":
        damper = make_damper("linear", rebound_coefficient=linear[0], compression_coefficient=linear[1],
                             soft_ratio=soft_ratio)
    else:
        damper = make_damper(fidelity, damper_params)
    if isinstance(vehicle, FullCarParameters):
        return FullCar(vehicle, damper)
    return QuarterCar(vehicle_preset() if vehicle is None else vehicle, damper)


# ---- the full car in the studies -------------------------------------------------------
# A full car's front axle starts a wheelbase into the road (FullCar.run's default), so its rear
# wheels drive the road exactly where the quarter car's wheel does, and its left rear wheel
# meets the quarter car's road: the same road, seed and event positions serve both.

CORNER_FILE = "corners.csv"
"""The full car's per-corner table beside ``results.csv``: a row per case and corner."""

_FIGURE_NAMES = {"a_w_x": "a_w_x_m_s2", "a_w_y": "a_w_y_m_s2", "a_w_pitch": "a_w_pitch_rad_s2",
                 "a_w_roll": "a_w_roll_rad_s2"}
# full_car_ride_summary's per-axis a_w under names with their units (the tidy columns)


def is_full_car(car) -> bool:
    """Whether a study's car (or vehicle parameters) is the full car."""
    return isinstance(car, (FullCar, FullCarParameters))


def road_margin(car) -> float:
    """Road the studies add beyond the distance a run covers [m]: 10 m, or for a full car at
    least its wheelbase and 1 m more (its front axle starts a wheelbase ahead)."""
    return max(10.0, car.vehicle.geometry.wheelbase + 1.0) if is_full_car(car) else 10.0


def random_road(car, road_class: str, length: float, seed: int):
    """An ISO 8608 road of ``length`` [m]: one profile, or for a full car two tracks at its
    front track width whose left track is that profile (the same seed)."""
    if is_full_car(car):
        return iso8608_two_track(road_class, length, car.vehicle.geometry.front_track, seed=seed)
    return iso8608_road(road_class, length, seed=seed)


def study_event_road(car, position: float, event, length: float, track: str = "both"):
    """A flat road of ``length`` [m] with ``event`` at ``position`` [m]; for a full car on
    ``track`` (:data:`qcar.envs.two_track.TRACKS`: a hump across the lane on both, a pothole
    under the left or the right wheels)."""
    if is_full_car(car):
        return event_two_track([(position, event, track)], length)
    return event_road([(position, event)], length)


def felt_road(road, contact_length: float):
    """The road as the tyres feel it: enveloped over ``contact_length`` [m], each track of a
    two-track road on its own; unchanged for 0 (a point contact)."""
    if contact_length <= 0.0:
        return road
    if isinstance(road, TwoTrackRoad):
        return envelope_two_track(road, contact_length)
    return envelope(road, contact_length)


def driven_iri(car, road, speed: float, duration: float) -> dict:
    """IRI of the road the car drove [m/km]: the profile under the quarter car's wheel over
    ``speed * duration``; for a full car (all four wheels: a wheelbase more) the lane's, the
    mean of its two wheel paths (as road surveys report it), and each path's."""
    if not is_full_car(car):
        driven = road.distance <= speed * duration
        return {"iri_m_km": international_roughness_index(road.distance[driven], road.height[driven])}
    driven = road.distance <= car.vehicle.geometry.wheelbase + speed * duration
    left, right = (international_roughness_index(track.distance[driven], track.height[driven])
                   for track in (road.left, road.right))
    return {"iri_m_km": 0.5 * (left + right), "iri_left_m_km": left, "iri_right_m_km": right}


# ---- a road of one's own: a measured profile or an OpenCRG surface ------------------------

OWN_ROAD = "road"
"""The label of a road of one's own in the studies' tables (ride's case, road's class, bump's
event); the road's own name is in the settings."""


def _first_row_width(path: Path) -> int | None:
    """Cells in the first non-blank row of a CSV (trailing empty cells left out), to choose
    its reader; None when it cannot be read (the reader then says why)."""
    import csv

    try:
        with open(path, newline="", encoding="utf-8") as fh:
            for row in csv.reader(fh):
                while row and not row[-1].strip():
                    row = row[:-1]
                if row:
                    return len(row)
    except (OSError, UnicodeDecodeError, csv.Error):
        pass
    return None


def read_road_file(path: str | Path, vehicle=None, *, dx: float | None = None) -> RoadProfile | TwoTrackRoad:
    """A measured road for a study's car, from a file.

    A ``.crg`` file (OpenCRG, :func:`qcar.envs.crg.load_crg`, the ``crg`` extra): its centre
    line for a quarter car, for a full car the wheel tracks at half its front track width
    left and right of the reference line. Any other file is a CSV with a header row allowed:
    two columns, distance and height [m], are one track; three, distance, left and right
    height [m], two tracks (:func:`qcar.envs.two_track.load_two_track_csv`). A row with
    another count of columns is refused naming the file and its line.

    Parameters
    ----------
    path : str or Path
    vehicle : VehicleParameters or FullCarParameters or a car, optional
        What drives the road: a full car takes a CRG's two tracks.
    dx : float, optional
        Sample spacing [m]; default the file's own (a CRG's u increment, a CSV's median
        spacing).

    Raises
    ------
    ValueError
        Naming the file and what is wrong with it.
    """
    path = Path(path)
    if path.suffix.lower() == ".crg":
        from qcar.envs.crg import load_crg

        width = vehicle.vehicle.geometry.front_track if isinstance(vehicle, FullCar) else (
            vehicle.geometry.front_track if isinstance(vehicle, FullCarParameters) else None)
        return load_crg(path, track_width=width, dx=dx)
    columns = _first_row_width(path)
    if columns == 3:
        return load_two_track_csv(path, dx=dx)
    if columns is not None and columns > 3:
        raise ValueError(f"{path}: {columns} columns in its first row; a road file has two (distance m, height m: "
                         "one track) or three (distance m, left height m, right height m: two tracks), or is an "
                         "OpenCRG .crg file")
    x, (height,) = read_profile_columns(path, ("height",), "road profile", dx=dx)
    return RoadProfile(distance=x, height=height, name=path.name)


def _from_zero(road):
    """``road`` with its distances counted from its first sample (the studies' roads start at 0)."""
    if isinstance(road, TwoTrackRoad):
        if road.distance[0] == 0.0:
            return road
        return TwoTrackRoad(_from_zero(road.left), _from_zero(road.right), name=road.name)
    if road.distance[0] == 0.0:
        return road
    return RoadProfile(distance=road.distance - road.distance[0], height=road.height, name=road.name)


def own_road(car, road) -> tuple[RoadProfile | TwoTrackRoad, str]:
    """A road of one's own as ``car`` drives it, its distances from 0, and what of it the car
    drives (a sentence for the reports).

    A quarter car drives a one-track road, or the left track of a two-track road (as the
    random roads' left track is the quarter car's road); a full car drives a two-track road
    with its left wheels on the left track, or a one-track road under both its wheel tracks
    (then the road gives no roll input).
    """
    full = is_full_car(car)
    if isinstance(road, TwoTrackRoad):
        if full:
            return _from_zero(road), "the full car's left wheels drive its left track, the right wheels its right"
        return _from_zero(road.left), "the quarter car drives its left track (of two)"
    if not isinstance(road, RoadProfile):
        raise TypeError(f"road must be a RoadProfile or a TwoTrackRoad, got {type(road).__name__}")
    if full:
        return (_from_zero(TwoTrackRoad(road, road, name=road.name)),
                "one track: the full car's left and right wheels both drive it, so the road gives no roll input")
    return _from_zero(road), "the quarter car drives it"


def own_road_time(car, road, speed: float, duration: float | None = None, *, least: float = 0.0,
                  study: str = "a run") -> float:
    """How long [s] a run at ``speed`` [m/s] drives a road of one's own: to its end (a full
    car's front axle, which starts a wheelbase in; two physics steps short of it), or
    ``duration`` [s] if that is shorter. Refused when it is not over ``least`` [s].

    ``car`` is the car or its vehicle parameters (its physics step is theirs)."""
    vehicle = car.vehicle if isinstance(car, (QuarterCar, FullCar)) else car
    ahead = vehicle.geometry.wheelbase if is_full_car(car) else 0.0
    whole = (road.length - ahead) / speed - 2.0 * vehicle.simulation.timestep
    time = whole if duration is None else min(duration, whole)
    if not time > least and duration is not None and duration < whole:
        raise ValueError(f"duration = {duration:g} s: {study} needs more than {least:g} s")
    if not time > least:
        start = f" from the front axle's start a wheelbase ({ahead:g} m) in" if ahead else ""
        raise ValueError(f"road '{road.name}': {road.length:g} m at {3.6 * speed:g} km/h{start} lasts "
                         f"{max(whole, 0.0):.3g} s; {study} needs more than {least:g} s (a longer road or a lower "
                         "speed)")
    return time


def comfort_signal(run) -> np.ndarray:
    """The vertical acceleration the comfort figures weigh [m/s^2]: the quarter car's body;
    the full car's seat surface (the floor at the driver's seat through the cushion and
    occupant of :class:`qcar.envs.seat.SeatParameters`, as :func:`full_car_ride_summary`)."""
    if isinstance(run, FullCarResult):
        return seat_response(run.seat_floor_acceleration()["z"], run.dt)
    return run.body_acceleration


def split_corners(figures: dict) -> tuple[dict, dict]:
    """A full-car summary (:func:`qcar.envs.full_car_simulator.full_car_ride_summary`) as its
    seat and body figures (per-axis a_w named with units) and ``{corner: figures}``; the
    summary's worst-corner figures are left out (each corner's are there)."""
    body, corners = {}, {c: {} for c in CORNERS}
    for key, value in figures.items():
        corner = key.rsplit("_", 1)[-1]
        if corner in corners:
            corners[corner][key[: -len(corner) - 1]] = value
        else:
            body[_FIGURE_NAMES.get(key, key)] = value
    return {k: v for k, v in body.items() if k not in corners[CORNERS[0]]}, corners


def car_figures(car, run, skip: float = 0.0) -> tuple[dict, dict | None]:
    """The ride figures of a run (SI): :func:`qcar.envs.metrics.ride_summary` and None for the
    quarter car; for the full car the seat and body figures and those per corner
    (:func:`split_corners`)."""
    if is_full_car(car):
        return split_corners(full_car_ride_summary(run, car.vehicle, skip=skip))
    return ride_summary(run, car.vehicle, skip=skip), None


def _write_body_history(run: FullCarResult, path: Path) -> Path:
    """The body's and the seat's time histories of a full-car run as a tidy CSV (SI units),
    through a temporary file as :func:`qcar.studies._output.write_history`."""
    floor = run.seat_floor_acceleration()
    columns = {"time_s": run.time, "heave_m": run.heave, "pitch_rad": run.pitch, "roll_rad": run.roll,
               "heave_velocity_m_s": run.heave_velocity, "pitch_rate_rad_s": run.pitch_rate,
               "roll_rate_rad_s": run.roll_rate, "heave_acceleration_m_s2": run.heave_acceleration,
               "pitch_acceleration_rad_s2": run.pitch_acceleration, "roll_acceleration_rad_s2": run.roll_acceleration,
               "seat_floor_x_acceleration_m_s2": floor["x"], "seat_floor_y_acceleration_m_s2": floor["y"],
               "seat_floor_z_acceleration_m_s2": floor["z"], "seat_surface_acceleration_m_s2": comfort_signal(run)}
    return write_columns(path, columns)


class CornerWriter:
    """The per-corner files of a full-car study beside its :class:`StudyWriter`'s:
    ``corners.csv`` a row per case and corner, written as each case finishes, and with
    ``--histories`` each case's time histories per corner (``<case>_fl.csv`` ..., the
    quarter car's columns) and of the body and seat (``<case>_body.csv``)."""

    def __init__(self, writer: StudyWriter, columns: list[str]) -> None:
        self.columns = list(columns)
        self.rows: list[dict] = []
        self.histories = writer.histories
        self._csv = CsvAppender(writer.out_dir / CORNER_FILE, self.columns)

    @property
    def path(self) -> Path:
        return self._csv.path

    def add(self, rows: list[dict], run: FullCarResult | None, *name_parts) -> None:
        """Record one case's corner rows, and its histories when they are asked for."""
        self.rows.extend(rows)
        self._csv.rows([[row[c] for c in self.columns] for row in rows])
        if self.histories is not None and run is not None:
            for corner in CORNERS:
                write_history(run.corner(corner), self.histories / history_name(*name_parts, corner))
            _write_body_history(run, self.histories / history_name(*name_parts, "body"))

    def close(self) -> None:
        self._csv.close()


def corner_writer(writer: StudyWriter, columns: list[str]) -> CornerWriter:
    """A :class:`CornerWriter` beside ``writer``; should it fail, the folder's lock that
    ``writer`` took is released before the error goes on."""
    try:
        return CornerWriter(writer, columns)
    except BaseException:
        writer._lock.release()
        raise


@dataclass
class BumpCase:
    """One event at one speed: its figures and time histories (SI units).

    For a full car ``track`` is where the event lay, ``figures`` are the seat's and the body's
    (``body_acceleration`` is the seat surface's), ``corners`` the figures per corner and
    ``tyre_force``, ``stroke`` have a row per corner (``(4, n)``, :data:`CORNERS` order).
    """

    event: str
    height: float
    length: float
    speed: float
    figures: dict
    time: np.ndarray = field(repr=False)
    body_acceleration: np.ndarray = field(repr=False)
    tyre_force: np.ndarray = field(repr=False)
    stroke: np.ndarray = field(repr=False)
    run: RunResult | FullCarResult | None = field(default=None, repr=False)  # all its time histories
    track: str | None = None
    corners: dict | None = field(default=None, repr=False)

    def _key(self) -> dict:
        return {"event": self.event, **({} if self.track is None else {"track": self.track}),
                "height_mm": 1e3 * self.height, "length_m": self.length, "speed_km_h": round(3.6 * self.speed, 6)}

    def row(self) -> dict:
        """The case's row of results.csv and summary.json; a settling time that never came
        within the run (``inf``) is ``None``: an empty cell, ``null`` in JSON ("did not settle")."""
        row = {**self._key(), **self.figures}
        if not np.isfinite(row.get("settling_time_s", 0.0)):
            row["settling_time_s"] = None
        return row

    def corner_rows(self) -> list[dict]:
        """A full car's rows of corners.csv, one per corner (none for a quarter car)."""
        return [{**self._key(), "corner": c, **f} for c, f in (self.corners or {}).items()]


COLUMNS = ["event", "height_mm", "length_m", "speed_km_h", "iri_m_km", "peak_acceleration_m_s2",
           "peak_to_peak_acceleration_m_s2", "settling_time_s", "vdv_m_s1_75", "min_tyre_load_N",
           "lift_off_fraction", "lift_off_count", "peak_compression_m", "peak_rebound_m", "bump_stop_contacts",
           "peak_rebound_force_N", "peak_compression_force_N"]

FULL_CAR_COLUMNS = ["event", "track", "height_mm", "length_m", "speed_km_h", "iri_m_km", "iri_left_m_km",
                    "iri_right_m_km", "peak_acceleration_m_s2", "peak_to_peak_acceleration_m_s2", "settling_time_s",
                    "vdv_m_s1_75", "peak_pitch_deg", "peak_roll_deg", "peak_pitch_rate_deg_s",
                    "peak_roll_rate_deg_s"]
"""results.csv of a full car: the seat surface's acceleration figures (peak, peak to peak,
settling, VDV) and the body's peak pitch and roll, a row per case."""

CORNER_COLUMNS = ["event", "track", "height_mm", "length_m", "speed_km_h", "corner", "peak_tyre_load_N",
                  "min_tyre_load_N", "lift_off_fraction", "lift_off_count", "peak_compression_m", "peak_rebound_m",
                  "bump_stop_contacts", "peak_rebound_force_N", "peak_compression_force_N"]
"""corners.csv of a full car: a row per case and corner."""

_CORNER_FIGURES = CORNER_COLUMNS[CORNER_COLUMNS.index("min_tyre_load_N"):]


def _full_car_event_figures(car: FullCar, run: FullCarResult, figures: dict) -> dict:
    """Add a full car's seat VDV and peak pitch and roll to ``figures``; its figures per corner."""
    body, corners = car_figures(car, run)
    figures["vdv_m_s1_75"] = body["vdv_m_s1_75"]
    for name in ("pitch", "roll"):
        figures[f"peak_{name}_deg"] = body[f"peak_{name}_deg"]
    for name, rate in (("pitch", run.pitch_rate), ("roll", run.roll_rate)):
        figures[f"peak_{name}_rate_deg_s"] = math.degrees(float(np.abs(rate).max()))
    return {c: {"peak_tyre_load_N": float(run.tyre_force[i].max()), **{k: corners[c][k] for k in _CORNER_FIGURES}}
            for i, c in enumerate(CORNERS)}


DEFAULT_EVENTS = ("speed_hump", "half_sine", "pothole")
"""The events :func:`run_bump` drives by default."""


def _height_range(road) -> float:
    """Highest minus lowest height of a road [m]; of a two-track road, its larger track's."""
    tracks = (road.left, road.right) if isinstance(road, TwoTrackRoad) else (road,)
    return max(float(np.ptp(t.height)) for t in tracks)


def _as_event_road(road, lead: float, after: float):
    """A road of one's own as the bump study's event road: flat at its first height for
    ``lead`` [m] before it and at its last height for ``after`` [m] after it (both rounded up
    to whole samples of its spacing), each track on its own; and where it starts [m]."""
    count = road.distance.size
    dx = road.length / (count - 1)
    before, behind = (int(math.ceil(d / dx - 1e-9)) for d in (lead, after))
    distance = dx * np.arange(before + count + behind)

    def pad(track: RoadProfile) -> RoadProfile:
        return RoadProfile(distance=distance, height=np.pad(track.height, (before, behind), mode="edge"),
                           name=track.name)

    if isinstance(road, TwoTrackRoad):
        return TwoTrackRoad(pad(road.left), pad(road.right), name=road.name), before * dx
    return pad(road), before * dx


def run_bump(
    vehicle: VehicleParameters | FullCarParameters | None = None,
    damper_params: DamperParameters | None = None,
    *,
    fidelity: str = "dynamic",
    events: Sequence[str] | None = None,
    speeds: Sequence[float] = (20.0, 40.0),
    height: float | None = None,
    length: float | None = None,
    contact_length: float = 0.2,
    track: str | None = None,
    road: RoadProfile | TwoTrackRoad | None = None,
    on_case: Callable[[BumpCase], None] | None = None,
) -> list[BumpCase]:
    """Drive over each event at each speed [km/h] on a flat road; event figures per case.

    ``events`` are kinds of :data:`qcar.envs.roads.EVENTS` (default :data:`DEFAULT_EVENTS`);
    ``height`` [m] and ``length`` [m] override their defaults. The settling time counts from
    the moment the tyre leaves the event; ``contact_length`` [m] envelopes the road (0: point
    contact).

    With a :class:`qcar.envs.full_car.FullCarParameters` the full car drives: ``track`` says
    where the events lie, ``"both"`` (the default: across the lane) or under the ``"left"``
    or ``"right"`` wheels (a pothole under one wheel), a quarter car takes none. Its rear
    wheels meet the event where the quarter car's wheel does (its front a wheelbase earlier),
    and its settling time counts from the rear tyres leaving the event. Its acceleration
    figures are the seat surface's, with the body's peak pitch and roll; per corner
    (``BumpCase.corners``) the peak and least tyre load, lift-off, peak strokes, bump-stop
    contacts and peak damper forces.

    ``road``, a road of one's own (a measured profile or an OpenCRG surface,
    :func:`read_road_file`), is the event instead of ``events`` (``height``, ``length`` and
    ``track`` are then not given): flat road at its first height leads to it, as to an
    event, and flat road at its last height follows it, so that every wheel crosses all of
    it and the settling time counts from the (rear) tyres leaving its end. The car drives it
    as :func:`own_road` says (a quarter car one track, a full car both). Its case is
    :data:`OWN_ROAD`, its height the road's height range (highest minus lowest point), its
    length the road's; a full car's track is ``"both"`` for a one-track road, ``"two-track"``
    for a road of two.
    """
    if road is not None:
        for name, value in (("events", events), ("height", height), ("length", length), ("track", track)):
            if value is not None:
                raise ValueError(f"{name} = {value!r}: with a road of your own (road=...) that road is the event; "
                                 f"give {name} or the road, not both")
    elif events is None:
        events = DEFAULT_EVENTS
    for kind in events or ():
        if kind not in EVENTS:
            raise ValueError(f"event {kind!r}: unknown (valid: {', '.join(EVENTS)})")
    if (road is None and not events) or not speeds:
        raise ValueError("give at least one event and one speed")
    for s in speeds:
        finite_positive("speed", s, "km/h")
    if length is not None and not (isinstance(length, (int, float)) and MIN_EVENT_LENGTH <= length <= MAX_EVENT_LENGTH):
        raise ValueError(f"length = {length!r} m must be from {MIN_EVENT_LENGTH:g} to {MAX_EVENT_LENGTH:g} m (the "
                         "road is sampled every 5 mm; a longer event is a stretch of road)")
    full = is_full_car(vehicle)
    if track is not None and not full:
        raise ValueError(f"track = {track!r}: a quarter car has one wheel track (track is for a full car)")
    if full and track is None and road is None:
        track = "both"
    if full and road is None and track not in TRACKS:
        raise ValueError(f"track = {track!r}: unknown (valid: {', '.join(TRACKS)})")
    car = make_car(vehicle, damper_params, fidelity)
    radius = car.vehicle.tyre.radius
    if height is not None and isinstance(height, (int, float)) and abs(height) >= radius:
        raise ValueError(f"height = {height!r} m: as high as the tyre's radius ({radius:g} m) or higher, which no "
                         "wheel rolls over (or into)")
    ahead = car.vehicle.geometry.wheelbase if full else 0.0  # the front axle's start
    # the event _LEAD ahead of the front wheels, whatever the wheelbase; it ends when the
    # rear wheels (at the road's start) have crossed it
    lead = _LEAD + ahead

    def event_roads():
        """(case label, height [m], length [m], road, where the event starts [m], track), one
        per event, made as its cases come."""
        if road is not None:
            driven, _ = own_road(car, road)
            # after its end: the front axle's lead, the settling time at the top speed, 2 m to spare
            padded, start = _as_event_road(driven, lead, ahead + max(speeds) / 3.6 * _AFTER + 2.0)
            where = None if not full else ("two-track" if isinstance(road, TwoTrackRoad) else "both")
            yield OWN_ROAD, _height_range(driven), driven.length, padded, start, where
            return
        for kind in events:
            event = default_event(kind, height, length)
            yield (kind, event.height, event.length, study_event_road(car, lead, event, lead + event.length + 200.0,
                                                                      track), lead, track)

    out = []
    for kind, event_height, event_length, event_road_, start, where in event_roads():
        felt = felt_road(event_road_, contact_length)
        for speed_kmh in speeds:
            speed = speed_kmh / 3.6
            event_end = (start + event_length) / speed
            duration = event_end + _AFTER
            if ahead + speed * duration > event_road_.length - 1.0:
                raise ValueError(f"speed {speed_kmh!r} km/h: too fast for the {event_road_.length:g} m test road")
            run = car.run(felt, speed, duration)
            signal = comfort_signal(run)
            figures = event_metrics(signal, run.dt, event_end=event_end)
            figures.update(driven_iri(car, event_road_, speed, duration))
            corners = None
            if full:
                corners = _full_car_event_figures(car, run, figures)
            else:
                figures["vdv_m_s1_75"] = vdv(weighted(run.body_acceleration, run.dt), run.dt)
                figures["min_tyre_load_N"] = float(run.tyre_force.min())
                figures["lift_off_fraction"], figures["lift_off_count"] = lift_off(run.tyre_force)
                ws = working_space(run.stroke, car.vehicle.suspension.compression_travel,
                                   car.vehicle.suspension.rebound_travel)
                figures.update({k: ws[k] for k in ("peak_compression_m", "peak_rebound_m", "bump_stop_contacts")})
                figures["peak_rebound_force_N"] = float(run.damper_force.max())
                figures["peak_compression_force_N"] = float(run.damper_force.min())
            case = BumpCase(event=kind, height=event_height, length=event_length, speed=speed, figures=figures,
                            time=run.time, body_acceleration=signal, tyre_force=run.tyre_force,
                            stroke=run.stroke, run=run, track=where, corners=corners)
            out.append(case)
            if on_case is not None:
                on_case(case)
    return out


def _label(c: BumpCase) -> str:
    where = "" if c.track is None else f" ({c.track})"
    return f"{c.event}{where} {1e3 * c.height:g} mm, {3.6 * c.speed:g} km/h"


def plot_bump(cases: list[BumpCase], axes=None):
    """Body acceleration and tyre force against distance from the event's start, per case;
    for a full car the seat surface's acceleration and the body's pitch (solid) and roll
    (dashed) against the front axle's distance (its tyre forces: :func:`plot_bump_corners`)."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    full = cases[0].corners is not None
    for k, c in enumerate(cases):
        x = c.speed * c.time - _LEAD
        axes[0].plot(x, c.body_acceleration, lw=0.9, label=_label(c))
        if full:
            axes[1].plot(x, np.degrees(c.run.pitch), lw=0.9, color=f"C{k % 10}")
            axes[1].plot(x, np.degrees(c.run.roll), lw=0.9, ls="--", color=f"C{k % 10}")
        else:
            axes[1].plot(x, 1e-3 * c.tyre_force, lw=0.9, label=_label(c))
    axes[0].set_ylabel("seat-surface acceleration [m/s$^2$]" if full else "body acceleration [m/s$^2$]")
    axes[1].set_ylabel("pitch (solid), roll (dashed) [deg]" if full else "tyre load [kN]")
    axes[1].set_xlabel("front axle's distance from the event's start [m]" if full else
                       "distance from the event's start [m]")
    axes[0].legend(fontsize=7, ncol=2)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return axes


def plot_bump_corners(cases: list[BumpCase], axes=None):
    """A full car's tyre load per corner (a panel each, 2 x 2) against the front axle's
    distance from the event's start, per case."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(2, 2, figsize=(12, 6.5), sharex=True)
    panels = np.ravel(axes)
    for c in cases:
        x = c.speed * c.time - _LEAD
        for i, ax in enumerate(panels):
            ax.plot(x, 1e-3 * c.tyre_force[i], lw=0.9, label=_label(c))
    for ax, corner in zip(panels, CORNERS):
        ax.set_title(f"corner {corner}", fontsize=9)
        ax.set_ylabel("tyre load [kN]")
        ax.set_xlabel("front axle's distance from the event's start [m]")
        ax.grid(True, alpha=0.3)
    panels[0].legend(fontsize=6, ncol=2)
    return axes


class BumpWriter(StudyWriter):
    """``results.csv`` a row per finished case; ``summary.json`` and ``bump.png`` at the end.
    A full car's (``full_car``) also ``corners.csv`` a row per case and corner and
    ``bump_corners.png``."""

    OUTPUTS = ("bump.png", "bump_corners.png", CORNER_FILE)
    """Every file of either car beside results.csv and summary.json: a previous run's are removed."""

    def __init__(self, out_dir: Path, histories: bool = False, full_car: bool = False) -> None:
        super().__init__(out_dir, FULL_CAR_COLUMNS if full_car else COLUMNS, self.OUTPUTS, histories)
        self.corners = corner_writer(self, CORNER_COLUMNS) if full_car else None

    def case(self, case: BumpCase) -> None:
        name = (case.event, *(() if case.track is None else (case.track,)), 1e3 * case.height, "mm",
                3.6 * case.speed, "km_h")
        self.add(case.row(), None if self.corners else case.run, *name)
        if self.corners is not None:
            self.corners.add(case.corner_rows(), case.run, *name)

    def finish(self, cases: list[BumpCase] | None, settings: dict, interrupted: bool = False,
               error: str | None = None) -> list[Path]:
        summary = {"settings": settings, "cases": self.rows}
        figures = [("bump.png", (2, 1), (9, 6.5), lambda axes: plot_bump(cases, axes))] if cases else []
        files = []
        if self.corners is not None:
            self.corners.close()
            summary["corners"] = self.corners.rows
            files.append(self.corners.path)
            if cases:
                figures.append(("bump_corners.png", (2, 2), (12, 6.5), lambda axes: plot_bump_corners(cases, axes)))
        return files + super().finish(summary, figures, interrupted, error)
