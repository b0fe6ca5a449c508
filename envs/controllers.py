"""Classic semi-active control laws, and controllers that turn them into valve commands.

The laws (functions) map the body velocity ``z_s'``, wheel velocity ``z_u'``, body
acceleration ``z_s''`` and the stroke velocity ``v_rel = z_s' - z_u'`` (extension positive) to
a damping coefficient between ``c_min`` and ``c_max`` [N s/m] (ride-standards.md,
"Semi-active control laws"). The controllers (classes) apply a law to measured signals and
turn the desired force into the damper's valve command through the damper's own steady force
map F(v, u) (:class:`damper.ForceMap`): a semi-active damper can only dissipate, so the force
it can give at ``v_rel`` lies between its passive (command 0) and softest (command 1)
characteristic, and the inverse map clips to that range.

Sign convention: the damper force is tension positive; it acts on the body as ``-F`` and on
the wheel as ``+F``. The ideal skyhook force on the body ``-c_sky z_s'`` is therefore the
damper force ``F = c_sky z_s'``, which a passive device can give only when it has the sign
of ``v_rel`` (``z_s' v_rel > 0``); likewise groundhook ``F = -c_gnd z_u'`` when
``-z_u' v_rel > 0``. A desired damping coefficient ``c`` means the force
``F = F_0 + c v_rel``, with ``F_0`` the map's force at rest (the gas force).

Each controller lists the signals it ``needs``; :meth:`Controller.policy` checks them against
the environment's observation and says which one is missing (body and wheel velocity are not
among a real car's default sensors: a car estimates them from its accelerometers).

References
----------
D. Karnopp, M. J. Crosby, R. A. Harwood, "Vibration control using semi-active force
generators", J. Eng. Industry 96 (1974) - skyhook. M. Valasek et al., "Extended groundhook",
Vehicle System Dynamics 28 (1997) - groundhook. M. Ahmadian, "Hybrid control for semi-active
suspensions" (hybrid skyhook-groundhook, 1999-2004). S. M. Savaresi, E. Silani, S. Bittanti,
"Acceleration-Driven-Damper (ADD)", J. Dyn. Sys. Meas. Control 127 (2005). S. M. Savaresi,
C. Spelta, "Mixed sky-hook and ADD", IEEE Trans. Control Systems Technology 15 (2007).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from damper.forcemap import ForceMap

__all__ = [
    "ADD",
    "SHADD",
    "Controller",
    "Groundhook",
    "HybridSkyGround",
    "Limits",
    "Passive",
    "Skyhook",
    "SkyhookContinuous",
    "acceleration_driven",
    "classic_controllers",
    "groundhook",
    "limits_from_map",
    "sh_add",
    "skyhook",
    "skyhook_continuous",
]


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


def limits_from_map(force_map: ForceMap, band: tuple[float, float] = (0.05, 1.0)) -> Limits:
    """The damping range of a semi-active damper from its force map [N s/m].

    ``c_max`` is the largest and ``c_min`` the smallest secant ``(F(v, u) - F_0) / v`` of the
    passive (u = 0) and softest (u = 1) characteristics over ``band[0] <= |v| <= band[1]``
    [m/s]. With these limits an on-off law's c_max asks for at least the passive force at
    every velocity (the inverse map gives command 0) and its c_min at most the softest
    (command 1), so on-off laws switch between the two ends of the valve.
    """
    v = force_map.velocities
    f0 = force_map.force(0.0, 0.0)
    keep = (np.abs(v) >= band[0]) & (np.abs(v) <= band[1])
    hard = (force_map.forces[keep, 0] - f0) / v[keep]
    soft = (force_map.forces[keep, -1] - f0) / v[keep]
    return Limits(c_min=float(max(soft.min(), 1e-6)), c_max=float(hard.max()))


def _positive(owner: str, key: str, value, unit: str = "N s/m") -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{owner}: {key} = {value!r} {unit} must be > 0")
    return float(value)


class Controller:
    """A semi-active controller: measured signals -> valve command in [0, 1].

    Subclasses set :attr:`name`, :attr:`needs` (the signals they read, by the names of the
    environment's observation) and implement :meth:`command`.
    """

    name: str = "controller"
    needs: tuple[str, ...] = ()

    def reset(self) -> None:
        """Forget any internal state (none for the classic laws)."""

    def command(self, signals: Mapping[str, float]) -> float:
        """Valve command for the current measurements (0: passive, hardest; 1: softest)."""
        raise NotImplementedError

    def policy(self, observation_names: Sequence[str]) -> Callable[[np.ndarray], np.ndarray]:
        """A function from the environment's observation to its action.

        Raises
        ------
        ValueError
            When the observation lacks a signal this controller needs; the message names it
            and the env keyword that adds it.
        """
        names = list(observation_names)
        missing = [s for s in self.needs if s not in names]
        if missing:
            raise ValueError(f"controller '{self.name}' needs {', '.join(missing)}, which the observation "
                             f"({', '.join(names)}) does not give: make the env with "
                             f"observe={tuple(missing)!r} (a real car estimates velocities from its "
                             "accelerometers)")
        index = {s: names.index(s) for s in self.needs}
        action = np.zeros(1, dtype=np.float32)

        def act(observation: np.ndarray) -> np.ndarray:
            action[0] = self.command({s: float(observation[i]) for s, i in index.items()})
            return action.copy()

        return act


class Passive(Controller):
    """A fixed valve command (0: the passive damper's own, hardest; 1: bypass open, softest)."""

    def __init__(self, command: float, name: str | None = None) -> None:
        if not (isinstance(command, (int, float)) and 0.0 <= command <= 1.0):
            raise ValueError(f"Passive: command = {command!r} must be in [0, 1]")
        self.fixed = float(command)
        self.name = name or f"passive u={command:g}"

    def command(self, signals: Mapping[str, float]) -> float:
        return self.fixed


class _MapController(Controller):
    """A law giving a desired damping coefficient, applied through the force map."""

    def __init__(self, force_map: ForceMap, limits: Limits | None = None) -> None:
        if not isinstance(force_map, ForceMap):
            raise TypeError(f"{type(self).__name__}: force_map must be a damper.ForceMap "
                            "(damper.tabulate_force_map(params))")
        self.force_map = force_map
        self.limits = limits_from_map(force_map) if limits is None else limits
        self._f0 = force_map.force(0.0, 0.0)

    def _for_force(self, stroke_velocity: float, damping_force: float) -> float:
        return self.force_map.command_for_force(stroke_velocity, self._f0 + damping_force)

    def _for_coefficient(self, stroke_velocity: float, coefficient: float) -> float:
        return self._for_force(stroke_velocity, coefficient * stroke_velocity)


class Skyhook(_MapController):
    """On-off skyhook (Karnopp 1974): hardest when ``z_s' v_rel > 0``, else softest."""

    name = "skyhook"
    needs = ("body_velocity", "stroke_velocity")

    def command(self, signals: Mapping[str, float]) -> float:
        v = signals["stroke_velocity"]
        return self._for_coefficient(v, skyhook(signals["body_velocity"], v, self.limits))


class SkyhookContinuous(_MapController):
    """Continuous (clipped) skyhook: damper force ``c_sky z_s'`` where it dissipates, else softest.

    Parameters
    ----------
    force_map : ForceMap
    c_sky : float
        Skyhook coefficient [N s/m].
    """

    name = "skyhook continuous"
    needs = ("body_velocity", "stroke_velocity")

    def __init__(self, force_map: ForceMap, c_sky: float, limits: Limits | None = None) -> None:
        super().__init__(force_map, limits)
        self.c_sky = _positive("SkyhookContinuous", "c_sky", c_sky)

    def command(self, signals: Mapping[str, float]) -> float:
        zs, v = signals["body_velocity"], signals["stroke_velocity"]
        if zs * v > 0.0:
            return self._for_force(v, self.c_sky * zs)
        return 1.0


class Groundhook(_MapController):
    """On-off groundhook (Valasek 1997): hardest when ``-z_u' v_rel > 0``, else softest."""

    name = "groundhook"
    needs = ("wheel_velocity", "stroke_velocity")

    def command(self, signals: Mapping[str, float]) -> float:
        v = signals["stroke_velocity"]
        return self._for_coefficient(v, groundhook(signals["wheel_velocity"], v, self.limits))


class HybridSkyGround(_MapController):
    """Hybrid skyhook-groundhook (Ahmadian): ``F = alpha c_sky s_sky + (1 - alpha) c_gnd s_gnd``.

    ``s_sky = z_s'`` where ``z_s' v_rel > 0`` (else 0) and ``s_gnd = -z_u'`` where
    ``-z_u' v_rel > 0`` (else 0); alpha = 1 is skyhook, 0 groundhook.
    """

    name = "hybrid sky-ground"
    needs = ("body_velocity", "wheel_velocity", "stroke_velocity")

    def __init__(self, force_map: ForceMap, c_sky: float, c_ground: float, alpha: float = 0.5,
                 limits: Limits | None = None) -> None:
        super().__init__(force_map, limits)
        self.c_sky = _positive("HybridSkyGround", "c_sky", c_sky)
        self.c_ground = _positive("HybridSkyGround", "c_ground", c_ground)
        if isinstance(alpha, bool) or not (isinstance(alpha, (int, float)) and 0.0 <= alpha <= 1.0):
            raise ValueError(f"HybridSkyGround: alpha = {alpha!r} must be in [0, 1]")
        self.alpha = float(alpha)

    def command(self, signals: Mapping[str, float]) -> float:
        zs, zu, v = signals["body_velocity"], signals["wheel_velocity"], signals["stroke_velocity"]
        sky = zs if zs * v > 0.0 else 0.0
        ground = -zu if -zu * v > 0.0 else 0.0
        force = self.alpha * self.c_sky * sky + (1.0 - self.alpha) * self.c_ground * ground
        if force == 0.0:
            return 1.0
        return self._for_force(v, force)


class ADD(_MapController):
    """Acceleration-driven damper (Savaresi et al. 2005): hardest when ``z_s'' v_rel > 0``.

    Needs only a real car's default sensors (body accelerometer and stroke sensor).
    """

    name = "ADD"
    needs = ("body_acceleration", "stroke_velocity")

    def command(self, signals: Mapping[str, float]) -> float:
        v = signals["stroke_velocity"]
        return self._for_coefficient(v, acceleration_driven(signals["body_acceleration"], v, self.limits))


class SHADD(_MapController):
    """SH-ADD (Savaresi and Spelta 2007): ADD above the crossover frequency, skyhook below.

    Parameters
    ----------
    force_map : ForceMap
    crossover : float
        Crossover ``alpha`` [rad/s]: the frequency where skyhook and ADD filter the body
        acceleration equally (Savaresi and Spelta tune it per car).
    """

    name = "SH-ADD"
    needs = ("body_velocity", "body_acceleration", "stroke_velocity")

    def __init__(self, force_map: ForceMap, crossover: float, limits: Limits | None = None) -> None:
        super().__init__(force_map, limits)
        self.crossover = _positive("SHADD", "crossover", crossover, "rad/s")

    def command(self, signals: Mapping[str, float]) -> float:
        v = signals["stroke_velocity"]
        c = sh_add(signals["body_velocity"], signals["body_acceleration"], v, self.limits, self.crossover)
        return self._for_coefficient(v, c)


def classic_controllers(vehicle, force_map: ForceMap) -> list[Controller]:
    """The classic set with defaults tuned from the car, as the comparison uses them.

    * passive soft / medium / hard: commands 1, 0.5, 0;
    * skyhook coefficient ``c_sky = 2 sqrt(k_s m_s)`` (critical damping of the body on its
      spring: the usual starting point, Karnopp 1974);
    * groundhook coefficient ``c_gnd = sqrt((k_s + k_t) m_u)`` (half the wheel's critical
      damping);
    * hybrid with alpha = 0.5;
    * SH-ADD crossover ``alpha = 2 pi sqrt(f_body f_wheel)``, the geometric mean of the
      body and wheel-hop frequencies (between the band where skyhook and the band where
      ADD filters best; Savaresi and Spelta tune it per car).

    Parameters
    ----------
    vehicle : envs.vehicle.VehicleParameters
    force_map : ForceMap
        The car's damper map (:func:`damper.tabulate_force_map`).
    """
    m_s, m_u = vehicle.masses.sprung, vehicle.masses.unsprung
    k_s, k_t = vehicle.suspension.spring_rate, vehicle.tyre.rate
    c_sky = 2.0 * math.sqrt(k_s * m_s)
    c_ground = math.sqrt((k_s + k_t) * m_u)
    crossover = 2.0 * math.pi * math.sqrt(vehicle.body_frequency * vehicle.wheel_hop_frequency)
    return [
        Passive(1.0, "passive soft"),
        Passive(0.5, "passive medium"),
        Passive(0.0, "passive hard"),
        Skyhook(force_map),
        SkyhookContinuous(force_map, c_sky),
        Groundhook(force_map),
        HybridSkyGround(force_map, c_sky, c_ground, 0.5),
        ADD(force_map),
        SHADD(force_map, crossover),
    ]
