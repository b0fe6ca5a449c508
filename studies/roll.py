"""Roll in cornering: the full car under a lateral acceleration, per damper case.

Load
----
Cornering at a lateral acceleration ``a_y(t)`` is applied as the sprung mass's inertial load
at its centre of gravity: the force ``-m_s a_y(t)`` along the world's y axis on the body
(MuJoCo's ``xfrc_applied``, which acts at the body's CG). With the roll centre on the road
(:mod:`qcar.envs.full_car`) its roll moment is ``m_s a_y h``; gravity on the rolled body adds
``m_s g h phi`` by itself. The unsprung masses sit on vertical slides: they take no lateral
load in the model, whereas in a car their own inertial load ``m_u a_y`` at hub height goes
straight into the tyres and adds ``2 m_u a_y r / t`` to an axle's load transfer (Milliken &
Milliken 1995, ch. 18, the unsprung weight transfer). The study leaves that share out of the
simulation and reports its size (:attr:`RollTheory.unsprung_load_transfer`). With the roll
centre on the road there is no geometric (link) load transfer either: all of the sprung
mass's transfer goes through the springs, bars and dampers, so at steady state each axle
carries ``K_axle phi / t_axle`` (:meth:`RollTheory.load_transfer`).

The force is set between holds of the drive (:data:`CONTROL_PERIOD`): a zero-order hold, the
value at the hold's start kept over it. Holding every physics step costs about 55 us per
step, every 2 steps 31 us, every 10 steps 12 us (the passenger car on the dynamic CDC damper
at a fixed command; the roll skyhook's four force-map look-ups per hold make it 97, 53 and
16 us). 2 ms is 1/300 of the 1.5 Hz roll mode's period and a seventh of the semi-active
valve's 15 ms lag, so the 2 ms hold loses nothing a 1 ms one would show.

Sign convention: a left-hand turn, ``a_y > 0`` towards +y (left). The body leans out of the
turn, ``phi > 0`` (left side up, the model's roll), and load goes to the outside (right)
wheels: the load transfer of an axle is ``(F_right - F_left) / 2`` [N], positive.

Inputs
------
``step`` (at :data:`REST` s), ``ramp`` (from :data:`REST` s over the ramp time, then held) and
``sweep``: a sine dwell at each frequency (a fresh drive from rest, a settling time, then whole
cycles), whose fundamental is fitted by least squares: roll angle per g and its phase, and
each axle's load transfer per g, a describing function of the nonlinear dampers.

Damper cases
------------
The damper held at each fixed valve command (the whole passive front of the semi-active
damper, 0 hardest ... 1 softest; :class:`qcar.envs.controllers.Passive`) and a roll skyhook:
at each corner Karnopp's on-off skyhook (:class:`qcar.envs.controllers.Skyhook`, the project's
one implementation) fed the corner's body velocity due to roll alone, ``y_i phi'``: hard when
the damper's force opposes the roll (``y_i phi' v_i > 0``), soft otherwise. Its measurements are
the drive's last physics sample (one physics step old, as the gym env's).

References
----------
W. F. Milliken, D. L. Milliken, *Race Car Vehicle Dynamics*, SAE 1995, ch. 18 (roll gradient,
lateral load transfer). T. D. Gillespie, *Fundamentals of Vehicle Dynamics*, SAE 1992, ch. 8
(roll rate, roll stiffness distribution). D. Karnopp, M. J. Crosby, R. A. Harwood, "Vibration
control using semi-active force generators", J. Eng. Industry 96 (1974) (skyhook).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import mujoco
import numpy as np

from qcar.damper import Damper, DamperParameters, LinearDamper, QuasiStaticDamper, tabulate_force_map
from qcar.envs.controllers import Controller, Passive, Skyhook
from qcar.envs.full_car import CORNERS, FullCarParameters, full_car_preset
from qcar.envs.full_car_simulator import FullCar, FullCarResult
from qcar.envs.metrics import fundamental, settling_time
from qcar.envs.semi_active import default_damper_params
from qcar.envs.simulator import RECORD
from qcar.envs.two_track import event_two_track
from qcar.envs.vehicle import GRAVITY
from qcar.parameter_files import finite_positive

from ._output import CsvAppender, StudyWriter, history_name, write_columns, write_history
from .bump import make_car

__all__ = ["CONTROL_PERIOD", "DEFAULT_COMMANDS", "INPUTS", "MAX_LATERAL_G", "MAX_SWEEP_FREQUENCY",
           "MIN_SWEEP_FREQUENCY", "RollCase", "RollResult", "RollTheory", "RollWriter", "compare_with_passive",
           "drive_lateral", "gas_spring_rate", "lateral_profile", "make_full_car", "plot_load_transfer", "plot_roll",
           "plot_sweep", "roll_skyhook", "roll_theory", "run_roll", "sine_dwell", "step_figures",
           "write_roll_histories"]

INPUTS = ("step", "ramp", "sweep")
MAX_LATERAL_G = 1.2
"""The largest lateral acceleration the study takes [g]: road tyres on dry asphalt grip to
about 1.0-1.2 g; beyond it a car slides and there is no steady cornering to load it with."""
MAX_SWEEP_FREQUENCY = 10.0
"""The highest sweep frequency [Hz]: steering and cornering inputs lie below about 5 Hz; from
about 12 Hz on the wheels hop (a lateral load is no longer what excites the car)."""
MIN_SWEEP_FREQUENCY = 0.02
"""The lowest sweep frequency [Hz]: a cycle of 50 s; slower, the car is in steady cornering,
which the step's steady state gives."""
DEFAULT_COMMANDS = (0.0, 0.25, 0.5, 0.75, 1.0)
"""Fixed valve commands of the passive front (0 hardest, 1 softest)."""
CONTROL_PERIOD = 0.002
"""Hold of the lateral force and of the valve commands [s] (see the module's docstring)."""
REST = 0.1
"""Time at rest before a step or ramp begins [s] (the records show the level it starts from)."""
STEADY_WINDOW = 0.5
"""The last seconds of a step or ramp run whose mean is the steady state [s]."""
SETTLE_FRACTION = 0.05
"""Settled: the roll stays within this fraction of its steady value."""
DEFAULT_DURATION = 5.0
"""Length of a step or ramp run [s]."""
DEFAULT_SWEEP_SETTLE = 5.0
"""Time each sweep frequency settles before its measured cycles [s]: four to five time
constants of the CDC damper's softest roll mode at resonance (damping ratio about 0.1 at
1.4 Hz, from its sweep: a peak of 4-5.5 times the steady gain)."""
SWEEP_MEASURE = 2.0
"""Least measured time at each sweep frequency [s] (whole cycles, at least one)."""
LINEAR = (1500.0, 600.0)
"""Rebound and compression coefficients of the linear damper fidelity [N s/m]."""
LINEAR_SOFT_RATIO = 0.2
"""The linear damper's coefficient at command 1 over command 0, so that its commands span a
semi-active damper's range (the CDC preset's hardest over softest is about 5:1 in rebound)."""
SPEED = 20.0
"""Driving speed [m/s]; on the flat road the study drives it has no effect on the roll."""
_ROAD_DX = 0.1  # m: the road is flat, its sampling only needs to cover the drive
_GAS_SPRING_STEP = 1e-3  # m: the damper's static force is sampled this far either side of mid-stroke


