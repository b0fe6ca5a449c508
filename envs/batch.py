"""Many quarter cars stepped together: multi-car MuJoCo models, one compiled loop per block.

Layout
------
``N`` cars are packed up to 64 to a MuJoCo model (each car attached at the origin with a
prefix, so its bodies, tendons and actuators are those of :func:`qcar.envs.vehicle.build_spec`
for its own vehicle and damper, without the geoms, camera and light only a viewer needs).
The cars are split into one shard of models per thread, and the shards' models into blocks
of about 64 cars (their MuJoCo data stays in the core's cache). The threads share out a hold's
blocks as they go, each taking the next block not yet run, and a block runs the whole hold in
one call of a compiled loop (:func:`qcar.envs._batch_kernels.run_steps`, between refills of the road input): for every
car the per-step work of the simulator's loop (damper at mid-step, tyre damping, road), then
MuJoCo's C ``mj_step`` on each of the block's models, then the accelerations and the log.
Both slide joints of a car have diagonal mass entries and every force element belongs to one
car, so a car computes exactly what it computes alone; the loop repeats the simulator's
floating-point operations in the same order.

Result: a car in a batch follows its single-car trajectory (:class:`qcar.envs.simulator.Drive`)
bit for bit, whatever the batch size, the packing or the thread count
(``tests/test_batch.py``).
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

from qcar.damper import HydraulicDamper
from qcar.parameter_files import finite_positive

from . import _batch_kernels as kern
from .roads import RoadProfile, road_input
from .simulator import (RECORD, QuarterCar, RunResult, _check_commands, _real, _step_count, pack_dampers,
                        kernel_kind)
from .vehicle import GRAVITY, INTEGRATORS, build_spec

__all__ = ["BatchDrive", "CarBatch", "copies"]

_SERIAL_BELOW = 64  # cars: smaller batches run in one thread unless threads are asked for
_CHUNK = 256  # physics steps of road input computed at a time (memory: N x chunk x 3 floats)
# cars run together through a hold: their models' data stay in a core's cache, and a hold has
# enough blocks for the threads to share them out as they go (see BatchDrive.hold)
_BLOCK_CARS = 64


class CarBatch:
    """N quarter cars, each with its own vehicle and damper, to be driven together.

    Parameters
    ----------
    cars : sequence of QuarterCar
        The cars (their dampers are copied: the batch keeps its own state). All must share
        the physics step, the integrator and the damper fidelity; parameters may differ.
    per_model : int, optional
        Cars per MuJoCo model (default: the batch split evenly over the threads, at most 64).
    threads : int, optional
        Threads for MuJoCo and the damper kernels (default: all cores).

    Raises
    ------
    ValueError
        For an empty batch, a car that is not a QuarterCar, mixed timesteps, integrators or
        damper fidelities (naming the first car that differs).
    """

    def __init__(self, cars: Sequence[QuarterCar], *, per_model: int | None = None,
                 threads: int | None = None) -> None:
        cars = list(cars)
        h, kind, threads = check_batch(cars, QuarterCar, "CarBatch", lambda car: car.damper, per_model, threads)
        self.cars = cars
        self.size = len(cars)
        self.timestep = h
        self.kind = kind
        self.threads = threads
        # one shard of consecutive cars per thread, each with its own models: the threads never
        # wait for each other within a hold (MuJoCo and the kernels release the GIL)
        count = min(self.threads, self.size)
        bounds = np.linspace(0, self.size, count + 1).round().astype(int)
        self.shards = [_Shard(cars, int(a), int(z), per_model) for a, z in zip(bounds[:-1], bounds[1:])]
        self.per_model = self.shards[0].per_model
        self.models = [m for s in self.shards for m in s.models]
        self.k_t = np.array([c.vehicle.tyre.rate for c in cars])
        self.c_t = np.array([c.vehicle.tyre.damping for c in cars])
        self.radius = np.array([c.vehicle.tyre.radius for c in cars])
        self.gap = np.array([c._tyre_gap for c in cars])
        self.static_forces = np.array([c._static_damper_force for c in cars])

    def __reduce__(self):
        # its shards hold the addresses of their MuJoCo data: a copy would step the original's
        raise TypeError("a CarBatch cannot be copied or pickled (it holds the addresses of its MuJoCo data); "
                        "build another from the same cars")

    def __copy__(self):
        self.__reduce__()

    def __deepcopy__(self, memo):
        self.__reduce__()

    def shard_of(self, car: int) -> tuple["_Shard", int]:
        """The shard holding car ``car`` and the car's index in it."""
        for shard in self.shards:
            if shard.start <= car < shard.stop:
                return shard, car - shard.start
        raise IndexError(car)

    def __len__(self) -> int:
        return self.size


