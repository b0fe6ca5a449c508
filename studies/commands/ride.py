"""``qcar ride``: the main job (:mod:`qcar.studies.ride`)."""

from __future__ import annotations

import time

from .common import (SEAT_COLUMNS, Column, add_damper_options, add_histories_option, add_out_option,
                     add_road_file_option, add_vehicle_options, check_duration, check_out, check_own_road, load_damper,
                     load_road_file, load_vehicle, own_road_settings, positive, print_table, seed, speed_list, stream,
                     subcommand)

COLUMNS = (
    Column("case", "", 12, lambda c: c.name),
    Column("speed", "km/h", 6, lambda c: 3.6 * c.speed, ".0f"),
    Column("IRI", "m/km", 6, lambda c: c.iri, ".2f"),
    Column("a_w", "m/s2", 6, lambda c: c.figures["a_w_m_s2"], ".3f"),
    Column("VDV", "m/s^1.75", 6, lambda c: c.figures["vdv_m_s1_75"], ".3f"),
    Column("DLC", "-", 6, lambda c: c.figures["dlc"], ".3f"),
    Column("lift-off", "% time", 8, lambda c: 100 * c.figures["lift_off_fraction"], ".2f"),
    Column("stroke", "mm peak", 7, lambda c: 1e3 * max(c.figures["peak_compression_m"],
                                                       c.figures["peak_rebound_m"]), ".1f"),
    Column("comfort (ISO 2631-1 Annex C)", "", 0, lambda c: c.figures["comfort"], align="<", sep="  "),
)

FULL_CAR_COLUMNS = (
    Column("case", "", 12, lambda c: c.name),
    Column("speed", "km/h", 6, lambda c: 3.6 * c.speed, ".0f"),
    Column("IRI", "m/km", 6, lambda c: c.iri, ".2f"),
    *SEAT_COLUMNS,
    Column("comfort at the seat (ISO 2631-1 Annex C, a_v)", "", 0, lambda c: c.figures["comfort"], align="<",
           sep="  "),
)
"""The full car's seat: a_w (seat surface, Wk), the vibration total value a_v, VDV, SEAT and
the body's RMS pitch and roll."""


def _corner_columns() -> tuple[Column, ...]:
    from qcar.envs.full_car import CORNERS

    def stroke(c, k):
        return 1e3 * max(c.corners[k]["peak_compression_m"], c.corners[k]["peak_rebound_m"])

    return (Column("case", "", 12, lambda c: c.name),
            *(Column(f"DLC {k}", "-", 6, lambda c, k=k: c.corners[k]["dlc"], ".3f") for k in CORNERS),
            *(Column(f"stroke {k}", "mm peak", 9, lambda c, k=k: stroke(c, k), ".1f") for k in CORNERS))


def add_parser(subparsers) -> None:
    p = subcommand(
        subparsers, "ride", run, help="the main job: comfort and road holding over a hump and ISO roads B, C, D",
        description="The quarter car with its damper over a speed hump at 30 km/h and ISO 8608 random roads of "
                    "class B at 100 km/h, C at 80 km/h and D at 50 km/h: ISO 2631-1 comfort (a_w, VDV, MTVV, "
                    "Annex C reaction), road holding (DLC, minimum load, lift-off), working space and damper "
                    "figures, each road described by its IRI. Writes results.csv (a row per case, written as "
                    "it finishes), summary.json and ride.png into --out, and prints a table. With a full car "
                    "(--vehicle full_car or a full-car file) the hump lies across the lane and the ISO roads "
                    "have two tracks: comfort at the driver's seat (a_w at the seat surface, the vibration total "
                    "value a_v, VDV, SEAT, pitch and roll), road holding and strokes per corner in corners.csv "
                    "(a row per case and corner) and ride_corners.png. With --road a measured road (CSV or "
                    "OpenCRG) is rated instead, a case per --speeds, each over the whole road.",
    )
    add_damper_options(p)
    add_vehicle_options(p, full_car=True)
    p.add_argument("--duration", type=positive("s"), default=None, metavar="S",
                   help="simulated time per random-road case [s] (> 3 s; the first 2 s are left out; default: 20 s); "
                        "with --road the longest a case drives it (default: all of it)%(default).0s")
    p.add_argument("--seed", type=seed, default=0, help="seed of the random roads (reproducible), >= 0")
    p.add_argument("--speeds", type=speed_list, default=None, metavar="KMH",
                   help="with --road: the speeds [km/h] to rate it at, comma separated, each from 1 to 400 (default: "
                        "50, 80, 100; without --road the cases have their own)%(default).0s")
    add_road_file_option(p, "the hump and the ISO roads")
    add_out_option(p, "results/ride")
    add_histories_option(p)


def run(args) -> int:
    from qcar.studies.bump import is_full_car, own_road, own_road_time
    from qcar.studies.ride import _LEAST_OWN, DEFAULT_CASES, DEFAULT_ROAD_SPEEDS, RideWriter, run_ride

    damper_params = load_damper(args)
    vehicle = load_vehicle(args, full_car=True)
    full = is_full_car(vehicle)
    road = load_road_file(args, vehicle)
    if road is None:
        if args.speeds is not None:
            raise ValueError("--speeds: the speeds to rate --road at; without --road the cases have their own speeds")
        duration, speeds = (20.0 if args.duration is None else args.duration), None
        random = [speed for _, road_kind, speed in DEFAULT_CASES if len(road_kind) == 1]  # the others: a fixed time
        # a full car's run holds four corners' histories
        check_duration(duration, vehicle.simulation.timestep, runs=len(random) * (4 if full else 1),
                       speed_kmh=max(random), speed_option="the case speed")
    else:
        duration, speeds = args.duration, args.speeds or list(DEFAULT_ROAD_SPEEDS)
        driven, tracks = own_road(vehicle, road)
        check_own_road(args, vehicle, speeds, [own_road_time(vehicle, driven, s / 3.6, duration, least=_LEAST_OWN,
                                                             study="a ride case") for s in speeds])
    check_out(args.out)
    writer = RideWriter(args.out, args.histories, full_car=full)
    started = time.perf_counter()

    def compute():
        result = run_ride(vehicle, damper_params, fidelity=args.fidelity, duration=duration, seed=args.seed,
                          contact_length=args.contact_length, road=road, speeds=speeds, on_case=writer.case)
        if road is not None:
            result.settings.update(own_road_settings(args, driven, tracks))
        return result

    result, files = stream(writer, compute)
    print(f"vehicle {vehicle.name}, damper {result.settings['damper']} ({args.fidelity})")
    if road is not None:
        print(f"road: {driven.name} ({tracks})")
    print_table(FULL_CAR_COLUMNS if full else COLUMNS, result.cases)
    if full:
        print("\nper corner")
        print_table(_corner_columns(), result.cases)
    print(f"\nwrote {len(files)} files to {args.out} in {time.perf_counter() - started:.1f} s")
    return 0
