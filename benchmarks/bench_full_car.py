"""Benchmark: full-car physics steps per second with four dynamic dampers, in one run.

Usage::

    python benchmarks/bench_full_car.py [--seconds 10] [--rounds 3] [--sizes 1,16,100]

The full car (:class:`qcar.envs.full_car_simulator.FullCar`) over the same two-track ISO 8608
class C road at 72 km/h, 1 kHz physics, with a damper at each corner:

* the dynamic hydraulic damper, and the quasi-static one;
* the reference: the same car step with the linear law ``F = c v``
  (:class:`qcar.damper.LinearDamper`: no chambers, no substeps), recording the same signals;

alone (:meth:`FullCar.run`) and as batches of N cars (:class:`qcar.envs.full_car_batch.FullCarBatch`,
all cores, histories not kept). Rounds are interleaved and the best of each is kept.
Target: with the dynamic dampers at least half the rate of the linear law, alone and batched.
"""

from __future__ import annotations

import argparse
import time

from qcar.damper import DynamicDamper, LinearDamper, QuasiStaticDamper
from qcar.envs.full_car_batch import FullCarBatch
from qcar.envs.full_car_simulator import FullCar
from qcar.envs.two_track import iso8608_two_track

SPEED = 20.0  # m/s
DAMPERS = {"linear law": lambda: LinearDamper(1500.0, 600.0), "dynamic hydraulic": DynamicDamper,
           "quasi-static hydraulic": QuasiStaticDamper}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per measurement")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds; the best is kept")
    parser.add_argument("--sizes", default="1,16,100", help="batch sizes (comma-separated)")
    args = parser.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    cars = {name: FullCar(damper=make()) for name, make in DAMPERS.items()}
    road = iso8608_two_track("C", SPEED * args.seconds + 50.0, cars["linear law"].vehicle.geometry.front_track,
                             seed=1)
    h = cars["linear law"].timestep
    steps = round(args.seconds / h)
    batches = {(name, n): FullCarBatch([FullCar(damper=make()) for _ in range(n)]) for name, make in DAMPERS.items()
               for n in sizes}
    for car in cars.values():
        car.run(road, SPEED, 0.1, record_pressures=False)  # warm up (compile)
    for batch in batches.values():
        batch.run(road, SPEED, 0.1, record=False)
    best = {key: 0.0 for key in [*cars, *batches]}
    for _ in range(args.rounds):
        for name, car in cars.items():
            start = time.perf_counter()
            car.run(road, SPEED, args.seconds, record_pressures=False)
            best[name] = max(best[name], steps / (time.perf_counter() - start))
        for (name, n), batch in batches.items():
            start = time.perf_counter()
            batch.run(road, SPEED, args.seconds, record=False)
            best[(name, n)] = max(best[(name, n)], n * steps / (time.perf_counter() - start))
    print(f"{'full car, 4 dampers, 1 kHz':28} {'car-steps/s':>12} {'x real time':>12} {'vs linear law':>14}")
    for name in cars:
        rate = best[name]
        print(f"{name:28} {rate:12,.0f} {rate * h:12.0f} {rate / best['linear law']:13.2f}x")
    ok = best["dynamic hydraulic"] >= 0.5 * best["linear law"]
    for n in sizes:
        print(f"\nbatch of {n}")
        ref = best[("linear law", n)]
        for name in DAMPERS:
            rate = best[(name, n)]
            print(f"{name:28} {rate:12,.0f} {rate * h:12.0f} {rate / ref:13.2f}x")
        ok = ok and best[("dynamic hydraulic", n)] >= 0.5 * ref
    print(f"\ntarget: dynamic dampers at least half the linear law, alone and batched: {'met' if ok else 'NOT met'}")


if __name__ == "__main__":
    main()