# ---- theory ----------------------------------------------------------------------------


@dataclass(frozen=True)
class RollTheory:
    """The steady roll of the linear full car (Milliken & Milliken 1995, ch. 18; Gillespie
    1992, ch. 8), roll centre on the road.

    Attributes
    ----------
    front_roll_stiffness, rear_roll_stiffness : float
        Each axle's roll stiffness at the body [N m/rad]: springs (plus the dampers' gas
        springs) and bar, ``(k/2 + k_b) t^2``, in series with the tyres' ``k_t t^2 / 2``.
    sprung_mass, cg_height : float
        [kg], [m].
    front_track, rear_track : float
        [m].
    unsprung_mass_front, unsprung_mass_rear, tyre_radius : float
        [kg], [kg], [m] (for the unsprung load transfer the model leaves out).
    gas_spring_rate : float
        The dampers' gas spring included, per corner [N/m].
    """

    front_roll_stiffness: float
    rear_roll_stiffness: float
    sprung_mass: float
    cg_height: float
    front_track: float
    rear_track: float
    unsprung_mass_front: float
    unsprung_mass_rear: float
    tyre_radius: float
    gas_spring_rate: float = 0.0

    @property
    def gradient(self) -> float:
        """Roll per lateral acceleration ``phi / a_y = m_s h / (K_f + K_r - m_s g h)`` [rad s^2/m]."""
        m, h = self.sprung_mass, self.cg_height
        return m * h / (self.front_roll_stiffness + self.rear_roll_stiffness - m * GRAVITY * h)

    @property
    def gradient_deg_per_g(self) -> float:
        """The roll gradient [deg/g]."""
        return math.degrees(self.gradient * GRAVITY)

    @property
    def front_share(self) -> float:
        """The front axle's share of the roll stiffness [-] (the share of the load transfer)."""
        return self.front_roll_stiffness / (self.front_roll_stiffness + self.rear_roll_stiffness)

    def load_transfer(self, roll: float) -> tuple[float, float]:
        """Front and rear steady load transfer at a body roll ``roll`` [rad]: ``K_axle phi / t`` [N].

        The axle's roll moment ``K_axle phi`` is what its tyres carry: half the left-right
        difference of its tyre loads at the half track either side, ``dF t``.
        """
        return self.front_roll_stiffness * roll / self.front_track, self.rear_roll_stiffness * roll / self.rear_track

    def unsprung_load_transfer(self, lateral_acceleration: float) -> tuple[float, float]:
        """Front and rear load transfer of the unsprung masses' own inertial load at hub
        height, ``2 m_u a_y r / t`` [N]: in a car, not in this model (its wheels take no lateral load)."""
        a, r = lateral_acceleration, self.tyre_radius
        return (2 * self.unsprung_mass_front * a * r / self.front_track,
                2 * self.unsprung_mass_rear * a * r / self.rear_track)

    def summary(self, lateral_g: float) -> dict:
        """The theory's figures at ``lateral_g`` [g], for the summary (SI, degrees where named)."""
        a_y = lateral_g * GRAVITY
        front, rear = self.load_transfer(self.gradient * a_y)
        unsprung_front, unsprung_rear = self.unsprung_load_transfer(a_y)
        return {"roll_gradient_deg_g": self.gradient_deg_per_g, "gas_spring_rate_N_m": self.gas_spring_rate,
                "front_roll_stiffness_N_m_rad": self.front_roll_stiffness,
                "rear_roll_stiffness_N_m_rad": self.rear_roll_stiffness, "front_share": self.front_share,
                "steady_roll_deg": math.degrees(self.gradient * a_y), "load_transfer_front_N": front,
                "load_transfer_rear_N": rear, "unsprung_load_transfer_front_N_not_modelled": unsprung_front,
                "unsprung_load_transfer_rear_N_not_modelled": unsprung_rear}


