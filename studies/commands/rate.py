"""``qcar rate``: the ISO 2631-1 figures of a measured acceleration recording (:mod:`qcar.studies.rate`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import Column, add_out_option, check_out, nonnegative, print_table, subcommand

AXIS_COLUMNS = (
    Column("axis", "", 5, lambda r: r["axis"], align="<"),
    Column("channel", "", 16, lambda r: _short(r["channel"]), align="<"),
    Column("weight", "", 6, lambda r: r["weighting"], align="<"),
    Column("a_w", "SI", 7, lambda r: r["a_w_m_s2_or_rad_s2"], ".4f"),
    Column("MTVV", "SI", 7, lambda r: r["mtvv_m_s2_or_rad_s2"], ".4f"),
    Column("VDV", "SI^1.75", 8, lambda r: r["vdv_m_s1_75_or_rad_s1_75"], ".4f"),
    Column("crest", "-", 6, lambda r: r["crest_factor"], ".2f"),
    Column("MTVV/a_w", "<= 1.5", 8, lambda r: r["mtvv_over_a_w"], ".3f"),
    Column("VDV/a_wT^.25", "<= 1.75", 12, lambda r: r["vdv_over_a_w_T_1_4"], ".3f"),
    Column("factor", "", 6, lambda r: "-" if r["factor_k_or_r_m_rad"] is None else f"{r['factor_k_or_r_m_rad']:.2f}"),
    Column("k a_w", "m/s2", 7, lambda r: "-" if r["k_a_w_m_s2"] is None else f"{r['k_a_w_m_s2']:.4f}"),
)
"""The printed table, a row per axis (SI: m/s^2 on x, y, z, rad/s^2 on roll, pitch, yaw)."""


def _short(text: str, width: int = 16) -> str:
    return text if len(text) <= width else text[: width - 1] + "~"


def axis_mapping(text: str) -> tuple[str, str]:
    """``AXIS=CHANNEL``: a seat-surface axis (x, y, z, roll, pitch, yaw) and the column or
    channel of the recording that holds it."""
    from qcar.studies.rate import AXES

    axis, sep, channel = text.partition("=")
    axis, channel = axis.strip().lower(), channel.strip()
    if not sep or not axis or not channel:
        raise argparse.ArgumentTypeError(f"'{text}' is not AXIS=CHANNEL (e.g. z=acc_z)")
    if axis not in AXES:
        raise argparse.ArgumentTypeError(f"'{text}': unknown axis {axis!r} (valid: {', '.join(AXES)})")
    return axis, channel


def add_parser(subparsers) -> None:
    p = subcommand(
        subparsers, "rate", run, help="ISO 2631-1 figures of a measured acceleration recording (CSV or MDF)",
        description="Rate a measured acceleration recording (a seat pad, a floor accelerometer) by the ISO 2631-1 "
                    "figures of the simulated runs: per axis the weighted RMS a_w (Wk on z, Wd on x and y, We on "
                    "roll, pitch and yaw), MTVV, VDV, the crest factor and whether the basic method suffices "
                    "(6.3); the axis factors and the vibration total value a_v with its likely comfort reaction "
                    "(Annex C), or the health factors (7.2). The recording: CSV with a header row, a time column "
                    "[s] and acceleration columns [m/s^2, rad/s^2], or ASAM MDF (.mf4, .mdf; the [mdf] extra). "
                    "It must be uniformly sampled at 250 Hz or more (never resampled here). A static 1 g needs no "
                    "option: the weightings' band limit removes it. Writes results.csv, summary.json and rate.png "
                    "into --out, and prints a table.",
    )
    p.add_argument("recording", type=Path, metavar="RECORDING",
                   help="the recording: .csv/.txt/.tsv (a header row, then a row per sample) or .mf4/.mdf")
    p.add_argument("--axis", dest="axes", type=axis_mapping, action="append", default=None, metavar="AXIS=CHANNEL",
                   help="map a column or channel to an axis (x, y, z in m/s^2; roll, pitch, yaw in rad/s^2), "
                        "repeated per axis, e.g. --axis z=acc_z --axis x=acc_x (default: the channels named "
                        "x, y, z, roll, pitch, yaw)%(default).0s")
    p.add_argument("--time", dest="time_column", default=None, metavar="COLUMN",
                   help="CSV: the time column [s] (default: the column named time, t or timestamp)%(default).0s")
    p.add_argument("--units", choices=("m/s2", "g"), default=None,
                   help="units of the x, y, z channels: g converts (g_n = 9.80665 m/s^2); m/s2 skips the check "
                        "that refuses a z channel whose mean is about 1 (default: m/s^2, or what an MDF channel "
                        "declares)%(default).0s")
    p.add_argument("--purpose", choices=("comfort", "health"), default="comfort",
                   help="the multiplying factors: comfort (8.2, rotation included) or health (7.2, translation only)")
    p.add_argument("--skip", type=nonnegative("s"), default=0.0, metavar="S",
                   help="seconds at the start left out of every figure [s] (the weighting's start-up: about 2 s)")
    add_out_option(p, "results/rate")


def run(args) -> int:
    from qcar.studies.rate import load_recording, rate_recording, write_rating

    axes = None
    if args.axes:
        axes = {}
        for axis, channel in args.axes:
            if axis in axes:
                raise ValueError(f"--axis {axis}={channel}: axis {axis} is already --axis {axis}={axes[axis]}")
            axes[axis] = channel
    if not args.recording.exists():
        raise ValueError(f"RECORDING {args.recording}: no such file")
    recording = load_recording(args.recording, axes, time_column=args.time_column, units=args.units)
    try:
        rating = rate_recording(recording, purpose=args.purpose, skip=args.skip)
    except ValueError as exc:
        if args.skip and "MTVV" in str(exc):
            raise ValueError(f"--skip {args.skip:g} s: {exc}") from None
        raise
    check_out(args.out)
    settings = {"recording": str(args.recording), "axes": axes, "time_column": args.time_column,
                "units": args.units, "purpose": args.purpose, "skip_s": args.skip}
    files = write_rating(rating, args.out, settings)
    rec = rating.recording
    print(f"{rec.path}: {', '.join(f'{a} = {c!r} [{rec.units[a]}]' for a, c in rec.channels.items())}; "
          f"{rec.sampling_rate:.6g} Hz, {rec.duration:.4g} s, rated over {rating.rated_duration:.4g} s"
          + (f" after {args.skip:g} s" if args.skip else ""))
    print_table(AXIS_COLUMNS, rating.rows())
    line = f"\nvibration total value a_v = {rating.vibration_total_value:.4f} m/s2 ({args.purpose} factors)"
    if rating.reaction is not None:
        line += f": {rating.reaction} (ISO 2631-1 Annex C)"
    else:
        line += f"; highest axis {rating.highest_axis} (ISO 2631-1 7.2.3)"
    print(line)
    for note in rating.notes:
        print(f"note: {note}")
    print(f"\nwrote {len(files)} files to {args.out}")
    return 0
