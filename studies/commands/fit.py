"""``qcar fit``: the damper identified from measured dyno data (:mod:`qcar.studies.fit`)."""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from .common import Column, add_damper_options, add_out_option, check_out, load_damper, print_table, subcommand

PARAMETER_COLUMNS = (
    Column("parameter", "", 42, lambda p: p["name"], align="<"),
    Column("start", "SI", 11, lambda p: p["start"], ".5g"),
    Column("fitted", "SI", 11, lambda p: p["fitted"], ".5g"),
    Column("change", "%", 8, lambda p: f"{p['change_pct']:+.1f}"),
    Column("std. error", "%", 10, lambda p: 100.0 * p["relative_standard_error"], ".2f"),
)
TEST_COLUMNS = (
    Column("test", "", 30, lambda t: t["test"], align="<"),
    Column("peak force", "N", 10, lambda t: t["peak_force_N"], ".0f"),
    Column("RMS residual", "N", 12, lambda t: t["rms_residual_N"], ".1f"),
    Column("of peak", "%", 8, lambda t: 100.0 * t["rms_residual_share"], ".2f"),
)


def parameter_option(text: str) -> tuple[str, tuple[float, float] | None]:
    """``NAME`` or ``NAME=LOW:HIGH`` (SI units)."""
    name, _, spec = text.partition("=")
    name = name.strip()
    if not name:
        raise argparse.ArgumentTypeError(f"'{text}': give a dotted parameter name, e.g. "
                                         "piston.rebound_valve.spring_preload[=40:90]")
    if not spec:
        return name, None
    parts = spec.split(":")
    try:
        lo, hi = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}': bounds {spec!r} must be LOW:HIGH in SI units") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise argparse.ArgumentTypeError(f"'{text}': bounds {lo!r} ... {hi!r} must be positive and increasing")
    return name, (lo, hi)


def add_parser(subparsers) -> None:
    from qcar.studies.fit import DEFAULT_BOUNDS, DEFAULT_PARAMETERS

    p = subcommand(
        subparsers, "fit", run, help="identify the damper's valve parameters from measured dyno data",
        description="Fits physical parameters of the damper (defaults: "
                    f"{', '.join(DEFAULT_PARAMETERS)}) to dyno recordings (CSV: time [s], position [m], "
                    "force [N], optionally temperature and a test column; the model is driven by the measured "
                    "position) and/or a characteristic table (CSV: velocity [m/s], rebound [N], compression [N]; "
                    "the quasi-static model's steady force), by scipy's bounded least squares from a preset or a "
                    "parameter file. Writes the fitted damper as damper_fitted.toml (every study takes it with "
                    "--damper), summary.json, parameters.csv (with standard errors), correlation.csv, tests.csv "
                    "(the residual of each test as a share of its peak force) and fit.png into --out.",
    )
    p.add_argument("recordings", nargs="*", type=Path, metavar="RECORDING.csv", help="dyno recordings")
    p.add_argument("--characteristic", type=Path, metavar="FILE.csv", help="a characteristic table to fit as well")
    p.add_argument("--param", dest="params", action="append", type=parameter_option, default=None,
                   metavar="NAME[=LOW:HIGH]",
                   help="a parameter to fit (dotted, as in the damper's TOML), optionally with its bounds in SI "
                        f"units (default {DEFAULT_BOUNDS[0]:g} to {DEFAULT_BOUNDS[1]:g} times its start); repeat "
                        "for more; replaces the default set")
    p.add_argument("--max-evaluations", type=int, default=400, metavar="N",
                   help="most model runs of the residual (default: %(default)s)")
    add_damper_options(p)
    add_out_option(p, "results/fit")


def run(args) -> int:
    from qcar.studies.fit import (DEFAULT_PARAMETERS, fit_damper, load_characteristic_csv, load_dyno_csv,
                                  write_fit)

    if not args.recordings and args.characteristic is None:
        raise ValueError("give dyno recordings (RECORDING.csv ...) or --characteristic FILE.csv")
    if args.fidelity == "linear":
        raise ValueError("--fidelity linear: a linear damper has no valve parameters to fit; use dynamic or "
                         "quasi-static")
    if not 1 <= args.max_evaluations <= 100_000:
        raise ValueError(f"--max-evaluations {args.max_evaluations}: must be from 1 to 100000")
    base = load_damper(args)
    recordings = [rec for path in args.recordings for rec in load_dyno_csv(path)]
    characteristic = load_characteristic_csv(args.characteristic) if args.characteristic is not None else None
    names = tuple(n for n, _ in args.params) if args.params else DEFAULT_PARAMETERS
    bounds = {n: b for n, b in (args.params or []) if b is not None}
    check_out(args.out)
    started = time.perf_counter()
    result = fit_damper(base, recordings, characteristic, names=names, bounds=bounds, fidelity=args.fidelity,
                        max_evaluations=args.max_evaluations)
    files = write_fit(result, recordings, characteristic, args.out)
    summary = result.summary()
    print(f"damper {base.name} ({args.fidelity}), {len(recordings)} recording(s)"
          f"{' and a characteristic' if characteristic is not None else ''}: {result.evaluations} model runs, "
          f"{result.seconds:.1f} s; {result.message}")
    print_table(PARAMETER_COLUMNS, summary["parameters"])
    print()
    print_table(TEST_COLUMNS, result.tests)
    for item in summary["poorly_determined"]:
        print(f"the data hardly determine: {item}")
    for item in summary["poorly_fitted"]:
        print(f"the fitted model misses: {item}: check the units and the damper the fit starts from, or free more "
              "parameters")
    print(f"\nwrote {len(files)} files to {args.out} in {time.perf_counter() - started:.1f} s")
    return 0