def roll_theory(vehicle: FullCarParameters, gas_spring_rate: float = 0.0) -> RollTheory:
    """The steady roll of ``vehicle`` (:class:`RollTheory`), each corner's spring stiffened by
    the damper's gas spring ``gas_spring_rate`` [N/m] (0: the textbook formula)."""
    stiffness = [vehicle.roll_stiffness(axle, with_tyres=True, extra_spring_rate=gas_spring_rate)
                 for axle in ("front", "rear")]
    return RollTheory(stiffness[0], stiffness[1], vehicle.body.mass, vehicle.body.cg_height,
                      vehicle.geometry.front_track, vehicle.geometry.rear_track, vehicle.front.unsprung_mass,
                      vehicle.rear.unsprung_mass, vehicle.tyre.radius, gas_spring_rate)


def gas_spring_rate(damper: Damper) -> float:
    """The slope of a damper's static rod force over its position at mid-stroke [N/m].

    A hydraulic damper's gas volume shrinks as the rod goes in, so its push-out force grows:
    a spring in parallel with the corner's (243 N/m for the CDC preset, 1.35 % of the
    passenger car's spring); the linear damper has none.
    """
    probe = damper.copy()
    forces = []
    for position in (_GAS_SPRING_STEP, -_GAS_SPRING_STEP):
        probe.reset(position, 0.0, 0.0)
        forces.append(float(probe.force))
    return (forces[0] - forces[1]) / (2 * _GAS_SPRING_STEP)


# ---- the car and its controllers --------------------------------------------------------


def make_full_car(vehicle: FullCarParameters | None, damper_params: DamperParameters | None,
                  fidelity: str = "dynamic") -> FullCar:
    """The full car (default: the preset) with the same damper at each corner:
    ``damper_params`` at ``fidelity`` (``linear``: :data:`LINEAR` with :data:`LINEAR_SOFT_RATIO`)."""
    return make_car(full_car_preset() if vehicle is None else vehicle, damper_params, fidelity, linear=LINEAR,
                    soft_ratio=LINEAR_SOFT_RATIO)


def roll_skyhook(car: FullCar) -> Skyhook:
    """Karnopp's on-off skyhook on roll for ``car``'s damper (:class:`qcar.envs.controllers.Skyhook`
    through the damper's steady force map; :func:`drive_lateral` feeds it ``y_i phi'``)."""
    damper = car.dampers[0]
    steady = damper if isinstance(damper, LinearDamper) else QuasiStaticDamper(damper.params)
    force_map = tabulate_force_map(damper=steady)
    law = Skyhook(force_map)
    law.name = "roll skyhook"
    return law


def _commands(controller: Controller, signals: list[dict]) -> np.ndarray:
    return np.array([controller.command(s) for s in signals])


def lateral_profile(kind: str, lateral_g: float, timestep: float, ramp_time: float = 1.0) -> Callable[[float], float]:
    """``a_y(t)`` [m/s^2] of a ``step`` or ``ramp`` to ``lateral_g`` [g] from :data:`REST` s.

    The times it is read at are the holds' starts, multiples of ``timestep`` [s]: half a
    step's tolerance keeps the rounding of ``k h`` from moving the step a hold later.
    ``ramp_time`` [s] is the ramp's rise time.
    """
    level = lateral_g * GRAVITY
    if kind == "step":
        return lambda t: level if t >= REST - 0.5 * timestep else 0.0
    if kind == "ramp":
        return lambda t: level * min(max((t - REST) / ramp_time, 0.0), 1.0)
    raise ValueError(f"input {kind!r}: a profile is a step or a ramp (a sweep is sine_dwell's)")


