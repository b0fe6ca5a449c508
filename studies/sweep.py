"""Parameter sweep: damper or vehicle parameters over a grid or a Latin hypercube.

Every case runs the same road (an ISO 8608 class at a speed) and records the comfort and
road-holding figures; the cases run in parallel on all cores, each row is written to
``results.csv`` the moment it finishes, and a sweep started again in the same folder with
the same plan skips the cases already there (resume). The trade-off of comfort (a_w)
against road holding (DLC) is drawn with its Pareto front.
"""

from __future__ import annotations

import csv
import math
import os
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from damper import preset
from damper.parameters import ParameterError
from envs import vehicle_preset

from ._output import CsvAppender, write_json

__all__ = ["SweepPlan", "pareto_front", "parse_range", "run_sweep"]

FIGURES = ("a_w_m_s2", "vdv_m_s1_75", "dlc", "min_tyre_load_N", "lift_off_fraction", "rms_stroke_m",
           "std_stroke_m", "mean_stroke_m", "peak_compression_m", "damper_mean_power_W")


@dataclass(frozen=True)
class SweepPlan:
    """The cases of a sweep: parameter names (``damper.<field>`` or ``vehicle.<field>``,
    dotted as in the TOML files) and one row of values per case, plus the scenario."""

    names: tuple[str, ...]
    values: tuple[tuple[float, ...], ...]
    road_class: str = "C"
    speed_kmh: float = 80.0
    duration: float = 20.0
    seed: int = 0
    fidelity: str = "dynamic"
    contact_length: float = 0.2  # tyre enveloping [m]; 0: point contact
    damper_base: dict | None = None  # the damper every case varies (nested dict); None: the preset
    vehicle_base: dict | None = None  # likewise the vehicle

    def as_dict(self) -> dict:
        return {"names": list(self.names), "values": [list(v) for v in self.values], "road_class": self.road_class,
                "speed_km_h": self.speed_kmh, "duration_s": self.duration, "seed": self.seed,
                "fidelity": self.fidelity, "contact_length_m": self.contact_length, "damper_base": self.damper_base,
                "vehicle_base": self.vehicle_base}

    def bases(self):
        """The damper and vehicle parameter sets the cases start from."""
        from damper.parameters import from_dict
        from envs.vehicle import _from_dict

        damper = preset() if self.damper_base is None else from_dict(self.damper_base, "sweep base damper")
        vehicle = vehicle_preset() if self.vehicle_base is None else _from_dict(self.vehicle_base,
                                                                                 "sweep base vehicle")
        return damper, vehicle


def parse_range(text: str) -> tuple[str, float, float, int | None]:
    """``name=lo:hi[:count]`` -> (name, lo, hi, count); count is None for a Latin hypercube."""
    if "=" not in text:
        raise ValueError(f"sweep parameter {text!r}: write NAME=LOW:HIGH[:COUNT], e.g. "
                         "damper.gas.charge_pressure=3e5:8e5:4")
    name, spec = text.split("=", 1)
    parts = spec.split(":")
    if len(parts) not in (2, 3):
        raise ValueError(f"sweep parameter {name!r}: range {spec!r} must be LOW:HIGH or LOW:HIGH:COUNT")
    try:
        lo, hi = float(parts[0]), float(parts[1])
        count = int(parts[2]) if len(parts) == 3 else None
    except ValueError:
        raise ValueError(f"sweep parameter {name!r}: range {spec!r} is not numbers") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or not hi > lo:
        raise ValueError(f"sweep parameter {name!r}: empty or invalid range {lo!r} ... {hi!r} (need LOW < HIGH)")
    if count is not None and count < 2:
        raise ValueError(f"sweep parameter {name!r}: count {count} must be >= 2 (both ends of the range)")
    return name.strip(), lo, hi, count


def _check_names(names) -> None:
    damper, vehicle = preset(), vehicle_preset()
    for name in names:
        kind, _, field = name.partition(".")
        if kind not in ("damper", "vehicle") or not field:
            raise ValueError(f"sweep parameter {name!r}: must start with 'damper.' or 'vehicle.'")
        base = damper if kind == "damper" else vehicle
        try:
            value = _probe(base, field)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"'{field}' is not a number and cannot be swept")
            base.replace(**{field: value})
        except ParameterError as exc:
            raise ValueError(f"sweep parameter {name!r}: {exc}") from None


def _probe(params, field: str) -> float:
    obj = params
    for part in field.split("."):
        if not hasattr(obj, part):
            raise ParameterError(f"unknown parameter '{field}'")
        obj = getattr(obj, part)
    return obj


def make_plan(ranges: list[tuple[str, float, float, int | None]], *, samples: int | None = None, seed: int = 0,
              **scenario) -> SweepPlan:
    """A grid (every range with a count) or a Latin hypercube of ``samples`` cases."""
    if not ranges:
        raise ValueError("give at least one parameter to sweep")
    names = tuple(r[0] for r in ranges)
    if len(set(names)) != len(names):
        raise ValueError("a parameter appears twice in the sweep")
    _check_names(names)
    counts = [r[3] for r in ranges]
    if samples is None:
        if any(c is None for c in counts):
            raise ValueError("a grid needs LOW:HIGH:COUNT for every parameter (or give --lhs N)")
        axes = [np.linspace(lo, hi, c) for _, lo, hi, c in ranges]
        values = np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(ranges), -1).T
    else:
        if samples < 1:
            raise ValueError(f"--lhs {samples}: need at least one sample")
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(d=len(ranges), seed=seed).random(samples)
        lo = np.array([r[1] for r in ranges])
        hi = np.array([r[2] for r in ranges])
        values = lo + unit * (hi - lo)
    return SweepPlan(names=names, values=tuple(tuple(float(x) for x in row) for row in values), seed=seed,
                     **scenario)


