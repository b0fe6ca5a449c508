"""Full-car (7-DOF ride) parameters and the MuJoCo model built from them through MjSpec.

The MJCF file ``models/full_car.xml`` owns the structure (bodies, joints, tendons, actuators,
sites, names); this module owns the numbers: it loads a TOML preset, validates it with the
project's parameter machinery (:func:`qcar.parameter_files.build_parameters`, as
:mod:`qcar.envs.vehicle` does for the quarter car) and applies it with ``mujoco.MjSpec``,
placing the bodies at static equilibrium.

Coordinates: x forward, y left, z up, road surface at z = 0. The body's origin is its centre
of gravity (CG), ``cg_to_front_axle`` = a behind the front axle and b = L - a ahead of the
rear axle, ``cg_height`` = h above the road. Its degrees of freedom are heave ``body_z``
(slide, m), pitch ``body_pitch`` (hinge about +y through the CG, rad, nose down positive) and
roll ``body_roll`` (hinge about +x at road level below the CG, rad, left side up positive).
Each wheel slides vertically on its own joint ``wheel_<corner>_z``. All joints are zero at
static equilibrium.

Corner kinematics (small angles, the textbook 7-DOF ride model: Gillespie 1992, ch. 5;
Jazar 2008, ch. 15): the body's vertical displacement at corner i, at (x_i, y_i), is
``z - x_i theta + y_i phi``. Each suspension element is a fixed tendon over the joint
coordinates with exactly these coefficients, so its length is the corner's stroke
``z - x_i theta + y_i phi - z_wi``. This is why fixed tendons and not spatial tendons between
sites: the springs' potential is then exactly quadratic in the coordinates, so the model is
exactly the linear 7-DOF model for the linear tests (eigenfrequencies, roll gradient) and its
mechanical energy is conserved exactly with the dampers off; the geometric error against a
strut between the real corner points is of order the angle squared (6e-4 of the stroke at
2 deg of roll), and a spatial tendon would add a length that is a distance (always positive,
nonlinear in the body's lateral swing about the roll centre).

Roll centre: at road level (no anti-roll geometry), so the roll hinge lies on the road and
the lateral inertial load at the CG, height h above it, has the roll moment ``m_s a_y h``;
gravity acting on the rolled body adds ``m_s g h phi`` (Milliken & Milliken 1995, ch. 18).
Pitch is about the CG (no anti-dive or anti-squat geometry).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import mujoco

from qcar.models import model_path
from qcar.parameter_files import ParameterError, build_parameters, quantity, read_toml, replace_dotted

from .vehicle import (DEAD_BAND_END, GRAVITY, INTEGRATORS, SUSPENSION_LENGTH, BumpStops, Simulation, Tyre,
                      stop_dead_bands, travel_problems)

__all__ = [
    "CORNERS",
    "DRIVER_SEAT",
    "FullCarLayout",
    "FullCarParameters",
    "build_full_car_model",
    "build_full_car_spec",
    "full_car_from_dict",
    "full_car_layout",
    "full_car_preset",
    "load_full_car",
]

CORNERS = ("fl", "fr", "rl", "rr")
"""Corner names: front left, front right, rear left, rear right (element-name suffixes)."""

DRIVER_SEAT = (1.1, 0.37, 0.0)
"""Driver's seat mount (site ``driver_seat``) in the body frame [m]: behind the front axle,
left of the centre line, at CG height (:mod:`qcar.envs.seat` takes its accelerations here)."""


@dataclass(frozen=True)
class Body:
    """Sprung body: mass, inertia about its CG and CG position."""

    mass: float = quantity("kg", "positive", "sprung mass m_s (the car less its four unsprung masses)")
    pitch_inertia: float = quantity("kg m^2", "positive", "pitch moment of inertia I_y about the CG")
    roll_inertia: float = quantity("kg m^2", "positive", "roll moment of inertia I_x about the CG")
    cg_height: float = quantity("m", "positive", "CG height h above the road at rest (the roll arm: roll centre on the road)")
    cg_to_front_axle: float = quantity("m", "positive", "CG to front axle a (CG to rear axle b = wheelbase - a)")


@dataclass(frozen=True)
class Geometry:
    """Wheel positions."""

    wheelbase: float = quantity("m", "positive", "front to rear axle L")
    front_track: float = quantity("m", "positive", "front wheel centre to wheel centre t_f")
    rear_track: float = quantity("m", "positive", "rear wheel centre to wheel centre t_r")


@dataclass(frozen=True)
class Axle:
    """One axle's corners (left and right alike) and its anti-roll bar."""

    unsprung_mass: float = quantity("kg", "positive", "per corner: wheel, hub, brake and half the links")
    spring_rate: float = quantity("N/m", "positive", "per corner: wheel rate of the spring (motion ratio 1)")
    anti_roll_bar_rate: float = quantity("N/m", "nonnegative",
                                         "wheel rate of the bar with the other wheel of the axle held: force at "
                                         "each wheel per metre of the left-minus-right stroke difference")


