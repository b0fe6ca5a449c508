"""The subcommands of ``qcar``, one module each.

Each module defines ``add_parser(subparsers)``, which adds its parser (with ``run`` as its
default), and ``run(args) -> int``; a module may define ``prepare()``, called before any
parser is built, i.e. before MuJoCo is imported. The shared options, loading, table and
error handling are in :mod:`qcar.studies.commands.common`.
"""

from __future__ import annotations

from . import (animate, bench, bump, control, dyno, export_fmu, fit, freq, rate, ride, road, roll, sweep, uncertainty,
               view)

COMMANDS = {m.__name__.rsplit(".", 1)[1].replace("_", "-"): m
            for m in (ride, bump, road, freq, roll, sweep, uncertainty, control, dyno, fit, export_fmu, rate, bench,
                      view, animate)}
"""Subcommand name: its module, in the order ``qcar --help`` lists them."""

__all__ = ["COMMANDS", "prepare"]


def prepare(argv: list[str]) -> None:
    """Call the ``prepare()`` of the subcommand ``argv`` names, if it has one."""
    name = next((a for a in argv if not a.startswith("-")), None)
    hook = getattr(COMMANDS.get(name), "prepare", None)
    if hook is not None:
        hook()