def _run_case(plan: SweepPlan, index: int) -> dict:
    """One case in a worker process: build the car, drive the road, return the figures."""
    from envs import QuarterCar, envelope, iso8608_road
    from envs.metrics import ride_summary
    from studies.bump import make_car

    damper_changes, vehicle_changes = {}, {}
    damper_base, vehicle_base = plan.bases()
    for name, value in zip(plan.names, plan.values[index]):
        kind, _, field = name.partition(".")
        target = damper_changes if kind == "damper" else vehicle_changes
        base = damper_base if kind == "damper" else vehicle_base
        target[field] = int(round(value)) if isinstance(_probe(base, field), int) else value
    damper = damper_base.replace(**damper_changes)
    vehicle = vehicle_base.replace(**vehicle_changes)
    car: QuarterCar = make_car(vehicle, damper, plan.fidelity)
    speed = plan.speed_kmh / 3.6
    road = iso8608_road(plan.road_class, speed * plan.duration + 10.0, seed=plan.seed)
    if plan.contact_length > 0.0:
        road = envelope(road, plan.contact_length)
    figures = ride_summary(car.run(road, speed, plan.duration, record_pressures=False), vehicle, skip=2.0)
    return {"case": index, **dict(zip(plan.names, plan.values[index])), **{k: figures[k] for k in FIGURES}}


def road_iri(plan: SweepPlan) -> float:
    """IRI of the road every case of the plan drives [m/km]."""
    from envs import iso8608_road
    from envs.metrics import international_roughness_index

    road = iso8608_road(plan.road_class, plan.speed_kmh / 3.6 * plan.duration + 10.0, seed=plan.seed)
    return international_roughness_index(road.distance, road.height)


def pareto_front(aw: np.ndarray, dlc: np.ndarray) -> np.ndarray:
    """Indices of the cases no other case beats in both a_w and DLC, sorted by a_w."""
    order = np.lexsort((dlc, aw))
    front, best = [], math.inf
    for i in order:
        if dlc[i] < best:
            front.append(i)
            best = dlc[i]
    return np.array(front, dtype=int)


def _done_cases(path: Path, columns: list[str]) -> dict[int, dict]:
    """Complete rows of an earlier run; the file is rewritten without a row cut short by a
    hard kill, so appending goes on from a clean line."""
    if not path.is_file():
        return {}
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    complete = [r for r in rows if r.get("case", "").isdigit() and all(r.get(c) not in (None, "") for c in columns)]
    if len(complete) != len(rows) or not path.read_text(encoding="utf-8").endswith("\n"):
        with open(path, "w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=columns)
            writer.writeheader()
            writer.writerows({c: r[c] for c in columns} for r in complete)
    return {int(r["case"]): r for r in complete}


def run_sweep(plan: SweepPlan, out_dir: Path, *, workers: int | None = None,
              progress: Callable[[str], None] | None = None) -> list[dict]:
    """Run every case not yet in ``out_dir/results.csv``; returns all rows, in case order.

    Raises
    ------
    ValueError
        If ``out_dir`` holds a different sweep (its ``plan.json`` differs).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    plan_path = out_dir / "plan.json"
    import json

    if plan_path.is_file():
        if json.loads(plan_path.read_text()) != plan.as_dict():
            raise ValueError(f"{out_dir} holds a different sweep (plan.json differs): use another --out")
    else:
        write_json(plan_path, plan.as_dict())
    results_path = out_dir / "results.csv"
    columns = ["case", *plan.names, *FIGURES]
    done = _done_cases(results_path, columns)
    if done:
        writer = CsvAppender.reopen(results_path)
    else:
        writer = CsvAppender(results_path, columns)
    todo = [i for i in range(len(plan.values)) if i not in done]
    say = progress or (lambda text: print(text, file=sys.stderr))
    say(f"sweep: {len(plan.values)} cases, {len(done)} already done, {len(todo)} to run")
    started = time.perf_counter()
    rows = dict(done)
    workers = workers or os.cpu_count() or 1
    try:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            pending = {pool.submit(_run_case, plan, i) for i in todo}
            finished = 0
            while pending:
                complete, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in complete:
                    row = future.result()
                    writer.rows([[row[c] for c in columns]])
                    rows[row["case"]] = row
                    finished += 1
                    elapsed = time.perf_counter() - started
                    left = elapsed / finished * (len(todo) - finished)
                    say(f"sweep: {len(done) + finished}/{len(plan.values)} done, {elapsed:.0f} s elapsed, "
                        f"about {left:.0f} s left")
    finally:
        writer.close()
    return [rows[i] for i in sorted(rows)]


def plot_tradeoff(rows: list[dict], ax=None):
    """a_w against DLC for every case with the Pareto front."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6.5, 5))
    aw = np.array([float(r["a_w_m_s2"]) for r in rows])
    dlc = np.array([float(r["dlc"]) for r in rows])
    ax.plot(dlc, aw, "o", ms=4, alpha=0.7, label="cases")
    front = pareto_front(aw, dlc)
    ax.plot(dlc[front], aw[front], "r.-", lw=1.2, label="Pareto front")
    ax.set_xlabel("road holding: dynamic load coefficient DLC [-]")
    ax.set_ylabel("comfort: weighted RMS acceleration a$_w$ [m/s$^2$]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return ax
