"""``qcar bench``: speed measurements (:mod:`qcar.studies.bench`)."""

from __future__ import annotations

from .common import add_out_option, check_memory, check_out, float_list, subcommand

QUICK = {"single_seconds": 0.5, "batch_car_steps": 2e4, "env_sizes": (2,), "peer_seconds": 0.05,
         "full_car_sizes": (1, 4), "full_car_car_steps": 2e3}
"""Short measurements of ``--quick``: a smoke run, noisier figures."""


def add_parser(subparsers) -> None:
    p = subcommand(
        subparsers, "bench", run,
        help="speed: single car per fidelity, batches of 1-10000 cars, vector env, solve_ivp peer, full car",
        description="Measures in one run: single-car physics steps per second for each damper fidelity; batch "
                    "car-steps per second for N cars with the dynamic hydraulic damper and with the linear law "
                    "written into the loop (the bare-MuJoCo reference); the native vector env's steps per second; "
                    "and scipy's solve_ivp on the same quarter car and damper (the peer a user would write), with "
                    "its agreement; the full car with four dynamic dampers alone and as a batch of 100 against the same "
                    "with the linear law. Writes bench.json into --out.",
    )
    p.add_argument("--sizes", type=float_list("cars"), default=[1, 100, 1000, 10000], metavar="N",
                   help="batch sizes, comma separated")
    p.add_argument("--rounds", type=int, default=3, help="repeats; the best is kept (a noisy machine)")
    p.add_argument("--quick", action="store_true", help="short measurements (a smoke run, noisier figures)")
    add_out_option(p, "results/bench", "output folder")


def run(args) -> int:
    import dataclasses

    from qcar.studies._output import write_json
    from qcar.studies.bench import BYTES_PER_CAR, MAX_CARS, run_bench

    for n in args.sizes:
        if n > MAX_CARS:
            raise ValueError(f"--sizes {n:g}: more than the {MAX_CARS:,} cars a measured batch may have (up to about "
                             f"{MAX_CARS * BYTES_PER_CAR / 1e9:g} GB of memory)")
    sizes = [int(s) for s in args.sizes]
    if any(s != n for s, n in zip(sizes, args.sizes)):
        raise ValueError(f"--sizes {args.sizes}: car counts must be whole numbers")
    check_memory(f"--sizes {max(sizes)}", max(sizes) * BYTES_PER_CAR)
    if args.rounds < 1:
        raise ValueError(f"--rounds {args.rounds}: must be >= 1")
    check_out(args.out)
    result = run_bench(rounds=args.rounds, sizes=sizes, **(QUICK if args.quick else {}))
    write_json(args.out / "bench.json", {k: {str(kk): vv for kk, vv in v.items()}
                                         for k, v in dataclasses.asdict(result).items()})
    n = max(result.batch)
    print(f"\nbatch of {n}: dynamic {result.batch[n]:,.0f} car-steps/s = "
          f"{result.batch[n] / result.batch_linear[n]:.2f} of the linear-law batch; {result.batch[n] / result.single['dynamic']:.1f}x the single car; "
          f"{result.batch[n] / result.solve_ivp['car_steps_per_s']:,.0f}x the solve_ivp peer")
    # the targets of this project's 2-core machine, size by size (a noisy machine: compare runs)
    for label, meets in (("1,000,000 car-steps/s with the dynamic damper", lambda m: result.batch[m] >= 1e6),
                         ("half the linear-law batch rate", lambda m: result.batch[m] >= 0.5 * result.batch_linear[m])):
        met = [m for m in sorted(result.batch) if meets(m)]
        missed = [m for m in sorted(result.batch) if not meets(m)]
        parts = ([f"met at N = {', '.join(map(str, met))}"] if met else []) + (
            [f"{'not' if met else 'not met'} at N = {', '.join(map(str, missed))}"] if missed else [])
        print(f"target {label}: " + "; ".join(parts))
    full = {n: r["dynamic"] / r["linear"] for n, r in result.full_car.items()}
    print("target full car at least half the linear law: " + ", ".join(
        f"{'alone' if n == 1 else f'N = {n}'} {ratio:.2f} ({'met' if ratio >= 0.5 else 'NOT met'})"
        for n, ratio in full.items()))
    print(f"wrote {args.out / 'bench.json'}")
    return 0
