"""Flow elements of the damper network, laws (1)-(4) of Hou et al. (2011).

Each law is a Numba-compiled scalar function that returns the flow and its derivative with
respect to the pressure drop (the derivative feeds the implicit integrator). They are plain
callables from Python as well. Signs: ``dp`` is the pressure drop in the element's forward
direction [Pa] and the flow [m^3/s] is positive in that direction.

References
----------
.. [1] Y. Hou, L. Li, P. He, Y. Zhang, L. Chen, "Shock Absorber Modeling and Simulation
   Based on Modelica", Proc. 8th Modelica Conference, Dresden, 2011, eqs. (1)-(4).
.. [2] S. Timoshenko, S. Woinowsky-Krieger, *Theory of Plates and Shells*, 2nd ed.,
   McGraw-Hill, 1959, ch. 3 (symmetrical bending of circular plates).
.. [3] W. C. Young, R. G. Budynas, *Roark's Formulas for Stress and Strain*, 7th ed.,
   table 11.2 (annular plate, uniform load, inner edge fixed, outer edge free).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "disc_valve_flow",
    "orifice_flow",
    "orifice_transition_pressure",
    "plate_compliance",
    "plate_deflection",
]


def orifice_transition_pressure(
    *, density: float, kinematic_viscosity: float, discharge_coefficient: float,
    hydraulic_diameter: float, critical_reynolds: float,
) -> float:
    """Pressure drop at which orifice flow turns from laminar to turbulent [Pa].

    The turbulent law (1) gives a jet velocity ``u = C_d sqrt(2 dp / rho)``; setting the
    Reynolds number ``u d_h / nu`` equal to its critical value gives

    .. math:: \\Delta p_t = \\frac{\\rho}{2} \\left(\\frac{Re_{crit}\\, \\nu}{C_d\\, d_h}\\right)^2

    Parameters
    ----------
    density : float
        Oil density rho [kg/m^3].
    kinematic_viscosity : float
        nu [m^2/s].
    discharge_coefficient : float
        C_d [-].
    hydraulic_diameter : float
        d_h = 4 A / perimeter of one hole [m].
    critical_reynolds : float
        Re_crit [-]; about 10-15 for short sharp-edged orifices (12 is a common default of
        hydraulic libraries).
    """
    return 0.5 * density * (critical_reynolds * kinematic_viscosity / (discharge_coefficient * hydraulic_diameter)) ** 2


# inlined where it is called (the semi-active orifice is in the damper's hot path)
@njit(cache=True, fastmath=False, inline="always")
def orifice_flow(dp, conductance, dp_transition):
    """Orifice or hole, law (1), regularised near zero pressure drop.

    .. math:: Q = K \\frac{\\Delta p}{(\\Delta p^2 + \\Delta p_t^2)^{1/4}},
              \\qquad K = C_d A \\sqrt{2 / \\rho}

    For ``|dp| >> dp_t`` this is the paper's ``Q = C_d A sqrt(2 |dp| / rho) sign(dp)``
    (relative deviation ``-(dp_t/dp)^2 / 4``); near zero it turns into a laminar law
    ``Q = K dp / sqrt(dp_t)`` with finite slope, which removes the infinite derivative of
    the square root. ``dp_t`` comes from a critical Reynolds number
    (:func:`orifice_transition_pressure`).

    Parameters
    ----------
    dp : float
        Pressure drop in the forward direction [Pa].
    conductance : float
        K = C_d A sqrt(2/rho) of all holes of the set together [m^3/s/Pa^0.5].
    dp_transition : float
        dp_t [Pa], > 0.

    Returns
    -------
    (float, float)
        Flow Q [m^3/s] and dQ/d(dp) [m^3/(s Pa)].
    """
    s = dp * dp + dp_transition * dp_transition
    root4 = math.sqrt(math.sqrt(s))
    q = conductance * dp / root4
    # d/ddp [dp s^-1/4] = s^-1/4 - dp^2/2 s^-5/4 = (s - dp^2/2) / s^(5/4)
    dq = conductance * (s - 0.5 * dp * dp) / (s * root4)
    return q, dq


@njit(cache=True, fastmath=False)
def disc_valve_flow(dp, preload_dp, lift_compliance, max_lift, seat_perimeter, port_area, cd_sqrt):
    """Preloaded one-way disc valve, laws (2) and (3) with a port area in series.

    .. math::
        x = \\mathrm{clip}(c (\\Delta p - \\Delta p_0), 0, x_{max}), \\qquad
        A = (A_{port}^{-2} + (l_b x)^{-2})^{-1/2}, \\qquad
        Q = C_d A \\sqrt{2 \\Delta p / \\rho}

    Closed (``Q = 0``) for ``dp <= dp_0`` and for any reverse pressure drop. The lift law is
    linear in the pressure above preload for both valve kinds: for a coil-spring disc (2)
    ``c = A_disc / k_s``; for the deflecting compression disc (3) ``c`` is the plate
    compliance of law (4) (:func:`plate_compliance`). The series port area keeps the flow
    area finite at large lift (an extension of [1]_ that damper-model.md asks for). Flow
    forces on the disc and disc inertia are neglected (quasi-static lift, valid below
    about 20 Hz).

    Parameters
    ----------
    dp : float
        Pressure drop in the opening direction [Pa].
    preload_dp : float
        Cracking pressure drop dp_0 = preload / A_disc [Pa].
    lift_compliance : float
        c = dx / d(dp) [m/Pa].
    max_lift : float
        Lift or deflection stop [m].
    seat_perimeter : float
        l_b [m].
    port_area : float
        A_port [m^2].
    cd_sqrt : float
        C_d sqrt(2/rho) [m^1.5/kg^0.5].

    Returns
    -------
    (float, float)
        Flow Q [m^3/s] and dQ/d(dp) [m^3/(s Pa)].
    """
    if dp <= preload_dp:
        return 0.0, 0.0
    lift = lift_compliance * (dp - preload_dp)
    dlift = lift_compliance
    if lift >= max_lift:
        lift = max_lift
        dlift = 0.0
    curtain = seat_perimeter * lift
    inv = 1.0 / (port_area * port_area) + 1.0 / (curtain * curtain)
    area = 1.0 / math.sqrt(inv)
    # dA/dcurtain = A^3 / curtain^3
    darea = area * area * area / (curtain * curtain * curtain) * seat_perimeter * dlift
    root = math.sqrt(dp)
    q = cd_sqrt * area * root
    dq = cd_sqrt * (darea * root + 0.5 * area / root)
    return q, dq


def plate_deflection(
    pressure: float | np.ndarray, *, outer_radius: float, inner_radius: float, thickness: float,
    youngs_modulus: float, poisson_ratio: float, shim_count: int = 1,
) -> float | np.ndarray:
    """Deflection of the free outer edge of an annular plate clamped at its inner edge, law (4).

    Thin-plate (Kirchhoff) theory for a uniform pressure ``q`` over the annulus
    ``b <= r <= a``, inner edge clamped, outer edge free [2]_, [3]_. With
    ``rho = b / a`` and ``L = ln(a / b)``:

    .. math::
        w(a) = \\frac{3 (1 - \\nu^2) q a^4}{16 E h^3}
               \\frac{N}{(1 + \\nu) + (1 - \\nu) \\rho^2}

        N = (7 + 3\\nu) - (1 + 7\\nu)\\rho^2 - (7 - 5\\nu)\\rho^4 + (1 - \\nu)\\rho^6
            - 4 (5 - \\nu)\\rho^2 L - 4 (1 + \\nu)\\rho^4 L - 16 (1 + \\nu)\\rho^2 L^2

    Departure from the paper: the printed eq. (4) of [1]_ is garbled in the available text
    (it has no Poisson ratio and does not vanish as ``a -> b``); this plate-theory form is
    the model. It vanishes as ``a -> b`` (``N`` -> 0 like ``(1 - rho)^4``) and is checked
    against a numerical solution of the axisymmetric plate equation in the tests. A stack of
    ``n`` equal unbonded shims shares the load by bending stiffness, so it deflects ``1/n``
    as much. Small-deflection theory holds while ``w`` is below about ``h / 2``.

    Parameters
    ----------
    pressure : float or ndarray
        Uniform pressure q [Pa] (use ``dp - dp_0`` for a preloaded disc).
    outer_radius, inner_radius : float
        a, b [m], ``b < a``.
    thickness : float
        h of one shim [m].
    youngs_modulus : float
        E [Pa].
    poisson_ratio : float
        nu [-].
    shim_count : int
        n equal shims.

    Returns
    -------
    float or ndarray
        w(a) [m], positive in the direction of the pressure.
    """
    a, b, nu = outer_radius, inner_radius, poisson_ratio
    if not 0.0 < b < a:
        raise ValueError(f"plate radii must satisfy 0 < inner_radius < outer_radius, got b={b!r}, a={a!r}")
    r = b / a
    ln = math.log(a / b)
    n_poly = (
        (7 + 3 * nu) - (1 + 7 * nu) * r**2 - (7 - 5 * nu) * r**4 + (1 - nu) * r**6
        - 4 * (5 - nu) * r**2 * ln - 4 * (1 + nu) * r**4 * ln - 16 * (1 + nu) * r**2 * ln**2
    )
    factor = 3 * (1 - nu**2) * a**4 / (16 * youngs_modulus * thickness**3 * shim_count)
    return factor * n_poly / ((1 + nu) + (1 - nu) * r**2) * pressure


def plate_compliance(**plate: float) -> float:
    """Edge deflection per unit pressure w(a)/q of :func:`plate_deflection` [m/Pa]."""
    return float(plate_deflection(1.0, **plate))
