"""``qcar bump``: road events at chosen speeds (:mod:`qcar.studies.bump`)."""

from __future__ import annotations

import argparse
import math

from .common import (Column, add_damper_options, add_histories_option, add_out_option, add_road_file_option,
                     add_vehicle_options, check_out, check_own_road, event_kinds, load_damper, load_road_file,
                     load_vehicle, own_road_settings, print_table, speed_list, stream, subcommand)

COLUMNS = (
    Column("event", "", 12, lambda c: c.event),
    Column("height", "mm", 7, lambda c: 1e3 * c.height, ".0f"),
    Column("speed", "km/h", 6, lambda c: 3.6 * c.speed, ".0f"),
    Column("a_peak", "m/s2", 7, lambda c: c.figures["peak_acceleration_m_s2"], ".2f"),
    Column("a_p2p", "m/s2", 7, lambda c: c.figures["peak_to_peak_acceleration_m_s2"], ".2f"),
    Column("settle", "s", 7, lambda c: c.figures["settling_time_s"], ".2f"),
    Column("F_t min", "N", 8, lambda c: c.figures["min_tyre_load_N"], ".0f"),
    Column("stroke", "mm", 7, lambda c: 1e3 * max(c.figures["peak_compression_m"], c.figures["peak_rebound_m"]),
           ".1f"),
    Column("stops", "", 5, lambda c: c.figures["bump_stop_contacts"], "d"),
)

FULL_CAR_COLUMNS = (
    Column("event", "", 12, lambda c: c.event),
    Column("track", "", 5, lambda c: c.track),
    Column("height", "mm", 7, lambda c: 1e3 * c.height, ".0f"),
    Column("speed", "km/h", 6, lambda c: 3.6 * c.speed, ".0f"),
    Column("a_peak", "m/s2", 7, lambda c: c.figures["peak_acceleration_m_s2"], ".2f"),
    Column("a_p2p", "m/s2", 7, lambda c: c.figures["peak_to_peak_acceleration_m_s2"], ".2f"),
    Column("settle", "s", 7, lambda c: c.figures["settling_time_s"], ".2f"),
    Column("VDV", "m/s^1.75", 8, lambda c: c.figures["vdv_m_s1_75"], ".3f"),
    Column("pitch", "deg peak", 8, lambda c: c.figures["peak_pitch_deg"], ".2f"),
    Column("roll", "deg peak", 8, lambda c: c.figures["peak_roll_deg"], ".2f"),
)
"""The full car at the seat surface (acceleration, settling, VDV) and the body's peak pitch
and roll."""


def _corner_columns() -> tuple[Column, ...]:
    from qcar.envs.full_car import CORNERS

    def stroke(c, k):
        return 1e3 * max(c.corners[k]["peak_compression_m"], c.corners[k]["peak_rebound_m"])

    return (Column("event", "", 12, lambda c: c.event), Column("track", "", 5, lambda c: c.track),
            Column("speed", "km/h", 6, lambda c: 3.6 * c.speed, ".0f"),
            *(Column(f"F_t max {k}", "N", 10, lambda c, k=k: c.corners[k]["peak_tyre_load_N"], ".0f")
              for k in CORNERS),
            *(Column(f"stroke {k}", "mm", 9, lambda c, k=k: stroke(c, k), ".1f") for k in CORNERS))


def event_height(text: str) -> float:
    """An event height [mm]: finite and not zero (negative for a pothole or a step down)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number [mm]") from None
    if not math.isfinite(value) or value == 0.0:
        raise argparse.ArgumentTypeError(f"{value!r} mm: an event needs a height, finite and not 0 [mm] (negative "
                                         "for a pothole or a step down)")
    return value


def event_length(text: str) -> float:
    """An event length [m] within the bump study's bounds (:data:`qcar.studies.bump.MAX_EVENT_LENGTH`)."""
    from qcar.studies.bump import MAX_EVENT_LENGTH, MIN_EVENT_LENGTH

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number [m]") from None
    if not (math.isfinite(value) and MIN_EVENT_LENGTH <= value <= MAX_EVENT_LENGTH):
        raise argparse.ArgumentTypeError(
            f"{value:g} m must be from {MIN_EVENT_LENGTH:g} to {MAX_EVENT_LENGTH:g} m (the test road is sampled "
            "every 5 mm; a longer event is a stretch of road: speed humps and tables are at most about 10 m)")
    return value


