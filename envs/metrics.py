"""Ride metrics: ISO 2631-1 comfort, road holding, working space, damper and event figures, IRI.

One implementation for the studies and (later) the gym environment. SI units: accelerations
[m/s^2], forces [N], strokes [m], times [s].

References
----------
ISO 2631-1:1997, Mechanical vibration and shock - Evaluation of human exposure to whole-body
vibration - Part 1: General requirements (weightings Annex A / ISO 8041; metrics 6.1-6.3;
comfort Annex C). M. W. Sayers, "On the calculation of international roughness index from
longitudinal road profile", Transportation Research Record 1501, 1995 (golden car; ASTM E1926).
D. Cebon, Handbook of Vehicle-Road Interaction, Swets & Zeitlinger, 1999 (dynamic load
coefficient).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.linalg import expm

from qcar.parameter_files import finite_positive

__all__ = [
    "COMFORT_REACTIONS",
    "WEIGHTINGS",
    "WeightingFilter",
    "basic_method_valid",
    "comfort_figures",
    "comfort_reaction",
    "corner_figures",
    "crest_factor",
    "damper_work",
    "dynamic_load_coefficient",
    "event_metrics",
    "fundamental",
    "international_roughness_index",
    "lift_off",
    "ride_summary",
    "running_rms",
    "settling_time",
    "vdv",
    "weighted",
    "weighted_rms",
    "weighting_response",
    "working_space",
]


@dataclass(frozen=True)
class _Weighting:
    f1: float
    f2: float
    f3: float | None
    f4: float | None
    q4: float | None
    f5: float | None
    q5: float | None
    f6: float | None
    q6: float | None


WEIGHTINGS = {
    # ISO 2631-1 Table A.2 (analog band-limiting, a-v transition and upward step sections)
    "Wk": _Weighting(0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),  # vertical, seated
    "Wd": _Weighting(0.4, 100.0, 2.0, 2.0, 0.63, None, None, None, None),  # horizontal
    # ISO 2631-1 Table A.2, additional weightings (no upward step)
    "Wc": _Weighting(0.4, 100.0, 8.0, 8.0, 0.63, None, None, None, None),  # fore-aft, seat back
    "We": _Weighting(0.4, 100.0, 1.0, 1.0, 0.63, None, None, None, None),  # rotational, seat surface
}
"""Frequency weightings of ISO 2631-1 by name, with their section parameters [Hz].

