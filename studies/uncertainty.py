"""Uncertainty study: Monte-Carlo over uncertain parameters given as distributions in TOML.

Example file (SI units, names as in the sweep)::

    samples = 64
    [[parameter]]
    name = "damper.piston.rebound_valve.spring_preload"
    distribution = "normal"      # mean, std
    mean = 60.0
    std = 6.0
    [[parameter]]
    name = "damper.gas.charge_pressure"
    distribution = "uniform"     # low, high
    low = 4.0e5
    high = 6.0e5
    [[parameter]]
    name = "damper.oil.kinematic_viscosity"
    distribution = "lognormal"   # median, sigma (of the log)
    median = 1.5e-5
    sigma = 0.2

Every sample is a case of the sweep machinery (same road, parallel, written as it finishes,
resumable). The result: the distributions of comfort (a_w) and road holding (DLC), and a
ranking of the parameters by the magnitude of their Spearman rank correlation with each
figure - which uncertainty matters most, the purpose Hou et al. give for a detailed model.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from qcar.parameter_files import ParameterError, finite_positive, read_toml

from .sweep import _WHY_LIMIT, MAX_CASES, SweepPlan, _check_names, _no_prefix

__all__ = ["DISTRIBUTIONS", "load_distributions", "plan_monte_carlo", "rank_parameters", "statistics"]

DISTRIBUTIONS = {"normal": ("mean", "std"), "uniform": ("low", "high"), "lognormal": ("median", "sigma")}
"""Distribution kinds and their arguments."""


def load_distributions(path: str | Path, vehicle=None) -> tuple[list[dict], int | None]:
    """Read the TOML file: the list of parameter distributions and the optional sample count.

    ``vehicle`` is the base vehicle whose fields ``vehicle.*`` names must be (default: the
    quarter-car preset; a full car's parameters for a full-car study).

    Raises
    ------
    ValueError
        Naming the file, the parameter and the argument for an unknown distribution, a
        missing or invalid argument (std <= 0, low >= high, ...), an unknown name, a
        parameter given twice, a ``parameter`` that is not a list of tables, or a sample
        count above :data:`qcar.studies.sweep.MAX_CASES`.
    """
    path = Path(path)
    data = read_toml(path, "distributions file")  # ParameterError is a ValueError
    unknown = set(data) - {"samples", "parameter"}
    if unknown:
        raise ValueError(f"{path}: unknown key(s) {', '.join(sorted(unknown))} (valid: samples, [[parameter]])")
    params = data.get("parameter", [])
    if not isinstance(params, list) or not params:
        raise ValueError(f"{path}: parameter = {params!r}: give at least one [[parameter]] table "
                         "(name, distribution and its arguments)")
    out = []
    first: dict[str, int] = {}
    for i, p in enumerate(params):
        if not isinstance(p, dict):
            raise ValueError(f"{path}: parameter {i + 1} = {p!r} is not a table: write each parameter as a "
                             "[[parameter]] table (name, distribution and its arguments), not parameter = [...]")
        name = p.get("name")
        where = f"{path}, parameter {i + 1} ({name if isinstance(name, str) else '?'})"
        if not isinstance(name, str) or not name:
            raise ValueError(f"{where}: name = {name!r} must be a parameter name such as 'damper.gas.volume'")
        if name in first:
            raise ValueError(f"{where}: {name!r} is already parameter {first[name] + 1}; give each parameter "
                             "once (one distribution each)")
        first[name] = i
        kind = p.get("distribution")
        if kind not in DISTRIBUTIONS:
            raise ValueError(f"{where}: distribution = {kind!r} unknown (valid: {', '.join(DISTRIBUTIONS)})")
        args = DISTRIBUTIONS[kind]
        extra = set(p) - {"name", "distribution", *args}
        if extra:
            raise ValueError(f"{where}: unknown key(s) {', '.join(sorted(extra))} for {kind} (needs {', '.join(args)})")
        values = {}
        for a in args:
            v = p.get(a)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{where}: {a} = {v!r} must be a finite number")
            values[a] = float(v)
        if kind == "normal":
            finite_positive(f"{where}: std", values["std"])
        if kind == "uniform" and values["low"] >= values["high"]:
            raise ValueError(f"{where}: low = {values['low']!r} must be < high = {values['high']!r}")
        if kind == "lognormal":
            finite_positive(f"{where}: median", values["median"])
            finite_positive(f"{where}: sigma", values["sigma"])
        out.append({"name": name, "distribution": kind, **values})
    _check_names([d["name"] for d in out], [f"{path}, parameter {i + 1} ({d['name']})" for i, d in enumerate(out)],
                 vehicle)
    samples = data.get("samples")
    if samples is not None and (isinstance(samples, bool) or not isinstance(samples, int) or samples < 2):
        raise ValueError(f"{path}: samples = {samples!r} must be an integer >= 2")
    if samples is not None and samples > MAX_CASES:
        raise ValueError(f"{path}: samples = {samples} is more than the limit of {MAX_CASES} ({_WHY_LIMIT})")
    return out, samples


def _draw(d: dict, n: int, rng: np.random.Generator) -> np.ndarray:
    if d["distribution"] == "normal":
        return rng.normal(d["mean"], d["std"], n)
    if d["distribution"] == "uniform":
        return rng.uniform(d["low"], d["high"], n)
    return d["median"] * np.exp(rng.normal(0.0, d["sigma"], n))


def plan_monte_carlo(distributions: list[dict], samples: int, *, seed: int = 0, max_cases: int = MAX_CASES,
                     option: str = "samples", **scenario) -> SweepPlan:
    """Draw ``samples`` parameter sets; every one is checked before anything runs.

    ``option`` names the sample count in messages (``"--samples"`` when it comes from the
    command line).

    Raises
    ------
    ValueError
        If ``samples`` is not an integer in 2 ... ``max_cases`` (checked before anything is
        drawn), a parameter is given twice, or a drawn value makes a parameter set
        non-physical (e.g. a normal tail below zero); the message names the parameter and
        the value, so the distribution can be narrowed.
    """
    given = f"{option} {samples!r}" if option.startswith("--") else f"{option} = {samples!r}"
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
        raise ValueError(f"{given}: need a whole number >= 2")
    if samples > max_cases:
        raise ValueError(f"{given}: more than the limit of {max_cases} samples ({_WHY_LIMIT})")
    names = [d["name"] for d in distributions]
    for j, name in enumerate(names):
        if name in names[:j]:
            raise ValueError(f"parameter {name!r} is given twice (distributions {names.index(name) + 1} and {j + 1}); "
                             "give each parameter once")
    rng = np.random.default_rng(seed)
    columns = [_draw(d, samples, rng) for d in distributions]
    values = tuple(tuple(float(c[k]) for c in columns) for k in range(samples))
    names = tuple(d["name"] for d in distributions)
    plan = SweepPlan(names=names, values=values, seed=seed, **scenario)
    damper, vehicle = plan.bases()
    for row in values:
        changes = {"damper": {}, "vehicle": {}}
        for name, v in zip(names, row):
            kind, _, field = name.partition(".")
            changes[kind][field] = v
        try:
            if changes["damper"]:
                damper.replace(**changes["damper"])
            if changes["vehicle"]:
                vehicle.replace(**changes["vehicle"])
        except ParameterError as exc:
            raise ValueError(f"a drawn sample is not a valid parameter set ({_no_prefix(exc)}); narrow the "
                             "distribution") from None
    return plan


def statistics(rows: list[dict], figure: str) -> dict:
    """Mean, standard deviation and 5/50/95 % quantiles of a figure over the samples."""
    x = np.array([float(r[figure]) for r in rows])
    return {"mean": float(x.mean()), "std": float(x.std(ddof=1)), "p5": float(np.quantile(x, 0.05)),
            "p50": float(np.quantile(x, 0.5)), "p95": float(np.quantile(x, 0.95))}


def rank_parameters(rows: list[dict], names: tuple[str, ...], figure: str) -> list[tuple[str, float]]:
    """Parameters sorted by |Spearman rank correlation| with ``figure``, largest first."""
    y = np.array([float(r[figure]) for r in rows])
    ranked = []
    for name in names:
        x = np.array([float(r[name]) for r in rows])
        rho = spearmanr(x, y).statistic if np.ptp(x) > 0 and np.ptp(y) > 0 else 0.0
        ranked.append((name, float(rho)))
    return sorted(ranked, key=lambda item: -abs(item[1]))
