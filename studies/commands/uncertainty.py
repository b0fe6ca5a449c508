"""``qcar uncertainty``: Monte-Carlo over uncertain parameters (:mod:`qcar.studies.uncertainty`)."""

from __future__ import annotations

from pathlib import Path

from .common import add_scenario_options, bases, check_out, interrupted, scenario, subcommand

FIGURES = ("a_w_m_s2", "dlc")
"""The ride figures whose distributions and rankings are reported."""


def add_parser(subparsers) -> None:
    p = subcommand(
        subparsers, "uncertainty", run,
        help="Monte-Carlo over uncertain parameters (TOML): distributions and ranking",
        description="Draws the parameters of a TOML file of distributions (normal: mean, std; uniform: low, "
                    "high; lognormal: median, sigma; names damper.<field> or vehicle.<field>, SI units; see "
                    "studies/uncertainty.py), runs every sample on the same ISO 8608 road in parallel (resumable "
                    "like the sweep), and reports the distributions of comfort (a_w) and road holding (DLC) "
                    "and which parameter matters most (Spearman rank correlation). Writes plan.json, results.csv, "
                    "summary.json and uncertainty.png.",
    )
    p.add_argument("distributions", type=Path, metavar="FILE.toml", help="the uncertain parameters")
    p.add_argument("--samples", type=int, default=None, metavar="N",
                   help="Monte-Carlo samples (default: the file's 'samples', else 64)")
    add_scenario_options(p, "uncertainty", "seed of the draws and of the road")


def _plot(rows: list[dict], summary: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for ax, figure, label in ((axes[0], "a_w_m_s2", "a$_w$ [m/s$^2$]"), (axes[1], "dlc", "DLC [-]")):
        ax.hist([float(r[figure]) for r in rows], bins=max(5, len(rows) // 6), color="C0")
        ax.set_xlabel(label)
        ax.set_ylabel("samples")
        ax.grid(True, alpha=0.3)
    ranking = summary["a_w_m_s2"]["ranking"]
    axes[2].barh([r["parameter"].split(".", 1)[1] for r in ranking][::-1],
                 [r["spearman"] for r in ranking][::-1], color="C2")
    axes[2].set_xlabel("Spearman rank correlation with a$_w$ [-]")
    axes[2].tick_params(axis="y", labelsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args) -> int:
    from qcar.studies._output import folder_lock
    from qcar.studies.sweep import SweepPlan
    from qcar.studies.uncertainty import load_distributions, plan_monte_carlo

    scenario(args)  # checks the shared options
    base = bases(args)
    vehicle = SweepPlan(names=(), values=(), **base).bases()[1]
    distributions, file_samples = load_distributions(args.distributions, vehicle)
    samples = args.samples if args.samples is not None else (file_samples or 64)
    plan = plan_monte_carlo(distributions, samples, seed=args.seed,
                            option="--samples" if args.samples is not None else "samples",
                            road_class=args.road_class.upper(), speed_kmh=args.speed, duration=args.duration, fidelity=args.fidelity,
                            contact_length=args.contact_length, **base)
    check_out(args.out)
    with folder_lock(args.out):  # held through the summary and figures too
        return _run_locked(args, plan, distributions)


def _run_locked(args, plan, distributions: list[dict]) -> int:
    from qcar.studies._output import write_json
    from qcar.studies.sweep import road_iri, run_sweep
    from qcar.studies.uncertainty import rank_parameters, statistics

    try:
        rows = run_sweep(plan, args.out, workers=args.workers, scheduler=args.scheduler,
                         connect_timeout=args.connect_timeout, worker_timeout=args.worker_timeout)
    except KeyboardInterrupt:
        return interrupted(args, f"finished samples are in {args.out}/results.csv (run again to resume)")
    summary = {"plan": plan.as_dict(), "road_iri_m_km": road_iri(plan), "distributions": distributions}
    for figure in FIGURES:
        summary[figure] = {"statistics": statistics(rows, figure),
                           "ranking": [{"parameter": n, "spearman": r} for n, r in
                                       rank_parameters(rows, plan.names, figure)]}
    write_json(args.out / "summary.json", summary)
    _plot(rows, summary, args.out / "uncertainty.png")
    for figure in FIGURES:
        st = summary[figure]["statistics"]
        print(f"{figure}: mean {st['mean']:.4g}, std {st['std']:.3g}, 5-95 % {st['p5']:.4g} ... {st['p95']:.4g}")
        for item in summary[figure]["ranking"]:
            print(f"    {item['spearman']:+.2f}  {item['parameter']}")
    print(f"\n{len(rows)} samples in {args.out}")
    return 0