def add_parser(subparsers) -> None:
    from qcar.envs import EVENTS

    p = subcommand(
        subparsers, "bump", run, help="chosen road events at chosen speeds: time histories and event figures",
        description="The quarter car over discrete events on a flat road (one event per run, each at every "
                    "speed): peak and peak-to-peak body acceleration, settling time after the event, VDV, minimum "
                    "tyre load and lift-off, peak strokes, bump-stop contacts and peak damper forces. Events: "
                    + ", ".join(f"{k} ({1e3 * v[0]:g} mm x {v[1]:g} m: {v[2]})" for k, v in EVENTS.items())
                    + ". Writes results.csv, summary.json and bump.png into --out. With a full car (--vehicle "
                    "full_car or a full-car file) each event lies on --track: the figures at the driver's seat "
                    "and the body's peak pitch and roll, and per corner (corners.csv, bump_corners.png) the peak "
                    "and least tyre load, lift-off, peak strokes, bump-stop contacts and damper forces. With "
                    "--road a measured road (CSV or OpenCRG) is the event instead, with flat road before and "
                    "after it.",
    )
    add_damper_options(p)
    add_vehicle_options(p, full_car=True)
    p.add_argument("--events", type=event_kinds, default=None, metavar="KIND",
                   help="event kinds (either case), comma separated (default: speed_hump, half_sine, pothole; none "
                        "with --road)%(default).0s")
    p.add_argument("--speeds", type=speed_list, default=[20.0, 40.0], metavar="KMH",
                   help="speeds [km/h], comma separated, each from 1 to 400")
    p.add_argument("--height", type=event_height, default=None, metavar="MM",
                   help="event height [mm] for every event (negative for a pothole or a step down), below the "
                        "tyre's radius; default: each event's own")
    p.add_argument("--length", type=event_length, default=None, metavar="M",
                   help="event length [m] for every event, 0.02-20 m; default: each event's own")
    p.add_argument("--track", choices=("left", "right", "both"), default=None,
                   help="full car only: where the events lie, across the lane (both) or under the left or right "
                        "wheels (a pothole under one wheel: left); default: both%(default).0s")
    add_road_file_option(p, "the events")
    add_out_option(p, "results/bump")
    add_histories_option(p)


def _own_road(args, vehicle, full: bool):
    """The road of ``--road`` as the event (None without), checked before any work: none of
    the event options beside it, and its runs within what a run may take."""
    from qcar.studies.bump import _AFTER, _LEAD, DEFAULT_EVENTS, own_road

    road = load_road_file(args, vehicle)
    if road is None:
        args.events = list(DEFAULT_EVENTS) if args.events is None else args.events
        return None, None, None
    given = [f"--{k}" for k in ("events", "height", "length", "track") if getattr(args, k) is not None]
    if given:
        raise ValueError(f"{', '.join(given)}: with --road that road is the event (a one-track file under both "
                         "wheel tracks of a full car, a two-track file as it is); give them or --road, not both")
    driven, tracks = own_road(vehicle, road)
    # each run: the lead to the road, the road and the settling after it (run_bump's event road)
    lead = _LEAD + (vehicle.geometry.wheelbase if full else 0.0)
    check_own_road(args, vehicle, args.speeds, [(lead + driven.length) / (s / 3.6) + _AFTER for s in args.speeds])
    return road, driven, tracks


def run(args) -> int:
    from qcar.envs import default_event
    from qcar.studies.bump import BumpWriter, is_full_car, run_bump

    damper_params = load_damper(args)
    vehicle = load_vehicle(args, full_car=True)
    full = is_full_car(vehicle)
    road, driven, tracks = _own_road(args, vehicle, full)
    if args.track is not None and not full:
        raise ValueError(f"--track {args.track}: a quarter car has one wheel track; --track is for a full car "
                         "(--vehicle full_car or a full-car FILE.toml)")
    track = (args.track or "both") if full and road is None else None
    height = None if args.height is None else 1e-3 * args.height
    radius = vehicle.tyre.radius
    if height is not None and abs(height) >= radius:
        raise ValueError(f"--height {args.height:g} mm: as high as the tyre's radius ({1e3 * radius:g} mm) or "
                         "higher, which no wheel rolls over (or into)")
    for kind in args.events or ():  # each event as the options make it, before any file is written
        try:
            default_event(kind, height, args.length)
        except ValueError as exc:
            option = f"--height {args.height:g} mm" if args.height is not None else f"--length {args.length:g} m"
            raise ValueError(f"{option}: {exc}") from None
    check_out(args.out)
    writer = BumpWriter(args.out, args.histories, full_car=full)
    settings = {"events": args.events, "speeds_km_h": args.speeds, "height_mm": args.height,
                "length_m": args.length, "fidelity": args.fidelity, "vehicle": vehicle.name,
                "damper": damper_params.name, "contact_length_m": args.contact_length,
                **({"track": track} if full else {})}
    if road is not None:
        settings = {k: v for k, v in settings.items() if k != "track"}  # the cases say where the road lay
        settings.update({"events": [], **own_road_settings(args, driven, tracks)})
    cases, files = stream(writer, lambda: run_bump(
        vehicle, damper_params, fidelity=args.fidelity, events=None if road is not None else args.events,
        speeds=args.speeds, height=height, length=args.length,
        contact_length=args.contact_length, track=track, road=road, on_case=writer.case), settings)
    if road is not None:
        print(f"road: {driven.name} ({tracks})")
    print_table(FULL_CAR_COLUMNS if full else COLUMNS, cases)
    if full:
        print("\nper corner")
        print_table(_corner_columns(), cases)
    print(f"\nwrote {len(files)} files to {args.out}")
    return 0
