"""The full car in MuJoCo with a hydraulic damper submodel at each of its four corners.

The coupling is the quarter car's (:mod:`qcar.envs.simulator`), corner by corner, in the same
compiled car step: each corner's stroke is the small-angle suspension length change
``z - x_i theta + y_i phi - z_wheel_i`` of :mod:`qcar.envs.full_car` (the joints' state read
with the corner's lever arms), its damper is sampled at mid-step, its force enters through the
corner's ``damper_<corner>`` actuator and its tyre meets its own wheel's road. The front
wheels run on the two tracks of a :class:`qcar.envs.two_track.TwoTrackRoad` at the front axle's
distance, the rear wheels on the same tracks a wheelbase behind.

A corner that fails (a tyre through the road, a damper beyond its travel) stops the whole car.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import mujoco
import numpy as np

from qcar.damper import Damper, DynamicDamper

from .full_car import CORNERS, FullCarParameters, build_full_car_model, full_car_layout, full_car_preset
from .metrics import comfort_figures, comfort_reaction, corner_figures, weighted
from .roads import road_input
from .seat import SeatParameters, seat_accelerations, seat_effective_amplitude_transmissibility, seat_response, \
    seat_ride_summary
from .simulator import Corners, Drive, RunResult, _real, _run, check_damper_travel, kernel_kind
from .two_track import TwoTrackRoad
from .vehicle import GRAVITY

__all__ = ["FullCar", "FullCarResult", "full_car_ride_summary", "wheel_road_inputs"]


@dataclass
class FullCarResult:
    """Time histories of a full-car run, one sample per physics step (state at the step's start).

    Per-corner arrays have shape ``(4, n)`` in the order of :attr:`corners` (fl, fr, rl, rr).

    Attributes
    ----------
    time : ndarray
        [s].
    road_height, road_velocity : ndarray (4, n)
        Road under each tyre [m], [m/s] (each relative to its height where that wheel
        started).
    heave, pitch, roll : ndarray
        Body at its CG from static equilibrium [m], [rad] (nose down, left side up positive).
    heave_velocity, pitch_rate, roll_rate, heave_acceleration, pitch_acceleration, roll_acceleration : ndarray
        [m/s], [rad/s], [rad/s], [m/s^2], [rad/s^2], [rad/s^2].
    body_position, body_velocity, body_acceleration : ndarray (4, n)
        The body above each corner (``z - x_i theta + y_i phi``) [m], [m/s], [m/s^2].
    wheel_position, wheel_velocity, wheel_acceleration : ndarray (4, n)
        [m], [m/s], [m/s^2].
    stroke, stroke_velocity : ndarray (4, n)
        Damper position from mid-stroke (extension positive) [m], [m/s].
    damper_force : ndarray (4, n)
        Rod force, tension positive [N].
    tyre_force : ndarray (4, n)
        Vertical tyre load [N] (>= 0; static load included).
    contact : ndarray of bool (4, n)
    command : ndarray (4, n)
        Semi-active command applied [-].
    pressures : dict of ndarray (4, n)
        ``rebound``, ``compression``, ``reserve`` [Pa] (hydraulic dampers, ``record_pressures``).
    speed : float
        [m/s].
    static_tyre_force : ndarray (4,)
        [N].
    seat_position : tuple
        The driver's seat mount relative to the CG, body frame [m].
    roll_axis_depth : float
        The roll axis below the CG [m].
    road_name : str
    corners : tuple of str
    """

    time: np.ndarray
    road_height: np.ndarray
    road_velocity: np.ndarray
    heave: np.ndarray
    pitch: np.ndarray
    roll: np.ndarray
    heave_velocity: np.ndarray
    pitch_rate: np.ndarray
    roll_rate: np.ndarray
    heave_acceleration: np.ndarray
    pitch_acceleration: np.ndarray
    roll_acceleration: np.ndarray
    body_position: np.ndarray
    body_velocity: np.ndarray
    body_acceleration: np.ndarray
    wheel_position: np.ndarray
    wheel_velocity: np.ndarray
    wheel_acceleration: np.ndarray
    stroke: np.ndarray
    stroke_velocity: np.ndarray
    damper_force: np.ndarray
    tyre_force: np.ndarray
    contact: np.ndarray
    command: np.ndarray
    pressures: dict = field(default_factory=dict)
    speed: float = 0.0
    static_tyre_force: np.ndarray = field(default_factory=lambda: np.zeros(4))
    seat_position: tuple = (0.0, 0.0, 0.0)
    roll_axis_depth: float = 0.0
    road_name: str = ""
    corners: tuple = CORNERS

    @property
    def dt(self) -> float:
        """Sample interval [s]."""
        return float(self.time[1] - self.time[0])

    def seat_floor_acceleration(self, *, tilt: bool = True) -> dict:
        """Fore-aft, lateral and vertical acceleration at the driver's seat mount [m/s^2]
        (:func:`qcar.envs.seat.seat_accelerations`; ``tilt``: with gravity as a transducer
        tilting with the body senses it, as a seat-surface accelerometer of ISO 2631-1 does)."""
        angles = {"pitch_angle": self.pitch, "roll_angle": self.roll} if tilt else {}
        return seat_accelerations(self.heave_acceleration, self.pitch_acceleration, self.roll_acceleration,
                                  self.seat_position, roll_axis_depth=self.roll_axis_depth, **angles)

    def corner(self, name: str) -> RunResult:
        """One corner's histories as a quarter-car :class:`qcar.envs.simulator.RunResult` (its
        body signals are the body above the corner)."""
        if name not in self.corners:
            raise ValueError(f"corner {name!r}: unknown (valid: {', '.join(self.corners)})")
        i = self.corners.index(name)
        return RunResult(
            time=self.time, road_height=self.road_height[i], road_velocity=self.road_velocity[i],
            body_position=self.body_position[i], body_velocity=self.body_velocity[i],
            body_acceleration=self.body_acceleration[i], wheel_position=self.wheel_position[i],
            wheel_velocity=self.wheel_velocity[i], wheel_acceleration=self.wheel_acceleration[i],
            stroke=self.stroke[i], stroke_velocity=self.stroke_velocity[i], damper_force=self.damper_force[i],
            tyre_force=self.tyre_force[i], contact=self.contact[i], command=self.command[i],
            pressures={k: v[i] for k, v in self.pressures.items()}, speed=self.speed,
            static_tyre_force=float(self.static_tyre_force[i]), road_name=self.road_name)


class FullCar:
    """The full car (:mod:`qcar.envs.full_car`) with a damper submodel at each corner.

    Parameters
    ----------
    vehicle : FullCarParameters, optional
        Defaults to the ``passenger_car`` full-car preset.
    damper : Damper, optional
        The damper of all four corners (each corner gets its own copy); defaults to
        :class:`qcar.damper.DynamicDamper` with the ``passenger_car`` damper preset.
    front, rear : Damper, optional
        An axle's damper instead (each of its two corners a copy); the other axle takes
        ``damper`` or the default. Both must be of one kind (dynamic, quasi-static, linear or
        a Python damper).
    sensors : bool
        Evaluate the model's named MuJoCo sensors in every step (off by default, as for
        :class:`qcar.envs.simulator.QuarterCar`).
    """

    corner_names = CORNERS
    """The suspension corners: front left, front right, rear left, rear right."""
    _road_type, _road_module = TwoTrackRoad, "qcar.envs.two_track"
    _where = "front axle at "  # a failure's place on the road (the rear axle is a wheelbase behind)

    @property
    def _travel(self) -> tuple[float, float]:
        """Compression and rebound travel to the bump stops [m]."""
        return self.vehicle.travel.compression_travel, self.vehicle.travel.rebound_travel

    def __init__(self, vehicle: FullCarParameters | None = None, damper: Damper | None = None, *,
                 front: Damper | None = None, rear: Damper | None = None, sensors: bool = False) -> None:
        self.vehicle = full_car_preset() if vehicle is None else vehicle
        if not isinstance(self.vehicle, FullCarParameters):
            raise TypeError(f"vehicle must be a FullCarParameters (see qcar.envs.full_car_preset), got "
                            f"{type(self.vehicle).__name__}")
        base = DynamicDamper() if damper is None else damper
        axles = {"damper": base, "front": base if front is None else front, "rear": base if rear is None else rear}
        for name, d in axles.items():
            if not isinstance(d, Damper):
                raise TypeError(f"{name} must be a damper model (e.g. qcar.damper.DynamicDamper()), got {d!r}")
        if kernel_kind(axles["front"]) != kernel_kind(axles["rear"]):
            raise ValueError(f"front ({type(axles['front']).__name__}) and rear ({type(axles['rear']).__name__}) "
                             "dampers must be of one kind: dynamic, quasi-static, linear or Python")
        travel, stops = self.vehicle.travel, self.vehicle.bump_stops
        for axle in ("front", "rear"):
            check_damper_travel(axles[axle], travel.compression_travel, travel.rebound_travel,
                                stops.progressive_after, "travel")
        self.dampers: list[Damper] = [axles["front" if c[0] == "f" else "rear"].copy() for c in CORNERS]
        for d in self.dampers:
            d.reset()
        self._static_damper_force = tuple(float(d.force) for d in self.dampers)
        self.model = build_full_car_model(self.vehicle, damper_static_force=self._static_damper_force)
        if not sensors:
            self.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_SENSOR
        self.data = mujoco.MjData(self.model)
        m = self.model

        def find(kind, name):
            index = mujoco.mj_name2id(m, kind, name)
            if index < 0:
                raise RuntimeError(f"models/full_car.xml has no {name}")
            return index

        joint, actuator, tendon = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_ACTUATOR, mujoco.mjtObj.mjOBJ_TENDON
        body_joints = [find(joint, n) for n in ("body_z", "body_pitch", "body_roll")]
        wheels = [find(joint, f"wheel_{c}_z") for c in CORNERS]
        jtype = m.jnt_qposadr.dtype  # the batch's joint indices are MuJoCo's own arrays
        lever = np.array([[1.0, -x, y] for x, y in (self.vehicle.corner_position(c) for c in CORNERS)])
        self._tyres = np.array([find(tendon, f"tyre_{c}") for c in CORNERS])
        gap = m.tendon_lengthspring[self._tyres, 0].copy()
        tyre = self.vehicle.tyre
        self._corners_spec = Corners(
            body_joints=np.tile(m.jnt_qposadr[body_joints].astype(jtype), (4, 1)), body_coefficients=lever,
            body_dofs=np.tile(m.jnt_dofadr[body_joints].astype(jtype), (4, 1)),
            wheel_joint=m.jnt_qposadr[wheels].astype(jtype), wheel_dof=m.jnt_dofadr[wheels].astype(jtype),
            damper=np.array([find(actuator, f"damper_{c}") for c in CORNERS], dtype=np.int64),
            tyre_damping=np.array([find(actuator, f"tyre_damping_{c}") for c in CORNERS], dtype=np.int64),
            tyre=self._tyres.astype(np.int64), road_body=np.full(4, -1, dtype=np.int64), gap=gap,
            rate=np.full(4, tyre.rate), damping=np.full(4, tyre.damping), radius=np.full(4, tyre.radius))
        self.body_from_corners = np.linalg.pinv(lever)
        """(3, 4): the body's heave, pitch and roll from its four corners' vertical values
        (``z - x_i theta + y_i phi``): the least-squares inverse of the lever arms, exact for
        a rigid body."""
        self.layout = full_car_layout(self.vehicle, self._static_damper_force)
        seat = m.site_pos[find(mujoco.mjtObj.mjOBJ_SITE, "driver_seat")]
        self.seat_position = tuple(float(v) for v in seat)
        self.reset()

    @property
    def timestep(self) -> float:
        """Physics step h [s]."""
        return float(self.model.opt.timestep)

    @property
    def static_tyre_force(self) -> np.ndarray:
        """Static tyre load of each corner [N]: its share of the sprung weight plus its unsprung weight."""
        return np.array([load + self.vehicle.axle(c).unsprung_mass * GRAVITY
                         for c, load in zip(CORNERS, self.layout.corner_load)])

    def reset(self, command=0.0) -> None:
        """Static equilibrium on a flat road at rest, every valve settled at its command
        (one for all corners or one per corner)."""
        u = self._command(command)
        mujoco.mj_resetData(self.model, self.data)
        self.model.tendon_lengthspring[self._tyres, 0] = self._corners_spec.gap  # the flat road
        for c, damper in enumerate(self.dampers):
            damper.reset(0.0, 0.0, float(u[c]))
            self.data.ctrl[self._corners_spec.damper[c]] = -damper.force
        mujoco.mj_forward(self.model, self.data)

    def run(self, road: TwoTrackRoad, speed: float, duration: float, *, command=0.0, start: float | None = None,
            record_pressures: bool = True) -> FullCarResult:
        """Drive over a two-track ``road`` at ``speed`` for ``duration`` from static equilibrium.

        Parameters
        ----------
        road : TwoTrackRoad
            The left wheels run on its left track, the right wheels on its right track.
        speed : float
            [m/s], > 0.
        duration : float
            [s], > 0; the road must cover the front axle's ``speed * duration`` from ``start``.
        command : float or array_like
            Semi-active commands in [0, 1]: one for all, one per corner (4,), one per physics
            step (n,) or one per step and corner (n, 4).
        start : float, optional
            Distance of the front axle on the road at t = 0 [m]; by default the road's start
            plus the wheelbase (the rear wheels on the road's first sample).
        record_pressures : bool
            Record the hydraulic dampers' chamber pressures.

        Raises
        ------
        ValueError
            As :meth:`qcar.envs.simulator.QuarterCar.run`; a failure names the corner.
        """
        return _run(self, road, speed, duration, command, start, record_pressures)

    def drive(self, road: TwoTrackRoad, speed: float, duration: float, *, command=0.0, start: float | None = None,
              record_pressures: bool = True) -> Drive:
        """A :class:`qcar.envs.simulator.Drive` of this car, advanced a control period at a time."""
        return Drive(self, road, speed, duration, command=command, start=start, record_pressures=record_pressures)

    # ---- what the compiled car step and Drive ask of a car ---------------------------

    def _corners(self) -> Corners:
        return self._corners_spec

    def _start(self, road, start: float | None, speed: float, duration: float, t: np.ndarray) -> float:
        """The front axle's start on ``road`` [m], checked to leave the road under every wheel
        over the steps starting at ``t`` (``duration`` [s] long)."""
        h, wheelbase = self.timestep, self.vehicle.geometry.wheelbase
        first, last = float(road.distance[0]), float(road.distance[-1])
        x0 = first + wheelbase if start is None else _real("start", start)
        need = x0 + speed * (t[-1] + h)
        if not (first <= x0 - wheelbase and need <= last + 1e-9):
            raise ValueError(f"road '{road.name}' covers {first:g} ... {last:g} m; {duration:g} s at {speed:g} m/s "
                             f"with the front axle from {x0:g} m needs {x0 - wheelbase:g} (the rear axle, a "
                             f"wheelbase of {wheelbase:g} m behind) ... {need:g} m")
        return x0

    def _drive_inputs(self, road, start: float | None, speed: float, duration: float, t: np.ndarray) -> tuple:
        x0 = self._start(road, start, speed, duration, t)
        return (x0, *wheel_road_inputs(road, speed, x0, self.vehicle, t, self.timestep))

    def _command(self, command) -> np.ndarray:
        """The valve commands of one hold, checked: one for all corners or one per corner."""
        if np.ndim(command) == 0:
            value = _real("command", command)  # refuses None, strings, bools
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"command = {value!r} must be in [0, 1]")
            return np.full(4, value)
        u = _real_array("command", command)
        if u.shape != (4,):
            raise ValueError(f"command has shape {u.shape}: give one value, or one per corner {CORNERS}")
        for corner, value in zip(CORNERS, u.tolist()):
            if not 0.0 <= value <= 1.0:  # False for NaN too
                raise ValueError(f"command[{corner}] = {value!r} must be in [0, 1]")
        return u

    def _command_series(self, command, n: int) -> np.ndarray:
        """A run's commands, (n, 4): one value, one per corner, one per step or one per step and corner."""
        if np.ndim(command) == 0 or np.shape(command) == (4,):
            return np.broadcast_to(self._command(command), (n, 4))
        u = _real_array("command", command)
        if u.shape not in ((n,), (n, 4)):
            raise ValueError(f"command has shape {u.shape}; this run has {n} physics steps and 4 corners: give "
                             f"one value, (4,), ({n},) or ({n}, 4)")
        series = np.broadcast_to(u.reshape(n, -1), (n, 4))
        bad = np.flatnonzero(~((series >= 0.0) & (series <= 1.0)).all(axis=1))  # NaN too
        if bad.size:
            step = int(bad[0])
            corner = int(np.flatnonzero(~((series[step] >= 0.0) & (series[step] <= 1.0)))[0])
            where = f"command[{step}]" if u.ndim == 1 else f"command[{step}][{CORNERS[corner]}]"
            raise ValueError(f"{where} = {float(series[step, corner])!r} must be in [0, 1] (physics step {step})")
        return series

    def _result(self, drive: Drive, rec: np.ndarray, commands: np.ndarray, pr: np.ndarray | None) -> FullCarResult:
        n = rec.shape[1]
        return self._make_result(drive._time[:n], drive._zr[:n].T, drive._vr[:n].T, drive.speed, drive.road.name,
                                 rec, commands, pr)

    def _make_result(self, time: np.ndarray, zr: np.ndarray, vr: np.ndarray, speed: float, road_name: str,
                     rec: np.ndarray, commands: np.ndarray, pr: np.ndarray | None) -> FullCarResult:
        """A :class:`FullCarResult` from the car step's log ``rec`` (corners x steps x RECORD),
        the commands (corners x steps), the pressures and the road input (corners x steps)."""
        to_body = self.body_from_corners
        body = [to_body @ rec[:, :, k] for k in (0, 2, 4)]  # (3, n) each: heave, pitch, roll
        return FullCarResult(
            time=time.copy(), road_height=zr.copy(), road_velocity=vr.copy(),
            heave=body[0][0], pitch=body[0][1], roll=body[0][2], heave_velocity=body[1][0], pitch_rate=body[1][1],
            roll_rate=body[1][2], heave_acceleration=body[2][0], pitch_acceleration=body[2][1],
            roll_acceleration=body[2][2], body_position=rec[:, :, 0], body_velocity=rec[:, :, 2],
            body_acceleration=rec[:, :, 4], wheel_position=rec[:, :, 1], wheel_velocity=rec[:, :, 3],
            wheel_acceleration=rec[:, :, 5], stroke=rec[:, :, 6], stroke_velocity=rec[:, :, 7],
            damper_force=rec[:, :, 8], tyre_force=rec[:, :, 9], contact=rec[:, :, 9] > 0.0, command=commands.copy(),
            pressures={} if pr is None else {"rebound": pr[:, :, 0], "compression": pr[:, :, 1],
                                             "reserve": pr[:, :, 2]},
            speed=float(speed), static_tyre_force=self.static_tyre_force, seat_position=self.seat_position,
            roll_axis_depth=self.vehicle.body.cg_height, road_name=road_name)


def _real_array(name: str, values) -> np.ndarray:
    """``values`` as a float array, every entry a real number (not a string, bool or None)."""
    flat = np.asarray(values, dtype=object).reshape(-1)
    for i, v in enumerate(flat.tolist()):
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            raise ValueError(f"{name}: entry {i} = {v!r} must be a real number")
    return np.asarray(values, dtype=float)


def wheel_road_inputs(road: TwoTrackRoad, speed: float, x0: float, vehicle: FullCarParameters, t: np.ndarray,
                      h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The road as the four wheels' physics steps starting at ``t`` meet it
    (:func:`qcar.envs.roads.road_input` per wheel), (steps, 4) each in CORNERS order: height,
    rate and the height MuJoCo's step sees.

    The front wheels are at ``x0 + speed t`` on their tracks, the rear wheels a wheelbase
    behind on the same tracks. Each wheel's road is taken relative to its height where the
    wheel starts, so the car starts in equilibrium on it; the rear wheels then meet the road
    the front wheels met plus a constant (the tracks' rise over the wheelbase at the start),
    which for the linear car is a static pitch and changes nothing else.
    """
    rk4 = vehicle.simulation.integrator == "RK4"
    wheelbase = vehicle.geometry.wheelbase
    columns = []
    for corner in CORNERS:
        track = road.left if corner[1] == "l" else road.right
        x_wheel = x0 if corner[0] == "f" else x0 - wheelbase
        columns.append(road_input(track, x_wheel, speed, float(track.height_at(x_wheel)), t, h, rk4))
    return tuple(np.stack([c[k] for c in columns], axis=1) for k in range(3))


def full_car_ride_summary(run: FullCarResult, vehicle: FullCarParameters, *, skip: float = 0.0,
                          seat: SeatParameters | None = None) -> dict:
    """Every comfort and road-holding figure of a full-car run (one flat dict, SI).

    At the driver's seat (ISO 2631-1:1997): the seat-surface vertical acceleration (the
    floor's through the cushion and occupant of :class:`qcar.envs.seat.SeatParameters`),
    Wk-weighted: ``a_w_m_s2``, VDV, MTVV, crest factor and the comfort reaction; the floor's
    fore-aft and lateral accelerations (Wd, with the body's tilt) and pitch and roll
    accelerations (We) with the seated person's factors into the vibration total value
    ``a_v_m_s2`` (8.2.3); SEAT (seat surface over floor, Wk). The body's pitch and roll: RMS
    and peak angle and rate. Per corner (suffix ``_fl`` ...): DLC, least tyre load, lift-off,
    working space and the damper's dissipated power; without suffix, the worst corner's
    (``dlc``, ``min_tyre_load_N``, lift-off, strokes; the dampers' total power).

    Parameters
    ----------
    run : FullCarResult
    vehicle : FullCarParameters
        For the travel to the bump stops.
    skip : float
        Seconds at the start left out (the car leaving its static state).
    seat : SeatParameters, optional
        The cushion and occupant (defaults: :class:`qcar.envs.seat.SeatParameters`).
    """
    dt = run.dt
    keep = run.time >= skip
    floor = run.seat_floor_acceleration()
    surface = seat_response(floor["z"], dt, seat)
    axes = seat_ride_summary(dt, skip=skip, x=floor["x"], y=floor["y"], z=surface, pitch=run.pitch_acceleration,
                             roll=run.roll_acceleration)
    out = comfort_figures(weighted(surface, dt, "Wk")[keep], dt)
    total = axes["vibration_total_value_m_s2"]
    out["a_v_m_s2"] = total
    # judged on the vibration total value (ISO 2631-1 8.2.3, Annex C)
    out["comfort"] = comfort_reaction(total) + ("" if out["basic_method_valid"] else " (a_v understates: see VDV, MTVV)")
    out["seat_floor_a_w_m_s2"] = float(np.sqrt(np.mean(weighted(floor["z"], dt, "Wk")[keep] ** 2)))
    out["seat_effective_amplitude_transmissibility"] = seat_effective_amplitude_transmissibility(
        floor["z"], surface, dt, skip=skip)
    for axis in ("x", "y", "pitch", "roll"):
        out[f"a_w_{axis}"] = axes["axes"][axis]["a_w"]
    for name, angle, rate in (("pitch", run.pitch, run.pitch_rate), ("roll", run.roll, run.roll_rate)):
        out[f"rms_{name}_deg"] = math.degrees(float(np.sqrt(np.mean(angle[keep] ** 2))))
        out[f"peak_{name}_deg"] = math.degrees(float(np.abs(angle[keep]).max()))
        out[f"rms_{name}_rate_deg_s"] = math.degrees(float(np.sqrt(np.mean(rate[keep] ** 2))))
    travel = vehicle.travel
    for i, corner in enumerate(run.corners):
        figures = corner_figures(run.tyre_force[i, keep], float(run.static_tyre_force[i]), run.stroke[i, keep],
                                 run.stroke_velocity[i, keep], run.damper_force[i, keep], dt,
                                 travel.compression_travel, travel.rebound_travel)
        out.update({f"{key}_{corner}": value for key, value in figures.items()})
    # the car's road holding and strokes as one figure each: the worst corner's (the sum of
    # the dampers' power), so a full car's row has the quarter car's columns
    worst = {"dlc": max, "min_tyre_load_N": min, "lift_off_fraction": max, "rms_stroke_m": max,
             "std_stroke_m": max, "peak_compression_m": max, "peak_rebound_m": max, "damper_mean_power_W": sum}
    for key, pick in worst.items():
        out[key] = pick(out[f"{key}_{corner}"] for corner in run.corners)
    out["mean_stroke_m"] = max((out[f"mean_stroke_m_{corner}"] for corner in run.corners), key=abs)
    return out
