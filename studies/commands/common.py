"""What the subcommands of ``qcar`` share.

Option types (lists and numbers with their unit in the error), the damper, vehicle, output
and scenario options, loading the damper and vehicle those options name, streaming a study
into its writer, the printed table (from a declarative list of :class:`Column`) and the
mapping of exceptions to one line and an exit code (:func:`execute`).

Units at this boundary are those engineers use (mm, Hz, m/s, km/h); everything inside is SI.
Nothing here imports MuJoCo at module level: the ``animate`` command must be able to choose
the OpenGL back-end before MuJoCo is first imported.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

__all__ = [
    "Column", "FULL_CAR_VEHICLE", "SEAT_COLUMNS", "add_damper_options", "add_histories_option", "add_out_option",
    "add_road_file_option", "add_road_grid_options", "add_scenario_options", "add_vehicle_options", "bases",
    "check_duration", "check_memory", "check_out", "check_own_road", "command_list", "contact_length", "cycles",
    "event_kind", "event_kinds", "execute", "float_list", "free_memory", "grid_defaults", "interrupted",
    "load_damper", "load_road_file", "load_vehicle", "nonnegative", "out_folder", "own_road_settings", "positive",
    "print_table", "road_class", "road_classes", "road_file", "scenario", "seed", "speed", "speed_list", "stream",
    "subcommand", "Unsupported", "vehicle_kind", "words",
]

MIN_SPEED_KMH, MAX_SPEED_KMH = 1.0, 400.0
"""The speeds a study takes [km/h]: below walking pace a run of a few seconds covers less road
than the IRI's 0.25 m base length (and an event takes minutes to cross); above 400 km/h no
road car drives."""

MAX_RUN_STEPS = 50_000_000
"""The most physics steps one run may take (:func:`qcar.envs.simulator._step_count`)."""

BYTES_PER_STEP = 400
"""Memory a run holds per physics step until its study ends: its time histories, the
weighted copies of the figures and its share of the road (measured: about 270 B on long runs,
about 350 B with a 1000 s run's road; rounded up)."""

ROAD_DX = 0.05
"""Sample spacing of the random roads [m] (:func:`qcar.envs.iso8608_road`'s default); event
roads are sampled every 5 mm (:func:`qcar.envs.event_road`)."""

# ---- option types -------------------------------------------------------------------
# argparse turns an ArgumentTypeError into "qcar CMD: error: argument --OPTION: MESSAGE", so
# each message names the value and its unit, and argparse adds the option.


def float_list(unit: str) -> Callable[[str], list[float]]:
    """A comma (or space) separated list of finite numbers > 0 in ``unit``."""

    def parse(text: str) -> list[float]:
        try:
            values = [float(s) for s in text.replace(",", " ").split()]
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a list of numbers [{unit}]") from None
        if not values:
            raise argparse.ArgumentTypeError(f"empty list [{unit}]")
        bad = [v for v in values if not (math.isfinite(v) and v > 0.0)]
        if bad:
            raise argparse.ArgumentTypeError(f"{bad[0]!r} must be finite and > 0 [{unit}]")
        return values

    return parse


def command_list(text: str) -> list[float]:
    """Valve commands, each in [0, 1] (0 hardest, 1 softest), none repeated: the text read as
    numbers, then the dyno's own check (:func:`qcar.studies.dyno._command_list`)."""
    from qcar.studies.dyno import _command_list as check_commands

    try:
        values = [float(s) for s in text.replace(",", " ").split()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a list of numbers in [0, 1]") from None
    try:
        return check_commands(values)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _number(unit: str, accept: Callable[[float], bool], condition: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a number [{unit}]") from None
        if not (math.isfinite(value) and accept(value)):
            raise argparse.ArgumentTypeError(f"{value!r} must be finite and {condition} [{unit}]")
        return value

    return parse


def positive(unit: str) -> Callable[[str], float]:
    """A finite number > 0 in ``unit``."""
    return _number(unit, lambda v: v > 0.0, "> 0")


def nonnegative(unit: str) -> Callable[[str], float]:
    """A finite number >= 0 in ``unit``."""
    return _number(unit, lambda v: v >= 0.0, ">= 0")


def cycles(text: str) -> int:
    """A cycle count >= 2 (the first cycles settle the damper)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer") from None
    if value < 2:
        raise argparse.ArgumentTypeError(f"{value} must be >= 2 (the first cycles settle the damper)")
    return value


def words(text: str) -> list[str]:
    """A comma (or space) separated list of names, not empty."""
    values = [w for w in text.replace(",", " ").split() if w]
    if not values:
        raise argparse.ArgumentTypeError("empty list")
    return values


def _speed(text: str, value: float) -> float:
    if not (math.isfinite(value) and MIN_SPEED_KMH <= value <= MAX_SPEED_KMH):
        raise argparse.ArgumentTypeError(
            f"{text.strip()} km/h: must be from {MIN_SPEED_KMH:g} to {MAX_SPEED_KMH:g} km/h (slower, a run covers "
            "hardly any road; faster than any road car)")
    return value


def speed(text: str) -> float:
    """A speed [km/h] from :data:`MIN_SPEED_KMH` to :data:`MAX_SPEED_KMH`."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number [km/h]") from None
    return _speed(text, value)


def speed_list(text: str) -> list[float]:
    """Comma (or space) separated speeds [km/h], each as :func:`speed` takes it."""
    values = float_list("km/h")(text)
    for part, value in zip(text.replace(",", " ").split(), values):
        _speed(part, value)
    return values


def seed(text: str) -> int:
    """A seed of the random generators: an integer >= 0 (numpy's generators take no negative
    seed); argparse names the option (``--seed``)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer (a seed is an integer >= 0)") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} must be an integer >= 0 (numpy's random generators take no "
                                         "negative seed)")
    return value


def contact_length(text: str) -> float:
    """Tyre contact length [m], 0 (a point contact) up to :data:`qcar.envs.roads.MAX_CONTACT_LENGTH`."""
    from qcar.envs.roads import MAX_CONTACT_LENGTH

    value = nonnegative("m")(text)
    if value > MAX_CONTACT_LENGTH:
        raise argparse.ArgumentTypeError(
            f"{value:g} m: longer than a tyre's contact patch can be (at most {MAX_CONTACT_LENGTH:g} m; a passenger "
            "car's is 0.1-0.25 m, even large truck and tractor tyres stay under 0.5 m)")
    return value


def out_folder(text: str) -> Path:
    """The folder a command writes into: not empty (an empty name would be the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is empty: give the folder to write into (e.g. results/NAME)")
    return Path(text)


def road_class(text: str) -> str:
    """An ISO 8608 road class, a letter A-H in either case (returned in upper case)."""
    from qcar.envs.roads import ISO8608_CLASSES

    key = text.strip().upper()
    if key not in ISO8608_CLASSES:
        raise argparse.ArgumentTypeError(f"road class {text!r}: unknown (valid: ISO 8608 classes A-H)")
    return key


def road_classes(text: str) -> list[str]:
    """Comma (or space) separated ISO 8608 classes A-H, in either case (returned in upper case)."""
    return [road_class(w) for w in words(text)]


def event_kind(text: str) -> str:
    """A road event of :data:`qcar.envs.EVENTS`, in either case (returned as its lower-case name)."""
    from qcar.envs.roads import EVENTS

    key = text.strip().lower()
    if key not in EVENTS:
        raise argparse.ArgumentTypeError(f"event {text!r}: unknown (valid: {', '.join(EVENTS)})")
    return key


def event_kinds(text: str) -> list[str]:
    """Comma (or space) separated road events, in either case (returned as lower-case names)."""
    return [event_kind(w) for w in words(text)]


# ---- what a run needs -----------------------------------------------------------------


def free_memory() -> float | None:
    """Bytes of memory this machine has free for a new computation (Linux's MemAvailable);
    None when unknown (then no memory check is made)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return 1024.0 * float(line.split()[1])
    except (OSError, ValueError, IndexError):
        pass
    return None


def check_memory(what: str, need: float) -> None:
    """Refuse, naming ``what`` (the option and its value), a computation that would need
    ``need`` bytes of memory when this machine has less free."""
    free = free_memory()
    if free is not None and need > free:
        raise ValueError(f"{what}: would need about {need / 1e9:.3g} GB of memory, more than the "
                         f"{free / 1e9:.3g} GB this machine has free")


def check_duration(duration: float, timestep: float, *, option: str = "--duration", runs: int = 1,
                   speed_kmh: float | None = None, speed_option: str = "--speeds", road_dx: float = ROAD_DX) -> None:
    """Check a simulated duration [s] against what the run needs, before any work: at most
    :data:`MAX_RUN_STEPS` physics steps of ``timestep`` [s] (said as a duration), a road at
    ``speed_kmh`` [km/h] no longer than a road of ``road_dx`` [m] may be, and the memory of
    ``runs`` runs of that length held at once."""
    longest = MAX_RUN_STEPS * timestep
    if duration > longest:
        raise ValueError(f"{option} {duration:g} s: longer than one run may simulate, {longest:g} s "
                         f"({longest / 3600:.3g} h) at the vehicle's {1e3 * timestep:g} ms physics step")
    if speed_kmh is not None:
        from qcar.envs.roads import MAX_ROAD_SAMPLES

        length, limit = speed_kmh / 3.6 * duration, MAX_ROAD_SAMPLES * road_dx
        if length > limit:
            raise ValueError(f"{option} {duration:g} s at {speed_option} {speed_kmh:g} km/h: {length / 1e3:.4g} km "
                             f"of road, more than the {limit / 1e3:g} km a road may have")
    check_memory(f"{option} {duration:g} s" + (f" ({runs} runs held at once)" if runs > 1 else ""),
                 runs * duration / timestep * BYTES_PER_STEP)


# ---- options ------------------------------------------------------------------------


def subcommand(subparsers, name: str, run: Callable[[argparse.Namespace], int], *, help: str,
               description: str) -> argparse.ArgumentParser:
    """A subcommand's parser, its defaults shown in ``--help``, that runs ``run(args)``."""
    p = subparsers.add_parser(name, help=help, description=description,
                              formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.set_defaults(run=run)
    return p


def add_out_option(p: argparse.ArgumentParser, default: str, help: str = "output folder (created if missing)") -> None:
    """``--out DIR``, the folder a command writes into."""
    p.add_argument("--out", type=out_folder, default=Path(default), metavar="DIR", help=help)


def add_damper_options(parser: argparse.ArgumentParser, default_preset: str | None = "passenger_car") -> None:
    """``--preset``, ``--damper`` and ``--fidelity``; ``default_preset`` None: the semi-active
    control damper (:func:`qcar.envs.semi_active.default_damper_params`)."""
    from qcar.damper import FIDELITIES, preset_names

    group = parser.add_argument_group("damper")
    source = group.add_mutually_exclusive_group()
    # "%(default).0s" prints nothing but keeps the help formatter from adding "(default: None)"
    source.add_argument("--preset", default=default_preset, choices=preset_names(),
                        help="shipped damper parameter set (default: %(default)s)" if default_preset else
                        "shipped damper parameter set (default: the semi-active control damper, "
                        "qcar.envs.semi_active.default_damper_params())%(default).0s")
    source.add_argument("--damper", type=Path, metavar="FILE.toml",
                        help="damper parameter file in SI units (see damper/presets/passenger_car.toml), or the "
                             f"name of a shipped preset ({', '.join(preset_names())})")
    group.add_argument("--fidelity", default="dynamic", choices=FIDELITIES,
                       help="dynamic: compressible oil, pressures as states (lag, hysteresis, cavitation); "
                            "quasi-static: incompressible oil, algebraic flow balance; "
                            "linear: F = c v reference (default: %(default)s)")


def add_vehicle_options(p: argparse.ArgumentParser, full_car: bool = False) -> None:
    """``--vehicle-preset``, ``--vehicle`` and ``--contact-length``; with ``full_car``
    ``--vehicle`` names a full car too (:func:`load_vehicle`)."""
    from qcar.envs import vehicle_preset_names

    group = p.add_argument_group("vehicle")
    source = group.add_mutually_exclusive_group()
    source.add_argument("--vehicle-preset", default="passenger_car", choices=vehicle_preset_names(),
                        help="shipped vehicle parameter set")
    source.add_argument("--vehicle", type=Path, metavar="FILE.toml",
                        help=f"vehicle parameter file in SI units: a quarter car (see envs/presets/passenger_car.toml) "
                             f"or a full car (its [body] and [geometry] tables: see "
                             f"envs/presets/full_car/passenger_car.toml); or {FULL_CAR_VEHICLE}, the shipped full car"
                        if full_car else "vehicle parameter file in SI units (see envs/presets/passenger_car.toml)")
    p.add_argument("--contact-length", type=contact_length, default=0.2, metavar="M",
                   help="tyre enveloping: road averaged over this length [m], at most 0.5 m; 0 for a point contact")


def add_histories_option(p: argparse.ArgumentParser) -> None:
    """``--histories``: each case's time histories as a CSV."""
    p.add_argument("--histories", action="store_true",
                   help="also write each case's time histories (body and wheel motion, stroke, forces, pressures; "
                        "a row per physics step, SI units) as histories/<case>.csv, each as its case finishes; "
                        "a full car's as one file per corner and <case>_body.csv")


def add_road_grid_options(p: argparse.ArgumentParser, speeds: list[float],
                          default_preset: str | None = "passenger_car", full_car: bool = False,
                          own_road: bool = False) -> None:
    """Damper, vehicle (``full_car``: a full car too), and the classes x speeds x duration of
    the random-road studies; with ``own_road`` also ``--road`` (:func:`add_road_file_option`),
    and ``--classes`` and ``--duration`` then default to None (B, C, D and 20 s without
    ``--road``: :func:`grid_defaults`)."""
    add_damper_options(p, default_preset)
    add_vehicle_options(p, full_car)
    if own_road:
        p.add_argument("--classes", type=road_classes, default=None, metavar="CLASS",
                       help="ISO 8608 classes A-H (either case), comma separated (default: B, C, D; none with "
                            "--road)%(default).0s")
    else:
        p.add_argument("--classes", type=road_classes, default=["B", "C", "D"], metavar="CLASS",
                       help="ISO 8608 classes A-H (either case), comma separated")
    p.add_argument("--speeds", type=speed_list, default=speeds, metavar="KMH",
                   help=f"speeds [km/h], comma separated, each from {MIN_SPEED_KMH:g} to {MAX_SPEED_KMH:g}")
    if own_road:
        p.add_argument("--duration", type=positive("s"), default=None, metavar="S",
                       help="simulated time per road case [s] (> 3 s; the first 2 s are left out; default: 20 s); "
                            "with --road the longest a case drives it (default: all of it)%(default).0s")
        add_road_file_option(p, "the ISO 8608 roads")
    else:
        p.add_argument("--duration", type=positive("s"), default=20.0, metavar="S",
                       help="simulated time per road case [s] (> 3 s; the first 2 s are left out)")


def grid_defaults(args: argparse.Namespace) -> None:
    """Fill in ``--classes`` and ``--duration`` left to their defaults by
    :func:`add_road_grid_options` with ``own_road``: B, C, D and 20 s without ``--road``;
    no classes and the whole road with it (``--classes`` is then refused)."""
    if args.road is not None and args.classes is not None:
        raise ValueError(f"--classes {','.join(args.classes)}: with --road that road is driven, not ISO 8608 roads; "
                         "give --classes or --road, not both")
    if args.road is None:
        args.classes = ["B", "C", "D"] if args.classes is None else args.classes
        args.duration = 20.0 if args.duration is None else args.duration


# ---- a road of one's own ------------------------------------------------------------


def road_file(text: str) -> Path:
    """A road file's name (``--road``): not empty."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is empty: give a road file (.csv or .crg)")
    return Path(text)


def add_road_file_option(p: argparse.ArgumentParser, replaces: str) -> None:
    """``--road FILE`` (a measured road instead of ``replaces``) and ``--road-dx M``."""
    group = p.add_argument_group("a road of your own")
    group.add_argument("--road", type=road_file, default=None, metavar="FILE",
                       help=f"a measured road instead of {replaces}: a CSV of distance, height [m] (one track) or of "
                            "distance, left height, right height [m] (two tracks), a header row allowed; or an "
                            "OpenCRG .crg file (the [crg] extra): its centre line, for a full car its wheel tracks at "
                            "half the front track left and right of the reference line. A quarter car drives one "
                            "track (a two-track file's left), a full car both (a one-track file under both wheel "
                            "tracks)%(default).0s")
    group.add_argument("--road-dx", type=positive("m"), default=None, metavar="M",
                       help="resample --road every M metres (default: the file's own spacing, a CRG's u increment or "
                            "a CSV's median spacing)%(default).0s")


def load_road_file(args: argparse.Namespace, vehicle):
    """The road ``--road`` names, read for ``vehicle`` (:func:`qcar.studies.bump.read_road_file`,
    resampled every ``--road-dx``) and checked to be fine enough to envelope over
    ``--contact-length``; None without ``--road``.

    Raises
    ------
    ValueError
        The file cannot be read as a road, naming it (one line); ``--road-dx`` without ``--road``.
    """
    if args.road is None:
        if args.road_dx is not None:
            raise ValueError(f"--road-dx {args.road_dx:g} m resamples --road: give --road FILE too")
        return None
    from qcar.studies.bump import read_road_file

    if not args.road.is_file():
        raise ValueError(f"--road {args.road}: {'not a file' if args.road.exists() else 'no such file'}")
    road = read_road_file(args.road, vehicle, dx=args.road_dx)
    spacing = float(road.distance[1] - road.distance[0])
    width = int(round(args.contact_length / spacing))
    if args.contact_length > 0.0 and width + 1 - width % 2 < 3:  # envelope()'s window, odd
        raise ValueError(f"--road {args.road}: samples {spacing:g} m apart are too few to envelope over "
                         f"--contact-length {args.contact_length:g} m; resample it with --road-dx "
                         f"{args.contact_length / 4:.3g} (or give --contact-length 0, a point contact)")
    return road


def own_road_settings(args: argparse.Namespace, driven, tracks: str) -> dict:
    """What summary.json's settings say of ``--road``: the file, the road the car drove and how."""
    return {"road_file": str(args.road), "road": driven.name, "road_tracks": tracks,
            "road_dx_m": args.road_dx, "road_length_m": driven.length}


def check_own_road(args: argparse.Namespace, vehicle, speeds: Sequence[float], times: Sequence[float]) -> None:
    """The runs over ``--road`` (``times`` [s], one per speed [km/h]) against what a run may
    take, and the memory of them all held until the study ends, before any work."""
    from qcar.studies.bump import is_full_car

    corners = 4 if is_full_car(vehicle) else 1
    longest = max(range(len(times)), key=lambda i: times[i])
    check_duration(times[longest], vehicle.simulation.timestep,
                   option=f"--road {args.road} at {speeds[longest]:g} km/h: a run of")
    check_memory(f"--road {args.road} at {len(speeds)} speeds", sum(times) * corners /
                 vehicle.simulation.timestep * BYTES_PER_STEP)


def _add_base_options(p: argparse.ArgumentParser) -> None:
    from qcar.damper import preset_names
    from qcar.envs import vehicle_preset_names

    group = p.add_argument_group("the damper and vehicle every case starts from")
    d = group.add_mutually_exclusive_group()
    d.add_argument("--preset", default="passenger_car", choices=preset_names(), help="damper preset")
    d.add_argument("--damper", type=Path, metavar="FILE.toml", help="damper parameter file (SI units)")
    v = group.add_mutually_exclusive_group()
    v.add_argument("--vehicle-preset", default="passenger_car", choices=vehicle_preset_names(), help="vehicle preset")
    v.add_argument("--vehicle", type=Path, metavar="FILE.toml", help="vehicle parameter file (SI units)")


def add_scenario_options(p: argparse.ArgumentParser, study: str, seed_help: str) -> None:
    """The road, model, process and output options the sweep and the uncertainty study share."""
    p.add_argument("--class", dest="road_class", type=road_class, default="C",
                   help="ISO 8608 road class A-H (either case)")
    p.add_argument("--speed", type=speed, default=80.0, metavar="KMH",
                   help=f"speed [km/h], from {MIN_SPEED_KMH:g} to {MAX_SPEED_KMH:g}")
    p.add_argument("--duration", type=positive("s"), default=20.0, metavar="S", help="simulated time per case [s]")
    p.add_argument("--seed", type=seed, default=0, help=seed_help)
    p.add_argument("--fidelity", default="dynamic", choices=("dynamic", "quasi-static", "linear"),
                   help="damper model of every case (linear: 1500 / 600 N s/m, for vehicle parameters)")
    p.add_argument("--contact-length", type=contact_length, default=0.2, metavar="M",
                   help="tyre enveloping: road averaged over this length [m], at most 0.5 m; 0 for a point contact")
    _add_base_options(p)
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="threads of the batch engine on this machine (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="run the batches as tasks on this Dask distributed scheduler (the [cluster] extra)")
    p.add_argument("--connect-timeout", type=positive("s"), default=20.0, metavar="S",
                   help="seconds for --scheduler to answer as a Dask scheduler before giving up")
    p.add_argument("--worker-timeout", type=positive("s"), default=60.0, metavar="S",
                   help="seconds to wait for the scheduler to have a worker, at the start and whenever all have left")
    add_out_option(p, f"results/{study}", "output folder; the same folder resumes the same study (locked while a "
                                          "run writes there: a second run into it refuses)")


# ---- loading ------------------------------------------------------------------------


def load_damper(args: argparse.Namespace):
    """The damper parameters ``--preset`` / ``--damper`` name (a file or a preset's name)."""
    from qcar.damper import load_parameters, preset, preset_names

    if args.damper is None and args.preset is None:
        from qcar.envs.semi_active import default_damper_params

        return default_damper_params()
    if args.damper is None:
        return preset(args.preset)
    if not args.damper.exists():
        if str(args.damper) in preset_names():
            return preset(str(args.damper))
        raise ValueError(f"--damper {args.damper}: neither a file nor a shipped preset "
                         f"({', '.join(preset_names())})")
    return load_parameters(args.damper)


FULL_CAR_VEHICLE = "full_car"
"""``--vehicle full_car``: the shipped full car (``envs/presets/full_car/passenger_car.toml``),
unless a file of that name is there."""

_FULL_CAR_TABLES = ("body", "geometry")  # what a full-car file has and a quarter-car file has not
_QUARTER_CAR_TABLES = ("masses", "suspension")


def vehicle_kind(path: Path) -> str | None:
    """What a vehicle parameter file holds, by its tables: ``"full"`` (a full car: [body] and
    [geometry]), ``"quarter"`` ([masses] or [suspension]) or None (neither).

    Raises
    ------
    ParameterError
        The file cannot be read or is not TOML (naming it).
    """
    tables = set(_tables(path))
    if set(_FULL_CAR_TABLES) <= tables:
        return "full"
    if tables & set(_QUARTER_CAR_TABLES):
        return "quarter"
    return None


def load_vehicle(args: argparse.Namespace, full_car: bool = False):
    """The vehicle parameters ``--vehicle-preset`` / ``--vehicle`` name.

    With ``full_car`` (a study that takes either car) ``--vehicle`` may name a full car:
    :data:`FULL_CAR_VEHICLE` or a file with the full car's tables (:func:`vehicle_kind`),
    which gives a :class:`qcar.envs.full_car.FullCarParameters`; a file of neither kind is
    refused naming it. Without, a full car is refused naming the command; every other file
    goes to the quarter car's loader, as it always did.
    """
    from qcar.envs import full_car_preset, load_full_car, load_vehicle as load, vehicle_preset

    if args.vehicle is None:
        return vehicle_preset(args.vehicle_preset)
    path = args.vehicle
    if path.is_file():
        kind = vehicle_kind(path)
    elif not path.exists() and str(path) == FULL_CAR_VEHICLE:
        kind = "full"
    elif full_car and not path.exists():
        raise ValueError(f"--vehicle {path}: no such file (give a vehicle parameter file, or {FULL_CAR_VEHICLE} for "
                         "the shipped full car)")
    else:
        kind = "quarter"  # the quarter car's loader says what is wrong with it
    if kind == "full" and not full_car:
        raise ValueError(f"--vehicle {path}: a full car; qcar {getattr(args, 'command', '')} takes a quarter car only "
                         "(qcar ride, bump, road, freq, sweep and uncertainty take either)")
    if kind == "full":
        return load_full_car(path) if path.is_file() else full_car_preset()
    if kind is None and full_car:
        with_tables = ", ".join(f"[{t}]" for t in _tables(path)) or "no tables"
        raise ValueError(
            f"--vehicle {path}: neither a quarter-car nor a full-car parameter file (a quarter-car file has the "
            f"tables [{_QUARTER_CAR_TABLES[0]}] and [{_QUARTER_CAR_TABLES[1]}], see envs/presets/passenger_car.toml; "
            f"a full-car file [{_FULL_CAR_TABLES[0]}] and [{_FULL_CAR_TABLES[1]}], see "
            f"envs/presets/full_car/passenger_car.toml); it has {with_tables}")
    return load(path)


def _tables(path: Path) -> list[str]:
    """The top-level tables of a TOML file (a ParameterError naming it if it cannot be read)."""
    from qcar.parameter_files import read_toml

    return [k for k, v in read_toml(path, "vehicle parameter file").items() if isinstance(v, dict)]


def bases(args: argparse.Namespace) -> dict:
    """The damper and vehicle every sweep case starts from, as plain dictionaries."""
    import dataclasses

    from qcar.damper.parameters import to_dict

    # the sweep and Monte-Carlo plans take a full-car base vehicle too
    return {"damper_base": to_dict(load_damper(args)),
            "vehicle_base": dataclasses.asdict(load_vehicle(args, full_car=True))}


def scenario(args: argparse.Namespace) -> dict:
    """Check the shared scenario options; the keyword arguments of a SweepPlan."""
    import os

    from qcar.envs import ISO8608_CLASSES

    if args.road_class.upper() not in ISO8608_CLASSES:
        raise ValueError(f"--class {args.road_class!r}: unknown ISO 8608 class (valid: A-H)")
    if args.duration <= 3.0:
        raise ValueError(f"--duration {args.duration!r} s must be > 3 s (the first 2 s are left out)")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers {args.workers}: must be >= 1")
    base = bases(args)
    # a batch's logs are bounded by the sweep's own memory cap, and its cases' figures are
    # computed one run at a time: what must fit is one run (on a cluster, its workers' memory
    # is theirs to judge)
    check_duration(args.duration, base["vehicle_base"]["simulation"]["timestep"], speed_kmh=args.speed,
                   speed_option="--speed", runs=0 if args.scheduler else 1)
    return {"road_class": args.road_class.upper(), "speed_kmh": args.speed, "duration": args.duration,
            "fidelity": args.fidelity, "contact_length": args.contact_length, **base}


def check_out(out: Path) -> None:
    """Create ``--out`` and make sure it can be written, before any long computation."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".qcar-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise OSError(f"--out {out}: cannot write there ({exc.strerror or exc})") from None


# ---- running ------------------------------------------------------------------------


def stream(writer, compute: Callable[[], Any], *finish_args):
    """Run a study whose writer streams its rows: on Ctrl-C or an error the writer still
    closes its files (marked interrupted, or with the error) before the exception goes on
    to :func:`execute`, which turns it into one line and an exit code."""
    try:
        result = compute()
    except KeyboardInterrupt:
        writer.finish(None, *finish_args, interrupted=True)
        raise
    except Exception as exc:
        writer.finish(None, *finish_args, error=str(exc))
        raise
    try:
        return result, writer.finish(result, *finish_args)
    except KeyboardInterrupt:  # while writing the summary or drawing the figures
        mark_interrupted(writer.out_dir / "summary.json", lambda: writer.finish(None, *finish_args, interrupted=True))
        raise


def mark_interrupted(summary: Path, fallback: Callable[[], Any]) -> None:
    """A Ctrl-C after the study's work, while its files were being finished: its
    ``summary.json`` says ``"interrupted": true`` (the rest of it kept as written); without
    one yet, ``fallback()`` writes it."""
    import json

    from qcar.studies._output import write_json

    try:
        data = json.loads(summary.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        data = None
    if isinstance(data, dict):
        data["interrupted"] = True
        write_json(summary, data)
    else:
        fallback()


def interrupted(args: argparse.Namespace, kept: str) -> int:
    """Report a Ctrl-C on stderr, with where what had finished is kept; exit code 130."""
    print(f"qcar {args.command}: interrupted; {kept}", file=sys.stderr)
    return 130


class Unsupported(RuntimeError):
    """This machine cannot run the command as asked (no display, no OpenGL): exit code 1."""


def execute(args: argparse.Namespace) -> int:
    """Run the parsed command; every failure becomes one line on stderr and an exit code
    (0 ok, 1 the model failed or the machine cannot do it, 2 bad input, 130 interrupted),
    never a traceback."""
    from qcar.damper import ParameterError

    try:
        return args.run(args)
    except KeyboardInterrupt:  # also while writing the summary or drawing
        return interrupted(args, f"what had finished is in {getattr(args, 'out', '.')}")
    except Unsupported as exc:
        print(f"qcar {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except (ParameterError, ValueError, TypeError, OSError) as exc:
        print(f"qcar {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:  # the damper model did not converge
        print(f"qcar {args.command}: failed: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:  # a last resort: one line, never a traceback
        print(f"qcar {args.command}: failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1


# ---- the printed table --------------------------------------------------------------


@dataclass(frozen=True)
class Column:
    """One column of a printed table.

    Attributes
    ----------
    title, unit : str
        The header and, on the line below it, the unit (a table whose units are all empty
        prints no unit line).
    width : int
        Characters; 0 for a free-width column (the comment at a line's end).
    value : callable
        The cell's value from the row's object.
    format : str
        Format spec of the value without the width (``".3f"``); empty for text.
    align : {">", "<"}
    sep : str
        What stands before the column (ignored for the first).
    """

    title: str
    unit: str
    width: int
    value: Callable[[Any], Any]
    format: str = ""
    align: str = ">"
    sep: str = " "

    def cell(self, value: Any, format: str | None = None) -> str:
        spec = f"{self.align}{self.width}" if self.width else ""
        return f"{value:{spec}{self.format if format is None else format}}"


def _line(columns: Sequence[Column], cells: Iterable[str]) -> str:
    return "".join((c.sep if i else "") + cell for i, (c, cell) in enumerate(zip(columns, cells)))


SEAT_COLUMNS = (
    Column("a_w", "m/s2", 6, lambda c: c.figures["a_w_m_s2"], ".3f"),
    Column("a_v", "m/s2", 6, lambda c: c.figures["a_v_m_s2"], ".3f"),
    Column("VDV", "m/s^1.75", 8, lambda c: c.figures["vdv_m_s1_75"], ".3f"),
    Column("SEAT", "-", 5, lambda c: c.figures["seat_effective_amplitude_transmissibility"], ".2f"),
    Column("pitch", "deg rms", 7, lambda c: c.figures["rms_pitch_deg"], ".2f"),
    Column("roll", "deg rms", 7, lambda c: c.figures["rms_roll_deg"], ".2f"),
)
"""A full car's figures at the seat (a_w of the seat surface, a_v, VDV, SEAT) and the body's
RMS pitch and roll, for the tables of the studies that drive it."""


def print_table(columns: Sequence[Column], rows: Iterable[Any]) -> None:
    """Print the header, the unit line (when a column has a unit) and a line per row."""
    print(_line(columns, (c.cell(c.title, "") for c in columns)))
    if any(c.unit for c in columns):
        # free-width columns without a unit end the unit line early (no trailing blanks)
        shown = list(columns)
        while shown and not shown[-1].width and not shown[-1].unit:
            shown.pop()
        print(_line(shown, (c.cell(c.unit, "") for c in shown)))
    for row in rows:
        print(_line(columns, (c.cell(c.value(row)) for c in columns)))
