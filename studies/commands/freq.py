"""``qcar freq``: transmissibility by stepped sine road input (:mod:`qcar.studies.freq`)."""

from __future__ import annotations

from .common import (Column, add_damper_options, add_out_option, add_vehicle_options, check_out, float_list,
                     load_damper, load_vehicle, positive, print_table, stream, subcommand)

# each figure per unit road amplitude beside the linear reference's (p.reference)
COLUMNS = (
    Column("road", "mm", 6, lambda p: 1e3 * p.amplitude, ".1f"),
    Column("f", "Hz", 6, lambda p: p.frequency, ".2f"),
    Column("a_b/z_r", "1/s2", 9, lambda p: p.body_acceleration, ".1f"),
    Column("ref", "", 9, lambda p: p.reference[0], ".1f"),
    Column("x/z_r", "-", 7, lambda p: p.stroke, ".3f"),
    Column("ref", "", 7, lambda p: p.reference[1], ".3f"),
    Column("F_t/z_r", "kN/m", 9, lambda p: 1e-3 * p.tyre_load, ".1f"),
    Column("ref", "", 9, lambda p: 1e-3 * p.reference[2], ".1f"),
)

FULL_CAR_COLUMNS = (
    Column("road", "mm", 6, lambda p: 1e3 * p.amplitude, ".1f"),
    Column("input", "", 12, lambda p: p.input),
    Column("f", "Hz", 6, lambda p: p.frequency, ".2f"),
    Column("a_seat/z_r", "1/s2", 10, lambda p: p.seat_acceleration, ".1f"),
    Column("ref", "", 9, lambda p: p.reference["seat_acceleration"], ".1f"),
    Column("a_z/z_r", "1/s2", 9, lambda p: p.heave_acceleration, ".1f"),
    Column("ref", "", 9, lambda p: p.reference["heave_acceleration"], ".1f"),
    Column("a_pitch/z_r", "rad/(m s2)", 11, lambda p: p.pitch_acceleration, ".1f"),
    Column("ref", "", 9, lambda p: p.reference["pitch_acceleration"], ".1f"),
)
"""The full car: the seat floor's vertical, the heave and the pitch acceleration per unit road
amplitude beside the linear 7-DOF model's (the per-corner strokes and tyre loads: corners.csv)."""


def add_parser(subparsers) -> None:
    p = subcommand(
        subparsers, "freq", run, help="transmissibility by stepped sine road input, per amplitude",
        description="Body acceleration, stroke and dynamic tyre load per unit road amplitude against "
                    "frequency, from a stepped sine road input (the fundamental fitted over whole periods once "
                    "settled), at each road amplitude (the hydraulic damper is amplitude dependent), with the "
                    "closed-form linear 2-DOF quarter car overlaid. Writes results.csv, summary.json and freq.png. "
                    "With a full car (--vehicle full_car or a full-car file) both tracks carry the sine, in phase "
                    "front to rear (wavelength = wheelbase) and out of phase (twice it): the seat's vertical, the "
                    "heave and the pitch acceleration, and per corner (corners.csv, freq_corners.png) stroke and "
                    "tyre load, with the closed-form linear 7-DOF car overlaid.",
    )
    add_damper_options(p)
    add_vehicle_options(p, full_car=True)
    p.add_argument("--frequencies", type=float_list("Hz"), default=None, metavar="HZ",
                   help="frequencies [Hz], comma separated (default: 22 from 0.5 to 25 Hz, log spaced)")
    p.add_argument("--amplitudes", type=float_list("mm"), default=[2.0, 10.0], metavar="MM",
                   help="road amplitudes [mm], comma separated")
    p.add_argument("--reference-damping", type=positive("N s/m"), default=1500.0, metavar="NS_M",
                   help="damping of the linear reference [N s/m] (of each corner's damper for a full car)")
    add_out_option(p, "results/freq")


def run(args) -> int:
    from qcar.studies.bump import is_full_car
    from qcar.studies.freq import FULL_CAR_INPUTS, FreqWriter, run_freq

    damper_params = load_damper(args)
    vehicle = load_vehicle(args, full_car=True)
    full = is_full_car(vehicle)
    check_out(args.out)
    writer = FreqWriter(args.out, full_car=full)
    kwargs = {} if args.frequencies is None else {"frequencies": args.frequencies}
    settings = {"amplitudes_mm": args.amplitudes, "fidelity": args.fidelity, "vehicle": vehicle.name,
                "damper": damper_params.name, "reference_damping_N_s_m": args.reference_damping, **kwargs,
                **({"inputs_wavelength_in_wheelbases": FULL_CAR_INPUTS} if full else {})}
    points, files = stream(writer, lambda: run_freq(
        vehicle, damper_params, fidelity=args.fidelity, amplitudes=[1e-3 * a for a in args.amplitudes],
        reference_damping=args.reference_damping, on_point=writer.point, **kwargs), settings)
    print_table(FULL_CAR_COLUMNS if full else COLUMNS, points)
    print(f"\nwrote {len(files)} files to {args.out}")
    return 0
