"""The quarter-car simulator: MuJoCo for the masses and springs, the damper submodel beside it.

Coupling scheme (one physics step of length h, state at t_n)
-----------------------------------------------------------
1. Read the suspension stroke ``x_n = z_b - z_w`` and stroke velocity ``v_n`` from MuJoCo's
   state (both slide joints are absolute and zero at static equilibrium, so the stroke is
   the damper's position from mid-stroke, extension positive).
2. The damper's force will be held over the step, so the damper is sampled at the step's
   middle, predicted with the stroke acceleration of the previous step:
   ``v_m = v_n + a_(n-1) h/2``, ``x_m = x_n + v_m h/2``. It advances from the previous
   sample to ``(x_m, v_m)`` (:meth:`Damper.step`, its own implicit substeps) and returns
   its rod force ``F`` (tension positive).
3. Set the ``damper`` actuator to ``-F`` (the one place the damper force enters; a tendon
   actuator's positive force pushes the suspension's ends apart), the ``tyre_damping``
   actuator to the tyre damping force while in contact, and the road to ``z_r(t_n)``: the tyre
   tendon's lower spring length (where the tyre touches the road) and the road body, which is
   only drawn.
4. ``mujoco.mj_step``: MuJoCo evaluates its springs and gravity at ``t_n`` and integrates
   (semi-implicit Euler by default).

Error: sampling the held force at ``t_n`` itself would be first order in h (2-3 % amplitude
error around wheel hop at 1 ms); the mid-step sample makes it second order: at 1 ms the
response to sinusoidal road input matches the closed-form quarter car within 0.61 % up to
25 Hz, and halving h changes random-road ride metrics by well under 1 %
(``tests/test_simulator.py``). Run results report the state at ``t_n`` and the force
applied over ``[t_n, t_n + h]``.
"""

from __future__ import annotations

import math
import numbers
from array import array
from dataclasses import dataclass, field

import mujoco
import numpy as np

from qcar.damper import Damper, DynamicDamper, HydraulicDamper, LinearDamper, QuasiStaticDamper
from qcar.damper.compiled import LP_DECAY, LP_DT, LP_TIME_CONSTANT, N_TABLES, PRESSURES, TABLE_ROWS
from qcar.parameter_files import finite_positive

from . import _batch_kernels as kern
from .roads import RoadProfile, road_input
from .vehicle import GRAVITY, SUSPENSION_LENGTH, VehicleParameters, build_model, static_layout, vehicle_preset

__all__ = ["RECORD", "Drive", "QuarterCar", "RunResult"]


def _real(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} = {value!r} must be a real number")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} = {value!r} must be finite")
    return value


@dataclass
class RunResult:
    """Time histories of a run, one sample per physics step (state at the step's start).

    Attributes
    ----------
    time : ndarray
        [s].
    road_height, road_velocity : ndarray
        Road under the tyre [m], [m/s].
    body_position, body_velocity, body_acceleration : ndarray
        Sprung mass from static equilibrium [m], [m/s], [m/s^2] (acceleration without g).
    wheel_position, wheel_velocity, wheel_acceleration : ndarray
        Unsprung mass, likewise.
    stroke, stroke_velocity : ndarray
        Damper position from mid-stroke (extension positive) [m] and velocity [m/s].
    damper_force : ndarray
        Rod force, tension positive [N].
    tyre_force : ndarray
        Vertical tyre load [N] (>= 0; static load included).
    contact : ndarray of bool
        Tyre touching the road.
    command : ndarray
        Semi-active command applied [-].
    pressures : dict of ndarray
        ``rebound``, ``compression``, ``reserve`` chamber pressures [Pa] (hydraulic dampers
        and ``record_pressures=True`` only).
    speed : float
        Vehicle speed [m/s].
    static_tyre_force : float
        [N].
    road_name : str
    """

    time: np.ndarray
    road_height: np.ndarray
    road_velocity: np.ndarray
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
    static_tyre_force: float = 0.0
    road_name: str = ""

    @property
    def dt(self) -> float:
        """Sample interval [s]."""
        return float(self.time[1] - self.time[0])


