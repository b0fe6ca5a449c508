"""Classic semi-active control laws: the desired damping coefficient from the car's motion.

Each law maps the body velocity ``z_s'``, wheel velocity ``z_u'``, body acceleration
``z_s''`` and the stroke velocity ``v_rel = z_s' - z_u'`` to a damping coefficient between
``c_min`` and ``c_max`` [N s/m] (ride-standards.md, "Semi-active control laws"). Mapping a
coefficient to the damper's valve command goes through the damper's own force map
(:class:`damper.ForceMap`), because a semi-active damper can only dissipate: the force it
can give at ``v_rel`` lies between its softest and hardest characteristic.

References
----------
D. Karnopp, M. J. Crosby, R. A. Harwood, "Vibration control using semi-active force
generators", J. Eng. Industry 96 (1974) - skyhook. M. Valasek et al., "Extended groundhook",
Vehicle System Dynamics 28 (1997). S. M. Savaresi, E. Silani, S. Bittanti, "Acceleration-
Driven-Damper (ADD)", J. Dyn. Sys. Meas. Control 127 (2005). S. M. Savaresi, C. Spelta,
"Mixed sky-hook and ADD", IEEE Trans. Control Systems Technology 15 (2007).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Limits", "acceleration_driven", "groundhook", "sh_add", "skyhook", "skyhook_continuous"]


@dataclass(frozen=True)
class Limits:
    """Softest and hardest damping the damper can give [N s/m], ``0 < c_min < c_max``."""

    c_min: float
    c_max: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.c_min) and math.isfinite(self.c_max) and 0.0 < self.c_min < self.c_max):
            raise ValueError(f"damping limits c_min = {self.c_min!r}, c_max = {self.c_max!r} N s/m: "
                             "need 0 < c_min < c_max")


def skyhook(body_velocity: float, stroke_velocity: float, limits: Limits) -> float:
    """On-off skyhook (Karnopp): c_max when ``z_s' v_rel > 0``, else c_min."""
    return limits.c_max if body_velocity * stroke_velocity > 0.0 else limits.c_min


def skyhook_continuous(body_velocity: float, stroke_velocity: float, limits: Limits, c_sky: float) -> float:
    """Continuous (clipped) skyhook: ``clip(c_sky z_s' / v_rel, c_min, c_max)`` when
    ``z_s' v_rel > 0``, else c_min."""
    if body_velocity * stroke_velocity > 0.0:
        return min(max(c_sky * body_velocity / stroke_velocity, limits.c_min), limits.c_max)
    return limits.c_min


def groundhook(wheel_velocity: float, stroke_velocity: float, limits: Limits) -> float:
    """On-off groundhook: c_max when ``-z_u' v_rel > 0``, else c_min."""
    return limits.c_max if -wheel_velocity * stroke_velocity > 0.0 else limits.c_min


def acceleration_driven(body_acceleration: float, stroke_velocity: float, limits: Limits) -> float:
    """Acceleration-driven damping (ADD, Savaresi 2005): c_max when ``z_s'' v_rel > 0``."""
    return limits.c_max if body_acceleration * stroke_velocity > 0.0 else limits.c_min


def sh_add(body_velocity: float, body_acceleration: float, stroke_velocity: float, limits: Limits,
           crossover: float) -> float:
    """SH-ADD (Savaresi and Spelta 2007): ADD where ``z_s''^2 > alpha^2 z_s'^2`` (motion above
    the crossover frequency ``alpha`` [rad/s]), skyhook elsewhere."""
    if body_acceleration**2 > crossover**2 * body_velocity**2:
        return acceleration_driven(body_acceleration, stroke_velocity, limits)
    return skyhook(body_velocity, stroke_velocity, limits)