Wk: vertical, seat surface; Wd: horizontal, seat surface; Wc: fore-aft, seat back; We:
rotational (roll, pitch, yaw), seat surface. We weights an angular acceleration [rad/s^2] and
gives a weighted angular acceleration [rad/s^2] (ISO 2631-1:1997, 6.4 and Table 4)."""


def weighting_response(frequency: np.ndarray | float, kind: str = "Wk") -> np.ndarray:
    """Complex frequency response of an ISO 2631-1 weighting from its analog definition.

    ``H = H_h H_l H_t H_s`` with ``p = j 2 pi f``, ``w_i = 2 pi f_i``:

    * high-pass ``H_h = 1 / (1 + sqrt2 w1/p + (w1/p)^2)``
    * low-pass ``H_l = 1 / (1 + sqrt2 p/w2 + (p/w2)^2)``
    * a-v transition ``H_t = (1 + p/w3) / (1 + p/(Q4 w4) + (p/w4)^2)``
    * upward step ``H_s = (1 + p/(Q5 w5) + (p/w5)^2) / (1 + p/(Q6 w6) + (p/w6)^2) (w5/w6)^2``
      (Wk only)

    Parameters
    ----------
    frequency : float or ndarray
        [Hz], >= 0 (at 0 the response is 0: the band limit removes the mean).
    kind : {"Wk", "Wd", "Wc", "We"}
    """
    if kind not in WEIGHTINGS:
        raise ValueError(f"weighting {kind!r}: unknown (valid: {', '.join(WEIGHTINGS)})")
    w = WEIGHTINGS[kind]
    f = np.asarray(frequency, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        p = 1j * 2 * np.pi * f
        w1, w2 = 2 * np.pi * w.f1, 2 * np.pi * w.f2
        h = 1.0 / (1.0 + math.sqrt(2.0) * w1 / p + (w1 / p) ** 2)
        h = h / (1.0 + math.sqrt(2.0) * p / w2 + (p / w2) ** 2)
        w3, w4 = 2 * np.pi * w.f3, 2 * np.pi * w.f4
        h = h * (1.0 + p / w3) / (1.0 + p / (w.q4 * w4) + (p / w4) ** 2)
        if w.f5 is not None:
            w5, w6 = 2 * np.pi * w.f5, 2 * np.pi * w.f6
            h = h * (1.0 + p / (w.q5 * w5) + (p / w5) ** 2) / (1.0 + p / (w.q6 * w6) + (p / w6) ** 2) * (w5 / w6) ** 2
    return np.where(f > 0.0, h, 0.0)


def _analog_zpk(kind: str) -> tuple[np.ndarray, np.ndarray, float]:
    """Zeros, poles [rad/s] and gain of :func:`weighting_response`'s analog definition."""
    w = WEIGHTINGS[kind]
    w1, w2, w3, w4 = (2 * np.pi * f for f in (w.f1, w.f2, w.f3, w.f4))

    def pair(omega: float, q: float) -> np.ndarray:  # roots of p^2 + p omega/q + omega^2
        return np.roots([1.0, omega / q, omega**2])

    zeros = [0.0, 0.0, -w3]  # high-pass (double zero at 0), a-v transition
    poles = [*pair(w1, 1 / math.sqrt(2.0)), *pair(w2, 1 / math.sqrt(2.0)), *pair(w4, w.q4)]
    gain = w2**2 * w4**2 / w3
    if w.f5 is not None:  # upward step: its (w5/w6)^2 cancels the two sections' normalisation
        w5, w6 = 2 * np.pi * w.f5, 2 * np.pi * w.f6
        zeros += list(pair(w5, w.q5))
        poles += list(pair(w6, w.q6))
    return np.array(zeros, dtype=complex), np.array(poles, dtype=complex), float(gain)


@njit(cache=True)
def _sos_in_place(sos: np.ndarray, state: np.ndarray, x: np.ndarray) -> float:
    """Cascaded biquads (transposed direct form II) over ``x`` in place; returns sum of y^2.

    Compiled: the env filters one control period (10 samples) per step, where a scipy call
    costs more than the ten physics steps themselves.
    """
    total = 0.0
    for n in range(x.size):
        y = x[n]
        for s in range(sos.shape[0]):
            b0, b1, b2, a1, a2 = sos[s, 0], sos[s, 1], sos[s, 2], sos[s, 4], sos[s, 5]
            out = b0 * y + state[s, 0]
            state[s, 0] = b1 * y - a1 * out + state[s, 1]
            state[s, 1] = b2 * y - a2 * out
            y = out
        x[n] = y
        total += y * y
    return total


class WeightingFilter:
    """Causal (real-time) ISO 2631-1 frequency weighting, for online use (the gym env's reward).

    The analog definition of :func:`weighting_response` discretised by the bilinear
    transform (as the digital instruments of ISO 8041 do), as second-order sections. Its
    response at frequency f equals the analog one at the warped frequency
    ``tan(pi f dt) / (pi dt)``: at 1 kHz sampling the magnitude is within 0.15 % of the analog
    weighting to 20 Hz (where a car's body acceleration lies), 0.6 % at 40 Hz and 3.4 % at
    80 Hz (near the 100 Hz band limit, where the warp matters most). Offline,
    :func:`weighted` is exact.

    Parameters
    ----------
    dt : float
        Sample interval [s]; the sampling rate must exceed twice the band limit (200 Hz).
    kind : {"Wk", "Wd", "Wc", "We"}

    Examples
    --------
    >>> f = WeightingFilter(1e-3)
    >>> block = f.filter(np.zeros(10))   # call with consecutive blocks of samples
    """

    def __init__(self, dt: float, kind: str = "Wk") -> None:
        from scipy.signal import bilinear_zpk, zpk2sos

        if kind not in WEIGHTINGS:
            raise ValueError(f"weighting {kind!r}: unknown (valid: {', '.join(WEIGHTINGS)})")
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and 0.0 < dt < 1.0 / (2.0 * WEIGHTINGS[kind].f2)):
            raise ValueError(f"dt = {dt!r} s: the weighting filter needs a sampling rate above "
                             f"{2.0 * WEIGHTINGS[kind].f2:g} Hz (dt < {0.5 / WEIGHTINGS[kind].f2:g} s)")
        self.dt, self.kind = float(dt), kind
        z, p, k = bilinear_zpk(*_analog_zpk(kind), fs=1.0 / dt)
        self.sos = zpk2sos(z, p, k)
        self.reset()

    def reset(self) -> None:
        """Start from rest (zero input so far)."""
        self._state = np.zeros((self.sos.shape[0], 2))

    def filter(self, acceleration: np.ndarray) -> np.ndarray:
        """Weighted samples of the next block of acceleration samples [m/s^2]."""
        out = np.array(acceleration, dtype=float).ravel()
        _sos_in_place(self.sos, self._state, out)
        return out

    def response(self, frequency: np.ndarray | float) -> np.ndarray:
        """Complex response of the digital filter at ``frequency`` [Hz]."""
        from scipy.signal import sosfreqz

        _, h = sosfreqz(self.sos, worN=np.atleast_1d(np.asarray(frequency, dtype=float)), fs=1.0 / self.dt)
        return h