class QuarterCar:
    """Quarter car in MuJoCo with a damper submodel advanced alongside every physics step.

    Parameters
    ----------
    vehicle : VehicleParameters, optional
        Defaults to the ``passenger_car`` vehicle preset.
    damper : Damper, optional
        Any damper model (dynamic, quasi-static, linear); defaults to
        :class:`qcar.damper.DynamicDamper` with the ``passenger_car`` damper preset. It must
        accept the car's travel (its half stroke must exceed the travel to the bump stops).
        A damper without a compiled step (a Python :class:`qcar.damper.Damper` of one's own)
        works too, stepped from Python at each physics step (slower).
    sensors : bool
        Evaluate the model's named MuJoCo sensors (``models/quarter_car.xml``: positions,
        velocities, accelerometers, stroke, forces) in every step, into ``data.sensordata``.
        Off by default: they cost about 15 % of a MuJoCo step, and every signal they give is
        in the run's result already.
    """

    def __init__(self, vehicle: VehicleParameters | None = None, damper: Damper | None = None, *,
                 sensors: bool = False) -> None:
        self.vehicle = vehicle_preset() if vehicle is None else vehicle
        self.damper = DynamicDamper() if damper is None else damper
        if not isinstance(self.damper, Damper):
            raise TypeError(f"damper must be a damper model (e.g. qcar.damper.DynamicDamper()), got {self.damper!r}")
        s, stops = self.vehicle.suspension, self.vehicle.bump_stops
        check_damper_travel(self.damper, s.compression_travel, s.rebound_travel, stops.progressive_after,
                            "suspension")
        self.damper.reset()
        self._static_damper_force = float(self.damper.force)
        self.model = build_model(self.vehicle, self._static_damper_force)
        if not sensors:
            self.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_SENSOR
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._jb = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "body_z")]
        self._jw = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "wheel_z")]
        self._vb = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "body_z")]
        self._vw = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "wheel_z")]
        self._a_damper = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "damper")
        self._a_tyre = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "tyre_damping")
        self._mocap = m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "road")]
        self._tyre = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, "tyre")
        self.layout = static_layout(self.vehicle, self._static_damper_force)
        # wheel position [m] at which the tyre touches a road at height 0 (tyre compression
        # = gap + z_r - z_w): the tyre spring's length as built (qcar.envs.vehicle.build_spec); the
        # road's height moves it by as much
        self._tyre_gap = float(m.tendon_lengthspring[self._tyre, 0])
        self.reset()

    corner_names = ("",)
    """The suspension corners (one, unnamed)."""

    @property
    def dampers(self) -> list[Damper]:
        """The car's dampers, one per corner: ``[damper]``."""
        return [self.damper]

    @property
    def timestep(self) -> float:
        """Physics step h [s]."""
        return float(self.model.opt.timestep)

    def _corners(self) -> Corners:
        m = self.model
        joint = m.jnt_qposadr.dtype  # the batch's joint indices are MuJoCo's own arrays

        def index(value, dtype=np.int64) -> np.ndarray:
            return np.array([int(value)], dtype=dtype)

        tyre = self.vehicle.tyre
        return Corners(index(self._jb, joint)[:, None], np.ones((1, 1)), index(self._vb, joint)[:, None],
                       index(self._jw, joint), index(self._vw, joint), index(self._a_damper), index(self._a_tyre),
                       index(self._tyre), index(3 * self._mocap + 2), np.array([self._tyre_gap]),
                       np.array([tyre.rate]), np.array([tyre.damping]), np.array([tyre.radius]))

    def _drive_inputs(self, road, start: float | None, speed: float, duration: float, t: np.ndarray) -> tuple:
        """(start, road height, rate, the height MuJoCo's step sees), one column per corner."""
        h = self.timestep
        x0 = float(road.distance[0]) if start is None else _real("start", start)
        need = x0 + speed * (t[-1] + h)
        if not (road.distance[0] <= x0 and need <= road.distance[-1] + 1e-9):
            raise ValueError(f"road '{road.name}' covers {road.distance[0]:g} ... {road.distance[-1]:g} m; "
                             f"{duration:g} s at {speed:g} m/s from {x0:g} m needs up to {need:g} m")
        rk4 = self.vehicle.simulation.integrator == "RK4"
        zr, vr, z_step = road_input(road, x0, speed, float(road.height_at(x0)), t, h, rk4)
        return x0, zr[:, None], vr[:, None], z_step[:, None]

    def _command(self, command) -> np.ndarray:
        """The valve command of one hold, checked."""
        command = _real("command", command)
        if not 0.0 <= command <= 1.0:
            raise ValueError(f"command = {command!r} must be in [0, 1]")
        return np.array([command])

    def _command_series(self, command, n: int) -> np.ndarray:
        """A run's commands, one per physics step (a column per corner), checked."""
        commands = np.broadcast_to(np.asarray(command, dtype=float), (n,)) if np.ndim(command) == 0 else \
            np.asarray(command, dtype=float)
        if commands.shape != (n,):
            raise ValueError(f"command has {commands.size} values; this run has {n} physics steps")
        _check_commands(commands)
        return commands[:, None]

    def _result(self, drive: "Drive", rec: np.ndarray, commands: np.ndarray, pr: np.ndarray | None) -> "RunResult":
        n = rec.shape[1]
        rec = rec[0]
        return RunResult(
            time=drive._time[:n].copy(), road_height=drive._zr[:n, 0].copy(), road_velocity=drive._vr[:n, 0].copy(),
            body_position=rec[:, 0], body_velocity=rec[:, 2], body_acceleration=rec[:, 4],
            wheel_position=rec[:, 1], wheel_velocity=rec[:, 3], wheel_acceleration=rec[:, 5], stroke=rec[:, 6],
            stroke_velocity=rec[:, 7], damper_force=rec[:, 8], tyre_force=rec[:, 9], contact=rec[:, 9] > 0.0,
            command=commands[0].copy(),
            pressures={} if pr is None else {"rebound": pr[0, :, 0], "compression": pr[0, :, 1],
                                             "reserve": pr[0, :, 2]},
            speed=float(drive.speed), static_tyre_force=self.static_tyre_force, road_name=drive.road.name,
        )

    @property
    def tyre_contact_gap(self) -> float:
        """Wheel position [m] at which the tyre touches a road at height 0: the tyre's
        compression is ``gap + z_road - z_wheel``."""
        return self._tyre_gap

    @property
    def static_tyre_force(self) -> float:
        """Static tyre load (m_s + m_u) g [N]."""
        return (self.vehicle.masses.sprung + self.vehicle.masses.unsprung) * GRAVITY

    _road_type, _road_module = RoadProfile, "qcar.envs.roads"
    _where = ""  # what a failure's place on the road is of

    @property
    def _travel(self) -> tuple[float, float]:
        """Compression and rebound travel to the bump stops [m]."""
        s = self.vehicle.suspension
        return s.compression_travel, s.rebound_travel

    def reset(self, command: float = 0.0) -> None:
        """Static equilibrium on a flat road at rest, the semi-active valve settled at ``command``."""
        mujoco.mj_resetData(self.model, self.data)
        self.model.tendon_lengthspring[self._tyre, 0] = self._tyre_gap  # the flat road
        self.damper.reset(0.0, 0.0, command)
        self.data.ctrl[self._a_damper] = -self.damper.force
        mujoco.mj_forward(self.model, self.data)

    def mechanical_energy(self, road_height: float = 0.0) -> float:
        """Kinetic + gravitational + spring energy of the current state [J] (bump stops included).

        Gravity is counted from the static positions; the tyre spring only while compressed.
        """
        v = self.vehicle
        q, qd = self.data.qpos, self.data.qvel
        zb, zw = q[self._jb], q[self._jw]
        kinetic = 0.5 * (v.masses.sprung * qd[self._vb] ** 2 + v.masses.unsprung * qd[self._vw] ** 2)
        gravity = GRAVITY * (v.masses.sprung * zb + v.masses.unsprung * zw)
        length = SUSPENSION_LENGTH + zb - zw
        spring = 0.5 * v.suspension.spring_rate * (length - self.layout.suspension_free_length) ** 2
        tyre_compression = v.tyre.radius - (self.layout.hub_height + zw - road_height)
        tyre = 0.5 * v.tyre.rate * max(tyre_compression, 0.0) ** 2
        s, b = v.suspension, v.bump_stops
        stops = 0.0
        for depth in (SUSPENSION_LENGTH - s.compression_travel - length, length - SUSPENSION_LENGTH - s.rebound_travel):
            if depth > 0.0:
                stops += 0.5 * b.rate * depth**2
            if depth > b.progressive_after:
                stops += 0.5 * b.progressive_rate * (depth - b.progressive_after) ** 2
        return kinetic + gravity + spring + tyre + stops

    def run(
        self,
        road: RoadProfile,
        speed: float,
        duration: float,
        *,
        command: float | np.ndarray = 0.0,
        start: float | None = None,
        record_pressures: bool = True,
    ) -> RunResult:
        """Drive over ``road`` at ``speed`` for ``duration`` from static equilibrium.

        The car starts at rest in equilibrium on the road's height at the start point: road
        heights in the result are relative to it. With the RK4 integrator the road is set to
        its height at mid-step (the integrator's stages span the step); with semi-implicit
        Euler to its height at the step's start, where Euler evaluates its forces.

        Parameters
        ----------
        road : RoadProfile
        speed : float
            Vehicle speed [m/s], > 0.
        duration : float
            [s], > 0; the road must be long enough (``speed * duration`` from ``start``).
        command : float or array_like
            Semi-active command in [0, 1], one value or one per physics step; the valve
            starts settled at the first value.
        start : float, optional
            Distance on the road where the tyre starts [m] (default: the road's start).
        record_pressures : bool
            Record the hydraulic damper's chamber pressures.

        Raises
        ------
        ValueError
            For a non-positive or non-finite speed, duration or start, a road that is too
            short, a command outside [0, 1] or of the wrong length, and when the car leaves
            its model: the suspension bottoming out through a bump stop beyond the damper's
            travel, or the tyre compressed beyond its radius (the message gives the time and
            the distance on the road).

        See Also
        --------
        Drive : the same run advanced a few steps at a time (feedback control).
        """
        return _run(self, road, speed, duration, command, start, record_pressures)


