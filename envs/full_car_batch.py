"""Many full cars driven together: multi-car MuJoCo models, one compiled loop per shard.

The full-car counterpart of :mod:`qcar.envs.batch`. Up to ``per_model`` full cars are attached
to one MuJoCo model (each at the origin with a prefix, without what only a viewer needs); the
compiled car step (:func:`qcar.envs._batch_kernels.run_steps`) treats each car's four corners
as its cars, ``group = 4``, so a corner that fails stops its own car only. The cars are split
into one shard per thread, each shard run to the end of the drive in one thread (MuJoCo and
the kernels release the GIL), refilling its road input every ``_CHUNK`` steps.

Every car of a batch follows its single-car trajectory (:meth:`qcar.envs.full_car_simulator.FullCar.run`)
bit for bit: each car is its own kinematic tree, so MuJoCo's factorisation of the mass matrix
and every force element are those of the car alone (``tests/test_full_car_batch.py``).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

from qcar.parameter_files import finite_positive

from . import _batch_kernels as kern
from .batch import check_batch, multi_car_models, physics_only
from .full_car import CORNERS, build_full_car_spec
from .full_car_simulator import FullCar, FullCarResult, _real_array, wheel_road_inputs
from .simulator import _step_count, pack_dampers
from .two_track import TwoTrackRoad

__all__ = ["FullCarBatch"]

_CHUNK = 256  # physics steps of road input computed at a time (memory: 4 N x chunk x 3 floats)
_PER_MODEL = 16  # full cars per MuJoCo model (112 degrees of freedom)
_SERIAL_BELOW = 16  # cars: smaller batches run in one thread unless threads are asked for
_BODY_JOINTS = ("body_z", "body_pitch", "body_roll")


class FullCarBatch:
    """N full cars, each with its own vehicle and dampers, driven together.

    Parameters
    ----------
    cars : sequence of FullCar
        The cars (their dampers are copied at each run: the batch keeps its own state). All
        must share the physics step, the integrator and the damper fidelity; parameters may
        differ.
    per_model : int, optional
        Cars per MuJoCo model (default 16, fewer for a small batch).
    threads : int, optional
        Threads (default: all cores; one for fewer than 16 cars).

    Raises
    ------
    ValueError
        For an empty batch, a car that is not a FullCar, mixed timesteps, integrators or
        damper kinds (naming the first car that differs) or a damper without a compiled step.
    """

    def __init__(self, cars: Sequence[FullCar], *, per_model: int | None = None, threads: int | None = None) -> None:
        cars = list(cars)
        h, self.kind, self.threads = check_batch(cars, FullCar, "FullCarBatch", lambda car: car.dampers[0], per_model,
                                                 threads, _SERIAL_BELOW)
        self.cars, self.size, self.timestep = cars, len(cars), h
        count = min(self.threads, self.size)
        bounds = np.linspace(0, self.size, count + 1).round().astype(int)
        self.shards = [_Shard(cars[a:z], int(a), per_model) for a, z in zip(bounds[:-1], bounds[1:])]

    def __reduce__(self):
        raise TypeError("a FullCarBatch cannot be copied or pickled (it holds the addresses of its MuJoCo data); "
                        "build another from the same cars")

    def run(self, roads, speeds, duration: float, *, commands=0.0, starts=None, record: bool = True,
            on_error: str = "raise") -> list[FullCarResult | str]:
        """Drive every car from static equilibrium for ``duration`` over its road.

        Parameters
        ----------
        roads : TwoTrackRoad or sequence of TwoTrackRoad
            One road for all cars, or one per car.
        speeds : float or sequence of float
            [m/s], > 0.
        duration : float
            [s].
        commands : float or array_like
            Valve commands held over the run, in [0, 1]: one for all, one per car (N,) or one
            per car and corner (N, 4).
        starts : float or sequence, optional
            The front axle's distance on each road at t = 0 [m] (default: road start plus
            the car's wheelbase).
        record : bool
            Keep the histories (``4 N x steps x 10`` floats); without, each entry of the
            result is None (for throughput).
        on_error : {"raise", "mark"}
            A car that leaves its model raises ``ValueError`` naming the car and corner, or
            (``"mark"``) its entry of the result is that message and the others go on.

        Returns
        -------
        list
            Per car its :class:`FullCarResult` (or None without ``record``), or the message
            of its failure.
        """
        if on_error not in ("raise", "mark"):
            raise ValueError(f"FullCarBatch.run: on_error = {on_error!r} (valid: 'raise', 'mark')")
        n = self.size
        roads = _per_car("roads", roads, n)
        for i, road in enumerate(roads):
            if not isinstance(road, TwoTrackRoad):
                raise ValueError(f"FullCarBatch.run: roads[{i}] must be a TwoTrackRoad, got {type(road).__name__}")
        speeds = [finite_positive(f"FullCarBatch.run: speeds[{i}]", s, "m/s")
                  for i, s in enumerate(_per_car("speeds", speeds, n))]
        duration = finite_positive("FullCarBatch.run: duration", duration, "s")
        steps = _step_count(duration, self.timestep)
        u = _real_array("FullCarBatch.run: commands", commands)
        if u.ndim == 0 or u.shape == (n,):
            u = np.repeat(np.broadcast_to(u, (n,))[:, None], 4, axis=1)
        elif u.shape != (n, 4):
            raise ValueError(f"FullCarBatch.run: commands has shape {u.shape}: give one, ({n},) or ({n}, 4)")
        bad = np.flatnonzero(~((u >= 0.0) & (u <= 1.0)).reshape(-1))
        if bad.size:
            c, k = divmod(int(bad[0]), 4)
            raise ValueError(f"FullCarBatch.run: commands[{c}][{CORNERS[k]}] = {float(u[c, k])!r} must be in [0, 1]")
        start_list = [None] * n if starts is None else _per_car("starts", starts, n)
        t = self.timestep * np.arange(steps)
        plans = []
        for i, car in enumerate(self.cars):
            # the single car's checks of the road
            plans.append((roads[i], speeds[i], car._start(roads[i], start_list[i], speeds[i], duration, t)))
        jobs = [(shard, plans[shard.start:shard.start + shard.size], u[shard.start:shard.start + shard.size])
                for shard in self.shards]
        stop = threading.Event()
        if len(jobs) == 1:
            outcomes = [_run_shard(*jobs[0], steps, record, self.kind, stop)]
        else:
            with ThreadPoolExecutor(max_workers=len(jobs)) as pool:
                futures = [pool.submit(_run_shard, *job, steps, record, self.kind, stop) for job in jobs]
                try:
                    outcomes = [f.result() for f in futures]
                except BaseException:  # Ctrl-C: the other shards stop at their next chunk of road
                    stop.set()
                    raise
        results = [r for outcome in outcomes for r in outcome]
        if on_error == "raise":
            for r in results:
                if isinstance(r, str):
                    raise ValueError(r)
        return results


class _Shard:
    """Cars ``start ... start + size - 1`` of a batch: their multi-car models, one MjData each."""

    def __init__(self, cars: list[FullCar], start: int, per_model: int | None) -> None:
        self.cars, self.start, self.size = cars, start, len(cars)
        per = min(per_model or _PER_MODEL, self.size)
        self.per_model = per
        self.models = _models(cars, per)
        self.datas = [mujoco.MjData(m) for m in self.models]
        m = self.models[0]

        def ids(kind_obj, name):
            out = np.array([mujoco.mj_name2id(m, kind_obj, f"car{j}/{name}") for j in range(per)])
            if np.any(out < 0):
                raise RuntimeError(f"FullCarBatch: element {name} missing in the multi-car model")
            return out

        joint, actuator, tendon = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_ACTUATOR, mujoco.mjtObj.mjOBJ_TENDON
        jtype = m.jnt_qposadr.dtype  # one signature of the car step: MuJoCo's own index type
        body = np.stack([ids(joint, name) for name in _BODY_JOINTS], axis=1)  # (per, 3)
        wheels = np.stack([ids(joint, f"wheel_{c}_z") for c in CORNERS], axis=1)  # (per, 4)
        # slots: car j's corner i is the car step's car 4 j + i of the model
        self.body_joints = np.repeat(m.jnt_qposadr[body].astype(jtype), 4, axis=0)
        self.body_dofs = np.repeat(m.jnt_dofadr[body].astype(jtype), 4, axis=0)
        self.wheel_joint = m.jnt_qposadr[wheels].astype(jtype).reshape(-1)
        self.wheel_dof = m.jnt_dofadr[wheels].astype(jtype).reshape(-1)
        self.damper = np.stack([ids(actuator, f"damper_{c}") for c in CORNERS], axis=1).reshape(-1).astype(np.int64)
        self.tyre_damping = np.stack([ids(actuator, f"tyre_damping_{c}") for c in CORNERS],
                                     axis=1).reshape(-1).astype(np.int64)
        self.tyre = np.stack([ids(tendon, f"tyre_{c}") for c in CORNERS], axis=1).reshape(-1).astype(np.int64)
        self.road_body = np.full(4 * per, -1, dtype=np.int64)
        self.model_ptr = np.array([mm._address for mm in self.models], dtype=np.int64)
        self.data_ptr = np.array([d._address for d in self.datas], dtype=np.int64)
        self.fields = np.array([[getattr(d, f).ctypes.data for f in kern.DATA_FIELDS] +
                                [getattr(mm, f).ctypes.data for f in kern.MODEL_FIELDS]
                                for mm, d in zip(self.models, self.datas)], dtype=np.int64)
        # per corner of the shard's cars (padding cars of the last model copy the last car's)
        corners = [car._corners() for car in cars]
        self.lever = np.concatenate([c.body_coefficients for c in corners])
        self.gap = np.concatenate([c.gap for c in corners])
        self.rate = np.concatenate([c.rate for c in corners])
        self.damping = np.concatenate([c.damping for c in corners])
        self.radius = np.concatenate([c.radius for c in corners])


def _models(cars: list[FullCar], per: int) -> list[mujoco.MjModel]:
    """Multi-car models of ``per`` full cars each, the last padded with copies of the last car."""
    return multi_car_models(cars, per, lambda car: physics_only(
        build_full_car_spec(car.vehicle, damper_static_force=car._static_damper_force)))


def _per_car(name: str, value, n: int) -> list:
    if isinstance(value, (list, tuple, np.ndarray)):
        values = list(value)
        if len(values) != n:
            raise ValueError(f"FullCarBatch.run: {name} has {len(values)} entries for {n} cars")
        return values
    return [value] * n


def _run_shard(shard: _Shard, plans: list, commands: np.ndarray, steps: int, record: bool,
               kind: int, stop: threading.Event) -> list[FullCarResult | str | None]:
    """One shard's cars from static equilibrium to the end of the drive (or their failure);
    given up at a chunk's start once ``stop`` is set."""
    cars, per = shard.cars, shard.per_model
    size = 4 * shard.size
    h = shard.cars[0].timestep
    dampers = [d.copy() for car in cars for d in car.dampers]
    u = commands.reshape(-1).copy()
    for d, command in zip(dampers, u):
        d.reset(0.0, 0.0, float(command))
    set_of, params, tables, states = pack_dampers(dampers, kind, h)
    force = np.array([float(d.force) for d in dampers])
    for k, (m, d) in enumerate(zip(shard.models, shard.datas)):
        mujoco.mj_resetData(m, d)
        for slot in range(4 * per):
            c = min(4 * k * per + slot, size - 4 + slot % 4)  # padding cars: the last car's corners
            d.ctrl[shard.damper[slot]] = -force[c]
        mujoco.mj_forward(m, d)
    zr, zm, vr = (np.zeros((_CHUNK, size)) for _ in range(3))
    column = np.zeros(size, dtype=np.int64)
    count = np.zeros(size, dtype=np.int64)
    a_rel, a_wheel = np.zeros(size), np.zeros(size)
    alive = np.ones(size, dtype=np.bool_)
    error = np.zeros(size, dtype=np.int64)
    error_x = np.zeros((size, 3))
    scratch = np.zeros((size, kern.WIDTH))
    log = np.zeros((size, steps, kern.WIDTH) if record else (1, 1, kern.WIDTH))
    log_u = np.zeros((size, steps) if record else (1, 1))
    log_p = np.zeros((1, 1, 3))
    done = 0
    while done < steps:
        if stop.is_set():
            return []
        rows = min(_CHUNK, steps - done)
        t = h * np.arange(done, done + rows)
        evaluated: dict = {}
        for i, (road, speed, x0) in enumerate(plans):
            key = (id(road), speed, x0, cars[i].vehicle.geometry.wheelbase, cars[i].vehicle.simulation.integrator)
            if key not in evaluated:
                evaluated[key] = wheel_road_inputs(road, speed, x0, cars[i].vehicle, t, h)
            for k, block in enumerate(evaluated[key]):
                (zr, vr, zm)[k][:rows, 4 * i:4 * i + 4] = block
        column[:] = 0
        left = rows
        while left > 0 and alive.any():
            taken = kern.run_steps(left, _CHUNK, h, kern.MJ_STEP, shard.model_ptr, shard.data_ptr, shard.fields,
                                   4 * per, 4, shard.body_joints, shard.lever, shard.wheel_joint, shard.body_dofs,
                                   shard.wheel_dof, shard.damper, shard.tyre_damping, shard.tyre, shard.road_body,
                                   kind, states, params, tables, set_of, u, kern.NO_SERIES, zr, zm, vr, column, count,
                                   shard.rate, shard.damping, shard.radius, shard.gap, force, a_rel, a_wheel, alive,
                                   error, error_x, np.zeros((size, 4)), scratch, log, log_u, log_p, record, -1)
            left -= taken
            if taken == 0:
                break
        done += rows
        if not alive.any():
            break
    out: list[FullCarResult | str | None] = []
    for i, car in enumerate(cars):
        corners = slice(4 * i, 4 * i + 4)
        failed = np.flatnonzero(error[corners])
        if failed.size:
            out.append(_failure(car, i + shard.start, int(failed[0]), error[corners], error_x[corners],
                                int(count[4 * i]), plans[i], h))
        elif record:
            n = int(count[4 * i])
            road, speed, x0 = plans[i]
            time = h * np.arange(n)
            inputs = wheel_road_inputs(road, speed, x0, car.vehicle, time, h)
            out.append(car._make_result(time, inputs[0].T, inputs[1].T, speed, road.name, log[corners, :n],
                                        log_u[corners, :n], None))
        else:
            out.append(None)
    return out


def _failure(car: FullCar, index: int, corner: int, codes: np.ndarray, values: np.ndarray, step: int, plan,
             h: float) -> str:
    road, speed, x0 = plan
    where = f"at t = {step * h:.4g} s, {car._where}{x0 + speed * step * h:.4g} m along road '{road.name}'"
    value = float(values[corner, kern.ERRX_VALUE])
    name = CORNERS[corner]
    if codes[corner] == kern.ERR_TYRE:
        return (f"car {index}: corner {name}: the tyre is compressed by {value:.3g} m, beyond its radius "
                f"{car.vehicle.tyre.radius:g} m: the wheel went through the road {where}")
    if codes[corner] == kern.ERR_STROKE:
        return (f"car {index}: corner {name}: the damper's stroke within the step turns at {value:.6g} m, where a "
                f"chamber has no volume left, {where} (the suspension bottomed out through its bump stop beyond the "
                "damper's travel)")
    return (f"car {index}: corner {name}: the damper model failed at stroke {value:.4g} m {where} (beyond its "
            "travel, or no converged step)")
