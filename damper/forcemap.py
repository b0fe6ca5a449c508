"""Steady force map F(v, u) of the semi-active damper, and its inverse for controllers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .models import Damper, QuasiStaticDamper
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

    def _column(self, velocity: float) -> np.ndarray:
        """Forces at ``velocity`` (clamped to the table) for every tabulated command [N]."""
        v = self.velocities
        x = min(max(float(velocity), v[0]), v[-1])
        i = min(int(np.searchsorted(v, x, side="right")) - 1, v.size - 2)
        w = (x - v[i]) / (v[i + 1] - v[i])
        return (1.0 - w) * self.forces[i] + w * self.forces[i + 1]

    def force(self, velocity: float, command: float) -> float:
        """Bilinear interpolation of the map (clamped at the table edges) [N]."""
        u = min(max(float(command), self.commands[0]), self.commands[-1])
        return float(np.interp(u, self.commands, self._column(velocity)))

    def force_range(self, velocity: float) -> tuple[float, float]:
        """Forces at ``velocity`` with the valve at command 0 (passive) and 1 (softest) [N]."""
        column = self._column(velocity)
        return float(column[0]), float(column[-1])

    def command_for_force(self, velocity: float, desired_force: float) -> float:
        """Command that gives ``desired_force`` at ``velocity``, clipped to what is reachable.

        At a given velocity the force is monotone in the command (opening the bypass moves it
        toward the gas-and-friction force), so the signed column is inverted directly; a
        force beyond the passive one gives 0, one beyond the softest gives 1 (a semi-active
        damper cannot add energy).
        """
        column = self._column(velocity)
        if column[0] >= column[-1]:  # force falls with the command (rebound side)
            return float(np.interp(desired_force, column[::-1], self.commands[::-1]))
        return float(np.interp(desired_force, column, self.commands))


def tabulate_force_map(
    params: DamperParameters | None = None,
    velocities: np.ndarray | None = None,
    commands: np.ndarray | None = None,
    *,
    damper: Damper | None = None,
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
    damper : Damper, optional
        Tabulate this damper's settled force at mid-stroke instead (a copy of it is stepped),
        e.g. a :class:`qcar.damper.LinearDamper`; ``params`` is then not used.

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
    model = QuasiStaticDamper(params) if damper is None else damper.copy()
    forces = np.empty((v.size, u.size))
    for j, command in enumerate(u):
        for i, velocity in enumerate(v):
            model.reset(0.0, velocity, command)
            forces[i, j] = model.step(0.0, velocity, 1e-3, command)
    return ForceMap(velocities=v, commands=u, forces=forces)
