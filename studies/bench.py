"""``qcar bench``: how fast the quarter car runs, every way it can run, in one sitting.

Prints (and returns) in one run, so the ratios are measured on the same machine state:

* single-car physics steps per second for each damper fidelity (:meth:`QuarterCar.run`);
* batch car-steps per second for N = 1, 100, 1000, 10000 cars with the dynamic hydraulic
  damper (:mod:`qcar.envs.batch`), and the same batch with the linear law written into the
  compiled loop instead (the bare-MuJoCo reference);
* the native vector env's steps per second (and the car-steps they run);
* the full car with a dynamic damper at each corner, alone and as batches
  (:mod:`qcar.envs.full_car_batch`), against the same with the linear law;
* the peer a user would otherwise write: :func:`scipy.integrate.solve_ivp` on the same
  quarter car with the same damper (its chamber contents and valve lag as ODE states,
  the same element laws), converted to 1 ms car-steps per second, and how closely it
  agrees with the simulator.

Every figure is the best of ``rounds`` (the machine is shared and noisy); the dynamic and
linear-law batches are measured in turns, so their ratio is of the same moments.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from qcar.damper import DynamicDamper, LinearDamper, QuasiStaticDamper
from qcar.envs import QuarterCar, iso8608_road
from qcar.envs.batch import BatchDrive, CarBatch, copies
from qcar.envs.vehicle import GRAVITY, SUSPENSION_LENGTH

__all__ = ["BenchResult", "run_bench", "solve_ivp_quarter_car"]

SPEED = 20.0  # m/s, class C road

MAX_CARS = 100_000
"""Largest batch measured: ten times the default's largest, some 3-5 GB of cars and MuJoCo models
(:data:`BYTES_PER_CAR`); a larger one is a typo."""

BYTES_PER_CAR = 50_000
"""Memory a car of a measured batch takes (measured: about 33 kB at 10000 cars, a copy of the
damper and its share of the multi-car models and data; rounded up)."""


def check_sizes(sizes) -> list[int]:
    """Batch sizes: whole numbers from 1 to :data:`MAX_CARS`."""
    out = []
    for n in sizes:
        if isinstance(n, bool) or not isinstance(n, (int, float, np.integer, np.floating)) or not (
                1 <= n <= MAX_CARS and float(n) == int(n)):
            raise ValueError(f"sizes: {n!r} must be a whole number of cars from 1 to {MAX_CARS:,}")
        out.append(int(n))
    if not out:
        raise ValueError("sizes: give at least one batch size")
    return out


@dataclass
class BenchResult:
    single: dict  # fidelity -> physics steps/s
    batch: dict  # N -> car-steps/s, dynamic damper
    batch_linear: dict  # N -> car-steps/s, linear law
    vector_env: dict  # num_envs -> env steps/s
    solve_ivp: dict  # rate and agreement of the scipy peer
    full_car: dict  # N (1: alone) -> {"dynamic", "linear"} car-steps/s of full cars

    def rows(self) -> list[tuple[str, float, str]]:
        out = [(f"single car, {name}", rate, "steps/s") for name, rate in self.single.items()]
        out += [(f"batch N={n}, dynamic damper", rate, "car-steps/s") for n, rate in self.batch.items()]
        out += [(f"batch N={n}, linear law", rate, "car-steps/s") for n, rate in self.batch_linear.items()]
        out += [(f"vector env, {n} cars", rate, "env steps/s") for n, rate in self.vector_env.items()]
        out += [("solve_ivp peer (BDF), dynamic damper", self.solve_ivp["car_steps_per_s"], "car-steps/s")]
        for n, rates in self.full_car.items():
            where = "alone" if n == 1 else f"batch N={n}"
            out += [(f"full car {where}, {kind}", rate, "car-steps/s") for kind, rate in rates.items()]
        return out


def _best(rounds: int, measure) -> float:
    return max(measure() for _ in range(rounds))


def _best_interleaved(rounds: int, *measures) -> list[float]:
    """The best of ``rounds`` of each measure, taken in turns (a slow spell of the machine
    then hits all of them, and their ratio holds)."""
    best = [0.0] * len(measures)
    for _ in range(rounds):
        for i, measure in enumerate(measures):
            best[i] = max(best[i], measure())
    return best


def _single_rate(car: QuarterCar, road, seconds: float) -> float:
    start = time.perf_counter()
    run = car.run(road, SPEED, seconds, record_pressures=False)
    return run.time.size / (time.perf_counter() - start)


def _batch_rate(cars: list[QuarterCar], road, steps: int) -> float:
    drive = BatchDrive(CarBatch(cars), road, SPEED, (steps + 20) * 1e-3, commands=0.3, record=False)
    drive.hold(0.3, 10)  # compiled, warmed
    start = time.perf_counter()
    drive.hold(0.3, steps)
    return len(cars) * steps / (time.perf_counter() - start)


def _vector_rate(num_envs: int, env_steps: int) -> float:
    from qcar.envs.vector import QuarterCarSemiActiveVectorEnv

    venv = QuarterCarSemiActiveVectorEnv(num_envs, road_classes="C", speed_range=SPEED,
                                         episode_duration=(env_steps + 5) / 100.0)
    venv.reset(seed=0)
    actions = np.full((num_envs, 1), 0.5, np.float32)
    venv.step(actions)
    start = time.perf_counter()
    for _ in range(env_steps):
        venv.step(actions)
    return env_steps / (time.perf_counter() - start)


# ---- the scipy peer ------------------------------------------------------------------


def solve_ivp_quarter_car(car: QuarterCar, road, speed: float, duration: float, *, rtol: float = 1e-6,
                          method: str = "BDF") -> tuple[np.ndarray, np.ndarray, float]:
    """The quarter car as one ODE for :func:`scipy.integrate.solve_ivp` (a user's own model).

    States: body and wheel position and velocity (from static equilibrium), the oil contents
    of the rebound and compression chambers and the lagged valve opening (command 0). The
    damper's force and flows are the simulator's damper's own, written as an ODE
    (:meth:`qcar.damper.DynamicDamper.rates`: chamber equation of state, gas spring, valve network,
    rod force);
    the car's forces are those of ``models/quarter_car.xml`` (spring, two-stage bump stops,
    a tyre that only pushes with its damping, gravity).

    Returns
    -------
    (ndarray, ndarray, float)
        Times [s] at 1 ms, body acceleration there [m/s^2], wall time of the solve [s].
    """
    from scipy.integrate import solve_ivp

    damper = car.damper
    if not isinstance(damper, DynamicDamper):
        raise ValueError("solve_ivp_quarter_car: needs the dynamic hydraulic damper (its chamber states)")
    v = car.vehicle
    local = damper.copy()
    local.reset(0.0, 0.0, 0.0)
    contents = local.oil_content()
    nu0 = (contents["rebound"], contents["compression"])
    m_s, m_u = v.masses.sprung, v.masses.unsprung
    k_s, k_t, c_t, radius = v.suspension.spring_rate, v.tyre.rate, v.tyre.damping, v.tyre.radius
    free = car.layout.suspension_free_length
    gap = car.tyre_contact_gap
    stops = v.bump_stops
    c_travel, r_travel = v.suspension.compression_travel, v.suspension.rebound_travel
    x0, level = float(road.distance[0]), float(road.height_at(road.distance[0]))
    xs, zs = road.distance, road.height
    slope = np.diff(zs) / np.diff(xs)

    def road_at(t: float) -> tuple[float, float]:
        x = x0 + speed * t
        i = min(max(int(np.searchsorted(xs, x)) - 1, 0), slope.size - 1)
        return float(np.interp(x, xs, zs)) - level, float(slope[i]) * speed

    def rhs(t, y):
        zb, zw, vb, vw, nur, nuc, opening = y
        x, rel = zb - zw, vb - vw
        force, d_nur, d_nuc, d_opening = local.rates(x, rel, nur, nuc, opening)
        length = SUSPENSION_LENGTH + x
        spring = k_s * (length - free)  # tension pulls body and wheel together
        stop = 0.0
        for depth, sign in ((SUSPENSION_LENGTH - c_travel - length, -1.0), (length - SUSPENSION_LENGTH - r_travel, 1.0)):
            if depth > 0.0:
                stop += sign * stops.rate * depth
            if depth > stops.progressive_after:
                stop += sign * stops.progressive_rate * (depth - stops.progressive_after)
        zr, vr = road_at(t)
        compression = gap + zr - zw
        tyre = 0.0
        if compression > 0.0:
            tyre = max(k_t * compression + c_t * (vr - vw), 0.0)
        pull = spring + stop + force  # all act along the suspension, tension positive
        ab = (-pull - m_s * GRAVITY) / m_s
        aw = (pull + tyre - m_u * GRAVITY) / m_u
        return [vb, vw, ab, aw, d_nur, d_nuc, d_opening]

    # static equilibrium of this model (the simulator's bodies start there)
    t_eval = 1e-3 * np.arange(int(round(duration / 1e-3)))
    start = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, t_eval[-1]), [0.0, 0.0, 0.0, 0.0, *nu0, 0.0], method=method, t_eval=t_eval,
                    rtol=rtol, atol=[1e-9, 1e-9, 1e-7, 1e-7, 1e-13, 1e-13, 1e-9], max_step=1e-3)
    wall = time.perf_counter() - start
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    acc = np.array([rhs(t, y)[2] for t, y in zip(sol.t, sol.y.T)])
    return sol.t, acc, wall


def _full_car_rate(cars, road, seconds: float) -> float:
    """Car-steps per second of full cars: a FullCar alone, or a FullCarBatch."""
    from qcar.envs.full_car_batch import FullCarBatch

    batch = isinstance(cars, FullCarBatch)
    start = time.perf_counter()
    if batch:
        cars.run(road, SPEED, seconds, record=False)
    else:
        cars.run(road, SPEED, seconds, record_pressures=False)
    return (cars.size if batch else 1) * round(seconds / cars.timestep) / (time.perf_counter() - start)


FULL_CAR_DAMPERS = {"dynamic": DynamicDamper, "quasi-static": QuasiStaticDamper,
                    "linear": lambda: LinearDamper(1500.0, 600.0)}
"""The dampers of the full-car measurement; ``linear`` is the reference (the linear law in the car step)."""


def full_car_rates(sizes=(1, 100), car_steps: float = 1e6, rounds: int = 3, say=print,
                   kinds=("dynamic", "linear")) -> dict:
    """Car-steps per second of full cars with each damper kind of ``kinds``, alone (N = 1) and
    as batches of N, about ``car_steps`` car-steps a measurement, the kinds measured in turns
    (their ratio is of the same moments): ``{N: {kind: rate}}``."""
    from qcar.envs import FullCar, iso8608_two_track
    from qcar.envs.full_car_batch import FullCarBatch

    out = {}
    for n in check_sizes(sizes):
        seconds = max(0.05, car_steps / n * 1e-3)
        two_track = iso8608_two_track("C", SPEED * seconds + 50.0, 1.56, seed=1)
        cars = [FullCar(damper=FULL_CAR_DAMPERS[kind]()) if n == 1 else
                FullCarBatch([FullCar(damper=FULL_CAR_DAMPERS[kind]()) for _ in range(n)]) for kind in kinds]
        for group in cars:
            _full_car_rate(group, two_track, 0.02)  # compile, build the models
        rates = _best_interleaved(rounds, *[lambda g=g: _full_car_rate(g, two_track, seconds) for g in cars])
        out[n] = dict(zip(kinds, rates))
        ratios = "   ".join(f"{kind} {rate:12,.0f}" for kind, rate in out[n].items())
        say(f"full car {'alone' if n == 1 else f'batch N={n}':12} {ratios} car-steps/s   dynamic/linear "
            f"{out[n]['dynamic'] / out[n]['linear']:.2f}")
    return out


def run_bench(*, rounds: int = 3, sizes=(1, 100, 1000, 10000), single_seconds: float = 10.0,
              batch_car_steps: float = 4e6, env_sizes=(1, 100), peer_seconds: float = 1.0,
              full_car_sizes=(1, 100), full_car_car_steps: float = 1e6, say=print) -> BenchResult:
    """Measure everything (see the module docstring); ``say`` prints each line as it comes."""
    sizes = check_sizes(sizes)
    road = iso8608_road("C", SPEED * max(single_seconds, 5.0) + 50.0, seed=1)
    single = {}
    for name, damper in (("dynamic", DynamicDamper()), ("quasi-static", QuasiStaticDamper()),
                         ("linear", LinearDamper(1500.0, 600.0))):
        car = QuarterCar(damper=damper)
        car.run(road, SPEED, 0.05, record_pressures=False)  # compile
        single[name] = _best(rounds, lambda: _single_rate(car, road, single_seconds))
        say(f"single car, {name:13} {single[name]:12,.0f} steps/s")
    dynamic_car = QuarterCar(damper=DynamicDamper())
    linear_car = QuarterCar(damper=LinearDamper(1500.0, 600.0))
    batch, batch_linear = {}, {}
    for n in sizes:
        steps = int(min(4000, max(20, batch_car_steps // n)))
        batch[n], batch_linear[n] = _best_interleaved(rounds, lambda: _batch_rate(copies(dynamic_car, n), road, steps),
                                                      lambda: _batch_rate(copies(linear_car, n), road, steps))
        say(f"batch N={n:<6} dynamic {batch[n]:12,.0f} car-steps/s   linear law {batch_linear[n]:12,.0f} "
            f"car-steps/s   ratio {batch[n] / batch_linear[n]:.2f}")
    vector = {}
    for n in env_sizes:
        env_steps = int(max(20, min(500, 20000 // n)))
        vector[n] = _best(rounds, lambda: _vector_rate(n, env_steps))
        say(f"vector env, {n:<5} cars {vector[n]:10,.1f} env steps/s = {vector[n] * n:12,.0f} car env-steps/s "
            f"({vector[n] * n * 10:,.0f} car-steps/s)")
    peer_road = iso8608_road("C", SPEED * peer_seconds + 20.0, seed=2)
    t, acc, wall = solve_ivp_quarter_car(dynamic_car, peer_road, SPEED, peer_seconds)
    ours = dynamic_car.run(peer_road, SPEED, peer_seconds, record_pressures=False)
    n = min(t.size, ours.time.size)
    rms = float(np.sqrt(np.mean(ours.body_acceleration[:n] ** 2)))
    peer = {"car_steps_per_s": n / wall, "wall_s": wall, "simulated_s": peer_seconds,
            "rms_body_acceleration_ours": rms,
            "rms_body_acceleration_peer": float(np.sqrt(np.mean(acc[:n] ** 2))),
            "rms_difference": float(np.sqrt(np.mean((acc[:n] - ours.body_acceleration[:n]) ** 2)))}
    say(f"solve_ivp (BDF) peer       {peer['car_steps_per_s']:12,.0f} car-steps/s "
        f"({peer_seconds:g} s simulated in {wall:.1f} s); body acceleration RMS {peer['rms_body_acceleration_peer']:.4f}"
        f" vs ours {rms:.4f} m/s^2, difference RMS {peer['rms_difference']:.4f}")
    full_car = full_car_rates(full_car_sizes, full_car_car_steps, rounds, say)
    return BenchResult(single=single, batch=batch, batch_linear=batch_linear, vector_env=vector, solve_ivp=peer,
                       full_car=full_car)

