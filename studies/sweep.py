"""Parameter sweep: damper or vehicle parameters over a grid or a Latin hypercube.

Every case runs the same road (an ISO 8608 class at a speed) and records the comfort and
road-holding figures; the cases run in batches on the batch engine (all cores), or as tasks
on a Dask cluster, each case's row written to ``results.csv`` the moment its figures are
known, and a sweep started again in the same folder with the same plan skips the cases
already there (resume). The output folder is locked for the run
(:class:`qcar.studies._output.FolderLock`): a second run into it refuses. The trade-off of
comfort (a_w) against road holding (DLC) is drawn with its Pareto front.

A batch's cars drive in lockstep and all finish at the same physics step, so a batch's rows
come at its end: batches are kept small enough that an interruption loses at most about a
twentieth of a sweep (:func:`batch_size`), and large enough for the batch engine's speed.
"""

from __future__ import annotations

import asyncio
import csv
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from qcar.damper import preset
from qcar.parameter_files import ParameterError
from qcar.envs import vehicle_preset

from ._output import CsvAppender, FolderLock, write_json

__all__ = ["MAX_CASES", "SweepPlan", "batch_size", "case_parameters", "make_plan", "pareto_front", "parse_range",
           "run_cases", "run_sweep"]

MAX_CASES = 1_000_000
"""Most cases a plan may have: the whole plan is held in memory and written to plan.json
before the first case runs (a million cases of three parameters: about 1 GB at its peak,
a 90 MB plan.json and 12 s, measured)."""
_WHY_LIMIT = "the whole plan is held in memory and in plan.json before anything runs: ~1 GB at the limit"

FIGURES = ("a_w_m_s2", "vdv_m_s1_75", "dlc", "min_tyre_load_N", "lift_off_fraction", "rms_stroke_m",
           "std_stroke_m", "mean_stroke_m", "peak_compression_m", "damper_mean_power_W")
FULL_CAR_FIGURES = FIGURES + ("a_v_m_s2", "seat_effective_amplitude_transmissibility", "rms_pitch_deg",
                              "rms_roll_deg")
"""A full car's row: a_w and VDV at the seat surface, the worst corner's road holding and
strokes (:func:`qcar.envs.full_car_simulator.full_car_ride_summary`), and the seat's and body's own."""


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

    @property
    def full_car(self) -> bool:
        """The cases are full cars (the base vehicle is a full-car parameter set)."""
        return self.vehicle_base is not None and "geometry" in self.vehicle_base

    def bases(self):
        """The damper and vehicle parameter sets the cases start from."""
        from qcar.damper.parameters import from_dict
        from qcar.envs.full_car import full_car_from_dict
        from qcar.envs.vehicle import vehicle_from_dict

        damper = preset() if self.damper_base is None else from_dict(self.damper_base, "sweep base damper")
        if self.vehicle_base is None:
            vehicle = vehicle_preset()
        elif self.full_car:
            vehicle = full_car_from_dict(self.vehicle_base, "sweep base full car")
        else:
            vehicle = vehicle_from_dict(self.vehicle_base, "sweep base vehicle")
        return damper, vehicle

    @property
    def figures(self) -> tuple[str, ...]:
        """The figures of each case's row."""
        return FULL_CAR_FIGURES if self.full_car else FIGURES


def parse_range(text: str) -> tuple[str, float, float, int | None]:
    """``name=lo:hi[:count]`` -> (name, lo, hi, count); count is None for a Latin hypercube.

    Errors name the option as given (``--param damper.gas.volume=...``)."""
    where = f"--param {text}"
    if "=" not in text:
        raise ValueError(f"{where}: write NAME=LOW:HIGH[:COUNT], e.g. damper.gas.charge_pressure=3e5:8e5:4")
    name, spec = text.split("=", 1)
    parts = spec.split(":")
    if len(parts) not in (2, 3):
        raise ValueError(f"{where}: range {spec!r} must be LOW:HIGH or LOW:HIGH:COUNT")
    try:
        lo, hi = float(parts[0]), float(parts[1])
        count = int(parts[2]) if len(parts) == 3 else None
    except ValueError:
        raise ValueError(f"{where}: range {spec!r} is not numbers") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or not hi > lo:
        raise ValueError(f"{where}: empty or invalid range {lo!r} ... {hi!r} (need LOW < HIGH)")
    if count is not None and count < 2:
        raise ValueError(f"{where}: count {count} must be >= 2 (both ends of the range)")
    return name.strip(), lo, hi, count


