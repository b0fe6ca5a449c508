"""Benchmark: full-car physics steps per second with four dynamic dampers, in one run.

Usage::

    python benchmarks/bench_full_car.py [--car-steps 1e6] [--rounds 3] [--sizes 1,16,100]

The full car (:class:`qcar.envs.full_car_simulator.FullCar`) over a two-track ISO 8608 class C
road at 72 km/h, 1 kHz physics, with a damper at each corner: the dynamic and the
quasi-static hydraulic damper and, as the reference, the same car step with the linear law
``F = c v`` (:class:`qcar.damper.LinearDamper`: no chambers, no substeps); alone
(:meth:`FullCar.run`) and as batches of N cars (:class:`qcar.envs.full_car_batch.FullCarBatch`,
all cores, histories not kept). The kinds are measured in turns and the best of each kept
(:func:`qcar.studies.bench.full_car_rates`, also part of ``qcar bench``).
Target: with the dynamic dampers at least half the rate of the linear law, alone and batched.
"""

from __future__ import annotations

import argparse

from qcar.studies.bench import full_car_rates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--car-steps", type=float, default=1e6, help="car-steps per measurement")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds; the best is kept")
    parser.add_argument("--sizes", default="1,16,100", help="batch sizes (comma-separated; 1: the car alone)")
    args = parser.parse_args()
    rates = full_car_rates([int(s) for s in args.sizes.split(",")], args.car_steps, args.rounds,
                           kinds=("linear", "dynamic", "quasi-static"))
    ok = all(r["dynamic"] >= 0.5 * r["linear"] for r in rates.values())
    print(f"\ntarget: dynamic dampers at least half the linear law, alone and batched: {'met' if ok else 'NOT met'}")


if __name__ == "__main__":
    main()