def _run(car, road, speed: float, duration: float, command, start, record_pressures: bool):
    """One :class:`Drive` of ``car`` advanced in one go (``QuarterCar.run``, ``FullCar.run``)."""
    _check_road_type(car, road)
    speed, duration = finite_positive("speed", speed), finite_positive("duration", duration)
    commands = car._command_series(command, _step_count(duration, car.timestep))
    first = commands[0] if commands.shape[1] > 1 else float(commands[0, 0])
    drive = Drive(car, road, speed, duration, command=first, start=start, record_pressures=record_pressures)
    drive._advance(commands)
    return drive.result()


def _check_road_type(car, road) -> None:
    if not isinstance(road, car._road_type):
        raise TypeError(f"road must be a {car._road_type.__name__} (see {car._road_module}), got {type(road).__name__}")


def _step_count(duration: float, h: float) -> int:
    n = int(round(duration / h))
    if n < 2:
        raise ValueError(f"duration = {duration!r} s is shorter than two physics steps of {h!r} s")
    if n > 50_000_000:
        raise ValueError(f"duration = {duration!r} s is {n:.3g} physics steps: more than 5e7 in one run")
    return n


def _check_commands(commands: np.ndarray) -> None:
    inside = (commands >= 0.0) & (commands <= 1.0)  # False for NaN too
    if not np.all(inside):
        bad = int(np.flatnonzero(~inside)[0])
        raise ValueError(f"command[{bad}] = {float(commands[bad])!r} must be in [0, 1]")