@dataclass(frozen=True)
class Travel:
    """Travel from the static position to the bump stops, at every corner."""

    compression_travel: float = quantity("m", "positive", "static position to compression-stop contact")
    rebound_travel: float = quantity("m", "positive", "static position to rebound-stop contact")


@dataclass(frozen=True)
class FullCarParameters:
    """Complete full-car parameter set (see ``envs/presets/full_car/passenger_car.toml``)."""

    body: Body
    geometry: Geometry
    front: Axle
    rear: Axle
    travel: Travel
    bump_stops: BumpStops
    tyre: Tyre
    simulation: Simulation
    name: str = "custom"

    @property
    def cg_to_rear_axle(self) -> float:
        """b = L - a [m]."""
        return self.geometry.wheelbase - self.body.cg_to_front_axle

    def corner_position(self, corner: str) -> tuple[float, float]:
        """(x_i, y_i) of a corner's wheel centre relative to the CG [m]."""
        front = corner[0] == "f"
        x = self.body.cg_to_front_axle if front else -self.cg_to_rear_axle
        track = self.geometry.front_track if front else self.geometry.rear_track
        return x, (track / 2 if corner[1] == "l" else -track / 2)

    def axle(self, corner: str) -> Axle:
        """The :class:`Axle` of a corner (``"fl"`` ... ``"rr"``)."""
        return self.front if corner[0] == "f" else self.rear

    def roll_stiffness(self, axle: str, *, with_tyres: bool = False, extra_spring_rate: float = 0.0) -> float:
        """An axle's roll stiffness at the body [N m/rad]: springs and bar, tyres rigid, or
        (``with_tyres``) in series with the tyres.

        ``K_phi = ((k_s + k_extra) / 2 + k_b) t^2`` (Gillespie 1992, ch. 8, roll rate;
        Milliken & Milliken 1995, ch. 18): two springs at +-t/2 and the bar on the stroke
        difference t phi; the tyres' roll stiffness is ``k_t t^2 / 2``. ``extra_spring_rate``
        [N/m] stiffens each corner's spring (a damper's gas spring).
        """
        a = self.front if axle == "front" else self.rear
        t = self.geometry.front_track if axle == "front" else self.geometry.rear_track
        suspension = ((a.spring_rate + extra_spring_rate) / 2 + a.anti_roll_bar_rate) * t * t
        return series_stiffness(suspension, self.tyre.rate * t * t / 2) if with_tyres else suspension

    def replace(self, **changes: Any) -> "FullCarParameters":
        """A validated copy with dotted fields changed, e.g. ``replace(**{"body.mass": 1300})``."""
        return full_car_from_dict(replace_dotted(self, changes, "full car"), "replace()")


def _checks(car: FullCarParameters) -> list[str]:
    """Cross-field rules, each problem naming the field and its value."""
    problems = []
    a, L = car.body.cg_to_front_axle, car.geometry.wheelbase
    if a >= L:
        problems.append(f"body.cg_to_front_axle = {a!r}: must be < geometry.wheelbase = {L!r} m "
                        f"(the CG lies between the axles)")
    problems += travel_problems("travel", car.travel, car.bump_stops)
    if problems:  # the rest needs a valid CG position
        return problems
    layout = full_car_layout(car)
    for axle, deflection in (("front", layout.tyre_deflection[0]), ("rear", layout.tyre_deflection[2])):
        if deflection >= 0.5 * car.tyre.radius:
            problems.append(f"tyre.rate = {car.tyre.rate!r}: static {axle} tyre deflection {deflection:.3g} m "
                            f"exceeds half the radius {car.tyre.radius!r} m")
    # roll stability: the springs, bars and tyres must hold the body up against gravity's
    # overturning moment m g h phi about the roll centre
    total = car.roll_stiffness("front", with_tyres=True) + car.roll_stiffness("rear", with_tyres=True)
    overturning = car.body.mass * GRAVITY * car.body.cg_height
    if total <= overturning:
        problems.append(f"body.cg_height = {car.body.cg_height!r}: the body rolls over under its own weight (roll "
                        f"stiffness {total:.4g} N m/rad <= m_s g h = {overturning:.4g} N m/rad)")
    return problems


def series_stiffness(k1: float, k2: float) -> float:
    """Two springs in series: ``k1 k2 / (k1 + k2)``."""
    return k1 * k2 / (k1 + k2)