class _Shard:
    """Cars ``start ... stop - 1`` of a batch: their multi-car models, one MjData each."""

    def __init__(self, cars: list[QuarterCar], start: int, stop: int, per_model: int | None) -> None:
        self.start, self.stop = start, stop
        mine = cars[start:stop]
        per = min(per_model or 64, len(mine))
        self.per_model = per
        self.models = _models(mine, per)
        self.datas = [mujoco.MjData(m) for m in self.models]
        m = self.models[0]

        def ids(kind_obj, name, attr=None):
            out = np.array([mujoco.mj_name2id(m, kind_obj, f"car{j}/{name}") for j in range(per)])
            if np.any(out < 0):
                raise RuntimeError(f"CarBatch: element {name} missing in the multi-car model")
            return out if attr is None else getattr(m, attr)[out]

        joint = mujoco.mjtObj.mjOBJ_JOINT
        self.jb, self.jw = ids(joint, "body_z", "jnt_qposadr"), ids(joint, "wheel_z", "jnt_qposadr")
        self.ib, self.iw = ids(joint, "body_z", "jnt_dofadr"), ids(joint, "wheel_z", "jnt_dofadr")
        # the car step's body side: one joint per car, coefficient 1
        self.body_joints, self.body_dofs = self.jb[:, None].copy(), self.ib[:, None].copy()
        self.ad = ids(mujoco.mjtObj.mjOBJ_ACTUATOR, "damper")
        self.at = ids(mujoco.mjtObj.mjOBJ_ACTUATOR, "tyre_damping")
        self.ts = ids(mujoco.mjtObj.mjOBJ_TENDON, "tyre")
        self.mz = np.full(per, -1, dtype=np.int64)  # no road body: a batch is never drawn
        # what the compiled loop reads: the addresses of the models, the datas and, per model,
        # of its data arrays (the MjData objects stay alive with the shard, their arrays in place)
        self.model_ptr = np.array([mm._address for mm in self.models], dtype=np.int64)
        self.data_ptr = np.array([d._address for d in self.datas], dtype=np.int64)
        self.fields = np.array([[getattr(d, f).ctypes.data for f in kern.DATA_FIELDS] +
                                [getattr(mm, f).ctypes.data for f in kern.MODEL_FIELDS]
                                for mm, d in zip(self.models, self.datas)], dtype=np.int64)
        self.qpos, self.qvel = [d.qpos for d in self.datas], [d.qvel for d in self.datas]
        self.ctrl = [d.ctrl for d in self.datas]
        self.tyre_spring = [mm.tendon_lengthspring for mm in self.models]

    def reset(self) -> None:
        for m, d in zip(self.models, self.datas):
            mujoco.mj_resetData(m, d)

    def where(self, local: int) -> tuple[int, int]:
        """(model, slot) of a shard-local car index."""
        return divmod(int(local), self.per_model)