def _option(r: tuple) -> str:
    """The ``--param`` option of a parsed range, for messages."""
    name, lo, hi, count = r
    return f"--param {name}={lo!r}:{hi!r}" + ("" if count is None else f":{count}")


def _no_prefix(exc: Exception) -> str:
    """A parameter set's message without its internal source (``replace(): ``)."""
    return str(exc).removeprefix("replace(): ")


def _check_names(names, labels=None, vehicle=None) -> None:
    """Every name is a number field of the damper or the ``vehicle`` (default: the
    quarter-car preset); ``labels`` (one per name, default ``sweep parameter 'NAME'``) start
    the messages."""
    damper, vehicle = preset(), vehicle_preset() if vehicle is None else vehicle
    labels = labels or [f"sweep parameter {name!r}" for name in names]
    for name, label in zip(names, labels):
        if not isinstance(name, str):
            raise ValueError(f"{label}: name = {name!r} must be a string such as 'damper.gas.volume'")
        kind, _, field = name.partition(".")
        if kind not in ("damper", "vehicle") or not field:
            raise ValueError(f"{label}: must start with 'damper.' or 'vehicle.'")
        base = damper if kind == "damper" else vehicle
        try:
            value = _probe(base, field)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"'{field}' is not a number and cannot be swept")
            base.replace(**{field: value})
        except ParameterError as exc:
            raise ValueError(f"{label}: {_no_prefix(exc)}") from None


def _probe(params, field: str) -> float:
    obj = params
    for part in field.split("."):
        if not hasattr(obj, part):
            raise ParameterError(f"unknown parameter '{field}'")
        obj = getattr(obj, part)
    return obj


def make_plan(ranges: list[tuple[str, float, float, int | None]], *, samples: int | None = None, seed: int = 0,
              max_cases: int = MAX_CASES, **scenario) -> SweepPlan:
    """A grid (every range with a count) or a Latin hypercube of ``samples`` cases.

    The number of cases is checked against ``max_cases`` before the plan is built, and each
    range's ends against the damper's and the vehicle's rules (a grid: also its corners), so
    a range that cannot run is refused naming its ``--param`` before anything starts.
    """
    if not ranges:
        raise ValueError("give at least one parameter to sweep")
    names = tuple(r[0] for r in ranges)
    for j, name in enumerate(names):
        if name in names[:j]:
            raise ValueError(f"{_option(ranges[j])}: parameter {name!r} is swept twice (also "
                             f"{_option(ranges[names.index(name)])}); give each parameter once")
    _check_names(names, [_option(r) for r in ranges], SweepPlan(names=names, values=(), **scenario).bases()[1])
    counts = [r[3] for r in ranges]
    if samples is None:
        if any(c is None for c in counts):
            raise ValueError("a grid needs LOW:HIGH:COUNT for every parameter (or give --lhs N)")
        cases = math.prod(counts)  # Python integers: exact however large
        if cases > max_cases:
            grid = " x ".join(f"{c} ({n})" for c, n in zip(counts, names))
            raise ValueError(f"--param: the grid of {grid} is {cases} cases, more than the limit of {max_cases} "
                             f"({_WHY_LIMIT}); use fewer points per range, or --lhs N")
    else:
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise ValueError(f"--lhs {samples!r}: need a whole number of samples >= 1")
        if samples > max_cases:
            raise ValueError(f"--lhs {samples}: more than the limit of {max_cases} cases ({_WHY_LIMIT})")
    plan = SweepPlan(names=names, values=(), seed=seed, **scenario)
    _check_ranges(plan, ranges, corners=samples is None)
    if samples is None:
        axes = [np.linspace(lo, hi, c) for _, lo, hi, c in ranges]
        values = np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(ranges), -1).T
    else:
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(d=len(ranges), seed=seed).random(samples)
        lo = np.array([r[1] for r in ranges])
        hi = np.array([r[2] for r in ranges])
        values = lo + unit * (hi - lo)
    return SweepPlan(names=names, values=tuple(tuple(float(x) for x in row) for row in values), seed=seed,
                     **scenario)