def drive_lateral(car: FullCar, acceleration: Callable[[float], float], duration: float, controller: Controller,
                  period: float = CONTROL_PERIOD) -> tuple[FullCarResult, np.ndarray]:
    """Drive ``car`` on a flat road under the lateral acceleration ``acceleration(t)`` [m/s^2].

    Each hold of ``period`` [s] (whole physics steps, at least one) keeps the body's
    inertial load ``-m_s a_y`` at its start value and each corner's command at what
    ``controller`` asked after the previous hold.

    Returns
    -------
    FullCarResult
    ndarray
        The lateral acceleration held over each physics step [m/s^2].
    """
    h = car.timestep
    steps = max(1, int(round(period / h)))
    vehicle = car.vehicle
    road = event_two_track([], SPEED * duration + vehicle.geometry.wheelbase + 1.0, dx=_ROAD_DX)
    signals = [{"body_velocity": 0.0, "stroke_velocity": 0.0} for _ in CORNERS]
    command = _commands(controller, signals)
    drive = car.drive(road, SPEED, duration, command=command, record_pressures=False)
    load = car.data.xfrc_applied[mujoco.mj_name2id(car.model, mujoco.mjtObj.mjOBJ_BODY, "body")]
    held = np.zeros(drive.n_steps)
    done = 0
    try:
        while done < drive.n_steps:
            count = min(steps, drive.n_steps - done)
            held[done:done + count] = a_y = acceleration(done * h)
            load[:] = 0.0
            load[1] = -vehicle.body.mass * a_y
            drive.hold(command, count)
            done += count
            _measure_roll(signals, drive.last_corners, vehicle)
            command = _commands(controller, signals)
    finally:
        load[:] = 0.0  # the car's next drive starts unloaded
    return drive.result(), held


_BODY_VELOCITY, _STROKE_VELOCITY = RECORD.index("body_velocity"), RECORD.index("stroke_velocity")


def _measure_roll(signals: list[dict], sample: np.ndarray, vehicle: FullCarParameters) -> None:
    """Each corner's roll skyhook signals from the drive's last sample: the body velocity due
    to roll alone, ``y_i phi'``, and the stroke velocity [m/s]."""
    # the front corners' body velocities differ by t_f phi' (heave and pitch are common to both)
    roll_rate = (sample[0, _BODY_VELOCITY] - sample[1, _BODY_VELOCITY]) / vehicle.geometry.front_track
    for signal, corner, values in zip(signals, CORNERS, sample):
        signal["body_velocity"] = vehicle.corner_position(corner)[1] * roll_rate
        signal["stroke_velocity"] = float(values[_STROKE_VELOCITY])


def _load_transfer(run: FullCarResult) -> tuple[np.ndarray, np.ndarray]:
    """Front and rear ``(F_right - F_left) / 2`` of the tyre loads [N] (fl, fr, rl, rr rows)."""
    f = run.tyre_force
    return (f[1] - f[0]) / 2, (f[3] - f[2]) / 2


# ---- figures of a run ------------------------------------------------------------------


def step_figures(run: FullCarResult, lateral_g: float, input_end: float, theory: RollTheory) -> dict:
    """Steady roll, gradient, load transfer, overshoot, settling and peaks of a step or ramp run.

    Parameters
    ----------
    run : FullCarResult
    lateral_g : float
        The steady lateral acceleration [g].
    input_end : float
        When the input reached its level [s]: the settling time counts from here.
    theory : RollTheory
        For the formula columns (the gradient, and the load transfer at the measured roll).
    """
    dt = run.dt
    steady = run.time >= run.time[-1] + dt - STEADY_WINDOW
    roll = float(run.roll[steady].mean())
    front, rear = _load_transfer(run)
    transfer = float(front[steady].mean()), float(rear[steady].mean())
    expected = theory.load_transfer(roll)
    static = run.static_tyre_force
    error = run.roll - roll
    # the limit is 5 % of the step, whatever the overshoot (settling_time takes a fraction of the peak)
    settle = settling_time(error, dt, after=input_end, fraction=SETTLE_FRACTION * abs(roll) / np.abs(error).max())
    return {
        "steady_roll_deg": math.degrees(roll),
        "roll_gradient_deg_g": math.degrees(roll) / lateral_g,
        "gradient_vs_formula_pct": 100.0 * (roll / (theory.gradient * lateral_g * GRAVITY) - 1.0),
        "load_transfer_front_N": transfer[0], "load_transfer_rear_N": transfer[1],
        # the left-right difference over the axle's static load: 1 lifts the inside wheel
        "load_transfer_ratio_front": transfer[0] / float(static[0]),
        "load_transfer_ratio_rear": transfer[1] / float(static[2]),
        "load_transfer_front_vs_formula_pct": 100.0 * (transfer[0] / expected[0] - 1.0),
        "load_transfer_rear_vs_formula_pct": 100.0 * (transfer[1] / expected[1] - 1.0),
        "overshoot_pct": 100.0 * (float(run.roll.max()) / roll - 1.0),
        "settling_time_s": settle,
        "peak_roll_deg": math.degrees(float(run.roll.max())),
        "peak_roll_rate_deg_s": math.degrees(float(np.abs(run.roll_rate).max())),
        "peak_load_transfer_front_N": float(front.max()), "peak_load_transfer_rear_N": float(rear.max()),
        "min_tyre_load_N": float(run.tyre_force.min()),
        "settled": bool(math.isfinite(settle)),
    }