def _check_signal(name: str, signal: np.ndarray, dt: float) -> np.ndarray:
    x = np.asarray(signal, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise ValueError(f"{name}: need a 1-D signal of at least 2 samples")
    if not np.all(np.isfinite(x)):
        i = int(np.flatnonzero(~np.isfinite(x))[0])
        raise ValueError(f"{name}[{i}] = {float(x[i])!r} is not finite")
    finite_positive("dt", dt, "s")
    return x


def weighted(acceleration: np.ndarray, dt: float, kind: str = "Wk") -> np.ndarray:
    """Frequency-weighted acceleration, applying the analog weighting exactly in frequency.

    Method: the record is zero-padded to at least twice its length (to a power of two),
    transformed by a real FFT, multiplied bin by bin by :func:`weighting_response` and
    transformed back. The magnitude and phase are those of the analog definition at every
    bin (no discretisation error at any frequency below Nyquist, at 1 kHz sampling far above
    the 80 Hz of the standard's range); the padding turns the FFT's circular convolution into
    a linear one up to the weighting's decay (its slowest pole, 0.4 Hz, decays in ~1.5 s: the
    first seconds of a record see the filter's start-up, as a real instrument would).
    """
    x = _check_signal("acceleration", acceleration, dt)
    n = 1 << int(math.ceil(math.log2(2 * x.size)))
    spectrum = np.fft.rfft(x, n)
    spectrum *= weighting_response(np.fft.rfftfreq(n, dt), kind)
    return np.fft.irfft(spectrum, n)[: x.size]


def weighted_rms(acceleration: np.ndarray, dt: float, kind: str = "Wk") -> float:
    """ISO 2631-1 eq. (1): RMS of the weighted acceleration a_w [m/s^2]."""
    aw = weighted(acceleration, dt, kind)
    return float(np.sqrt(np.mean(aw**2)))


def running_rms(weighted_acceleration: np.ndarray, dt: float, tau: float = 1.0) -> np.ndarray:
    """ISO 2631-1 eq. (2), linear integration: ``sqrt(1/tau int_{t-tau}^t a_w^2)`` [m/s^2].

    The first ``tau`` of the record integrates over what exists (divided by tau). Its
    maximum is the MTVV.
    """
    x = _check_signal("weighted_acceleration", weighted_acceleration, dt)
    finite_positive("tau", tau, "s")
    window = max(1, int(round(tau / dt)))
    energy = np.concatenate([[0.0], np.cumsum(x**2) * dt])
    lagged = np.concatenate([np.zeros(window), energy[:-window]])[: energy.size]
    return np.sqrt(np.maximum(energy[1:] - lagged[1:], 0.0) / tau)


def vdv(weighted_acceleration: np.ndarray, dt: float) -> float:
    """ISO 2631-1 eq. (5): vibration dose value ``(int a_w^4 dt)^(1/4)`` [m/s^1.75]."""
    x = _check_signal("weighted_acceleration", weighted_acceleration, dt)
    return float(np.sum(x**4) * dt) ** 0.25


def crest_factor(weighted_acceleration: np.ndarray) -> float:
    """ISO 2631-1 6.2.1: peak of |a_w| over its RMS [-]."""
    x = np.asarray(weighted_acceleration, dtype=float)
    rms = float(np.sqrt(np.mean(x**2)))
    return float(np.abs(x).max() / rms) if rms > 0.0 else math.nan


COMFORT_REACTIONS = (
    (0.0, 0.315, "not uncomfortable"),
    (0.315, 0.63, "a little uncomfortable"),
    (0.5, 1.0, "fairly uncomfortable"),
    (0.8, 1.6, "uncomfortable"),
    (1.25, 2.5, "very uncomfortable"),
    (2.0, math.inf, "extremely uncomfortable"),
)
"""ISO 2631-1 Annex C: likely reactions by a_w band [m/s^2]; the standard's bands overlap."""


def comfort_reaction(aw: float) -> str:
    """Likely reaction to a weighted RMS acceleration (ISO 2631-1 Annex C).

    Where the standard's bands overlap, both reactions are given, e.g. 0.55 m/s^2 is
    "a little / fairly uncomfortable".
    """
    if not (math.isfinite(aw) and aw >= 0.0):
        raise ValueError(f"a_w = {aw!r} m/s^2 must be finite and >= 0")
    labels = [label for lo, hi, label in COMFORT_REACTIONS if lo <= aw < hi]
    if len(labels) == 1:
        return labels[0]
    first, second = labels[0], labels[1]
    common = " uncomfortable"
    if first.endswith(common) and second.endswith(common) and first != "fairly uncomfortable":
        return f"{first[: -len(common)]} / {second}"
    return f"{first} / {second}"


def basic_method_valid(aw: float, mtvv: float, vdv_value: float, crest: float, duration: float) -> bool:
    """ISO 2631-1 6.2: the basic method (a_w) suffices for crest factors up to 9 unless
    MTVV / a_w > 1.5 or VDV / (a_w T^(1/4)) > 1.75, which call for the additional methods."""
    if aw <= 0.0:
        return True
    return crest <= 9.0 and mtvv / aw <= 1.5 and vdv_value / (aw * duration**0.25) <= 1.75


def dynamic_load_coefficient(tyre_force: np.ndarray, static_force: float) -> float:
    """DLC = RMS(F_z - F_static) / F_static [-] (Cebon 1999)."""
    f = np.asarray(tyre_force, dtype=float)
    finite_positive("static_force", static_force, "N")
    return float(np.sqrt(np.mean((f - static_force) ** 2)) / static_force)


def lift_off(tyre_force: np.ndarray) -> tuple[float, int]:
    """Lift-off time fraction [-] and count of lift-offs (F_z = 0, the tyre cannot pull)."""
    airborne = np.asarray(tyre_force, dtype=float) <= 0.0
    starts = np.count_nonzero(airborne[1:] & ~airborne[:-1]) + int(airborne[0])
    return float(np.mean(airborne)), int(starts)


# golden car of the IRI (Sayers 1995; ASTM E1926): rates per unit sprung mass
_GOLDEN = {"k1": 653.0, "k2": 63.3, "c": 6.0, "mu": 0.15}
_IRI_SPEED = 80.0 / 3.6  # m/s
_IRI_BASELENGTH = 0.25  # m, slope smoothing


def international_roughness_index(distance: np.ndarray, height: np.ndarray) -> float:
    """IRI of a road profile [m/km]: the golden car at 80 km/h (Sayers 1995, ASTM E1926).

    The profile is smoothed by a 250 mm moving average, its slope drives the golden quarter
    car (``k_t/m_s = 653``, ``k_s/m_s = 63.3``, ``c_s/m_s = 6``, ``m_u/m_s = 0.15`` [SI per
    kg]) integrated exactly for a piecewise-constant slope over each sample (matrix
    exponential, as Sayers' reference algorithm), starting at rest on the slope of the first
    11 m; IRI is the mean |z_s' - z_u'| over the distance, per unit speed, in m/km.
    """
    x = np.asarray(distance, dtype=float)
    z = _check_signal("height", height, 1.0)
    if x.shape != z.shape or np.any(np.diff(x) <= 0):
        raise ValueError("distance must increase strictly and match height")
    dx = float(np.median(np.diff(x)))
    if np.any(np.abs(np.diff(x) - dx) > 1e-6 * dx):
        raise ValueError("IRI needs evenly spaced samples (resample the profile first)")
    base = max(1, int(round(_IRI_BASELENGTH / dx)))
    if z.size <= base + 1:
        raise ValueError(f"profile of {x[-1] - x[0]:g} m is too short for the IRI (needs > {_IRI_BASELENGTH} m)")
    slope = (z[base:] - z[:-base]) / (base * dx)  # smoothed slope
    k1, k2, c, mu = _GOLDEN["k1"], _GOLDEN["k2"], _GOLDEN["c"], _GOLDEN["mu"]
    # state [z_s, z_s', z_u, z_u'] in slope units (profile slope input), time per sample dx / V
    A = np.array([[0, 1, 0, 0], [-k2, -c, k2, c], [0, 0, 0, 1], [k2 / mu, c / mu, -(k1 + k2) / mu, -c / mu]])
    B = np.array([0.0, 0.0, 0.0, k1 / mu])
    dt = dx / _IRI_SPEED
    M = expm(np.block([[A, B[:, None]], [np.zeros((1, 5))]]) * dt)
    Ad, Bd = M[:4, :4], M[:4, 4]
    start = min(slope.size, max(1, int(round(11.0 / dx))))
    s0 = (z[min(start, z.size - 1)] - z[0]) / (x[min(start, z.size - 1)] - x[0])
    state = np.array([s0, 0.0, s0, 0.0])
    total = 0.0
    for s in slope:
        state = Ad @ state + Bd * s
        total += abs(state[0] - state[2])  # relative slope dz_s/dx - dz_u/dx = (z_s' - z_u') / V
    return float(total / slope.size * 1000.0)


def working_space(stroke: np.ndarray, compression_travel: float, rebound_travel: float) -> dict:
    """Suspension working space: RMS, mean and dynamic stroke, peaks [m], bump-stop contacts.

    ``stroke`` is the damper position from the static position, extension positive; a
    contact starts each time it passes ``-compression_travel`` or ``+rebound_travel``.
    ``mean_stroke_m`` is the damper's jacking: an asymmetric damper (more force in rebound)
    pulls the car down on a rough road; ``std_stroke_m`` is the dynamic stroke about it.
    """
    x = np.asarray(stroke, dtype=float)
    hits = (x < -compression_travel) | (x > rebound_travel)
    contacts = int(np.count_nonzero(hits[1:] & ~hits[:-1]) + int(hits[0]))
    return {"rms_stroke_m": float(np.sqrt(np.mean(x**2))), "mean_stroke_m": float(np.mean(x)),
            "std_stroke_m": float(np.std(x)), "peak_compression_m": float(max(-x.min(), 0.0)),
            "peak_rebound_m": float(max(x.max(), 0.0)), "bump_stop_contacts": contacts}


def damper_work(force: np.ndarray, stroke_velocity: np.ndarray, dt: float) -> dict:
    """Energy the damper takes from the car, ``int F v dt`` [J], its mean power [W], peak forces [N].

    ``force`` is the rod force (tension positive), ``stroke_velocity`` extension positive,
    so ``F v`` is the power flowing into the damper.
    """
    f = np.asarray(force, dtype=float)
    v = np.asarray(stroke_velocity, dtype=float)
    energy = float(np.sum(f * v) * dt)
    return {"damper_energy_J": energy, "damper_mean_power_W": energy / (f.size * dt),
            "peak_rebound_force_N": float(f.max()), "peak_compression_force_N": float(f.min())}


def settling_time(signal: np.ndarray, dt: float, after: float = 0.0, fraction: float = 0.05) -> float:
    """Time from ``after`` [s] until |signal| stays below ``fraction`` of its peak [s].

    ``inf`` if it never settles within the record.
    """
    x = np.abs(np.asarray(signal, dtype=float))
    start = int(round(after / dt))
    limit = fraction * x.max()
    above = np.flatnonzero(x[start:] > limit)
    if above.size == 0:
        return 0.0
    last = above[-1]
    if last == x.size - start - 1:
        return math.inf
    return float((last + 1) * dt)


def event_metrics(acceleration: np.ndarray, dt: float, event_end: float = 0.0) -> dict:
    """Peak and peak-to-peak body acceleration [m/s^2] and the settling time after an event [s]."""
    a = np.asarray(acceleration, dtype=float)
    return {"peak_acceleration_m_s2": float(np.abs(a).max()), "peak_to_peak_acceleration_m_s2": float(np.ptp(a)),
            "settling_time_s": settling_time(a, dt, after=event_end)}


def fundamental(time: np.ndarray, signal: np.ndarray, frequency: float) -> complex:
    """The component of ``signal`` at ``frequency`` [Hz] as the phasor ``A e^(i psi)`` of
    ``A cos(2 pi f t + psi)``: least squares on a cosine, a sine and an offset (exact for a
    sine over whole cycles, the steady state of a stepped-sine or sine-dwell test)."""
    w = 2 * math.pi * frequency
    t = np.asarray(time, dtype=float)
    basis = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)])
    (c, s, _), *_ = np.linalg.lstsq(basis, np.asarray(signal, dtype=float), rcond=None)
    return complex(c, -s)