_MAX_CORNERS = 64  # a grid's corners checked up to this many (2 ** parameters); each check ~2 ms


def _check_ranges(plan: SweepPlan, ranges, corners: bool) -> None:
    """A one-parameter sweep's LOW and HIGH, or a grid's corners, are valid parameter sets;
    else one line naming the ``--param`` and the rule broken."""
    import itertools

    damper_base, vehicle_base = plan.bases()

    def check(values: dict[int, float]) -> None:
        changes = {"damper": {}, "vehicle": {}}
        for j, value in values.items():
            kind, _, field = ranges[j][0].partition(".")
            base = damper_base if kind == "damper" else vehicle_base
            changes[kind][field] = int(round(value)) if isinstance(_probe(base, field), int) else value
        if changes["damper"]:
            damper_base.replace(**changes["damper"])
        if changes["vehicle"]:
            vehicle_base.replace(**changes["vehicle"])

    # an end is checked alone only in a one-parameter sweep: with others swept, the end may be
    # valid only with their values (a coupled design space need not hold the base point),
    # so a grid's corners are checked instead and other cases fail by name as they run
    for j, r in enumerate(ranges if len(ranges) == 1 else ()):
        for end, value in (("LOW", r[1]), ("HIGH", r[2])):
            try:
                check({j: value})
            except ParameterError as exc:
                raise ValueError(f"{_option(r)}: {end} {value!r} is not a valid {r[0].partition('.')[0]} "
                                 f"({_no_prefix(exc)})") from None
    if corners and 1 < len(ranges) and 2 ** len(ranges) <= _MAX_CORNERS:
        for ends in itertools.product((1, 2), repeat=len(ranges)):
            try:
                check({j: ranges[j][e] for j, e in enumerate(ends)})
            except ParameterError as exc:
                corner = ", ".join(f"{r[0]} = {r[e]!r}" for r, e in zip(ranges, ends))
                raise ValueError(f"--param: the grid's case {corner} is not a valid parameter set "
                                 f"({_no_prefix(exc)}); narrow the ranges") from None


def case_parameters(plan: SweepPlan, index: int):
    """The damper and vehicle parameter sets of case ``index``."""
    damper_changes, vehicle_changes = {}, {}
    damper_base, vehicle_base = plan.bases()
    for name, value in zip(plan.names, plan.values[index]):
        kind, _, field = name.partition(".")
        target = damper_changes if kind == "damper" else vehicle_changes
        base = damper_base if kind == "damper" else vehicle_base
        target[field] = int(round(value)) if isinstance(_probe(base, field), int) else value
    return damper_base.replace(**damper_changes), vehicle_base.replace(**vehicle_changes)


def plan_road(plan: SweepPlan):
    """The road every case drives (enveloped over the contact length); a full car's: two
    tracks at its front track width, the left one the quarter car's road."""
    from qcar.envs import envelope, iso8608_road
    from qcar.envs.two_track import envelope_two_track, iso8608_two_track

    length = plan.speed_kmh / 3.6 * plan.duration + 10.0
    if plan.full_car:
        vehicle = plan.bases()[1]
        road = iso8608_two_track(plan.road_class, length + vehicle.geometry.wheelbase, vehicle.geometry.front_track,
                                 seed=plan.seed)
        return envelope_two_track(road, plan.contact_length) if plan.contact_length > 0.0 else road
    road = iso8608_road(plan.road_class, length, seed=plan.seed)
    return envelope(road, plan.contact_length) if plan.contact_length > 0.0 else road