def sine_dwell(car: FullCar, controller: Controller, frequency: float, lateral_g: float,
               settle: float = DEFAULT_SWEEP_SETTLE, period: float = CONTROL_PERIOD) -> dict:
    """One sweep frequency: ``a_y = lateral_g g sin(2 pi f t)`` from rest, ``settle`` [s],
    then whole cycles (at least :data:`SWEEP_MEASURE` s).

    Their fundamentals give the roll angle per g [deg/g] and its phase [deg] (negative:
    lagging) and each axle's load transfer per g [N/g], each against the held input's own
    fundamental (so the hold's half-period delay is in the input, not in the car's
    response); with the least tyre load over the measured cycles [N].
    """
    cycles = max(1, math.ceil(SWEEP_MEASURE * frequency))
    duration = settle + cycles / frequency
    amplitude, w = lateral_g * GRAVITY, 2 * math.pi * frequency
    run, held = drive_lateral(car, lambda t: amplitude * math.sin(w * t), duration, controller, period)
    window = slice(run.time.size - int(round(cycles / frequency / run.dt)), None)
    t = run.time[window]
    a_y = fundamental(t, held[window], frequency) / GRAVITY  # [g]
    roll = fundamental(t, run.roll[window], frequency) / a_y
    front, rear = (fundamental(t, x[window], frequency) / a_y for x in _load_transfer(run))
    return {"frequency_Hz": frequency, "roll_gain_deg_g": math.degrees(abs(roll)),
            "roll_phase_deg": math.degrees(np.angle(roll)), "load_transfer_front_N_per_g": abs(front),
            "load_transfer_rear_N_per_g": abs(rear),
            # 0: an inside wheel lifted, where the car is no longer the linear one of the formula
            "min_tyre_load_N": float(run.tyre_force[:, window].min())}


def _sweep_figures(points: list[dict]) -> dict:
    peak = max(points, key=lambda p: p["roll_gain_deg_g"])
    return {"low_frequency_Hz": points[0]["frequency_Hz"], "low_frequency_gain_deg_g": points[0]["roll_gain_deg_g"],
            "peak_gain_frequency_Hz": peak["frequency_Hz"], "peak_gain_deg_g": peak["roll_gain_deg_g"],
            "high_frequency_Hz": points[-1]["frequency_Hz"],
            "high_frequency_gain_deg_g": points[-1]["roll_gain_deg_g"],
            "min_tyre_load_N": min(p["min_tyre_load_N"] for p in points)}


# ---- the study ---------------------------------------------------------------------------


@dataclass
class RollCase:
    """One damper case: its figures, and for a step or ramp its run (SI units).

    Attributes
    ----------
    name : str
        ``passive u=<command>`` or the controller's name.
    command : float or None
        The fixed valve command; None for a controller.
    input_kind : str
        ``step``, ``ramp`` or ``sweep``.
    lateral_g : float
        [g].
    figures : dict
    sweep : list of dict
        Per frequency (sweep only): :func:`sine_dwell`'s rows.
    run : FullCarResult, optional
        The step or ramp run.
    lateral_acceleration : ndarray, optional
        Held over each physics step of ``run`` [m/s^2].
    """

    name: str
    command: float | None
    input_kind: str
    lateral_g: float
    figures: dict
    sweep: list = field(default_factory=list, repr=False)
    run: FullCarResult | None = field(default=None, repr=False)
    lateral_acceleration: np.ndarray | None = field(default=None, repr=False)

    def row(self) -> dict:
        """The case's row of results.csv and summary.json; a settling time that never came
        within the run (``inf``) is None ("did not settle")."""
        row = {"case": self.name, "command": self.command, **self.figures}
        if not math.isfinite(row.get("settling_time_s", 0.0)):
            row["settling_time_s"] = None
        return row


@dataclass
class RollResult:
    """The study's cases, the theory they are checked against and the controller against
    every passive command."""

    settings: dict
    theory: dict
    cases: list[RollCase]
    comparison: dict
    formula: RollTheory = field(repr=False, default=None)


STEP_METRICS = ("overshoot_pct", "settling_time_s", "peak_roll_deg", "peak_roll_rate_deg_s")
SWEEP_METRICS = ("peak_gain_deg_g",)
"""The figures a controller is compared on, each lower-is-better."""