def comfort_figures(weighted_acceleration: np.ndarray, dt: float) -> dict:
    """ISO 2631-1 figures of a weighted acceleration record: a_w, VDV, MTVV (1 s running
    RMS), the crest factor and whether the basic method suffices (6.2, 6.3)."""
    aw_signal = np.asarray(weighted_acceleration, dtype=float)
    aw = float(np.sqrt(np.mean(aw_signal**2)))
    mtvv = float(running_rms(aw_signal, dt).max())
    vdv_value = vdv(aw_signal, dt)
    crest = crest_factor(aw_signal)
    return {"a_w_m_s2": aw, "vdv_m_s1_75": vdv_value, "mtvv_m_s2": mtvv, "crest_factor": crest,
            "basic_method_valid": basic_method_valid(aw, mtvv, vdv_value, crest, aw_signal.size * dt)}


def corner_figures(tyre_force: np.ndarray, static_force: float, stroke: np.ndarray, stroke_velocity: np.ndarray,
                   damper_force: np.ndarray, dt: float, compression_travel: float, rebound_travel: float) -> dict:
    """Road holding, working space and damper work of one suspension corner's record: DLC,
    the least tyre load [N], lift-off, :func:`working_space` and :func:`damper_work`."""
    fraction, count = lift_off(tyre_force)
    out = {"dlc": dynamic_load_coefficient(tyre_force, static_force), "min_tyre_load_N": float(np.min(tyre_force)),
           "lift_off_fraction": fraction, "lift_off_count": count}
    out.update(working_space(stroke, compression_travel, rebound_travel))
    out.update(damper_work(damper_force, stroke_velocity, dt))
    return out


def ride_summary(run, vehicle, *, skip: float = 0.0) -> dict:
    """Every comfort, road-holding, working-space and damper figure of a run (one dict, SI).

    Parameters
    ----------
    run : qcar.envs.simulator.RunResult
    vehicle : qcar.envs.vehicle.VehicleParameters
        For the travel to the bump stops.
    skip : float
        Seconds at the start left out (the car leaving its static state).
    """
    dt = run.dt
    keep = run.time >= skip
    out = comfort_figures(weighted(run.body_acceleration, dt, "Wk")[keep], dt)
    # the a_w reaction; where the basic method is not enough (shocks), MTVV and VDV rule
    out["comfort"] = comfort_reaction(out["a_w_m_s2"]) + (
        "" if out["basic_method_valid"] else " (a_w understates: see VDV, MTVV)")
    out["rms_body_acceleration_m_s2"] = float(np.sqrt(np.mean(run.body_acceleration[keep] ** 2)))
    out.update(corner_figures(run.tyre_force[keep], run.static_tyre_force, run.stroke[keep],
                              run.stroke_velocity[keep], run.damper_force[keep], dt,
                              vehicle.suspension.compression_travel, vehicle.suspension.rebound_travel))
    return out