def run_cases(plan: SweepPlan, indices: list[int], threads: int | None = None,
              on_case: Callable[[int, dict | None, str | None], None] | None = None
              ) -> tuple[list[dict], dict[int, str]]:
    """Cases ``indices`` of the plan driven together as batches; their rows and failures.

    The unit of work of a sweep, on this machine and on a cluster alike. A car in a batch
    drives exactly as it would alone (:mod:`qcar.envs.batch`), so rows do not depend on how the
    cases are grouped or where they run. Cases with another physics step or integrator (a
    swept ``vehicle.simulation.*``) go into batches of their own.

    ``on_case(index, row, failure)`` is called for each case as soon as its row (or its
    failure) is known, so a caller can write it at once: the cars of a batch drive in
    lockstep, so a batch's cases are known together at its end, one batch (group) after the
    other.

    Returns
    -------
    (list of dict, dict)
        The rows of the cases that finished, and ``{case: message}`` for those that left the
        car's model (bottoming out, a tyre through the road) or whose parameter set is not
        valid (a combination of swept values that breaks a rule).
    """
    from qcar.envs.batch import BatchDrive, CarBatch
    from qcar.envs.full_car_batch import FullCarBatch
    from qcar.envs.full_car_simulator import full_car_ride_summary
    from qcar.envs.metrics import ride_summary
    from qcar.studies.bump import make_car

    rows, failures = {}, {}

    def fail(index: int, message: str) -> None:
        failures[index] = message
        if on_case is not None:
            on_case(index, None, message)

    params = {}
    for i in indices:
        try:
            params[i] = case_parameters(plan, i)
        except ParameterError as exc:
            values = ", ".join(f"{n} = {v!r}" for n, v in zip(plan.names, plan.values[i]))
            fail(i, f"case {i}: {values} is not a valid parameter set ({_no_prefix(exc)})")
    groups: dict = {}
    for i in indices:
        if i in params:
            sim = params[i][1].simulation
            groups.setdefault((sim.timestep, sim.integrator), []).append(i)
    road = plan_road(plan) if groups else None
    for members in groups.values():
        cars = [make_car(params[i][1], params[i][0], plan.fidelity) for i in members]
        if plan.full_car:
            runs = FullCarBatch(cars, threads=threads).run(road, plan.speed_kmh / 3.6, plan.duration,
                                                           on_error="mark")
            errors = {c: run for c, run in enumerate(runs) if isinstance(run, str)}
            result = runs.__getitem__
            summary = full_car_ride_summary
        else:
            drive = BatchDrive(CarBatch(cars, threads=threads), road, plan.speed_kmh / 3.6, plan.duration,
                               on_error="mark")
            drive.hold(0.0, drive.n_steps)
            errors, result, summary = drive.errors, drive.result, ride_summary
        for c, index in enumerate(members):
            if c in errors:
                fail(index, f"case {index}: {errors[c].split(': ', 1)[1]}")
                continue
            figures = summary(result(c), params[index][1], skip=2.0)
            rows[index] = {"case": index, **dict(zip(plan.names, plan.values[index])),
                           **{k: figures[k] for k in plan.figures}}
            if on_case is not None:
                on_case(index, rows[index], None)
    return [rows[i] for i in sorted(rows)], failures


MEMORY = 256e6
"""Bytes of recorded histories a batch may hold (80 bytes a car-step; a full car 320)."""
INTERRUPT_SHARE = 20
"""A batch holds at most about 1/20 of a sweep's cases (when that is more than the floor
below): the cars of a batch finish together, so an interruption loses the running batch."""
MIN_CARS_PER_THREAD = 16
"""The floor of a batch: 16 cars a thread, and 64 at least (the batch engine runs fewer than
64 cars in one thread and packs 64 to a block); above it a car-step costs about the same
(measured 32 to 160 cars on 2 cores: within the machine's noise of ~15 %)."""


