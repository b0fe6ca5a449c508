"""``qcar export-fmu``: the damper as an FMI 2.0 co-simulation FMU (:mod:`qcar.studies.fmu`)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from .common import Unsupported, add_damper_options, check_out, load_damper, subcommand


def fmu_path(text: str) -> Path:
    """The file to write: a ``.fmu`` (FMI 2.0 names the archive so)."""
    path = Path(text)
    if path.suffix.lower() != ".fmu" or not path.stem:
        raise argparse.ArgumentTypeError(f"'{text}' must be a .fmu file (e.g. damper.fmu)")
    return path


def add_parser(subparsers) -> None:
    p = subcommand(
        subparsers, "export-fmu", run, help="the damper as an FMI 2.0 co-simulation FMU (Simulink, Modelica, ...)",
        description="Writes the hydraulic damper as an FMI 2.0 co-simulation FMU: inputs stroke position [m], "
                    "stroke velocity [m/s] and valve command [-]; outputs rod force [N] and the three chamber "
                    "pressures [Pa]; every number of the damper's parameter file an FMU parameter of the same "
                    "dotted name (gas.charge_pressure, ...), checked when the FMU is initialised. The FMU runs the "
                    "damper in Python: where it runs, Python (the version it was exported with) must import qcar, "
                    "and a host that is not Python must load Python's library (Linux: "
                    "LD_PRELOAD=libpython3.X.so; the limits are in qcar.studies.fmu). Needs pythonfmu (pip install "
                    "'qcar-ride[fmu]').",
    )
    add_damper_options(p)
    p.add_argument("--out", type=fmu_path, required=True, metavar="FILE.fmu",
                   help="the FMU to write (its folder is created; a file there is replaced)")


def run(args) -> int:
    from qcar.studies.fmu import FIDELITIES, MissingDependency, export_fmu, fmu_summary

    if args.fidelity not in FIDELITIES:
        raise ValueError(f"--fidelity {args.fidelity}: an FMU holds a hydraulic damper (valid: "
                         f"{', '.join(FIDELITIES)}; the linear reference has no parameters or pressures to export)")
    params = load_damper(args)
    try:
        check_out(args.out.parent)
    except OSError as exc:
        raise OSError(f"--out {args.out}: {str(exc).split(': ', 1)[-1]}") from None
    started = time.perf_counter()
    try:
        path = export_fmu(params, args.out, args.fidelity)
    except MissingDependency as exc:
        raise Unsupported(str(exc)) from None
    summary = fmu_summary(path)
    print(f"{summary['model_name']}: damper {params.name} ({args.fidelity}), FMI {summary['fmi_version']} "
          f"co-simulation, {summary['input']} inputs, {summary['output']} outputs, {summary['parameter']} parameters")
    print(f"wrote {path} in {time.perf_counter() - started:.1f} s (runs where Python can import qcar)")
    return 0