def kernel_kind(damper: Damper) -> int:
    """Which damper step the compiled car step runs (``KIND_*`` of :mod:`qcar.envs._batch_kernels`):
    a hydraulic or linear damper's compiled step, else the damper's own :meth:`Damper.step`."""
    step = type(damper).step
    # a subclass that overrides step() is run through it, not through the library's kernel
    if isinstance(damper, QuasiStaticDamper) and step is QuasiStaticDamper.step:
        return kern.KIND_QUASI_STATIC
    if isinstance(damper, HydraulicDamper) and step is HydraulicDamper.step:
        return kern.KIND_DYNAMIC
    if isinstance(damper, LinearDamper) and step is LinearDamper.step:
        return kern.KIND_LINEAR
    return kern.KIND_EXTERNAL


@dataclass(frozen=True)
class Corners:
    """Where the compiled car step finds each suspension corner of one MuJoCo model, and its
    tyre: one entry per corner (arrays of :func:`qcar.envs._batch_kernels.run_steps`).

    ``body_joints`` and ``body_coefficients`` (corners x terms) give the body side of the
    stroke, ``sum_m coefficient * q[joint]`` (``body_dofs`` likewise for velocities and
    accelerations); ``wheel_joint``/``wheel_dof`` the wheel's slide joint; ``damper`` and
    ``tyre_damping`` the actuators; ``tyre`` the tyre tendon; ``road_body`` the height index of
    the drawn road body in ``mocap_pos`` (-1: none); ``gap`` the wheel position at which the
    tyre touches a road at height 0 [m]; ``rate`` [N/m], ``damping`` [N s/m], ``radius`` [m].
    """

    body_joints: np.ndarray
    body_coefficients: np.ndarray
    body_dofs: np.ndarray
    wheel_joint: np.ndarray
    wheel_dof: np.ndarray
    damper: np.ndarray
    tyre_damping: np.ndarray
    tyre: np.ndarray
    road_body: np.ndarray
    gap: np.ndarray
    rate: np.ndarray
    damping: np.ndarray
    radius: np.ndarray

    def stroke(self, data: mujoco.MjData, corner: int) -> float:
        """The corner's stroke in ``data``'s current state [m]."""
        q = data.qpos
        body = sum(c * q[j] for c, j in zip(self.body_coefficients[corner], self.body_joints[corner]))
        return float(body - q[self.wheel_joint[corner]])