def full_car_from_dict(data: Any, source: str) -> FullCarParameters:
    """Build and validate :class:`FullCarParameters` from a nested dict (as a TOML file holds
    it); every problem is one :class:`qcar.parameter_files.ParameterError` prefixed by ``source``."""
    return build_parameters(FullCarParameters, data, source, _checks)


def load_full_car(path: str | Path) -> FullCarParameters:
    """Read a full-car TOML file (see ``envs/presets/full_car/passenger_car.toml``).

    Raises
    ------
    ParameterError
        Naming the file, the field and the value, for any unknown, missing, non-finite or
        non-physical entry.
    """
    path = Path(path)
    data = read_toml(path, "full car parameter file")
    data.setdefault("name", path.stem)
    return full_car_from_dict(data, str(path))


def full_car_preset(name: str = "passenger_car") -> FullCarParameters:
    """A shipped full-car preset by name (``envs/presets/full_car/<name>.toml``; beside the
    quarter-car presets' folder, so that neither kind lists the other's)."""
    folder = resources.files("qcar.envs") / "presets" / "full_car"
    if not (folder / f"{name}.toml").is_file():
        shipped = sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))
        raise ParameterError(f"unknown full car preset '{name}' (valid: {', '.join(shipped)})")
    with resources.as_file(folder / f"{name}.toml") as path:
        return load_full_car(path)


@dataclass(frozen=True)
class FullCarLayout:
    """Static equilibrium of the full car, per corner in :data:`CORNERS` order."""

    corner_load: tuple[float, ...]  # sprung weight on each corner's spring [N]
    hub_height: tuple[float, ...]  # wheel hub above the road at rest [m]
    tyre_deflection: tuple[float, ...]  # static tyre deflection [m]
    suspension_free_extension: tuple[float, ...]  # spring free length minus design length [m]


def full_car_layout(car: FullCarParameters, damper_static_force: float | tuple = 0.0) -> FullCarLayout:
    """Static equilibrium: the springs' free lengths that hold the body at its design position.

    The body's weight splits by the lever rule between the axles (front ``m_s g b / L``, rear
    ``m_s g a / L``) and evenly left-right (the CG is on the centre line); at rest the body has
    no pitch or roll moment then, and the anti-roll bars are untwisted. Per corner, as
    :func:`qcar.envs.vehicle.static_layout`: ``k_s e_free - F_d0 = F_corner`` with the
    damper's static rod force ``F_d0`` (tension positive), and ``k_t d_t = F_corner + m_u g``.

    Parameters
    ----------
    car : FullCarParameters
    damper_static_force : float or sequence of 4 floats
        Each damper's rod force at rest at mid-stroke [N], tension positive (the gas force);
        one for all, or one per corner in :data:`CORNERS` order.
    """
    m, a, L = car.body.mass, car.body.cg_to_front_axle, car.geometry.wheelbase
    b = L - a
    forces = _per_corner(damper_static_force)
    loads, hubs, deflections, free = [], [], [], []
    for corner, static_force in zip(CORNERS, forces):
        axle = car.axle(corner)
        load = m * GRAVITY * (b if corner[0] == "f" else a) / (2 * L)
        deflection = (load + axle.unsprung_mass * GRAVITY) / car.tyre.rate
        loads.append(load)
        deflections.append(deflection)
        hubs.append(car.tyre.radius - deflection)
        free.append((load + static_force) / axle.spring_rate)
    return FullCarLayout(tuple(loads), tuple(hubs), tuple(deflections), tuple(free))


def _per_corner(value) -> tuple[float, ...]:
    """One float per corner from one for all or a sequence of four (each finite)."""
    values = (value,) * len(CORNERS) if isinstance(value, (int, float)) else tuple(value)
    if len(values) != len(CORNERS):
        raise ValueError(f"damper_static_force: {len(values)} values; give one, or one per corner {CORNERS}")
    for corner, v in zip(CORNERS, values):
        if not math.isfinite(v):
            raise ValueError(f"damper_static_force[{corner}] = {v!r} N must be finite")
    return tuple(float(v) for v in values)


def build_full_car_model(car: FullCarParameters, *, damper_static_force: float | tuple = 0.0,
                         suspension_damping: float = 0.0) -> mujoco.MjModel:
    """Compile ``models/full_car.xml`` with the car's numbers, at static equilibrium.

    Parameters
    ----------
    car : FullCarParameters
    damper_static_force : float or sequence of 4 floats
        Each damper's rod force at rest at mid-stroke [N], tension positive (the gas force),
        one for all or one per corner.
    suspension_damping : float
        A linear viscous damper on each corner's stroke [N s/m], as MuJoCo tendon damping of
        the ``suspension_<corner>`` tendons (for the linear tests and studies; the hydraulic
        damper's force enters through the ``damper_<corner>`` actuators instead).
    """
    return build_full_car_spec(car, damper_static_force=damper_static_force,
                               suspension_damping=suspension_damping).compile()