def compare_with_passive(cases: Sequence[RollCase], metrics: Sequence[str]) -> dict:
    """Each controller case against every fixed-command case, figure by figure (lower is
    better): its value, every passive value, the best passive one and how many it beats."""
    passive = [c for c in cases if c.command is not None]
    out = {}
    for law in (c for c in cases if c.command is None):
        figures = {}
        for metric in metrics:
            mine = law.figures[metric]
            others = {p.name: p.figures[metric] for p in passive}
            best = min(others, key=others.get) if others else None
            figures[metric] = {"controller": mine, "passive": others, "best_passive": best,
                               "best_passive_value": others.get(best),
                               "passive_beaten": sum(mine < v for v in others.values()), "passive_cases": len(others)}
        out[law.name] = figures
    return out


def _check(name: str, value, low: float, high: float, unit: str, why: str) -> float:
    value = finite_positive(name, value, unit)
    if not low < value <= high:
        raise ValueError(f"{name} = {value!r} {unit} must be > {low:g} and at most {high:g} {unit} ({why})")
    return value


def _check_settings(kind, lateral_g, duration, ramp_time, frequencies, commands) -> None:
    if kind not in INPUTS:
        raise ValueError(f"input {kind!r}: unknown (valid: {', '.join(INPUTS)})")
    _check("lateral_g", lateral_g, 0.0, MAX_LATERAL_G, "g", "tyres grip to about 1.2 g; beyond it a car slides")
    finite_positive("duration", duration, "s")
    if kind == "ramp":
        finite_positive("ramp_time", ramp_time, "s")
    if kind != "sweep":
        need = REST + (ramp_time if kind == "ramp" else 0.0) + STEADY_WINDOW
        if duration <= need:
            raise ValueError(f"duration = {duration!r} s must be longer than {need:g} s (the {REST:g} s at rest, "
                             f"the input and the {STEADY_WINDOW:g} s whose mean is the steady state)")
    else:
        if len(frequencies) < 1:
            raise ValueError("a sweep needs at least one frequency")
        for f in frequencies:
            _check("frequency", f, 0.0, MAX_SWEEP_FREQUENCY, "Hz", "above it the wheels hop")
            if f < MIN_SWEEP_FREQUENCY:
                raise ValueError(f"frequency = {f!r} Hz must be at least {MIN_SWEEP_FREQUENCY:g} Hz (slower is "
                                 "steady cornering: see the step's steady state)")
        if list(frequencies) != sorted(set(frequencies)):
            raise ValueError(f"frequencies {list(frequencies)!r} Hz must increase")
    for u in commands:
        if isinstance(u, bool) or not (isinstance(u, (int, float)) and 0.0 <= u <= 1.0):
            raise ValueError(f"command {u!r} must be in [0, 1]")


def run_roll(
    vehicle: FullCarParameters | None = None,
    damper_params: DamperParameters | None = None,
    *,
    fidelity: str = "dynamic",
    input_kind: str = "step",
    lateral_g: float = 0.4,
    duration: float | None = None,
    ramp_time: float = 1.0,
    frequencies: Sequence[float] = (),
    commands: Sequence[float] = DEFAULT_COMMANDS,
    controller: bool = True,
    period: float = CONTROL_PERIOD,
    on_case: Callable[[RollCase], None] | None = None,
) -> RollResult:
    """Roll under a step, ramp or sine-sweep lateral acceleration, per damper case.

    Parameters
    ----------
    vehicle : FullCarParameters, optional
        Default the ``passenger_car`` full-car preset.
    damper_params : DamperParameters, optional
        The damper at every corner; default the semi-active damper
        (:func:`qcar.envs.semi_active.default_damper_params`), whose commands the cases span.
    fidelity : {"dynamic", "quasi-static", "linear"}
    input_kind : {"step", "ramp", "sweep"}
    lateral_g : float
        Steady level or sine amplitude [g], in (0, :data:`MAX_LATERAL_G`].
    duration : float, optional
        A step or ramp run [s] (default :data:`DEFAULT_DURATION`); for a sweep the time each
        frequency settles before its measured cycles (default :data:`DEFAULT_SWEEP_SETTLE`).
    ramp_time : float
        Rise time of the ramp [s].
    frequencies : sequence of float
        Sweep frequencies [Hz], increasing, at most :data:`MAX_SWEEP_FREQUENCY`.
    commands : sequence of float
        Fixed valve commands of the passive cases, each in [0, 1].
    controller : bool
        Add the roll skyhook (:func:`roll_skyhook`).
    period : float
        Hold of the force and the commands [s].
    on_case : callable, optional
        Called with each finished :class:`RollCase`.

    Raises
    ------
    ValueError
        A setting out of range (named with its value), or a run that leaves the model.
    """
    if duration is None:
        duration = DEFAULT_SWEEP_SETTLE if input_kind == "sweep" else DEFAULT_DURATION
    _check_settings(input_kind, lateral_g, duration, ramp_time, frequencies, commands)
    finite_positive("period", period, "s")
    if damper_params is None and fidelity != "linear":
        damper_params = default_damper_params()
    car = make_full_car(vehicle, damper_params, fidelity)
    gas = gas_spring_rate(car.dampers[0])
    theory, textbook = roll_theory(car.vehicle, gas), roll_theory(car.vehicle)
    laws: list[Controller] = [Passive(float(u)) for u in commands]
    if controller:
        laws.append(roll_skyhook(car))
    cases = []
    for law in laws:
        case = _run_case(car, law, input_kind, lateral_g, duration, ramp_time, frequencies, period, theory)
        cases.append(case)
        if on_case is not None:
            on_case(case)
    settings = {"input": input_kind, "lateral_g": lateral_g, "duration_s": duration, "ramp_time_s": ramp_time,
                "frequencies_Hz": list(frequencies), "commands": list(commands), "controller": controller,
                "fidelity": fidelity, "vehicle": car.vehicle.name, "hold_period_s": period,
                "damper": getattr(damper_params, "name", None) if fidelity != "linear" else "linear"}
    summary = {"formula": textbook.summary(lateral_g), "formula_with_gas_spring": theory.summary(lateral_g)}
    metrics = SWEEP_METRICS if input_kind == "sweep" else STEP_METRICS
    return RollResult(settings, summary, cases, compare_with_passive(cases, metrics), theory)