def _blocks(shard: _Shard) -> list[tuple[int, int]]:
    """The shard's models in blocks of about ``_BLOCK_CARS`` cars, as (first, past-last) indices."""
    per_block = max(1, _BLOCK_CARS // shard.per_model)
    count = len(shard.models)
    return [(k0, min(k0 + per_block, count)) for k0 in range(0, count, per_block)]


def copies(car: QuarterCar, n: int) -> list[QuarterCar]:
    """``n`` cars like ``car`` (shared model and parameters, each damper its own copy): a
    batch of one car on many roads without rebuilding its damper tables."""
    out = []
    for _ in range(n):
        twin = object.__new__(QuarterCar)
        twin.__dict__.update(car.__dict__)
        twin.damper = car.damper.copy() if hasattr(car.damper, "copy") else car.damper
        out.append(twin)
    return out


def check_batch(cars: list, kind_of_car: type, who: str, damper_of, per_model, threads,
                serial_below: int = _SERIAL_BELOW) -> tuple[float, int, int]:
    """The checks every batch of cars makes (one kind of car, one physics step, integrator and
    damper fidelity, a compiled damper step, a valid ``per_model``); returns the physics step,
    the damper's kernel kind and the thread count (one for a batch under ``serial_below``
    cars unless ``threads`` is given: a small batch runs faster in one thread)."""
    if not cars:
        raise ValueError(f"{who}: give at least one car")
    for i, car in enumerate(cars):
        if not isinstance(car, kind_of_car):
            raise ValueError(f"{who}: cars[{i}] is a {type(car).__name__}, not a qcar.envs.{kind_of_car.__name__}")
    first = cars[0]
    h, integrator = first.timestep, first.vehicle.simulation.integrator
    kind = kernel_kind(damper_of(first))
    if kind == kern.KIND_EXTERNAL:
        raise ValueError(f"{who}: damper {type(damper_of(first)).__name__} has no compiled step (dynamic, "
                         "quasi-static, linear): drive it alone")
    for i, car in enumerate(cars):
        if car.timestep != h:
            raise ValueError(f"{who}: cars[{i}] has timestep {car.timestep!r} s, cars[0] {h!r} s (one step for all)")
        if car.vehicle.simulation.integrator != integrator:
            raise ValueError(f"{who}: cars[{i}] integrates with {car.vehicle.simulation.integrator}, "
                             f"cars[0] with {integrator}")
        if kernel_kind(damper_of(car)) != kind:
            raise ValueError(f"{who}: cars[{i}] has a {damper_of(car).fidelity} damper, cars[0] a "
                             f"{damper_of(first).fidelity} one (one fidelity per batch)")
    if per_model is not None and not (isinstance(per_model, int) and not isinstance(per_model, bool)
                                      and per_model >= 1):
        raise ValueError(f"{who}: per_model = {per_model!r} must be an integer >= 1")
    count = max(1, int(threads or os.cpu_count() or 1))
    if threads is None and len(cars) < serial_below:
        count = 1
    return h, kind, count


def _models(cars: list[QuarterCar], per: int) -> list[mujoco.MjModel]:
    """Multi-car models, ``per`` cars each; the last one padded with copies of the last car."""
    return multi_car_models(cars, per, lambda car: physics_only(build_spec(car.vehicle, car._static_damper_force)))


def multi_car_models(cars: list, per: int, spec_of) -> list[mujoco.MjModel]:
    """MuJoCo models of ``per`` cars each (the last padded with copies of the last car), each
    car the spec ``spec_of(car)`` attached at the origin with the prefix ``car<j>/``.

    Groups with the same vehicles and damper gas forces are compiled once; each group has its
    own copy, since the road is written into it (the tyre springs' lengths).
    """
    cache: dict = {}
    models = []
    first = cars[0].vehicle.simulation
    for start in range(0, len(cars), per):
        group = cars[start:start + per]
        group = group + [group[-1]] * (per - len(group))
        key = tuple((c.vehicle, c._static_damper_force) for c in group)
        if key not in cache:
            parent = mujoco.MjSpec()
            parent.option.timestep = first.timestep
            parent.option.integrator = INTEGRATORS[first.integrator]
            parent.option.gravity = [0.0, 0.0, -GRAVITY]
            for j, car in enumerate(group):
                # every car at the origin: its geometry (and so its arithmetic) is that of a single car
                parent.attach(spec_of(car), prefix=f"car{j}/", frame=parent.worldbody.add_frame())
            # nothing here collides or constrains (no geoms, limits or equalities): skip the
            # stages, whose results would be empty (qacc is then the unconstrained one, as in
            # the single-car model, bit for bit)
            parent.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
            cache[key] = parent.compile()
            models.append(cache[key])
        else:
            models.append(copy.copy(cache[key]))
    return models


def physics_only(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """The car without what only the viewer or a MuJoCo user needs (geoms, camera, light, the
    road body, the sensors and their sites): a batch is never drawn and logs its own signals,
    and MuJoCo places every body and geom of every car each step (the road bodies cost ~15 % of
    its step, the geoms ~5 %) and evaluates every sensor (the accelerometers add a pass over
    the bodies). The masses are explicit inertials, no force acts through the road body and
    sensors only read, so the dynamics are the same."""
    # the sensors first: they name the sites and the road body
    for element in [*spec.sensors, *spec.sites, *spec.geoms, *spec.cameras, *spec.lights]:
        spec.delete(element)
    road = spec.body("road")  # the quarter car's; the full car has none
    if road is not None:
        spec.delete(road)
    return spec


def _per_car(name: str, value, n: int, check) -> list:
    if isinstance(value, (list, tuple, np.ndarray)):
        values = list(value)
        if len(values) != n:
            raise ValueError(f"BatchDrive: {name} has {len(values)} entries for {n} cars")
    else:
        values = [value] * n
    return [check(f"{name}[{i}]", v) for i, v in enumerate(values)]


class BatchDrive:
    """A batch of cars driven over their roads together, a few physics steps at a time.

    The batch counterpart of :class:`qcar.envs.simulator.Drive`: each car has its own road,
    speed, start and valve command; :meth:`hold` advances every live car by the same number
    of steps; :meth:`restart` starts one car afresh on a new road (the vector env's autoreset).

    Parameters
    ----------
    batch : CarBatch
    roads : RoadProfile or sequence of RoadProfile
        One road for all cars, or one per car.
    speeds : float or sequence of float
        [m/s], > 0.
    duration : float
        Longest a car drives [s]; each road must cover it.
    commands : float or sequence of float
        Valve commands the dampers start settled at, in [0, 1].
    starts : float or sequence, optional
        Distance on each road where its tyre starts [m].
    record : bool
        Keep every physics sample of every car (``N x steps x 10`` floats; off for pure
        throughput).
    on_error : {"raise", "mark"}
        A car that leaves its model (bottoming out, tyre through the road) raises
        ``ValueError`` naming the car, or (``"mark"``) stops where it is: its message in
        :attr:`errors`, the other cars go on.
    """

    def __init__(self, batch: CarBatch, roads, speeds, duration: float, *, commands=0.0, starts=None,
                 record: bool = True, on_error: str = "raise") -> None:
        if not isinstance(batch, CarBatch):
            raise ValueError(f"BatchDrive: batch must be an qcar.envs.batch.CarBatch, got {type(batch).__name__}")
        if on_error not in ("raise", "mark"):
            raise ValueError(f"BatchDrive: on_error = {on_error!r} (valid: 'raise', 'mark')")
        n = batch.size
        self.batch, self.on_error, self.record = batch, on_error, bool(record)

        def road_check(name, road):
            if not isinstance(road, RoadProfile):
                raise ValueError(f"BatchDrive: {name} must be an qcar.envs.RoadProfile, got {type(road).__name__}")
            return road

        self.roads = _per_car("roads", roads, n, road_check)
        self.speeds = np.array(_per_car("speeds", speeds, n, finite_positive))
        self.duration = finite_positive("duration", duration)
        h = batch.timestep
        self.n_steps = _step_count(self.duration, h)
        u0 = np.array(_per_car("commands", commands, n, _real))
        _check_commands(u0)
        start_list = [None] * n if starts is None else _per_car("starts", starts, n, _real)
        self.starts = np.array([float(r.distance[0]) if s is None else s for r, s in zip(self.roads, start_list)])
        self.levels = np.zeros(n)
        for c in range(n):
            self._check_road(c)
        self._rk4 = batch.cars[0].vehicle.simulation.integrator == "RK4"
        # per-car state of the loop
        self.force = np.zeros(n)
        self.a_rel = np.zeros(n)
        self.a_wheel = np.zeros(n)
        self.steps = np.zeros(n, dtype=np.int64)
        self.alive = np.ones(n, dtype=np.bool_)
        self.error_code = np.zeros(n, dtype=np.int64)
        self.error_x = np.zeros((n, 3))
        self._external = np.zeros((n, 4))  # unused: a batch's dampers all have a compiled step
        self.errors: dict[int, str] = {}
        self._scratch = np.zeros((n, kern.WIDTH))
        self._command = u0.copy()
        self._pool: ThreadPoolExecutor | None = None
        # road input, one row per step of the chunk (the kernels read a row across the cars)
        self._zr = np.zeros((_CHUNK, n))
        self._zm = np.zeros((_CHUNK, n))
        self._vr = np.zeros((_CHUNK, n))
        self._column = np.zeros(n, dtype=np.int64)
        self._log = np.zeros((n, self.n_steps, kern.WIDTH) if self.record else (1, 1, kern.WIDTH))
        self._log_u = np.zeros((n, self.n_steps) if self.record else (1, 1))
        self._log_p = np.zeros((1, 1, 3))  # a batch keeps no pressures
        # dampers: the batch's own copies, reset at rest with their commands; one row of state
        # per car, parameters and tables once per distinct damper
        kind = batch.kind
        self._kind = kind
        self._set_of, self._params, self._tables, self._states = pack_dampers([c.damper for c in batch.cars], kind, h)
        self._body_coefs = np.ones((n, 1))  # the car step's lever arms: a quarter car's body is its one joint
        for shard in batch.shards:
            shard.reset()
            # padding cars of a shard's last model rest at equilibrium under their gas force
            for k in range(len(shard.models)):
                for j in range(shard.per_model):
                    c = min(shard.start + k * shard.per_model + j, shard.stop - 1)
                    shard.ctrl[k][shard.ad[j]] = -batch.static_forces[c]
        for c in range(n):
            self._reset_car(c, float(u0[c]))

    # ---- set-up ------------------------------------------------------------------------

    def _check_road(self, c: int) -> None:
        road, x0, speed = self.roads[c], self.starts[c], self.speeds[c]
        h = self.batch.timestep
        need = x0 + speed * (h * (self.n_steps - 1) + h)
        if not (road.distance[0] <= x0 and need <= road.distance[-1] + 1e-9):
            raise ValueError(f"car {c}: road '{road.name}' covers {road.distance[0]:g} ... {road.distance[-1]:g} m; "
                             f"{self.duration:g} s at {speed:g} m/s from {x0:g} m needs up to {need:g} m")
        self.levels[c] = float(road.height_at(x0))

    def _reset_car(self, c: int, command: float) -> None:
        """Car ``c`` at rest in static equilibrium, its damper settled at ``command``."""
        batch = self.batch
        local = batch.cars[c].damper.copy()
        local.reset(0.0, 0.0, command)
        self._states[c] = local.compiled().state
        self.force[c] = local.force
        shard, local = batch.shard_of(c)
        k, j = shard.where(local)
        shard.qpos[k][shard.jb[j]] = 0.0
        shard.qpos[k][shard.jw[j]] = 0.0
        shard.qvel[k][shard.ib[j]] = 0.0
        shard.qvel[k][shard.iw[j]] = 0.0
        shard.ctrl[k][shard.ad[j]] = -self.force[c]
        shard.ctrl[k][shard.at[j]] = 0.0
        shard.tyre_spring[k][shard.ts[j], 0] = batch.gap[c]  # the flat road
        self.a_rel[c] = 0.0
        self.a_wheel[c] = 0.0
        self.steps[c] = 0
        self.alive[c] = True
        self.error_code[c] = 0
        self.errors.pop(c, None)
        self._command[c] = command
        self._fill(c)

    def _fill(self, cars) -> None:
        """Road input of ``cars`` for their next chunk of steps (the expressions of Drive).

        Cars on the same road at the same speed, start and step (a sweep's cases) share one
        evaluation.
        """
        h = self.batch.timestep
        groups: dict = {}
        for c in np.atleast_1d(cars).tolist():
            key = (id(self.roads[c]), self.starts[c], self.speeds[c], self.levels[c], int(self.steps[c]))
            groups.setdefault(key, []).append(c)
        for members in groups.values():
            c = members[0]
            s0 = int(self.steps[c])
            count = min(_CHUNK, self.n_steps - s0)
            if count > 0:
                zr, vr, zm = road_input(self.roads[c], self.starts[c], self.speeds[c], self.levels[c],
                                        h * np.arange(s0, s0 + count), h, self._rk4)
                self._zr[:count, members] = zr[:, None]
                self._vr[:count, members] = vr[:, None]
                self._zm[:count, members] = zm[:, None]
            self._column[members] = 0

    def restart(self, car: int, road: RoadProfile | None = None, speed: float | None = None, *,
                command: float = 0.0, start: float | None = None) -> None:
        """Start car ``car`` afresh (static equilibrium, step 0), on a new road and speed if given."""
        if not (isinstance(car, (int, np.integer)) and 0 <= car < self.batch.size):
            raise ValueError(f"BatchDrive.restart: car = {car!r} must be in 0 ... {self.batch.size - 1}")
        c = int(car)
        if road is not None:
            if not isinstance(road, RoadProfile):
                raise ValueError(f"BatchDrive.restart: road must be an qcar.envs.RoadProfile, got {type(road).__name__}")
            self.roads[c] = road
            self.starts[c] = float(road.distance[0]) if start is None else _real("start", start)
        elif start is not None:
            self.starts[c] = _real("start", start)
        if speed is not None:
            self.speeds[c] = finite_positive("speed", speed)
        command = _real("command", command)
        _check_commands(np.array([command]))
        self._check_road(c)
        self._reset_car(c, command)

    # ---- stepping ------------------------------------------------------------------------

    def hold(self, commands, steps: int, cars: np.ndarray | None = None) -> None:
        """Advance live cars ``steps`` physics steps with their valve commands held.

        Parameters
        ----------
        commands : float or array_like, shape (N,)
            In [0, 1].
        steps : int
            >= 1; no car may go past the drive's length.
        cars : array of bool, shape (N,), optional
            Only these cars move; the others keep their state exactly (MuJoCo steps whole
            models, so their positions and velocities are put back afterwards).
        """
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
            raise ValueError(f"steps = {steps!r} must be an integer >= 1")
        u = np.broadcast_to(np.asarray(commands, dtype=float), (self.batch.size,))
        _check_commands(u)
        active = self.alive.copy() if cars is None else self.alive & np.asarray(cars, dtype=bool)
        if int(self.steps[active].max(initial=0)) + steps > self.n_steps:
            raise ValueError(f"{steps} more physics steps go beyond the drive's {self.n_steps}")
        self._command[active] = u[active]
        frozen = np.flatnonzero(~active)
        if frozen.size:
            kept = self._state_of(frozen)
        blocks = [(shard, k0, k1) for shard in self.batch.shards for k0, k1 in _blocks(shard)]
        if len(self.batch.shards) == 1:
            for block in blocks:
                self._run_block(*block, active, steps)
        else:
            # the blocks are independent: each thread takes the next one not yet run when it is
            # free, so a core that runs slower (a busy machine, a core taken by its host) runs
            # fewer of them instead of holding up the hold (with one of two cores at half
            # speed, about twice the rate of a fixed shard per thread)
            if self._pool is None:
                self._pool = ThreadPoolExecutor(max_workers=len(self.batch.shards))
            for future in [self._pool.submit(self._run_block, *block, active, steps) for block in blocks]:
                future.result()
        if frozen.size:
            self._set_state(frozen, kept)
        if self.error_code.any():
            self.alive[np.flatnonzero(self.error_code)] = False
            self._collect_errors()

    def _run_block(self, shard: _Shard, k0: int, k1: int, active: np.ndarray, steps: int) -> None:
        """``steps`` physics steps of models ``k0 ... k1 - 1`` of a shard and their cars: the
        compiled loop, refilling the road input between its calls (views of the per-car
        arrays). The cars are independent, so a block runs all its steps before the next block
        starts: its MuJoCo data and car arrays stay in the core's cache (a whole shard of 10000
        cars, ~50 MB, would be streamed from memory every step)."""
        per = shard.per_model
        a = shard.start + k0 * per
        z = min(shard.start + k1 * per, shard.stop)
        n = self.batch.size
        live, column, count = active[a:z], self._column[a:z], self.steps[a:z]

        def rows(arr: np.ndarray) -> np.ndarray:  # per-car arrays sliced; record=False's stand-in logs not
            return arr[a:z] if arr.shape[0] == n else arr

        b = self.batch
        args = (kern.MJ_STEP, shard.model_ptr[k0:k1], shard.data_ptr[k0:k1], shard.fields[k0:k1], per, 1,
                shard.body_joints, self._body_coefs[a:z], shard.jw, shard.body_dofs, shard.iw, shard.ad, shard.at, shard.ts, shard.mz, self._kind,
                self._states[a:z], self._params, self._tables, self._set_of[a:z], self._command[a:z],
                kern.NO_SERIES,
                self._zr[:, a:z], self._zm[:, a:z], self._vr[:, a:z], column, count, b.k_t[a:z], b.c_t[a:z],
                b.radius[a:z], b.gap[a:z], self.force[a:z], self.a_rel[a:z], self.a_wheel[a:z], live,
                self.error_code[a:z], self.error_x[a:z], self._external[a:z], self._scratch[a:z], rows(self._log),
                rows(self._log_u), self._log_p, self.record, -1)
        left = steps
        while left > 0:
            refill = np.flatnonzero(live & (column >= _CHUNK))
            if refill.size:
                self._fill(a + refill)
            left -= kern.run_steps(left, _CHUNK, b.timestep, *args)

    def _state_of(self, cars: np.ndarray) -> np.ndarray:
        """Positions and velocities of ``cars`` (the whole MuJoCo state of a quarter car)."""
        out = np.zeros((4, cars.size))
        for i, c in enumerate(cars.tolist()):
            shard, local = self.batch.shard_of(c)
            k, j = shard.where(local)
            q, qd = shard.qpos[k], shard.qvel[k]
            out[:, i] = (q[shard.jb[j]], q[shard.jw[j]], qd[shard.ib[j]], qd[shard.iw[j]])
        return out

    def _set_state(self, cars: np.ndarray, state: np.ndarray) -> None:
        for i, c in enumerate(cars.tolist()):
            shard, local = self.batch.shard_of(c)
            k, j = shard.where(local)
            q, qd = shard.qpos[k], shard.qvel[k]
            q[shard.jb[j]], q[shard.jw[j]], qd[shard.ib[j]], qd[shard.iw[j]] = state[:, i]

    def _collect_errors(self) -> None:
        h = self.batch.timestep
        for c in np.flatnonzero(self.error_code):
            c = int(c)
            code, value = int(self.error_code[c]), float(self.error_x[c, kern.ERRX_VALUE])
            self.error_code[c] = 0
            i = int(self.steps[c])
            where = (f"at t = {i * h:.4g} s, {self.starts[c] + self.speeds[c] * i * h:.4g} m along road "
                     f"'{self.roads[c].name}'")
            if code == kern.ERR_TYRE:
                message = (f"car {c}: the tyre is compressed by {value:.3g} m, beyond its radius "
                           f"{self.batch.radius[c]:g} m: the wheel went through the road {where}")
            elif code == kern.ERR_STROKE:
                message = (f"car {c}: the damper's stroke within the step turns at {value:.6g} m, where a chamber has "
                           f"no volume left, {where} (the suspension bottomed out through its bump stop beyond the "
                           "damper's travel)")
            else:
                damper = self.batch.cars[c].damper
                lo, hi = damper.position_limits if isinstance(damper, HydraulicDamper) else (-math.inf, math.inf)
                if not lo <= value <= hi:
                    message = (f"car {c}: damper position {value:.4g} m is outside its admissible range "
                               f"[{lo:.3g}, {hi:.3g}] m {where} (the suspension bottomed out through its bump stop "
                               "beyond the damper's travel)")
                else:
                    message = f"car {c}: the damper model failed (no converged step) {where}"
            self.errors[c] = message
            if self.on_error == "raise":
                raise ValueError(message)

    # ---- results -----------------------------------------------------------------------

    @property
    def last(self) -> np.ndarray:
        """Each car's last physics sample, (N, 10) in the order of :data:`qcar.envs.simulator.RECORD`."""
        return self._scratch

    def result(self, car: int) -> RunResult:
        """Time histories of car ``car`` (needs ``record=True``)."""
        if not self.record:
            raise ValueError("BatchDrive.result: this drive was made with record=False")
        c = int(car)
        n = int(self.steps[c])
        h = self.batch.timestep
        road, speed = self.roads[c], self.speeds[c]
        t = h * np.arange(n)
        zr, vr, _ = road_input(road, self.starts[c], speed, self.levels[c], t, h, False)
        rec = self._log[c, :n]
        return RunResult(
            time=t, road_height=zr, road_velocity=vr, body_position=rec[:, 0].copy(), body_velocity=rec[:, 2].copy(),
            body_acceleration=rec[:, 4].copy(), wheel_position=rec[:, 1].copy(), wheel_velocity=rec[:, 3].copy(),
            wheel_acceleration=rec[:, 5].copy(), stroke=rec[:, 6].copy(), stroke_velocity=rec[:, 7].copy(),
            damper_force=rec[:, 8].copy(), tyre_force=rec[:, 9].copy(), contact=rec[:, 9] > 0.0,
            command=self._log_u[c, :n].copy(), pressures={}, speed=float(speed),
            static_tyre_force=self.batch.cars[c].static_tyre_force, road_name=road.name)


assert RECORD == ("body_position", "wheel_position", "body_velocity", "wheel_velocity", "body_acceleration",
                  "wheel_acceleration", "stroke", "stroke_velocity", "damper_force", "tyre_force")
assert kern.WIDTH == len(RECORD)  # the vector env reads the batch's log with the single env's row width
