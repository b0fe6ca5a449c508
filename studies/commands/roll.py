"""``qcar roll``: the full car's roll in cornering, per damper case (:mod:`qcar.studies.roll`)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from .common import (FULL_CAR_VEHICLE, Column, add_damper_options, add_histories_option, add_out_option,
                     check_duration, check_out, command_list, load_damper, load_vehicle, positive, print_table, stream,
                     subcommand)

MAX_F_POINTS = 50
"""The most sweep frequencies: each is a drive of its own (several seconds of simulation)."""

STEP_TABLE = (
    Column("case", "", 16, lambda c: c.name, align="<"),
    Column("roll", "deg", 6, lambda c: c.figures["steady_roll_deg"], ".3f"),
    Column("gradient", "deg/g", 8, lambda c: c.figures["roll_gradient_deg_g"], ".4f"),
    Column("vs formula", "%", 10, lambda c: c.figures["gradient_vs_formula_pct"], ".3f"),
    Column("dF front", "N", 8, lambda c: c.figures["load_transfer_front_N"], ".1f"),
    Column("dF rear", "N", 8, lambda c: c.figures["load_transfer_rear_N"], ".1f"),
    Column("overshoot", "%", 9, lambda c: c.figures["overshoot_pct"], ".1f"),
    Column("settle", "s", 7, lambda c: c.figures["settling_time_s"], ".3f"),
    Column("roll rate", "deg/s", 9, lambda c: c.figures["peak_roll_rate_deg_s"], ".2f"),
)
SWEEP_TABLE = (
    Column("case", "", 16, lambda c: c.name, align="<"),
    Column("f low", "Hz", 6, lambda c: c.figures["low_frequency_Hz"], ".3g"),
    Column("gain low", "deg/g", 8, lambda c: c.figures["low_frequency_gain_deg_g"], ".4f"),
    Column("f peak", "Hz", 6, lambda c: c.figures["peak_gain_frequency_Hz"], ".3g"),
    Column("gain peak", "deg/g", 9, lambda c: c.figures["peak_gain_deg_g"], ".3f"),
    Column("f high", "Hz", 6, lambda c: c.figures["high_frequency_Hz"], ".3g"),
    Column("gain high", "deg/g", 9, lambda c: c.figures["high_frequency_gain_deg_g"], ".3f"),
)


def lateral_g(text: str) -> float:
    """A lateral acceleration [g], > 0 and at most :data:`qcar.studies.roll.MAX_LATERAL_G`."""
    from qcar.studies.roll import MAX_LATERAL_G

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number [g]") from None
    if not (math.isfinite(value) and 0.0 < value <= MAX_LATERAL_G):
        raise argparse.ArgumentTypeError(f"{value!r} g must be > 0 and at most {MAX_LATERAL_G:g} g (road tyres "
                                         "grip to about 1.2 g; beyond it a car slides)")
    return value


def f_points(text: str) -> int:
    """The number of sweep frequencies, 2 to :data:`MAX_F_POINTS`."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer") from None
    if not 2 <= value <= MAX_F_POINTS:
        raise argparse.ArgumentTypeError(f"{value} must be from 2 to {MAX_F_POINTS} (each frequency is a drive of "
                                         "its own)")
    return value


def add_parser(subparsers) -> None:
    p = subcommand(
        subparsers, "roll", run, help="the full car's roll in cornering: roll gradient, load transfer, roll damping",
        description="The full car (heave, pitch, roll on four wheels, a hydraulic damper at each corner) under a "
                    "lateral acceleration applied as the sprung mass's inertial load at its CG: a step, a ramp to "
                    "steady cornering or a sine sweep (a dwell per frequency). Per damper case (the damper held "
                    "at each --commands value, and a roll skyhook: hard where the damper's force opposes the "
                    "roll): steady roll and roll gradient against Milliken & Milliken's formula, each axle's "
                    "load transfer, overshoot, settling time and peak roll rate; for the sweep roll per g and "
                    "its phase against frequency. Writes results.csv, summary.json and roll.png with "
                    "load_transfer.png (step, ramp) or sweep.csv with sweep.png (sweep) into --out.",
    )
    p.add_argument("--input", dest="input_kind", choices=("step", "ramp", "sweep"), default="step",
                   help="lateral acceleration input")
    p.add_argument("--lateral-g", type=lateral_g, default=0.4, metavar="G",
                   help="steady lateral acceleration, or the sweep's amplitude [g], > 0 and at most 1.2")
    p.add_argument("--ramp-time", type=positive("s"), default=1.0, metavar="S", help="rise time of --input ramp [s]")
    p.add_argument("--duration", type=positive("s"), default=None, metavar="S",
                   help="simulated time of a step or ramp run [s] (default 5); with --input sweep the time each "
                        "frequency settles before its measured cycles (default 5)%(default).0s")
    p.add_argument("--f-min", type=positive("Hz"), default=0.1, metavar="HZ",
                   help="lowest sweep frequency [Hz], at least 0.02")
    p.add_argument("--f-max", type=positive("Hz"), default=4.0, metavar="HZ",
                   help="highest sweep frequency [Hz], at most 10")
    p.add_argument("--f-points", type=f_points, default=12, metavar="N",
                   help=f"sweep frequencies, evenly on a log scale from --f-min to --f-max (2-{MAX_F_POINTS})")
    p.add_argument("--commands", type=command_list, default=[0.0, 0.25, 0.5, 0.75, 1.0], metavar="U",
                   help="fixed valve commands of the passive cases, comma separated, each in [0, 1] (0 hardest)")
    p.add_argument("--no-controller", action="store_true", help="leave out the roll skyhook")
    p.add_argument("--vehicle", type=Path, default=None, metavar="FILE.toml",
                   help="full-car parameter file in SI units (its [body] and [geometry] tables; default: the "
                        "shipped full car, envs/presets/full_car/passenger_car.toml)")
    add_damper_options(p, default_preset=None)
    add_out_option(p, "results/roll")
    add_histories_option(p)