def _run_case(car, law, kind, lateral_g, duration, ramp_time, frequencies, period, theory) -> RollCase:
    command = law.fixed if isinstance(law, Passive) else None
    if kind == "sweep":
        points = [{"case": law.name, "command": command, **sine_dwell(car, law, f, lateral_g, duration, period)}
                  for f in frequencies]
        return RollCase(law.name, command, kind, lateral_g, _sweep_figures(points), sweep=points)
    profile = lateral_profile(kind, lateral_g, car.timestep, ramp_time)
    run, held = drive_lateral(car, profile, duration, law, period)
    end = REST + (ramp_time if kind == "ramp" else 0.0)
    return RollCase(law.name, command, kind, lateral_g, step_figures(run, lateral_g, end, theory), run=run,
                    lateral_acceleration=held)


# ---- figures and files -------------------------------------------------------------------


def _style(case: RollCase) -> dict:
    if case.command is None:
        return {"color": "k", "lw": 1.4, "ls": "--"}
    import matplotlib.pyplot as plt

    return {"color": plt.get_cmap("viridis")(0.9 * case.command), "lw": 1.0}


def plot_roll(cases: Sequence[RollCase], theory: RollTheory, axes=None):
    """Roll angle and roll rate against time, per damper case, with the formula's steady roll."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for c in cases:
        axes[0].plot(c.run.time, np.degrees(c.run.roll), label=c.name, **_style(c))
        axes[1].plot(c.run.time, np.degrees(c.run.roll_rate), **_style(c))
    if cases:
        steady = math.degrees(theory.gradient * cases[0].lateral_g * GRAVITY)
        axes[0].axhline(steady, color="0.5", lw=0.8, ls=":", label=f"formula {steady:.4g} deg")
    axes[0].set_ylabel("roll angle [deg]")
    axes[1].set_ylabel("roll rate [deg/s]")
    axes[1].set_xlabel("time [s]")
    axes[0].legend(fontsize=7, ncol=2)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return axes


def plot_load_transfer(cases: Sequence[RollCase], theory: RollTheory, axes=None):
    """Each axle's load transfer ``(F_right - F_left) / 2`` against time, per damper case."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for c in cases:
        for ax, transfer in zip(axes, _load_transfer(c.run)):
            ax.plot(c.run.time, transfer, label=c.name, **_style(c))
    if cases:
        expected = theory.load_transfer(theory.gradient * cases[0].lateral_g * GRAVITY)
        for ax, value in zip(axes, expected):
            ax.axhline(value, color="0.5", lw=0.8, ls=":", label=f"formula {value:.4g} N")
    for ax, axle in zip(axes, ("front", "rear")):
        ax.set_ylabel(f"{axle} load transfer [N]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
    axes[1].set_xlabel("time [s]")
    return axes


def plot_sweep(cases: Sequence[RollCase], theory: RollTheory, axes=None):
    """Roll angle per g, its phase and each axle's load transfer per g against frequency."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    for c in cases:
        f = [p["frequency_Hz"] for p in c.sweep]
        axes[0].plot(f, [p["roll_gain_deg_g"] for p in c.sweep], marker="o", ms=3, label=c.name, **_style(c))
        axes[1].plot(f, [p["roll_phase_deg"] for p in c.sweep], marker="o", ms=3, **_style(c))
        axes[2].plot(f, [p["load_transfer_front_N_per_g"] for p in c.sweep], marker="o", ms=3, **_style(c))
        axes[2].plot(f, [p["load_transfer_rear_N_per_g"] for p in c.sweep], marker="s", ms=3,
                     **{**_style(c), "ls": ":"})
    axes[0].axhline(theory.gradient_deg_per_g, color="0.5", lw=0.8, ls=":",
                    label=f"steady formula {theory.gradient_deg_per_g:.3g} deg/g")
    axes[0].set_ylabel("roll angle per g [deg/g]")
    axes[1].set_ylabel("roll phase [deg]")
    axes[2].set_ylabel("load transfer per g [N/g]\n(front o, rear s dotted)")
    axes[2].set_xlabel("frequency [Hz]")
    axes[0].legend(fontsize=7, ncol=2)
    for ax in axes:
        ax.set_xscale("log")
        ax.grid(True, which="both", alpha=0.3)
    return axes


STEP_COLUMNS = ["case", "command", "steady_roll_deg", "roll_gradient_deg_g", "gradient_vs_formula_pct",
                "load_transfer_front_N", "load_transfer_rear_N", "load_transfer_ratio_front",
                "load_transfer_ratio_rear", "load_transfer_front_vs_formula_pct", "load_transfer_rear_vs_formula_pct",
                "overshoot_pct", "settling_time_s", "peak_roll_deg", "peak_roll_rate_deg_s",
                "peak_load_transfer_front_N", "peak_load_transfer_rear_N", "min_tyre_load_N", "settled"]
SWEEP_COLUMNS = ["case", "command", "low_frequency_Hz", "low_frequency_gain_deg_g", "peak_gain_frequency_Hz",
                 "peak_gain_deg_g", "high_frequency_Hz", "high_frequency_gain_deg_g", "min_tyre_load_N"]
SWEEP_POINT_COLUMNS = ["case", "command", "frequency_Hz", "roll_gain_deg_g", "roll_phase_deg",
                       "load_transfer_front_N_per_g", "load_transfer_rear_N_per_g", "min_tyre_load_N"]
_OUTPUTS = ("roll.png", "load_transfer.png", "sweep.png", "sweep.csv")  # every input's, removed at the start


def write_roll_histories(case: RollCase, folder: Path) -> list[Path]:
    """A step or ramp case's time histories, a row per physics step (SI units), as the other
    full-car studies write them: each corner's quarter-car columns (``<case>_fl.csv`` ...,
    :func:`qcar.studies._output.write_history`) and the body's with the lateral load
    (``<case>_body.csv``), each through a temporary file."""
    run = case.run
    paths = [write_history(run.corner(corner), folder / history_name(case.name, corner)) for corner in CORNERS]
    front, rear = _load_transfer(run)
    columns = {"time_s": run.time, "lateral_acceleration_m_s2": case.lateral_acceleration, "heave_m": run.heave,
               "pitch_rad": run.pitch, "roll_rad": run.roll, "roll_rate_rad_s": run.roll_rate,
               "roll_acceleration_rad_s2": run.roll_acceleration, "load_transfer_front_N": front,
               "load_transfer_rear_N": rear}
    return paths + [write_columns(folder / history_name(case.name, "body"), columns)]


class RollWriter(StudyWriter):
    """``results.csv`` a row per finished damper case (and for a sweep ``sweep.csv`` a row per
    case and frequency); ``summary.json`` and the figures at the end: ``roll.png`` and
    ``load_transfer.png`` for a step or ramp, ``sweep.png`` for a sweep."""

    def __init__(self, out_dir: Path, input_kind: str = "step", histories: bool = False) -> None:
        self.sweep = input_kind == "sweep"
        super().__init__(out_dir, SWEEP_COLUMNS if self.sweep else STEP_COLUMNS, _OUTPUTS, histories)
        self._points = CsvAppender(self.out_dir / "sweep.csv", SWEEP_POINT_COLUMNS) if self.sweep else None

    def case(self, case: RollCase) -> None:
        self.add(case.row())
        if self._points is not None:
            self._points.rows([[p[c] for c in SWEEP_POINT_COLUMNS] for p in case.sweep])
        if self.histories is not None and case.run is not None:
            write_roll_histories(case, self.histories)

    def finish(self, result: RollResult | None, settings: dict, interrupted: bool = False,
               error: str | None = None) -> list[Path]:
        files = []
        if self._points is not None:
            self._points.close()
            files.append(self._points.path)
        summary = {"settings": settings, "cases": self.rows}
        figures = []
        if result is not None:
            summary.update(settings={**settings, **result.settings}, theory=result.theory,
                           comparison=result.comparison)
            cases, theory = result.cases, result.formula
            if self.sweep:
                summary["sweep"] = [p for c in cases for p in c.sweep]
                figures.append(("sweep.png", (3, 1), (9, 9), lambda axes: plot_sweep(cases, theory, axes)))
            else:
                figures += [("roll.png", (2, 1), (9, 6.5), lambda axes: plot_roll(cases, theory, axes)),
                            ("load_transfer.png", (2, 1), (9, 6.5),
                             lambda axes: plot_load_transfer(cases, theory, axes))]
        return files + super().finish(summary, figures, interrupted, error)