def batch_size(plan: SweepPlan, memory: float = MEMORY, *, cases: int | None = None,
               threads: int | None = None) -> int:
    """Cases per batch.

    At most what keeps the recorded histories (80 bytes a car-step) within ``memory`` bytes
    at the plan's shortest physics step. With ``cases`` (the cases still to run), also at
    most about ``cases / INTERRUPT_SHARE``, but never below ``MIN_CARS_PER_THREAD`` cars a
    thread of ``threads`` (default all cores) nor below 64: a batch's cars finish together,
    so a smaller batch loses less to an interruption, and the floor keeps the batch
    engine's throughput.
    """
    _, vehicle = plan.bases()
    step = vehicle.simulation.timestep
    if "vehicle.simulation.timestep" in plan.names:
        column = plan.names.index("vehicle.simulation.timestep")
        step = min([step] + [row[column] for row in plan.values])
    steps = max(1, int(round(plan.duration / step)))
    per_step = 320 if plan.full_car else 80  # recorded bytes a car-step: 10 floats a corner
    size = int(min(512, max(1, memory // (per_step * steps))))
    if cases is not None:
        floor = max(64, MIN_CARS_PER_THREAD * max(1, threads or os.cpu_count() or 1))
        size = min(size, max(floor, math.ceil(cases / INTERRUPT_SHARE)))
    return max(1, size)


def road_iri(plan: SweepPlan) -> float:
    """IRI of the road every case of the plan drives [m/km]."""
    from qcar.envs import iso8608_road
    from qcar.envs.metrics import international_roughness_index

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


def _done_cases(path: Path, plan: SweepPlan, columns: list[str]) -> dict[int, dict]:
    """The cases an earlier run finished, each exactly once, from ``results.csv``.

    A row counts when it has every column, its case is one of the plan's, its parameter
    values are that case's and its figures are numbers; a line cut short by a hard kill
    (no line end) never counts. Repeated cases keep their first row. When anything was left
    out the file is rewritten (through a temporary file, so an interruption then cannot lose
    it) with only the rows that count, so appending goes on from a clean line and no case is
    ever twice in the file.

    Returns ``{case: row}`` with ``case`` an int and the other columns floats.

    Raises
    ------
    ValueError
        If the file's header is not this sweep's columns (written by another version).
    """
    if not path.is_file():
        return {}
    with open(path, newline="", encoding="utf-8") as fh:  # line ends as written (csv's \r\n)
        lines = fh.read().split("\n")
    complete = lines[:-1]  # the part after the last line end is cut short (or empty)
    if not complete:
        return {}  # not even a whole header: start the file afresh
    try:
        header = next(csv.reader([complete[0]]), [])
    except csv.Error:
        header = []
    if header != columns:
        raise ValueError(f"{path}: its columns ({', '.join(header)}) are not this sweep's ({', '.join(columns)}): "
                         "use another --out")
    n_params = len(plan.names)
    done: dict[int, dict] = {}
    kept = [complete[0]]
    for line in complete[1:]:
        try:
            cells = next(csv.reader([line]), [])
        except csv.Error:
            continue
        if len(cells) != len(columns) or not (cells[0].isascii() and cells[0].isdigit()):
            continue
        case = int(cells[0])
        if case >= len(plan.values) or case in done:
            continue
        try:
            numbers = [float(c) for c in cells[1:]]
        except ValueError:
            continue
        if tuple(numbers[:n_params]) != plan.values[case]:
            continue  # not this plan's case (parameter values differ)
        done[case] = {"case": case, **dict(zip(columns[1:], numbers))}
        kept.append(line)
    if len(kept) != len(lines) - 1 or lines[-1] != "":
        tmp = path.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            fh.write("".join(line + "\n" for line in kept))
        os.replace(tmp, path)
    return done


CONNECT_TIMEOUT = 20.0
"""s for a scheduler to answer (as a Dask scheduler) before a sweep gives up."""
WORKER_TIMEOUT = 60.0
"""s a sweep waits for the scheduler to have a worker, at the start and whenever every worker
has left while cases are still to run."""


def run_sweep(plan: SweepPlan, out_dir: Path, *, workers: int | None = None, scheduler: str | None = None,
              batch: int | None = None, progress: Callable[[str], None] | None = None,
              connect_timeout: float | None = None, worker_timeout: float | None = None) -> list[dict]:
    """Run every case not yet in ``out_dir/results.csv``; returns all rows, in case order.

    Cases run in batches (:func:`run_cases`, :func:`batch_size`): here one batch after the
    other on ``workers`` threads (default all cores), or, with ``scheduler`` (``tcp://HOST:PORT``
    of a running Dask distributed scheduler), as tasks on its workers. Each case's row is
    written when it is known (here: as its batch ends; on a cluster: as its task returns), so
    an interrupted or failed run keeps every finished case and a resume runs only the others.

    ``out_dir`` is locked for the run (:class:`qcar.studies._output.FolderLock`), released at
    the end, also on Ctrl-C or an error.

    ``connect_timeout`` [s] (default :data:`CONNECT_TIMEOUT`): how long the scheduler has to
    answer; ``worker_timeout`` [s] (default :data:`WORKER_TIMEOUT`): how long to wait for it
    to have a worker, at the start and whenever all have left.

    Raises
    ------
    ValueError
        If ``out_dir`` holds a different sweep (its ``plan.json`` differs), is in use by another
        run (:class:`qcar.studies._output.FolderInUse`), the scheduler cannot be reached or has
        no worker (naming its address), or (:class:`CasesFailed`, which holds the finished rows),
        after every other case is written, when cases left the car's model (naming them).
    """
    out_dir = Path(out_dir)
    with FolderLock(out_dir):
        return _run_sweep(plan, out_dir, workers, scheduler, batch, progress,
                          CONNECT_TIMEOUT if connect_timeout is None else connect_timeout,
                          WORKER_TIMEOUT if worker_timeout is None else worker_timeout)


def _run_sweep(plan, out_dir, workers, scheduler, batch, progress, connect_timeout, worker_timeout):
    import json

    if scheduler is not None:
        _check_address(scheduler)
    plan_path = out_dir / "plan.json"
    if plan_path.is_file():
        if json.loads(plan_path.read_text()) != plan.as_dict():
            raise ValueError(f"{out_dir} holds a different sweep (plan.json differs): use another --out")
    else:
        write_json(plan_path, plan.as_dict())
    results_path = out_dir / "results.csv"
    columns = ["case", *plan.names, *plan.figures]
    done = _done_cases(results_path, plan, columns)
    todo = [i for i in range(len(plan.values)) if i not in done]
    say = progress or (lambda text: print(text, file=sys.stderr))
    client = _connect(scheduler, connect_timeout, worker_timeout, say) if scheduler is not None and todo else None
    if batch:
        size = batch
    elif scheduler is not None:  # one thread a task; even chunks over the workers, so they all work
        size = max(1, min(batch_size(plan, cases=len(todo), threads=1), math.ceil(len(todo) / 8)))
    else:
        size = batch_size(plan, cases=len(todo), threads=workers)
    chunks = [todo[i:i + size] for i in range(0, len(todo), size)]
    where = f"on the cluster at {scheduler}" if scheduler else f"here on {workers or os.cpu_count() or 1} threads"
    say(f"sweep: {len(plan.values)} cases, {len(done)} already done, {len(todo)} to run in {len(chunks)} "
        f"batches {where}")
    started = time.perf_counter()
    rows = dict(done)
    failures: dict[int, str] = {}
    finished = 0

    try:
        writer = CsvAppender.reopen(results_path) if results_path.is_file() and done else \
            CsvAppender(results_path, columns)
    except BaseException:
        if client is not None:
            client.close()
        raise

    def case_done(index: int, row: dict | None, failure: str | None) -> None:
        nonlocal finished
        if index in rows or index in failures:
            return  # never a row twice (a task the cluster ran again)
        if row is not None:
            writer.rows([[row[c] for c in columns]])
            rows[index] = row
        else:
            failures[index] = failure
        finished += 1

    def report() -> None:
        elapsed = time.perf_counter() - started
        left = elapsed / max(finished, 1) * (len(todo) - finished)
        say(f"sweep: {len(done) + finished}/{len(plan.values)} done, {elapsed:.0f} s elapsed, about {left:.0f} s left")

    try:
        if client is None:
            for chunk in chunks:
                run_cases(plan, chunk, threads=workers, on_case=case_done)
                report()
        else:
            def record(result) -> None:
                batch_rows, batch_failures = result
                for row in batch_rows:
                    case_done(row["case"], row, None)
                for index, message in sorted(batch_failures.items()):
                    case_done(index, None, message)
                report()

            _run_on_cluster(client, scheduler, plan, chunks, record, worker_timeout)
    finally:
        writer.close()
        if client is not None:
            client.close()
    if failures:  # every finished case is written; the failed ones run again on a resume
        first = sorted(failures)
        raise CasesFailed(f"{len(failures)} of {len(plan.values)} cases left the car's model or are not valid "
                         f"parameter sets (their rows are not written; the others are): {failures[first[0]]}"
                         + (f"; also cases {', '.join(map(str, first[1:6]))}{' ...' if len(first) > 6 else ''}"
                            if len(first) > 1 else ""), [rows[i] for i in sorted(rows)], failures)
    return [rows[i] for i in sorted(rows)]


class CasesFailed(ValueError):
    """Cases of a sweep left the car's model or were not valid parameter sets; every other
    case ran and is written.

    Attributes
    ----------
    rows : list of dict
        The finished cases' rows, in case order.
    failures : dict
        Case index -> why it failed.
    """

    def __init__(self, message: str, rows: list[dict], failures: dict[int, str]) -> None:
        super().__init__(message)
        self.rows, self.failures = rows, dict(failures)


def _run_on_cluster(client, scheduler: str, plan: SweepPlan, chunks, record, worker_timeout: float) -> None:
    """Submit the chunks, record each result as its task returns; give up when the scheduler
    has had no worker for ``worker_timeout`` s while tasks are still to run."""
    from dask.distributed import as_completed

    futures = [client.submit(run_cases, plan, chunk, 1, pure=False) for chunk in chunks]
    try:
        pending = as_completed(futures)
        seen = time.monotonic()  # the last moment the scheduler had a worker
        checked = 0.0
        while not pending.is_empty():
            if pending.has_ready():
                record(next(pending).result())
                continue
            time.sleep(0.05)
            now = time.monotonic()
            if now - checked >= 1.0:
                checked = now
                if client.nthreads():
                    seen = now
                elif now - seen > worker_timeout:
                    raise ValueError(f"--scheduler {scheduler}: every worker has left and none joined in "
                                     f"{worker_timeout:g} s, with {pending.count()} batches still to run "
                                     f"(start workers: dask worker {scheduler}); finished cases are written")
    finally:
        client.cancel(futures)


def _check_address(scheduler) -> None:
    if not (isinstance(scheduler, str) and "://" in scheduler):
        raise ValueError(f"--scheduler {scheduler!r}: give the scheduler's address, e.g. tcp://10.0.0.5:8786")
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        raise ValueError("--scheduler needs dask.distributed: pip install '.[cluster]'") from None


def _identity(scheduler: str, timeout: float) -> dict:
    """What the server at ``scheduler`` says it is, asked in Dask's protocol within
    ``timeout`` s overall (Dask's own connect waits for a handshake without end)."""
    from concurrent.futures import ThreadPoolExecutor

    from distributed.comm import connect

    async def ask():
        comm = await connect(scheduler, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    async def bounded():
        return await asyncio.wait_for(ask(), timeout)

    with ThreadPoolExecutor(1) as pool:  # its own event loop, whatever loop the caller runs
        return pool.submit(asyncio.run, bounded()).result()


def _connect(scheduler: str, timeout: float = CONNECT_TIMEOUT, worker_timeout: float = WORKER_TIMEOUT,
             say: Callable[[str], None] | None = None):
    """A Dask client of the scheduler at ``scheduler`` (``tcp://HOST:PORT``) that has a worker.

    Raises
    ------
    ValueError
        Naming the address: nothing answers there within ``timeout`` s, what answers is not
        a Dask scheduler, or no worker joins it within ``worker_timeout`` s.
    """
    _check_address(scheduler)
    from dask.distributed import Client

    where = f"--scheduler {scheduler}"
    try:
        info = _identity(scheduler, timeout)
    except (TimeoutError, asyncio.TimeoutError):
        raise ValueError(f"{where}: cannot reach the Dask scheduler: nothing there answered as one within "
                         f"{timeout:g} s (is it the scheduler's address and port, usually 8786?)") from None
    except OSError as exc:
        raise ValueError(f"{where}: cannot reach the Dask scheduler ({exc})") from None
    except Exception as exc:  # something else listens there and its bytes are not Dask's (a web page, ...)
        raise ValueError(f"{where}: cannot reach the Dask scheduler: what listens there does not speak Dask's "
                         f"protocol ({type(exc).__name__}); is it the scheduler's port (usually 8786), not "
                         "its dashboard's?") from None
    kind = info.get("type") if isinstance(info, dict) else None
    if not (isinstance(kind, str) and kind.endswith("Scheduler")):
        raise ValueError(f"{where}: that is a Dask {kind or 'server'}, not a scheduler: give the scheduler's address")
    try:
        client = Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        raise ValueError(f"{where}: cannot reach the Dask scheduler ({exc})") from None
    try:
        if not client.nthreads():
            if say is not None:
                say(f"sweep: the scheduler at {scheduler} has no worker yet; waiting up to {worker_timeout:g} s "
                    "for one")
            client.wait_for_workers(1, timeout=worker_timeout)
    except TimeoutError:
        client.close()
        raise ValueError(f"{where}: the scheduler has no worker: none joined in {worker_timeout:g} s "
                         f"(start workers: dask worker {scheduler})") from None
    except BaseException:
        client.close()
        raise
    return client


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