def _load_full_car(args) -> object:
    """The full car ``--vehicle`` names (the shared loader: a quarter car is refused)."""
    from qcar.envs import FullCarParameters, full_car_preset

    if args.vehicle is None:
        return full_car_preset()
    vehicle = load_vehicle(argparse.Namespace(vehicle=args.vehicle, vehicle_preset=None, command="roll"),
                           full_car=True)
    if not isinstance(vehicle, FullCarParameters):
        raise ValueError(f"--vehicle {args.vehicle}: a quarter car; qcar roll takes a full car (its [body] and "
                         f"[geometry] tables), or {FULL_CAR_VEHICLE}")
    return vehicle


def _frequencies(args) -> list[float]:
    """The sweep's frequencies [Hz], checked against each other and the study's limit."""
    import numpy as np

    from qcar.studies.roll import MAX_SWEEP_FREQUENCY, MIN_SWEEP_FREQUENCY

    if args.f_min < MIN_SWEEP_FREQUENCY:
        raise ValueError(f"--f-min {args.f_min:g} Hz: below {MIN_SWEEP_FREQUENCY:g} Hz (a cycle of "
                         f"{1 / MIN_SWEEP_FREQUENCY:g} s; slower is steady cornering: see --input step)")
    if args.f_max > MAX_SWEEP_FREQUENCY:
        raise ValueError(f"--f-max {args.f_max:g} Hz: above {MAX_SWEEP_FREQUENCY:g} Hz (the wheels hop from "
                         "about 12 Hz; cornering inputs lie below 5 Hz)")
    if args.f_min >= args.f_max:
        raise ValueError(f"--f-min {args.f_min:g} Hz must be below --f-max {args.f_max:g} Hz")
    return [float(f) for f in np.geomspace(args.f_min, args.f_max, args.f_points)]


def _check_time(args, vehicle) -> None:
    """The run lengths the options ask for, before any work (each run's histories held to the end)."""
    from qcar.studies.roll import DEFAULT_DURATION, DEFAULT_SWEEP_SETTLE, REST, STEADY_WINDOW, SWEEP_MEASURE

    h = vehicle.simulation.timestep
    cases = len(args.commands) + (0 if args.no_controller else 1)
    if args.input_kind == "sweep":
        settle = DEFAULT_SWEEP_SETTLE if args.duration is None else args.duration
        # the longest dwell: the settling, then whole cycles of at least SWEEP_MEASURE s
        longest = settle + SWEEP_MEASURE + 1.0 / args.f_min
        check_duration(longest, h, option=f"--f-min {args.f_min:g} Hz (with --duration {settle:g} s): a dwell of",
                       runs=4)
        return
    duration = DEFAULT_DURATION if args.duration is None else args.duration
    need = REST + (args.ramp_time if args.input_kind == "ramp" else 0.0) + STEADY_WINDOW
    if duration <= need:
        ramp = f" with --ramp-time {args.ramp_time:g} s" if args.input_kind == "ramp" else ""
        raise ValueError(f"--duration {duration:g} s{ramp}: must be longer than {need:g} s (the {REST:g} s at rest, "
                         f"the input and the {STEADY_WINDOW:g} s whose mean is the steady state)")
    # four corners' logs per run, every case's run kept for the figures
    check_duration(duration, h, runs=4 * cases)


def run(args) -> int:
    from qcar.studies.roll import RollWriter, run_roll

    vehicle = _load_full_car(args)
    damper_params = load_damper(args)
    frequencies = _frequencies(args) if args.input_kind == "sweep" else []
    _check_time(args, vehicle)
    check_out(args.out)
    writer = RollWriter(args.out, args.input_kind, args.histories)
    settings = {"input": args.input_kind, "lateral_g": args.lateral_g, "full_car": vehicle.name,
                "damper": damper_params.name, "fidelity": args.fidelity, "commands": args.commands}
    result, files = stream(writer, lambda: run_roll(
        vehicle, damper_params, fidelity=args.fidelity, input_kind=args.input_kind, lateral_g=args.lateral_g,
        duration=args.duration, ramp_time=args.ramp_time, frequencies=frequencies, commands=args.commands,
        controller=not args.no_controller, on_case=writer.case), settings)
    formula = result.theory["formula_with_gas_spring"]
    print(f"formula (Milliken & Milliken ch. 18, the dampers' gas spring {formula['gas_spring_rate_N_m']:.0f} N/m "
          f"included): {formula['roll_gradient_deg_g']:.4f} deg/g, {100 * formula['front_share']:.1f} % of the "
          f"roll stiffness at the front; without the gas spring {result.theory['formula']['roll_gradient_deg_g']:.4f} "
          "deg/g\n")
    print_table(SWEEP_TABLE if args.input_kind == "sweep" else STEP_TABLE, result.cases)
    print(f"\nwrote {len(files)} files to {args.out}")
    return 0
