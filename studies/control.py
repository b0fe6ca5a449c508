"""Controller comparison: the classic semi-active laws against the passive valve settings.

Every controller drives the same seeded ISO 8608 roads (classes x speeds) and a bump through
the semi-active gym environment, all controllers of a case as the cars of one native vector
env (:class:`envs.vector.QuarterCarSemiActiveVectorEnv`, bit for bit the single env), so a
learned policy is judged by exactly the same code (:func:`run_episodes`). Reported per case:
a_w, VDV, DLC, peak stroke, damper energy, and each figure's change against the best passive
setting of that case; the transmissibility of each controller (road to body, wheel and tyre
load, estimated from a long random-road run, H1 = P_xy / P_xx, which for a nonlinear
controller is its equivalent linear gain under that road); and checks of what the theory
says, with the numbers (:func:`theory_checks`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.signal import csd, welch

from damper import DamperParameters, preset, tabulate_force_map
from envs import ISO8608_CLASSES, EVENTS, default_event, event_road
from envs.controllers import SHADD, Controller, Passive, classic_controllers
from envs.metrics import event_metrics, ride_summary
from envs.semi_active import QuarterCarSemiActiveEnv
from envs.vector import QuarterCarSemiActiveVectorEnv
from envs.simulator import RunResult
from envs.vehicle import VehicleParameters, vehicle_preset

from ._output import CsvAppender, StudyWriter

__all__ = ["ControlCase", "ControlResult", "default_cases", "make_env", "make_vector_env", "run_control",
           "run_episode", "run_episodes", "theory_checks"]

_SKIP = 2.0  # s left out of the random-road figures: the car leaving its static state
_LEAD = 5.0  # m of flat road before the bump
_AFTER = 3.0  # s after the bump
PASSIVE_SWEEP = (1.0, 0.75, 0.5, 0.25, 0.0)  # valve commands of the passive family (soft ... hard)
OBSERVE = ("body_velocity", "wheel_velocity")  # what the classic laws need beyond the default sensors
METRICS = ("a_w_m_s2", "vdv_m_s1_75", "dlc", "peak_stroke_m", "damper_energy_J")


@dataclass(frozen=True)
class ControlCase:
    """One road: an ISO 8608 class at a speed (``event`` None) or a bump on a flat road.

    Attributes
    ----------
    name : str
    speed : float
        [m/s].
    duration : float
        [s].
    seed : int
        Seed of the episode (road draw); the same for every controller.
    road_class : str, optional
    event : str, optional
        Event kind (default height and length, :data:`envs.roads.EVENTS`).
    """

    name: str
    speed: float
    duration: float
    seed: int
    road_class: str | None = None
    event: str | None = None


def default_cases(classes: Sequence[str] = ("B", "C", "D"), speeds_kmh: Sequence[float] = (50.0, 90.0),
                  duration: float = 20.0, seed: int = 0, bump: str | None = "half_sine",
                  bump_speed_kmh: float = 40.0) -> list[ControlCase]:
    """Every class at every speed (a seed per class), and a bump. Within a case every
    controller drives the same road; a class's road differs from speed to speed (its length
    follows the speed, and the synthesis with it)."""
    for c in classes:
        if str(c).upper() not in ISO8608_CLASSES:
            raise ValueError(f"road class {c!r}: unknown (valid: A-H)")
    for s in (*speeds_kmh, bump_speed_kmh):
        if not (isinstance(s, (int, float)) and math.isfinite(s) and s > 0.0):
            raise ValueError(f"speed {s!r} km/h must be finite and > 0")
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > _SKIP + 1.0):
        raise ValueError(f"duration = {duration!r} s must be finite and > {_SKIP + 1.0} s")
    cases = [ControlCase(f"class {str(c).upper()} {s:g} km/h", s / 3.6, float(duration), seed + i, str(c).upper())
             for i, c in enumerate(classes) for s in speeds_kmh]
    if bump is not None:
        if bump not in EVENTS:
            raise ValueError(f"bump {bump!r}: unknown event (valid: {', '.join(EVENTS)})")
        event = default_event(bump)
        speed = bump_speed_kmh / 3.6
        cases.append(ControlCase(f"{bump} {1e3 * event.height:g} mm {bump_speed_kmh:g} km/h", speed,
                                 (_LEAD + event.length) / speed + _AFTER, seed, None, bump))
    return cases


def _env_settings(case: ControlCase, vehicle: VehicleParameters | None, damper_params: DamperParameters | None,
                  fidelity: str, control_rate: float, observe: Sequence[str]) -> dict:
    """The env keywords of one case (its road fixed by the case's seed or event)."""
    road = None
    if case.event is not None:
        event = default_event(case.event)
        road = event_road([(_LEAD, event)], case.speed * case.duration + _LEAD + event.length + 10.0)
    physics_rate = 1.0 / (vehicle_preset() if vehicle is None else vehicle).simulation.timestep
    return {"vehicle": vehicle, "damper": fidelity, "damper_params": damper_params,
            "road_classes": case.road_class or "C", "speed_range": case.speed, "road": road,
            "episode_duration": case.duration, "control_rate": control_rate, "physics_rate": physics_rate,
            "observe": observe}


def make_env(case: ControlCase, vehicle: VehicleParameters | None = None,
             damper_params: DamperParameters | None = None, *, fidelity: str = "dynamic",
             control_rate: float = 100.0, observe: Sequence[str] = OBSERVE) -> QuarterCarSemiActiveEnv:
    """The environment of one case (its road fixed by the case's seed or event)."""
    return QuarterCarSemiActiveEnv(**_env_settings(case, vehicle, damper_params, fidelity, control_rate, observe))


def make_vector_env(case: ControlCase, count: int, vehicle: VehicleParameters | None = None,
                    damper_params: DamperParameters | None = None, *, fidelity: str = "dynamic",
                    control_rate: float = 100.0, observe: Sequence[str] = OBSERVE) -> QuarterCarSemiActiveVectorEnv:
    """``count`` cars of one case in the native vector env (each on the case's road)."""
    return QuarterCarSemiActiveVectorEnv(count, **_env_settings(case, vehicle, damper_params, fidelity, control_rate,
                                                                observe))


def run_episodes(venv: QuarterCarSemiActiveVectorEnv, acts: Sequence[Callable[[np.ndarray], np.ndarray]],
                 seed: int) -> list[RunResult]:
    """One episode per car, car ``i`` driven by policy ``acts[i]``, every car on the road of
    ``seed``; their physics-rate histories. The same physics as :func:`run_episode` per car
    (the vector env equals the single env bit for bit), in one batch.

    Raises ``ValueError`` if a car leaves its model.
    """
    if len(acts) != venv.num_envs:
        raise ValueError(f"{len(acts)} policies for {venv.num_envs} cars")
    obs, _ = venv.reset(seed=[seed] * venv.num_envs)
    actions = np.zeros((venv.num_envs, 1), dtype=np.float32)
    while True:
        for i, act in enumerate(acts):
            actions[i] = act(obs[i])
        obs, _, terminated, truncated, info = venv.step(actions)
        if terminated.any():
            i = int(np.flatnonzero(terminated)[0])
            raise ValueError(f"the car left its model: {info['left_model'][i]}")
        if truncated.all():
            return [venv.history(i) for i in range(venv.num_envs)]


def run_episode(env: QuarterCarSemiActiveEnv, act: Callable[[np.ndarray], np.ndarray], seed: int) -> RunResult:
    """One episode with the policy ``act`` (observation -> action); the physics-rate history.

    The one evaluation loop of the comparison, for the classic controllers and for learned
    policies alike. Raises ``ValueError`` if the car leaves its model.
    """
    obs, _ = env.reset(seed=seed)
    while True:
        obs, _, terminated, truncated, info = env.step(act(obs))
        if terminated:
            raise ValueError(f"the car left its model: {info.get('left_model', '')}")
        if truncated:
            return env.history()


def case_figures(run: RunResult, case: ControlCase, vehicle: VehicleParameters) -> dict:
    """The comparison's figures of one episode (SI)."""
    skip = _SKIP if case.event is None else 0.0
    f = ride_summary(run, vehicle, skip=skip)
    out = {key: f[key] for key in ("a_w_m_s2", "vdv_m_s1_75", "mtvv_m_s2", "dlc", "min_tyre_load_N",
                                   "lift_off_fraction", "bump_stop_contacts", "damper_energy_J")}
    out["peak_stroke_m"] = max(f["peak_compression_m"], f["peak_rebound_m"])
    out["peak_acceleration_m_s2"] = event_metrics(run.body_acceleration, run.dt)["peak_acceleration_m_s2"]
    out["mean_command"] = float(np.mean(run.command))
    return out


@dataclass
class Transmissibility:
    """Road-to-response gains of one controller from a random-road run (H1 estimates)."""

    controller: str
    frequency: np.ndarray  # [Hz]
    body: np.ndarray  # |z_b / z_r| [-]
    wheel: np.ndarray  # |z_w / z_r| [-]
    tyre_load: np.ndarray  # |dF_t / (k_t z_r)| [-]

    def peak(self, which: str, band: tuple[float, float]) -> float:
        """Largest gain of ``which`` in ``band`` [Hz]."""
        keep = (self.frequency >= band[0]) & (self.frequency <= band[1])
        return float(getattr(self, which)[keep].max())

    def mean(self, which: str, band: tuple[float, float]) -> float:
        """Mean gain of ``which`` over ``band`` [Hz]."""
        keep = (self.frequency >= band[0]) & (self.frequency <= band[1])
        return float(getattr(self, which)[keep].mean())


def transmissibility(run: RunResult, vehicle: VehicleParameters, name: str) -> Transmissibility:
    """H1 = P_xy / P_xx from road height to body, wheel and tyre load, 0.5-25 Hz (Welch, 4 s
    segments: 0.25 Hz resolution)."""
    keep = run.time >= _SKIP
    fs = 1.0 / run.dt
    nper = min(4096, int(keep.sum()) // 4)
    zr = run.road_height[keep] - run.road_height[keep].mean()
    f, pxx = welch(zr, fs=fs, nperseg=nper)

    def gain(y: np.ndarray) -> np.ndarray:
        return np.abs(csd(zr, y - y.mean(), fs=fs, nperseg=nper)[1] / pxx)

    band = (f >= 0.5) & (f <= 25.0)
    return Transmissibility(name, f[band], gain(run.body_position[keep])[band], gain(run.wheel_position[keep])[band],
                            gain(run.tyre_force[keep])[band] / vehicle.tyre.rate)


@dataclass
class ControlResult:
    """All rows, the changes against the best passive setting, the transmissibilities and checks."""

    rows: list[dict]
    improvements: list[dict]
    means: list[dict]
    transmissibility: list[Transmissibility] = field(repr=False)
    checks: list[dict]
    crossover_hz: float
    settings: dict


def _frontier_change(passive: list[dict], row: dict) -> float:
    """DLC change against the passive family at the same a_w [%] (NaN outside its a_w range).

    The passive settings trace a comfort-road holding line; a controller below it gives
    better road holding for the same comfort than any valve setting would.
    """
    line = sorted((p["a_w_m_s2"], p["dlc"]) for p in passive)
    aw = [p[0] for p in line]
    if len(line) < 2 or not aw[0] <= row["a_w_m_s2"] <= aw[-1]:
        return float("nan")
    dlc = float(np.interp(row["a_w_m_s2"], aw, [p[1] for p in line]))
    return 100.0 * (row["dlc"] - dlc) / dlc


def improvements(rows: list[dict]) -> list[dict]:
    """Each controller's change of every figure against the best passive setting of its case [%].

    Negative is better for every figure but the damper energy (reported, not judged). The
    best passive is chosen per figure (the softest valve is best for comfort, the hardest
    often for road holding: no single passive setting is best at all).
    """
    out = []
    for case in dict.fromkeys(r["case"] for r in rows):
        mine = [r for r in rows if r["case"] == case]
        passive = [r for r in mine if r["controller"].startswith("passive")]
        if not passive:  # nothing to compare with
            continue
        best = {m: min(passive, key=lambda r: r[m]) for m in METRICS}
        for r in mine:
            if r["controller"].startswith("passive"):
                continue
            row = {"case": case, "controller": r["controller"]}
            for m in METRICS:
                ref = best[m][m]
                row[f"{m}_change_pct"] = 100.0 * (r[m] - ref) / ref if ref else float("nan")
                row[f"{m}_best_passive"] = best[m]["controller"]
            row["dlc_at_equal_comfort_change_pct"] = _frontier_change(passive, r)
            out.append(row)
    return out


def mean_over_roads(rows: list[dict], changes: list[dict]) -> list[dict]:
    """Per controller, the means over the random-road cases of a_w, DLC, peak stroke and of
    the changes against the best passive setting [%] (NaN-free means of what exists)."""
    out = []
    for name in dict.fromkeys(r["controller"] for r in rows):
        mine = [r for r in rows if r["controller"] == name and r["event"] == ""]
        if not mine:
            continue
        row = {"controller": name, "a_w_m_s2": float(np.mean([r["a_w_m_s2"] for r in mine])),
               "dlc": float(np.mean([r["dlc"] for r in mine])),
               "peak_stroke_m": float(np.mean([r["peak_stroke_m"] for r in mine]))}
        cases = {r["case"] for r in mine}
        ch = [c for c in changes if c["controller"] == name and c["case"] in cases]
        for key in ("a_w_m_s2_change_pct", "dlc_change_pct", "peak_stroke_m_change_pct",
                    "dlc_at_equal_comfort_change_pct"):
            values = [c[key] for c in ch if math.isfinite(c[key])]
            row[key] = float(np.mean(values)) if values else float("nan")
        row["cases_at_equal_comfort"] = sum(math.isfinite(c["dlc_at_equal_comfort_change_pct"]) for c in ch)
        out.append(row)
    return out


def theory_checks(tr: dict[str, Transmissibility], rows: list[dict], vehicle: VehicleParameters) -> list[dict]:
    """What the theory says, held against the results (each with its numbers and a verdict).

    * skyhook lowers the body-resonance peak (|z_b/z_r| around f_body) below the passive
      settings that ride as well (medium) or better (soft);
    * groundhook lowers the wheel-hop peak (|dF_t / k_t z_r| around f_wheel) below passive
      soft and medium;
    * ADD lowers the body gain above the body resonance (the 2-8 Hz band where Wk weighs
      most) below passive medium and hard;
    * SH-ADD's a_w is the lowest of the two-state laws (skyhook, groundhook, ADD, SH-ADD;
      mean over the random roads), which is Savaresi and Spelta's comparison; the
      continuously variable laws are listed beside it.
    """
    fb, fw = vehicle.body_frequency, vehicle.wheel_hop_frequency
    body_band, wheel_band, above = (0.5 * fb, 2.0 * fb), (0.7 * fw, 1.4 * fw), (2.0, 8.0)
    checks = []

    def compare(claim: str, law: str, others: Sequence[str], value: Callable[[Transmissibility], float], unit: str):
        if law not in tr:
            return
        mine = value(tr[law])
        refs = {o: value(tr[o]) for o in others if o in tr}
        checks.append({"claim": claim, "controller": law, "value": mine, "unit": unit, "references": refs,
                       "holds": all(mine < v for v in refs.values())})

    compare(f"skyhook lowers the body-resonance peak ({body_band[0]:.2f}-{body_band[1]:.2f} Hz)", "skyhook continuous",
            ["passive soft", "passive medium"], lambda t: t.peak("body", body_band), "|z_b/z_r|")
    compare("on-off skyhook lowers the body-resonance peak", "skyhook", ["passive soft", "passive medium"],
            lambda t: t.peak("body", body_band), "|z_b/z_r|")
    compare(f"groundhook lowers the wheel-hop peak ({wheel_band[0]:.1f}-{wheel_band[1]:.1f} Hz)", "groundhook",
            ["passive soft", "passive medium"], lambda t: t.peak("tyre_load", wheel_band), "|dF_t/(k_t z_r)|")
    compare("ADD lowers the body gain above body resonance (2-8 Hz mean)", "ADD", ["passive medium", "passive hard"],
            lambda t: t.mean("body", above), "|z_b/z_r|")
    random = [r for r in rows if r["event"] == ""]
    laws = [c for c in dict.fromkeys(r["controller"] for r in random) if not c.startswith("passive")]
    two_state = [c for c in ("skyhook", "groundhook", "ADD") if c in laws]
    if "SH-ADD" in laws and two_state:
        mean_aw = {c: float(np.mean([r["a_w_m_s2"] for r in random if r["controller"] == c])) for c in laws}
        checks.append({"claim": "SH-ADD comes closest to the best comfort of the classic two-state laws (mean a_w; "
                                "Savaresi and Spelta compare two-state laws: skyhook, groundhook, ADD)",
                       "controller": "SH-ADD", "value": mean_aw["SH-ADD"], "unit": "m/s^2", "references": mean_aw,
                       "holds": all(mean_aw["SH-ADD"] < mean_aw[c] for c in two_state)})
    return checks


COLUMNS = ["case", "controller", "road_class", "speed_km_h", "event", "a_w_m_s2", "vdv_m_s1_75", "mtvv_m_s2",
           "dlc", "min_tyre_load_N", "lift_off_fraction", "peak_stroke_m", "bump_stop_contacts",
           "damper_energy_J", "peak_acceleration_m_s2", "mean_command"]


def run_control(
    vehicle: VehicleParameters | None = None,
    damper_params: DamperParameters | None = None,
    *,
    fidelity: str = "dynamic",
    cases: Sequence[ControlCase] | None = None,
    controllers: Sequence[Controller] | None = None,
    control_rate: float = 100.0,
    transmissibility_duration: float = 60.0,
    tune_crossover: bool = True,
    seed: int = 0,
    on_row: Callable[[dict], None] | None = None,
    on_transmissibility: Callable[[Transmissibility], None] | None = None,
) -> ControlResult:
    """Run the comparison.

    Parameters
    ----------
    vehicle, damper_params : optional
        Default presets.
    fidelity : {"dynamic", "quasi-static"}
    cases : sequence of ControlCase, optional
        Default :func:`default_cases`.
    controllers : sequence of Controller, optional
        Default: the passive family (valve commands 1, 0.75, 0.5, 0.25, 0) and
        :func:`envs.controllers.classic_controllers` (SH-ADD with its crossover tuned).
    control_rate : float
        [Hz].
    transmissibility_duration : float
        Length of the class C, 72 km/h run the transmissibilities come from [s] (0: none).
    tune_crossover : bool
        Choose SH-ADD's crossover from 0.5-6 Hz by a_w on a class C road of another seed
        (Savaresi and Spelta tune it per car).
    seed : int
        Seed of the transmissibility and tuning roads.
    """
    if not (transmissibility_duration == 0.0 or transmissibility_duration >= _SKIP + 8.0):
        raise ValueError(f"transmissibility duration = {transmissibility_duration!r} s: give 0 (none) or at least "
                         f"{_SKIP + 8.0:g} s (two 4 s analysis segments after the {_SKIP:g} s start)")
    if fidelity not in ("dynamic", "quasi-static"):
        raise ValueError(f"fidelity {fidelity!r}: the comparison needs a hydraulic damper with its semi-active "
                         "valve (dynamic or quasi-static)")
    vehicle = vehicle_preset() if vehicle is None else vehicle
    params = preset() if damper_params is None else damper_params
    cases = default_cases() if cases is None else list(cases)
    force_map = tabulate_force_map(params)
    crossover_hz = math.sqrt(vehicle.body_frequency * vehicle.wheel_hop_frequency)
    tuned = False
    if controllers is None:
        laws = [c for c in classic_controllers(vehicle, force_map) if not isinstance(c, Passive)]
        if tune_crossover:
            tuning = ControlCase("tuning", 20.0, 20.0, seed + 1000, "C")
            grid = (0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0)
            venv = make_vector_env(tuning, len(grid), vehicle, params, fidelity=fidelity, control_rate=control_rate)
            runs = run_episodes(venv, [SHADD(force_map, 2.0 * math.pi * f).policy(venv.observation_names)
                                       for f in grid], tuning.seed)
            scores = {f: ride_summary(run, vehicle, skip=_SKIP)["a_w_m_s2"] for f, run in zip(grid, runs)}
            crossover_hz = min(scores, key=scores.get)
            tuned = True
            laws = [SHADD(force_map, 2.0 * math.pi * crossover_hz) if isinstance(c, SHADD) else c for c in laws]
        names = {1.0: "passive soft", 0.5: "passive medium", 0.0: "passive hard"}
        controllers = [Passive(u, names.get(u)) for u in PASSIVE_SWEEP] + laws
    if not controllers:
        raise ValueError("give at least one controller")
    def drive(case: ControlCase) -> tuple[list[RunResult], VehicleParameters]:
        """Every controller on the case's road, one car each, in one batch."""
        venv = make_vector_env(case, len(controllers), vehicle, params, fidelity=fidelity, control_rate=control_rate)
        for controller in controllers:
            controller.reset()
        runs = run_episodes(venv, [c.policy(venv.observation_names) for c in controllers], case.seed)
        return runs, venv.template.vehicle

    rows = []
    for case in cases:
        runs, case_vehicle = drive(case)
        for controller, run in zip(controllers, runs):
            row = {"case": case.name, "controller": controller.name, "road_class": case.road_class or "",
                   "speed_km_h": round(3.6 * case.speed, 6), "event": case.event or "",
                   **case_figures(run, case, case_vehicle)}
            rows.append(row)
            if on_row is not None:
                on_row(row)
    trans = {}
    if transmissibility_duration > 0.0:
        case = ControlCase("transmissibility", 20.0, float(transmissibility_duration), seed, "C")
        runs, case_vehicle = drive(case)
        for controller, run in zip(controllers, runs):
            trans[controller.name] = transmissibility(run, case_vehicle, controller.name)
            if on_transmissibility is not None:
                on_transmissibility(trans[controller.name])
    settings = {"vehicle": vehicle.name, "damper": params.name, "fidelity": fidelity, "control_rate_Hz": control_rate,
                "cases": [c.__dict__ for c in cases], "controllers": [c.name for c in controllers],
                "transmissibility_duration_s": transmissibility_duration, "seed": seed,
                "sh_add_crossover_Hz": crossover_hz, "crossover_tuned": tuned}
    changes = improvements(rows)
    return ControlResult(rows=rows, improvements=changes, means=mean_over_roads(rows, changes),
                         transmissibility=list(trans.values()),
                         checks=theory_checks(trans, rows, vehicle), crossover_hz=crossover_hz, settings=settings)


# ---- figures and files ---------------------------------------------------------------------


def plot_tradeoff(rows: list[dict], axes) -> None:
    """a_w against DLC per case: the passive family as a line, each law a labelled point."""
    cases = list(dict.fromkeys(r["case"] for r in rows))
    axes = np.atleast_1d(axes).ravel()
    for ax, case in zip(axes, cases):
        mine = [r for r in rows if r["case"] == case]
        passive = [r for r in mine if r["controller"].startswith("passive")]
        ax.plot([r["dlc"] for r in passive], [r["a_w_m_s2"] for r in passive], "k.-", lw=1, label="passive family")
        for r in passive:
            if not r["controller"].startswith("passive u="):
                ax.annotate(r["controller"].replace("passive ", ""), (r["dlc"], r["a_w_m_s2"]), fontsize=6)
        for k, r in enumerate(x for x in mine if not x["controller"].startswith("passive")):
            ax.plot(r["dlc"], r["a_w_m_s2"], "o", color=f"C{k}", label=r["controller"])
        ax.set_title(case, fontsize=8)
        ax.set_xlabel("DLC [-]", fontsize=8)
        ax.set_ylabel("a$_w$ [m/s$^2$]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    for ax in axes[len(cases):]:
        ax.axis("off")
    axes[0].legend(fontsize=6)


def plot_transmissibility(trans: list[Transmissibility], axes) -> None:
    """Road to body, wheel and tyre load, each controller; passive settings dashed."""
    titles = ("body |z$_b$/z$_r$|", "wheel |z$_w$/z$_r$|", "tyre load |$\\Delta$F$_t$/(k$_t$ z$_r$)|")
    k = 0
    for t in trans:
        passive = t.controller.startswith("passive")
        if passive and t.controller.startswith("passive u="):
            continue
        style = {"ls": "--", "lw": 1.0, "color": "0.5" if "medium" in t.controller else
                 ("0.2" if "hard" in t.controller else "0.75")} if passive else {"lw": 1.2, "color": f"C{k}"}
        k += 0 if passive else 1
        for ax, y in zip(axes, (t.body, t.wheel, t.tyre_load)):
            ax.loglog(t.frequency, y, label=t.controller, **style)
    for ax, title in zip(axes, titles):
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("frequency [Hz]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=6)


class ControlWriter(StudyWriter):
    """``results.csv`` a row per finished (case, controller); ``transmissibility.csv`` per
    finished controller; ``improvements.csv``, ``summary.json``, ``tradeoff.png`` and
    ``transmissibility.png`` at the end."""

    def __init__(self, out_dir: Path) -> None:
        super().__init__(out_dir, COLUMNS, ("tradeoff.png", "transmissibility.png", "improvements.csv",
                                            "transmissibility.csv"))
        self._trans = CsvAppender(self.out_dir / "transmissibility.csv",
                                  ["controller", "frequency_Hz", "body_gain", "wheel_gain", "tyre_load_gain"])

    def transmissibility(self, t: Transmissibility) -> None:
        self._trans.rows([[t.controller, f, b, w, y] for f, b, w, y in
                          zip(t.frequency.tolist(), t.body.tolist(), t.wheel.tolist(), t.tyre_load.tolist())])

    def finish(self, result: ControlResult | None, settings: dict, interrupted: bool = False,
               error: str | None = None) -> list[Path]:
        self._trans.close()
        files = [self._trans.path]
        figures = []
        summary = {"settings": settings, "rows": self.rows}
        if result is not None:
            summary.update(settings=result.settings, mean_over_roads=result.means, improvements=result.improvements,
                           theory_checks=result.checks)
            if result.improvements:
                imp = CsvAppender(self.out_dir / "improvements.csv", list(result.improvements[0]))
                imp.rows([list(r.values()) for r in result.improvements])
                imp.close()
                files.append(imp.path)
            n = len({r["case"] for r in result.rows})
            cols = min(n, 4)
            nrows = max(1, math.ceil(n / cols))
            figures.append(("tradeoff.png", (nrows, cols), (3.4 * cols, 3.0 * nrows),
                            lambda axes: plot_tradeoff(result.rows, axes)))
            if result.transmissibility:
                figures.append(("transmissibility.png", (1, 3), (15, 4.2),
                                lambda axes: plot_transmissibility(result.transmissibility, axes)))
        return files + super().finish(summary, figures, interrupted, error)
