"""Benchmark: identification of the damper from a recording made by the model itself.

Usage::

    python benchmarks/bench_fit.py [--seeds 1,2,3] [--noise 0.02] [--off 0.3]

For each seed: the passenger-car damper with each parameter of
:data:`qcar.studies.fit.DEFAULT_PARAMETERS` off by a factor drawn from ``1 +- off`` (the
shim's thickness only down to twice its largest deflection, the limit of the model's
small-deflection plate theory), five dyno tests of that damper (5 mm at 1 Hz, 25 mm at 1 and
3 Hz, 50 mm at 3 and 5 Hz: 0.03 to 1.6 m/s) with Gaussian force noise of ``noise`` times
each test's peak force, then :func:`qcar.studies.fit.fit_damper` from the preset.

Goal: the loops reproduced within the noise (RMS residual about ``noise`` of the peak force),
every identifiable parameter (relative standard error below 2.5 %: its 95 % interval inside
5 %) recovered within 5 %, in under a minute.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from qcar.damper import preset
from qcar.studies.fit import DEFAULT_PARAMETERS, _value, fit_damper, synthetic_recording

TESTS = ((0.005, 1.0), (0.025, 1.0), (0.025, 3.0), (0.05, 3.0), (0.05, 5.0))
IDENTIFIABLE = 0.025  # relative standard error


def perturbed(base, off: float, rng: np.random.Generator):
    """``base`` with every default parameter off by up to ``off``, within the damper's rules."""
    changes = {}
    for name in DEFAULT_PARAMETERS:
        low = 1.0 - off
        if name == "base.compression_valve.thickness":  # thickness >= 2 max_deflection
            low = max(low, 2.0 * base.base.compression_valve.max_deflection / _value(base, name) * 1.001)
        changes[name] = _value(base, name) * rng.uniform(low, 1.0 + off)
    return base.replace(**changes)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="1,2,3", help="perturbations to fit (comma-separated seeds)")
    parser.add_argument("--noise", type=float, default=0.02, help="force noise, share of each test's peak force")
    parser.add_argument("--off", type=float, default=0.3, help="largest relative perturbation of a parameter")
    args = parser.parse_args()
    base = preset()
    ok = True
    for seed in (int(s) for s in args.seeds.split(",")):
        rng = np.random.default_rng(seed)
        truth = perturbed(base, args.off, rng)
        recordings = [synthetic_recording(truth, a, f, noise=args.noise, seed=100 * seed + i)
                      for i, (a, f) in enumerate(TESTS)]
        start = time.perf_counter()
        result = fit_damper(base, recordings)
        wall = time.perf_counter() - start
        print(f"\nseed {seed}: {result.evaluations} model runs, {wall:.1f} s, {result.message}")
        print(f"{'parameter':45} {'start':>10} {'true':>10} {'fitted':>10} {'error':>8} {'std err':>8}")
        for name, s, f, e in zip(result.names, result.start, result.fitted, result.relative_standard_error):
            true = _value(truth, name)
            error = f / true - 1.0
            identifiable = e < IDENTIFIABLE
            ok = ok and (abs(error) <= 0.05 or not identifiable)
            print(f"{name:45} {s:10.4g} {true:10.4g} {f:10.4g} {100 * error:+7.2f}% {100 * e:7.2f}%"
                  f"{'' if identifiable else '  (not identifiable here)'}")
        shares = [t["rms_residual_share"] for t in result.tests]
        print("RMS residual per test, share of its peak force: " + ", ".join(f"{100 * x:.2f} %" for x in shares))
        ok = ok and wall < 60.0 and all(x < 1.1 * args.noise for x in shares)
    print(f"\ngoal (within the noise, identifiable parameters within 5 %, under a minute): {'met' if ok else 'NOT met'}")


if __name__ == "__main__":
    main()
