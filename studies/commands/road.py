"""``qcar road``: ISO 8608 classes by speeds (:mod:`qcar.studies.road`)."""

from __future__ import annotations

from .common import (SEAT_COLUMNS, Column, add_histories_option, add_out_option, add_road_grid_options,
                     check_duration, check_out, check_own_road, grid_defaults, load_damper, load_road_file,
                     load_vehicle, own_road_settings, print_table, seed, stream, subcommand)

COLUMNS = (
    Column("class", "", 5, lambda c: c.road_class),
    Column("speed", "km/h", 6, lambda c: 3.6 * c.speed, ".0f"),
    Column("IRI", "m/km", 6, lambda c: c.iri, ".2f"),
    Column("a_w", "m/s2", 6, lambda c: c.figures["a_w_m_s2"], ".3f"),
    Column("VDV", "", 6, lambda c: c.figures["vdv_m_s1_75"], ".3f"),
    Column("DLC", "-", 6, lambda c: c.figures["dlc"], ".3f"),
    Column("lift-off", "% time", 8, lambda c: 100 * c.figures["lift_off_fraction"], ".2f"),
    Column("stroke", "mm rms", 7, lambda c: 1e3 * c.figures["rms_stroke_m"], ".1f"),
    Column("comfort", "", 0, lambda c: c.figures["comfort"], align="<", sep="  "),
)

FULL_CAR_COLUMNS = (
    Column("class", "", 5, lambda c: c.road_class),
    Column("speed", "km/h", 6, lambda c: 3.6 * c.speed, ".0f"),
    Column("IRI", "m/km", 6, lambda c: c.iri, ".2f"),
    *SEAT_COLUMNS,
    Column("comfort (a_v)", "", 0, lambda c: c.figures["comfort"], align="<", sep="  "),
)
"""The full car's seat: a_w (seat surface), a_v, VDV, SEAT and the body's RMS pitch and roll."""


def _corner_columns() -> tuple[Column, ...]:
    from qcar.envs.full_car import CORNERS

    return (Column("class", "", 5, lambda c: c.road_class), Column("speed", "km/h", 6, lambda c: 3.6 * c.speed, ".0f"),
            *(Column(f"DLC {k}", "-", 6, lambda c, k=k: c.corners[k]["dlc"], ".3f") for k in CORNERS),
            *(Column(f"stroke {k}", "mm rms", 9, lambda c, k=k: 1e3 * c.corners[k]["rms_stroke_m"], ".1f")
              for k in CORNERS))


def add_parser(subparsers) -> None:
    p = subcommand(
        subparsers, "road", run, help="ISO 8608 road classes by speeds: comfort and road holding, PSDs",
        description="The quarter car over ISO 8608 random roads, every class at every speed (the same road "
                    "per class): ISO 2631-1 comfort, road holding, working space and damper figures; PSDs of "
                    "body acceleration and tyre load; a_w and DLC against speed. Writes results.csv, "
                    "summary.json, road_psd.png and road_speed.png into --out. With a full car (--vehicle full_car "
                    "or a full-car file) the roads have two tracks: comfort at the driver's seat (a_w at the seat "
                    "surface, a_v, VDV, SEAT, pitch and roll) and per corner (corners.csv, road_corners.png) road "
                    "holding, strokes and tyre-load PSDs. With --road a measured road (CSV or OpenCRG) is driven "
                    "at every speed instead of the ISO roads, each speed over the whole road.",
    )
    add_road_grid_options(p, speeds=[30.0, 60.0, 90.0, 120.0], full_car=True, own_road=True)
    p.add_argument("--seed", type=seed, default=0, help="seed of the random roads (reproducible), >= 0")
    add_out_option(p, "results/road")
    add_histories_option(p)


def run(args) -> int:
    from qcar.studies.bump import is_full_car, own_road, own_road_time
    from qcar.studies.road import _SKIP, RoadWriter, run_road

    grid_defaults(args)
    damper_params = load_damper(args)
    vehicle = load_vehicle(args, full_car=True)
    full = is_full_car(vehicle)
    road = load_road_file(args, vehicle)
    if road is None:
        # every case's run is kept to the end (its PSDs and the figures); a full car's holds four corners
        check_duration(args.duration, vehicle.simulation.timestep,
                       runs=len(args.classes) * len(args.speeds) * (4 if full else 1), speed_kmh=max(args.speeds))
    else:
        driven, tracks = own_road(vehicle, road)
        if args.duration is not None and not args.duration > _SKIP + 1.0:
            raise ValueError(f"--duration {args.duration:g} s must be > {_SKIP + 1.0:g} s (the first {_SKIP:g} s "
                             "are left out)")
        check_own_road(args, vehicle, args.speeds, [
            own_road_time(vehicle, driven, s / 3.6, args.duration, least=_SKIP + 1.0,
                          study=f"the road study (its first {_SKIP:g} s left out)") for s in args.speeds])
    check_out(args.out)
    writer = RoadWriter(args.out, args.histories, full_car=full)
    settings = {"classes": args.classes, "speeds_km_h": args.speeds, "duration_s": args.duration,
                "seed": args.seed, "fidelity": args.fidelity, "vehicle": vehicle.name, "damper": damper_params.name,
                "contact_length_m": args.contact_length}
    if road is not None:
        settings = {"classes": [], **{k: v for k, v in settings.items() if k not in ("classes", "seed")},
                    **own_road_settings(args, driven, tracks)}
    cases, files = stream(writer, lambda: run_road(
        vehicle, damper_params, fidelity=args.fidelity, classes=args.classes, speeds=args.speeds,
        duration=args.duration, seed=args.seed, contact_length=args.contact_length, road=road,
        on_case=writer.case), settings)
    if road is not None:
        print(f"road: {driven.name} ({tracks})")
    print_table(FULL_CAR_COLUMNS if full else COLUMNS, cases)
    if full:
        print("\nper corner")
        print_table(_corner_columns(), cases)
    print(f"\nwrote {len(files)} files to {args.out}")
    return 0
