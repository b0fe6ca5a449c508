"""At the seat: rigid-body kinematics to the seat mount, a cushion with a seated occupant, and
the ISO 2631-1 ride figures at the seat surface.

SI units: positions [m], accelerations [m/s^2], angular accelerations [rad/s^2], angles
[rad], times [s], frequencies [Hz].

References
----------
ISO 2631-1:1997, Mechanical vibration and shock - Evaluation of human exposure to whole-body
vibration - Part 1: General requirements (weightings 6.4 and Annex A; multiplying factors
7.2 (health) and 8.2 (comfort); vibration total value 8.2.3; VDV 6.3.2).
M. J. Griffin, Handbook of Human Vibration, Academic Press, 1990 (seat effective amplitude
transmissibility, SEAT).
T. E. Fairley and M. J. Griffin, "The apparent mass of the seated human body: vertical
vibration", J. Biomechanics 22(2), 1989, 81-94 (the single-degree-of-freedom apparent-mass
model: a mass on the seat plus a spring-supported mass with natural frequency 5 Hz and
damping ratio 0.475, as quoted by M. J. Griffin, "Whole-body vibration", ch. 11 of
M. Kutz (ed.), Biomedical Engineering and Design Handbook, vol. 1, 2nd ed., McGraw-Hill,
2009).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from qcar.parameter_files import finite_positive

from .metrics import vdv, weighted
from .vehicle import GRAVITY

__all__ = [
    "AXIS_FACTORS",
    "AXIS_WEIGHTINGS",
    "SeatParameters",
    "seat_accelerations",
    "seat_apparent_mass",
    "seat_effective_amplitude_transmissibility",
    "seat_response",
    "seat_ride_summary",
    "seat_state_space",
    "seat_transmissibility",
]


def seat_accelerations(heave_acc, pitch_acc, roll_acc, seat_position, cg_position=(0.0, 0.0, 0.0), *,
                       roll_axis_depth: float = 0.0, pitch_angle=None, roll_angle=None) -> dict:
    """Fore-aft, lateral and vertical acceleration at a point of the rigid sprung body.

    Small angles, the conventions of :mod:`qcar.envs.full_car`: body frame at the CG, x
    forward, y left, z up; heave z up, pitch theta about +y through the CG (nose down
    positive), roll phi about +x through the roll axis ``roll_axis_depth`` below the CG (the
    full car's is on the road: pass ``car.body.cg_height``). A point at r = (x, y, z) from the
    CG moves by ``(z theta, -(z + d) phi, z_heave - x theta + y phi)``, so, to first order in
    the angles::

        a_x = z theta''                 [- g theta with the tilt]
        a_y = -(z + d) phi''            [+ g phi with the tilt]
        a_z = z'' - x theta'' + y phi''

    The bracketed terms are gravity seen by an accelerometer that tilts with the body (the
    seat-surface transducer of ISO 2631-1), included only when ``pitch_angle`` and
    ``roll_angle`` are given: the specific force ``a + g e_z`` along the pitched body's x
    axis (cos theta, 0, -sin theta) is ``a_x - g theta`` and along the rolled y axis
    (0, cos phi, sin phi) ``a_y + g phi``, to first order. Centripetal terms (products of the
    rates) and the angles' second-order terms are left out; the vertical axis carries no tilt
    term (its ``g (1 - cos)`` is second order), and its static 1 g is not included.

    Parameters
    ----------
    heave_acc, pitch_acc, roll_acc : float or ndarray
        z'' [m/s^2], theta'' [rad/s^2], phi'' [rad/s^2].
    seat_position : sequence of 3 floats
        The point in the body frame [m] (relative to ``cg_position``).
    cg_position : sequence of 3 floats
        The CG in the same frame as ``seat_position`` [m]; the default takes
        ``seat_position`` as relative to the CG already.
    roll_axis_depth : float
        Distance of the roll axis below the CG, d [m], >= 0.
    pitch_angle, roll_angle : float or ndarray, optional
        theta, phi [rad], for the tilt terms (both or neither).

    Returns
    -------
    dict
        ``{"x": a_x, "y": a_y, "z": a_z}`` [m/s^2], arrays shaped as the inputs broadcast.
    """
    x, y, z = (float(s) - float(c) for s, c in zip(seat_position, cg_position, strict=True))
    if not (math.isfinite(roll_axis_depth) and roll_axis_depth >= 0.0):
        raise ValueError(f"roll_axis_depth = {roll_axis_depth!r} m must be finite and >= 0")
    if (pitch_angle is None) != (roll_angle is None):
        raise ValueError("give both pitch_angle and roll_angle for the tilt terms, or neither")
    zdd, tdd, pdd = (np.asarray(v, dtype=float) for v in (heave_acc, pitch_acc, roll_acc))
    out = {"x": z * tdd, "y": -(z + roll_axis_depth) * pdd, "z": zdd - x * tdd + y * pdd}
    if pitch_angle is not None:
        out["x"] = out["x"] - GRAVITY * np.asarray(pitch_angle, dtype=float)
        out["y"] = out["y"] + GRAVITY * np.asarray(roll_angle, dtype=float)
    return out


# ISO 2631-1:1997 multiplying factors, seated person, seat surface: health 7.2.3, comfort
# 8.2.2 (the rotational factors in m/rad turn a weighted angular acceleration into m/s^2).
# Health is assessed on the translational axes only.
AXIS_FACTORS = {
    "health": {"x": 1.4, "y": 1.4, "z": 1.0},
    "comfort": {"x": 1.0, "y": 1.0, "z": 1.0, "roll": 0.63, "pitch": 0.4, "yaw": 0.2},
}
"""Multiplying factors k (translational, [-]) and r (rotational, [m/rad]) by purpose and axis."""

AXIS_WEIGHTINGS = {"x": "Wd", "y": "Wd", "z": "Wk", "roll": "We", "pitch": "We", "yaw": "We"}
"""ISO 2631-1 frequency weighting of each seat-surface axis (6.4; Table A.2)."""


def seat_ride_summary(dt: float, *, purpose: str = "comfort", skip: float = 0.0, **axes) -> dict:
    """ISO 2631-1 figures at the seat surface, per axis and combined.

    Per axis the weighted RMS a_w (Wd on x, y; Wk on z; We on roll, pitch, yaw), its
    multiplying factor, the factored value ``k a_w`` and the VDV of the weighted signal
    (unfactored); combined, the vibration total value ``a_v = sqrt(sum (k a_w)^2)``
    (ISO 2631-1:1997, 8.2.3) over the axes given that have a factor for ``purpose``.

    Parameters
    ----------
    dt : float
        Sample interval [s].
    purpose : {"comfort", "health"}
        Which factors (ISO 2631-1 8.2 or 7.2); health leaves rotational axes out of a_v.
    skip : float
        Seconds at the start left out of every figure (after weighting the whole record).
    **axes : ndarray
        Any of ``x``, ``y``, ``z`` [m/s^2] and ``roll``, ``pitch``, ``yaw`` [rad/s^2].

    Returns
    -------
    dict
        ``{"axes": {axis: {"weighting", "a_w", "factor", "k_a_w", "vdv"}}, "vibration_total_value_m_s2"}``;
        a_w in m/s^2 or rad/s^2, VDV in m/s^1.75 or rad/s^1.75; ``factor`` is None where the
        purpose has none.
    """
    if purpose not in AXIS_FACTORS:
        raise ValueError(f"purpose {purpose!r}: unknown (valid: {', '.join(AXIS_FACTORS)})")
    unknown = sorted(set(axes) - set(AXIS_WEIGHTINGS))
    if unknown or not axes:
        raise ValueError(f"axes {unknown or '(none)'}: give any of {', '.join(AXIS_WEIGHTINGS)}")
    finite_positive("dt", dt, "s")
    factors = AXIS_FACTORS[purpose]
    out, total = {}, 0.0
    for axis, signal in axes.items():
        kind = AXIS_WEIGHTINGS[axis]
        aw_signal = weighted(signal, dt, kind)
        aw_signal = aw_signal[int(round(skip / dt)):]
        aw = float(np.sqrt(np.mean(aw_signal**2)))
        k = factors.get(axis)
        out[axis] = {"weighting": kind, "a_w": aw, "factor": k, "k_a_w": None if k is None else k * aw,
                     "vdv": vdv(aw_signal, dt)}
        if k is not None:
            total += (k * aw) ** 2
    return {"axes": out, "vibration_total_value_m_s2": math.sqrt(total)}


@dataclass(frozen=True)
class SeatParameters:
    """Cushion and seated occupant, vertical (defaults: see ``docs/full_car.md``, At the seat).

    The occupant is the single-degree-of-freedom apparent-mass model of Fairley and Griffin
    (1989): a mass ``m0 = rigid_fraction * occupant_mass`` moving with the seat surface and a
    mass ``m1`` on a spring and damper with natural frequency ``f1 = sqrt(k1/m1)/(2 pi)`` and
    damping ratio ``zeta1 = c1 / (2 sqrt(k1 m1))``. The cushion is a spring and damper
    between the seat base (the ``driver_seat`` mount) and the seat surface carrying m0.
    """

    occupant_mass: float = 55.0  # [kg] supported on the seat pan (assumption: ~75 kg person)
    rigid_fraction: float = 0.2  # [-] m0 / occupant_mass (assumption, not from the paper)
    natural_frequency: float = 5.0  # [Hz] Fairley and Griffin 1989
    damping_ratio: float = 0.475  # [-] Fairley and Griffin 1989
    cushion_stiffness: float = 60e3  # [N/m] (assumption: a car seat cushion)
    cushion_damping: float = 400.0  # [N s/m] (assumption)

    def __post_init__(self) -> None:
        for name, unit in (("occupant_mass", "kg"), ("natural_frequency", "Hz"), ("damping_ratio", "-"),
                           ("cushion_stiffness", "N/m"), ("cushion_damping", "N s/m")):
            finite_positive(name, getattr(self, name), unit)
        if not (0.0 < self.rigid_fraction < 1.0):
            raise ValueError(f"rigid_fraction = {self.rigid_fraction!r} must lie in (0, 1)")

    @property
    def masses_springs(self) -> tuple[float, float, float, float]:
        """(m0 [kg], m1 [kg], k1 [N/m], c1 [N s/m])."""
        m0 = self.rigid_fraction * self.occupant_mass
        m1 = self.occupant_mass - m0
        w1 = 2 * math.pi * self.natural_frequency
        return m0, m1, m1 * w1 * w1, 2 * self.damping_ratio * m1 * w1


def seat_apparent_mass(frequency, seat: SeatParameters | None = None) -> np.ndarray:
    """The occupant's complex apparent mass on a rigid seat [kg] (Fairley and Griffin 1989).

    ``M(s) = m0 + m1 (k1 + c1 s) / (m1 s^2 + c1 s + k1)`` with ``s = j 2 pi f``.
    """
    m0, m1, k1, c1 = (seat or SeatParameters()).masses_springs
    s = 2j * np.pi * np.asarray(frequency, dtype=float)
    return m0 + m1 * (k1 + c1 * s) / (m1 * s * s + c1 * s + k1)


def seat_transmissibility(frequency, seat: SeatParameters | None = None) -> np.ndarray:
    """Complex seat transmissibility, seat-surface over seat-base acceleration [-].

    The cushion's force ``(k_c + c_c s)(Z_b - Z_s)`` accelerates the occupant's apparent mass:
    ``T(s) = (k_c + c_c s) / (k_c + c_c s + s^2 M(s))``, M from :func:`seat_apparent_mass`.
    """
    seat = seat or SeatParameters()
    s = 2j * np.pi * np.asarray(frequency, dtype=float)
    cushion = seat.cushion_stiffness + seat.cushion_damping * s
    return cushion / (cushion + s * s * seat_apparent_mass(frequency, seat))


def seat_state_space(seat: SeatParameters | None = None) -> tuple[np.ndarray, ...]:
    """(A, B, C, D) of the seat: input base acceleration, output seat-surface acceleration.

    States: u = z_s - z_b, w = z_1 - z_b (the seat surface and the occupant's sprung mass
    relative to the base) and their rates. With the base acceleration a_b::

        m0 (u'' + a_b) = -k_c u - c_c u' + k1 (w - u) + c1 (w' - u')
        m1 (w'' + a_b) = -k1 (w - u) - c1 (w' - u')

    and the output ``a_s = u'' + a_b`` (no direct feedthrough: D = 0).
    """
    seat = seat or SeatParameters()
    m0, m1, k1, c1 = seat.masses_springs
    kc, cc = seat.cushion_stiffness, seat.cushion_damping
    force = np.array([[-(kc + k1), -(cc + c1), k1, c1], [k1, c1, -k1, -c1]])  # on m0, m1
    a = np.zeros((4, 4))
    a[0, 1] = a[2, 3] = 1.0
    a[1] = force[0] / m0
    a[3] = force[1] / m1
    b = np.array([[0.0], [-1.0], [0.0], [-1.0]])
    c = (force[0] / m0)[None, :]
    return a, b, c, np.zeros((1, 1))


def seat_response(base_acc: np.ndarray, dt: float, seat: SeatParameters | None = None) -> np.ndarray:
    """Seat-surface acceleration [m/s^2] of a sampled seat-base acceleration, from rest.

    The state space of :func:`seat_state_space` stepped exactly for an input that is linear
    between the samples (a first-order hold, as :func:`scipy.signal.lsim` integrates it), in
    a compiled loop: exact to the matrix exponential's round-off at any sample interval.
    """
    x = np.asarray(base_acc, dtype=float)
    if x.ndim != 1 or x.size < 2 or not np.all(np.isfinite(x)):
        raise ValueError("base_acc: need a finite 1-D signal of at least 2 samples")
    finite_positive("dt", dt, "s")
    phi, g1, g2, c = _seat_hold(seat or SeatParameters(), float(dt))
    return _first_order_hold(phi, g1, g2, c, x)


@functools.lru_cache(maxsize=32)
def _seat_hold(seat: SeatParameters, dt: float) -> tuple[np.ndarray, ...]:
    """The seat's state step over ``dt`` for an input linear between samples.

    ``expm(dt [[A, B, 0], [0, 0, I/dt], [0, 0, 0]]) = [[Phi, G1, G2], ...]``: over a step the
    state goes ``x+ = Phi x + G1 u + G2 (u+ - u)`` (Franklin, Powell and Workman, *Digital
    Control of Dynamic Systems*, 3rd ed., 1998, sec. 6.3.2). Returns Phi, G1, G2 (as vectors:
    one input) and the output row C (no direct feedthrough).
    """
    from scipy.linalg import expm

    a, b, c, _ = seat_state_space(seat)
    n = a.shape[0]
    block = np.zeros((n + 2, n + 2))
    block[:n, :n], block[:n, n] = a * dt, b[:, 0] * dt
    block[n, n + 1] = 1.0
    e = expm(block)
    return e[:n, :n].copy(), e[:n, n].copy(), e[:n, n + 1].copy(), c[0].copy()


@njit(cache=True)
def _first_order_hold(phi, g1, g2, c, u):
    """Output ``y_k = C x_k`` of ``x+ = Phi x + G1 u_k + G2 (u_k+1 - u_k)`` from ``x_0 = 0``."""
    n = phi.shape[0]
    x = np.zeros(n)
    nxt = np.zeros(n)
    y = np.empty(u.size)
    for k in range(u.size):
        out = 0.0
        for i in range(n):
            out += c[i] * x[i]
        y[k] = out
        if k + 1 < u.size:
            du = u[k + 1] - u[k]
            for i in range(n):
                acc = g1[i] * u[k] + g2[i] * du
                for j in range(n):
                    acc += phi[i, j] * x[j]
                nxt[i] = acc
            for i in range(n):
                x[i] = nxt[i]
    return y


def seat_effective_amplitude_transmissibility(floor_acc: np.ndarray, seat_acc: np.ndarray, dt: float,
                                              skip: float = 0.0) -> float:
    """SEAT = a_w(seat) / a_w(floor), both Wk-weighted RMS (Griffin 1990) [-].

    Above 1 the seat makes the ride worse than a rigid seat on the same floor would.
    """
    start = int(round(skip / dt))
    aw_floor = weighted(floor_acc, dt, "Wk")[start:]
    aw_seat = weighted(seat_acc, dt, "Wk")[start:]
    floor = float(np.sqrt(np.mean(aw_floor**2)))
    if floor == 0.0:
        raise ValueError("floor_acc has no weighted content: SEAT is undefined")
    return float(np.sqrt(np.mean(aw_seat**2))) / floor