def pack_dampers(dampers: list, kind: int, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The compiled car step's damper arrays for ``dampers`` of one ``kind`` (``KIND_*``).

    Returns ``(set_of, parameters, tables, states)``: each damper's parameter set, the
    distinct parameter rows (and, hydraulic, passage tables, zero-padded to the longest),
    shared by the dampers that have the same damper so a homogeneous batch keeps one set of
    tables in cache, and a copy of every damper's state, one row each.
    """
    handles = [d.compiled() for d in dampers]
    sets: dict[bytes, int] = {}
    set_of = np.array([sets.setdefault(c.parameters.tobytes(), len(sets)) for c in handles], dtype=np.int64)
    first_of = {s: c for c, s in reversed(list(enumerate(set_of.tolist())))}
    distinct = [handles[first_of[s]] for s in range(len(sets))]
    params = np.array([c.parameters for c in distinct])
    if kind == kern.KIND_LINEAR:
        tables = np.zeros((1, 1, 1, 1))
        # the lag's decay over the step, set before threads share the rows (the kernel would
        # write it on the first step)
        for row in params:
            row[LP_DT], row[LP_DECAY] = h, math.exp(-h / row[LP_TIME_CONSTANT])
    elif len(distinct) == 1:
        tables = distinct[0].tables[None]  # a view: no copy of the ~0.5 MB of tables
    else:
        n_max = max(c.tables.shape[2] for c in distinct)
        tables = np.zeros((len(distinct), N_TABLES, TABLE_ROWS, n_max))
        for s, c in enumerate(distinct):
            tables[s, :, :, :c.tables.shape[2]] = c.tables
    states = np.array([c.state for c in handles])
    return set_of, params, tables, states


def check_damper_travel(damper: Damper, compression_travel: float, rebound_travel: float, progressive_after: float,
                        where: str) -> None:
    """A hydraulic damper must reach its end after the bump stop has stiffened (each travel
    plus twice the stop's soft stage within its half stroke); ``where`` prefixes the fields."""
    if not isinstance(damper, HydraulicDamper):
        return
    half = 0.5 * damper.params.geometry.stroke
    for key, travel in (("compression_travel", compression_travel), ("rebound_travel", rebound_travel)):
        if travel + 2.0 * progressive_after > half:
            raise ValueError(
                f"vehicle {where}.{key} = {travel!r} m plus twice bump_stops.progressive_after = "
                f"{progressive_after!r} m exceeds the damper's half stroke {half!r} m: the damper "
                "would reach its end before the bump stop stiffens")


class _CarLoop:
    """One vehicle for the compiled car step (:func:`qcar.envs._batch_kernels.run_steps`): its
    own MuJoCo model and data, its corners (one for the quarter car, four for the full car) as
    the step's cars of one model, their dampers' state, the drive's road input and logs."""

    def __init__(self, car, zr: np.ndarray, z_step: np.ndarray, vr: np.ndarray, command: np.ndarray,
                 record_pressures: bool) -> None:
        m, d = car.model, car.data
        n, size = zr.shape
        self.dampers = dampers = list(car.dampers)
        self.car, self.h = car, car.timestep
        self.corners = corners = car._corners()
        self.names = car.corner_names
        self.kind = kind = kernel_kind(dampers[0])
        self.record_pressures = record_pressures and kind in (kern.KIND_DYNAMIC, kern.KIND_QUASI_STATIC)
        self._own_states = []  # each damper's own state array, where the step's copies go back
        if kind == kern.KIND_EXTERNAL:
            self.set_of = np.zeros(size, dtype=np.int64)
            self.states = self.params = np.zeros((size, 1))
            self.tables = np.zeros((1, 1, 1, 1))
        else:
            # the step works on copies of the dampers' states, written back after each run
            self.set_of, self.params, self.tables, self.states = pack_dampers(dampers, kind, self.h)
            self._own_states = [damper.compiled().state for damper in dampers]
        self.command = np.array(command, dtype=float)
        self.series = np.zeros((1, 0))  # a command per step: set_series
        self.zr, self.zm, self.vr = zr.copy(), z_step.copy(), vr.copy()
        self.column = np.zeros(size, dtype=np.int64)
        self.count = np.zeros(size, dtype=np.int64)
        self.force = np.array([float(damper.force) for damper in dampers])
        self.a_rel, self.a_wheel = np.zeros(size), np.zeros(size)
        self.alive = np.ones(size, dtype=np.bool_)
        self.error = np.zeros(size, dtype=np.int64)
        self.error_x = np.zeros((size, 3))
        self.external = np.zeros((size, 4))
        self.scratch = np.zeros((size, kern.WIDTH))
        self.log = np.zeros((size, n, kern.WIDTH))
        self.flat_log = self.log.reshape(-1)
        self.log_u = np.zeros((size, n))
        self.log_p = np.zeros((size, n, 3) if self.record_pressures else (1, 1, 3))
        p0 = PRESSURES["rebound"] if self.record_pressures else -1
        fields = np.array([[getattr(d, f).ctypes.data for f in kern.DATA_FIELDS] +
                           [getattr(m, f).ctypes.data for f in kern.MODEL_FIELDS]], dtype=np.int64)
        c = corners
        self._args = (n, self.h, kern.MJ_STEP, np.array([m._address], dtype=np.int64),
                      np.array([d._address], dtype=np.int64), fields, size, size, c.body_joints,
                      c.body_coefficients, c.wheel_joint, c.body_dofs, c.wheel_dof, c.damper, c.tyre_damping, c.tyre,
                      c.road_body, kind, self.states, self.params, self.tables, self.set_of, self.command)
        self._rest = (self.zr, self.zm, self.vr, self.column, self.count, c.rate, c.damping, c.radius, c.gap,
                      self.force, self.a_rel, self.a_wheel, self.alive, self.error, self.error_x, self.external,
                      self.scratch, self.log, self.log_u, self.log_p, True, p0)
        self._failed_corner = 0

    def set_series(self, first: int, commands: np.ndarray) -> None:
        """Commands of the steps from ``first`` on, one row per step (one column per corner,
        or one for all)."""
        if self.series.shape[0] != self.zr.shape[0]:
            self.series = np.zeros(self.zr.shape)
        self.series[first:first + commands.shape[0]] = commands.reshape(commands.shape[0], -1)

    def run(self, steps: int, series: bool) -> None:
        """``steps`` car steps, or fewer where the car fails (:meth:`failure` says why).

        A Python damper (``KIND_EXTERNAL``) is stepped here at each sample the compiled step
        stops for; its ``ValueError`` propagates."""
        self._series = series
        args, rest = self._args, self._rest
        u_series = self.series if series else kern.NO_SERIES
        ext = self.external
        left = steps
        try:
            while left > 0:
                done = kern.run_steps(left, *args, u_series, *rest)
                left -= done
                # the usual end, every step taken in one call: no array checks on the env's path
                if left == 0 or not all(self.alive.tolist()):
                    break
                asked = np.flatnonzero(ext[:, kern.EXT_FLAG] == kern.EXT_ASKED)
                for c in asked.tolist():
                    self._failed_corner = c
                    u = u_series[self.column[c], c] if series else self.command[c]
                    ext[c, kern.EXT_FORCE] = self.dampers[c].step(ext[c, kern.EXT_STROKE], ext[c, kern.EXT_VELOCITY],
                                                                  self.h, u)
                    ext[c, kern.EXT_FLAG] = kern.EXT_GIVEN
                if not asked.size and done == 0:  # never: the drive checks its steps against its road input
                    raise RuntimeError("the car step made no progress (its road input is used up)")
        finally:
            for own, state in zip(self._own_states, self.states):
                own[:] = state

    def _label(self, corner: int) -> str:
        return f"corner {self.names[corner]}: " if len(self.names) > 1 else ""

    def failure(self) -> str | None:
        """Why the car stopped (without where), or None."""
        if not any(self.error.tolist()):  # ERR_NONE is 0; a list of one to four: cheaper than a ufunc
            return None
        failed = np.flatnonzero(self.error != kern.ERR_NONE)
        c = self._failed_corner = int(failed[0])
        code = int(self.error[c])
        value, self._stroke, v_mid = self.error_x[c].tolist()
        label = self._label(c)
        if code == kern.ERR_TYRE:
            self._bottomed = False
            return (f"{label}the tyre is compressed by {value:.3g} m, beyond its radius "
                    f"{self.corners.radius[c]:g} m: the wheel went through the road")
        x_mid = self._stroke + 0.5 * self.h * v_mid
        nan = f"{label}the damper returned a force of NaN at stroke {x_mid:.4g} m, stroke velocity {v_mid:.4g} m/s"
        if self.kind == kern.KIND_EXTERNAL:  # it answered NaN itself: stepping it again would advance it
            self._bottomed = False
            return nan
        # the damper's own step gives the reason (its state still holds the step's start)
        try:
            u = self.series[self.column[c], c] if self._series else self.command[c]
            self.dampers[c].step(x_mid, v_mid, self.h, float(u))
        except ValueError as exc:
            self._bottomed = True
            return f"{label}{exc}"
        self._bottomed = False
        return nan

    def damper_failure(self, exc: ValueError) -> str:
        """Why a Python damper failed (it raised on the sample the compiled step gave it)."""
        c = self._failed_corner
        self._stroke = self.corners.stroke(self.car.data, c)
        # a damper of one's own may refuse for its own reasons: "bottomed out" only past a stop
        compression, rebound = self.car._travel
        self._bottomed = not -compression <= self._stroke <= rebound
        return f"{self._label(c)}{exc}"

    def bottoming_note(self) -> str:
        """What a damper failure means for the car (after :meth:`failure`)."""
        if not self._bottomed:
            return ""
        return (f" (stroke {self._stroke:.4g} m: the suspension bottomed out through its bump stop beyond the "
                "damper's travel)")


RECORD = ("body_position", "wheel_position", "body_velocity", "wheel_velocity", "body_acceleration",
          "wheel_acceleration", "stroke", "stroke_velocity", "damper_force", "tyre_force")
"""Signals of one physics sample, in the order :attr:`Drive.last` gives them."""


class Drive:
    """A run in progress: the car advanced over its road a few physics steps at a time.

    :meth:`QuarterCar.run` is one :class:`Drive` advanced in one go; feedback controllers
    and the gym environment advance it by a control period at a time with the command they
    choose, through the same loop (so both give the same physics bit for bit).

    Parameters
    ----------
    car : QuarterCar or qcar.envs.FullCar
        Reset to static equilibrium here; a car carries one drive at a time.
    road : RoadProfile (a full car: qcar.envs.two_track.TwoTrackRoad)
    speed : float
        [m/s], > 0.
    duration : float
        Longest the drive can go [s] (the road must cover it).
    command : float or array_like
        Valve command the damper starts settled at, in [0, 1] (a full car: one, or one per
        corner).
    start : float, optional
        Distance on the road where the tyre (a full car: its front axle) starts [m].
    record_pressures : bool
        Record the hydraulic damper's chamber pressures.

    Attributes
    ----------
    steps_done : int
        Physics steps taken.
    n_steps : int
        Physics steps the road allows.
    """

    def __init__(self, car, road, speed: float, duration: float, *, command=0.0, start: float | None = None,
                 record_pressures: bool = True) -> None:
        _check_road_type(car, road)
        speed, duration = finite_positive("speed", speed), finite_positive("duration", duration)
        h = car.timestep
        n = _step_count(duration, h)
        t = h * np.arange(n)
        x0, zr, vr, z_step = car._drive_inputs(road, start, speed, duration, t)
        command = car._command(command)
        self.car, self.road, self.speed, self.start = car, road, speed, x0
        self.n_steps = n
        self._time, self._zr, self._vr = t, zr, vr
        car.reset(float(command[0]) if command.size == 1 else command)
        self._loop = _CarLoop(car, zr, z_step, vr, command, record_pressures)
        self.steps_done = 0
        self._failed: str | None = None

    @property
    def time(self) -> float:
        """Time of the car's current state [s]."""
        return self.steps_done * self.car.timestep

    @property
    def steps_left(self) -> int:
        """Physics steps the road still allows."""
        return self.n_steps - self.steps_done

    @property
    def last(self) -> tuple:
        """The last physics sample (the first corner's), in the order of :data:`RECORD` (state at
        the last step's start)."""
        if not self.steps_done:
            raise ValueError("no physics step taken yet")
        return tuple(self._loop.scratch[0].tolist())

    @property
    def samples(self) -> np.ndarray:
        """Every physics sample so far, flat: sample ``i`` is ``samples[10 i : 10 i + 10]`` in the
        order of :data:`RECORD` (a view, valid up to ``10 * steps_done``); a full car's corners
        one after the other, so these are its first corner's (:attr:`corner_samples` has all)."""
        return self._loop.flat_log

    @property
    def corner_samples(self) -> np.ndarray:
        """Every physics sample so far of every corner, (corners, steps, 10) in the order of
        :data:`RECORD` (a view, valid up to ``steps_done``; read in place, no copy)."""
        return self._loop.log

    @property
    def last_corners(self) -> np.ndarray:
        """The last physics sample of every corner, one row each in the order of :data:`RECORD`
        (a view, overwritten by the next step)."""
        if not self.steps_done:
            raise ValueError("no physics step taken yet")
        return self._loop.scratch

    def hold(self, command, steps: int) -> None:
        """Advance ``steps`` physics steps with the valve command held at ``command`` in [0, 1]
        (a full car: one for all corners or one per corner).

        Raises
        ------
        ValueError
            For a command outside [0, 1] (or not finite), more steps than the road allows, and
            when the car leaves its model (as :meth:`QuarterCar.run`); after that the drive
            is over.
        """
        if isinstance(steps, bool) or not isinstance(steps, numbers.Integral) or steps < 1:
            raise ValueError(f"steps = {steps!r} must be an integer >= 1")
        self._hold(self.car._command(command), int(steps))

    def _hold(self, command, steps: int) -> None:
        """:meth:`hold` with its arguments already checked (the env's control step)."""
        self._loop.command[:] = command
        self._run(steps, series=False)

    def _advance(self, commands: np.ndarray) -> None:
        """One physics step per row of ``commands`` (checked by the caller)."""
        commands = np.asarray(commands, dtype=float)
        if commands.size and np.all(commands == commands[0]):
            self._hold(commands[0], commands.shape[0])
        elif commands.size:
            self._loop.set_series(self.steps_done, commands)
            self._run(commands.shape[0], series=True)

    def _run(self, steps: int, series: bool) -> None:
        """The compiled car step, ``steps`` times; a failure becomes the drive's end."""
        if self._failed is not None:
            raise ValueError(f"this drive is over: {self._failed}")
        if self.steps_done + steps > self.n_steps:
            raise ValueError(f"{steps} more physics steps go beyond the drive's {self.n_steps} "
                             f"(road '{self.road.name}' at {self.speed:g} m/s; {self.steps_left} left)")
        loop = self._loop
        try:
            loop.run(steps, series)
            message = loop.failure()
        except ValueError as exc:  # a Python damper raised on its sample
            message = loop.damper_failure(exc)
        except BaseException as exc:  # anything else (a damper's own error, Ctrl-C) ends the drive too
            self._failed = f"{type(exc).__name__}: {exc}"
            raise
        finally:
            self.steps_done = int(loop.count[0])  # the samples taken stay the drive's
        if message is not None:
            i = self.steps_done
            h = self.car.timestep
            self._failed = (f"{message} at t = {i * h:.4g} s, {self.car._where}{self.start + self.speed * i * h:.4g} m along road "
                            f"'{self.road.name}'{loop.bottoming_note()}")
            raise ValueError(self._failed) from None

    def result(self):
        """Time histories of the steps taken so far (a :class:`RunResult`; a full car's
        :class:`qcar.envs.full_car_simulator.FullCarResult`)."""
        n = self.steps_done
        loop = self._loop
        # views on the logs once the road is done (no copy of a long run); copies while the
        # drive can go on
        done = n == self.n_steps or self._failed is not None
        rec = loop.log[:, :n] if done else loop.log[:, :n].copy()
        pr = (loop.log_p[:, :n] if done else loop.log_p[:, :n].copy()) if loop.record_pressures else None
        return self.car._result(self, rec, loop.log_u[:, :n], pr)