def build_full_car_spec(car: FullCarParameters, *, damper_static_force: float | tuple = 0.0,
                        suspension_damping: float = 0.0) -> mujoco.MjSpec:
    """The editable model of :func:`build_full_car_model` (an ``MjSpec``)."""
    if not isinstance(car, FullCarParameters):
        raise TypeError(f"car must be a FullCarParameters (see qcar.envs.full_car_preset), got {type(car).__name__}")
    # parameter sets built in code get the same checks as files
    car = full_car_from_dict(dataclasses.asdict(car), f"full car '{car.name}'")
    if not (math.isfinite(suspension_damping) and suspension_damping >= 0.0):
        raise ValueError(f"suspension_damping = {suspension_damping!r} N s/m must be finite and >= 0")
    layout = full_car_layout(car, damper_static_force)
    spec = mujoco.MjSpec.from_file(str(model_path("full_car.xml")))
    spec.option.timestep = car.simulation.timestep
    spec.option.integrator = INTEGRATORS[car.simulation.integrator]
    spec.option.gravity = [0.0, 0.0, -GRAVITY]

    b, h = car.body, car.body.cg_height
    body = spec.body("body")
    body.pos = [0.0, 0.0, h]
    body.mass = b.mass
    # no yaw freedom: the yaw inertia never acts; a flat plate's I_z = I_x + I_y keeps MuJoCo's
    # inertia inequalities satisfied
    body.inertia = [b.roll_inertia, b.pitch_inertia, b.roll_inertia + b.pitch_inertia]
    spec.joint("body_roll").pos = [0.0, 0.0, -h]  # the roll centre, on the road
    seat_x, seat_y, seat_z = DRIVER_SEAT
    spec.site("driver_seat").pos = [b.cg_to_front_axle - seat_x, seat_y, seat_z]
    for i, corner in enumerate(CORNERS):
        x, y = car.corner_position(corner)
        wheel = spec.body(f"wheel_{corner}")
        wheel.pos = [x, y, layout.hub_height[i]]
        wheel.mass = car.axle(corner).unsprung_mass
        spec.geom(f"tyre_{corner}").size = [car.tyre.radius, 0.1, 0.0]
        spec.site(f"mount_{corner}").pos = [x, y, layout.hub_height[i] + SUSPENSION_LENGTH - h]

    # rebuild the tendons in the file's order with this car's coefficients (MjSpec cannot
    # edit a fixed tendon's joint coefficients in place); actuators and sensors find them by name
    stops, travel = car.bump_stops, car.travel
    tendons = []
    for i, corner in enumerate(CORNERS):
        x, y = car.corner_position(corner)
        stroke = {"body_z": 1.0, "body_pitch": -x, "body_roll": y, f"wheel_{corner}_z": -1.0}
        free = layout.suspension_free_extension[i]
        tendons.append((f"suspension_{corner}", stroke, car.axle(corner).spring_rate, (free, free),
                        suspension_damping))
        tendons.append((f"tyre_{corner}", {f"wheel_{corner}_z": 1.0}, car.tyre.rate,
                        (layout.tyre_deflection[i], DEAD_BAND_END), 0.0))
        first, second = stop_dead_bands(travel, stops)
        tendons.append((f"bump_stop_{corner}", stroke, stops.rate, first, 0.0))
        tendons.append((f"bump_stop_progressive_{corner}", stroke, stops.progressive_rate, second, 0.0))
    for axle, track in (("front", car.geometry.front_track), ("rear", car.geometry.rear_track)):
        left, right = f"wheel_{axle[0]}l_z", f"wheel_{axle[0]}r_z"
        # (stroke left) - (stroke right) = t phi - z_wl + z_wr: heave and pitch cancel
        tendons.append((f"anti_roll_bar_{axle}", {"body_roll": track, left: -1.0, right: 1.0},
                        getattr(car, axle).anti_roll_bar_rate, (0.0, 0.0), 0.0))
    expected = [t.name for t in spec.tendons]
    if sorted(expected) != sorted(t[0] for t in tendons):
        raise RuntimeError(f"models/full_car.xml's tendons {expected} are not the ones this module builds")
    order = {name: k for k, name in enumerate(expected)}
    for old in list(spec.tendons):
        spec.delete(old)
    for name, coefs, rate, lengths, damping in sorted(tendons, key=lambda t: order[t[0]]):
        tendon = spec.add_tendon(name=name, stiffness=[rate, 0.0, 0.0], springlength=list(lengths),
                                 damping=[damping, 0.0, 0.0])
        for joint, coef in coefs.items():
            tendon.wrap_joint(joint, coef)
    return spec
