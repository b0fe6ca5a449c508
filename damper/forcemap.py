"""Steady force map F(v, u) of the semi-active damper, and its inverse for controllers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .models import QuasiStaticDamper
from .parameters import DamperParameters

__all__ = ["ForceMap", "tabulate_force_map"]


@dataclass(frozen=True)
class ForceMap:
    """Tabulated steady rod force [N] over stroke velocity [m/s] and valve command [-].

    Attributes
    ----------
    velocities : ndarray, shape (n_v,)
        Increasing stroke velocities [m/s] (positive: rebound).
    commands : ndarray, shape (n_u,)
        Increasing commands in [0, 1] (0: passive, 1: bypass fully open).
    forces : ndarray, shape (n_v, n_u)
        Rod force at mid-stroke, valve settled, tension positive [N].
    """

    velocities: np.ndarray
    commands: np.ndarray
    forces: np.ndarray

    def force(self, velocity: float, command: float) -> float:
        """Bilinear interpolation of the map (clamped at the table edges) [N]."""
        v = np.clip(velocity, self.velocities[0], self.velocities[-1])
        u = np.clip(command, self.commands[0], self.commands[-1])
        column = np.array([np.interp(v, self.velocities, self.forces[:, j]) for j in range(self.commands.size)])
        return float(np.interp(u, self.commands, column))

    def command_for_force(self, velocity: float, desired_force: float) -> float:
        """Command that gives ``desired_force`` at ``velocity``, clipped to what is reachable.

        The bypass can only lower the magnitude of the force at a given velocity, so the
        result is 0 when more than the passive force is asked for and 1 when less than the
        softest force is asked for (a semi-active damper cannot push).
        """
        v = np.clip(velocity, self.velocities[0], self.velocities[-1])
        column = np.array([np.interp(v, self.velocities, self.forces[:, j]) for j in range(self.commands.size)])
        # |F| decreases with the command: interpolate on the reversed, increasing magnitude
        magnitude = np.abs(column[::-1])
        target = abs(desired_force) if np.sign(desired_force) == np.sign(column[0]) else 0.0
        return float(np.clip(np.interp(target, magnitude, self.commands[::-1]), 0.0, 1.0))


def tabulate_force_map(
    params: DamperParameters | None = None,
    velocities: np.ndarray | None = None,
    commands: np.ndarray | None = None,
) -> ForceMap:
    """Tabulate F(v, u) with the quasi-static model (steady flow, settled valve, x = 0).

    Parameters
    ----------
    params : DamperParameters, optional
        Defaults to the ``passenger_car`` preset.
    velocities : array_like, optional
        Stroke velocities [m/s]; default 81 points over -1.5 ... 1.5 m/s.
    commands : array_like, optional
        Commands in [0, 1]; default 11 points.

    Returns
    -------
    ForceMap
    """
    v = np.linspace(-1.5, 1.5, 81) if velocities is None else np.asarray(velocities, dtype=float)
    u = np.linspace(0.0, 1.0, 11) if commands is None else np.asarray(commands, dtype=float)
    if v.ndim != 1 or v.size < 2 or np.any(np.diff(v) <= 0) or not np.all(np.isfinite(v)):
        raise ValueError("tabulate_force_map: velocities must be a finite, increasing 1-D array of >= 2 values")
    if u.ndim != 1 or u.size < 2 or np.any(np.diff(u) <= 0) or u[0] < 0 or u[-1] > 1:
        raise ValueError("tabulate_force_map: commands must be increasing values in [0, 1], at least 2")
    model = QuasiStaticDamper(params)
    forces = np.empty((v.size, u.size))
    for j, command in enumerate(u):
        for i, velocity in enumerate(v):
            model.reset(0.0, velocity, command)
            forces[i, j] = model.step(0.0, velocity, 1e-3, command)
    return ForceMap(velocities=v, commands=u, forces=forces)
