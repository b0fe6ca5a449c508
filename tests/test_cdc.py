"""The semi-active (CDC) damper: its control valve's law, its authority, and the passive
damper's physical checks at the commands a controller uses (test_models.py runs them all at
command 0)."""

import math

import numpy as np
import pytest
from conftest import lagged_difference, last_cycle, sine_run

from qcar.damper import (DynamicDamper, ParameterError, QuasiStaticDamper, load_parameters, preset, save_parameters,
                    tabulate_force_map)
from qcar.damper import _kernels as k
from qcar.studies.cli import main
from qcar.studies.dyno import run_dyno


@pytest.fixture(scope="module")
def cdc():
    return preset("cdc_passenger_car")


@pytest.fixture(scope="module")
def fan(cdc):
    """The dynamic dyno's characteristic at 0.5 m/s peak, +-25 mm, hardest and softest."""
    result = run_dyno(cdc, frequencies=[1.0], velocities=[0.5], commands=[0.0, 1.0], cycles=2)
    return {c.command: c for c in result.characteristic}


def test_authority_in_both_strokes(fan):
    hard, soft = fan[0.0], fan[1.0]
    print(f"0.5 m/s: rebound {hard.rebound_force:.0f} / {soft.rebound_force:.0f} N, "
          f"compression {hard.compression_force:.0f} / {soft.compression_force:.0f} N")
    assert hard.rebound_force / soft.rebound_force >= 3.0
    assert hard.compression_force / soft.compression_force >= 2.5
    # the figures the preset and docs/semi_active_damper.md give, to 5 %
    assert (hard.rebound_force, hard.compression_force) == pytest.approx((1275.0, -510.0), rel=0.05)
    assert (soft.rebound_force, soft.compression_force) == pytest.approx((223.0, -195.0), rel=0.05)


def test_the_hardest_setting_is_near_the_passive_damper(fan, params):
    """"Near": within 25 % in each stroke at 0.5 m/s (a CDC damper replaces the passive one of
    the same car, its hardest setting about as firm)."""
    (passive,) = run_dyno(params, frequencies=[1.0], velocities=[0.5], cycles=2).characteristic
    hard = fan[0.0]
    assert hard.rebound_force == pytest.approx(passive.rebound_force, rel=0.25)
    assert hard.compression_force == pytest.approx(passive.compression_force, rel=0.25)


def test_control_valve_law(cdc):
    """Closed below blow-off but for its bleed; far above it the pilot valve's characteristic
    ``dp = dp_0(u) + rho Q^2 / (2 (C_d A(u))^2)`` with both settings blended as documented."""
    model = DynamicDamper(cdc)
    P = model._P
    cv, rho = cdc.control_valve, cdc.oil.density
    for u in (0.0, 0.3, 1.0):
        blow_off = (1 - u) * cv.hard_pressure + u * cv.soft_pressure
        area = ((1 - u) / cv.hard_area**2 + u / cv.soft_area**2) ** -0.5
        bleed = ((1 - u) / cv.hard_bleed_area**2 + u / cv.soft_bleed_area**2) ** -0.5

        def bleed_flow(dp):
            return cv.discharge_coefficient * bleed * math.sqrt(2 * dp / rho)

        below = 0.9 * blow_off
        # the regularised orifice differs from the square root by (dp_t / dp)^2 / 4, < 1e-6 here
        assert k.control_valve_flow(below, u, P)[0] == pytest.approx(bleed_flow(below), rel=1e-6)
        # 100 opening pressures above blow-off the main stage's regularisation is 2.5e-5
        excess = 100.0 * cv.opening_pressure
        dp = blow_off + excess
        main = k.control_valve_flow(dp, u, P)[0] - bleed_flow(dp)
        assert dp == pytest.approx(blow_off + rho * main**2 / (2 * (cv.discharge_coefficient * area) ** 2), rel=1e-4)
        # the main stage is one-way: a reverse drop passes the bleed alone
        assert k.control_valve_flow(-2e5, u, P)[0] == pytest.approx(-bleed_flow(2e5), rel=1e-6)


def test_the_fan_is_ordered_and_its_map_inverts(cdc):
    """At every speed a higher command softens both strokes, so the map inverts uniquely."""
    fmap = tabulate_force_map(cdc, velocities=np.linspace(-1.0, 1.0, 21), commands=np.linspace(0, 1, 6))
    moving = np.abs(fmap.velocities) >= 0.1
    rebound = fmap.forces[moving & (fmap.velocities > 0)]
    compression = fmap.forces[moving & (fmap.velocities < 0)]
    assert np.all(np.diff(rebound, axis=1) < 0) and np.all(np.diff(compression, axis=1) > 0)
    for v in (-0.6, -0.2, 0.1, 0.3, 0.8):
        for u in (0.1, 0.5, 0.9):
            assert fmap.command_for_force(v, fmap.force(v, u)) == pytest.approx(u, abs=1e-9), (v, u)


def test_control_valve_flow_is_counted_as_content_of_its_upstream_chamber(cdc):
    """R -> E carries R's compressed oil (content = volume / s(p_R)); E -> R the reserve's,
    taken as incompressible (s = 1), as every other flow out of and into the reserve."""
    P, T = DynamicDamper(cdc)._P, DynamicDamper(cdc)._T
    for p_r, p_e in ((3e6, 5e5), (4e5, 5e5)):
        q = k.control_valve_flow(p_r - p_e, 0.4, P)[0]
        out = k.network_flows_at(p_r, p_r, p_e, 0.4, P, T)
        upstream = 1.0 / k.specific_volume(p_r, P) if p_r >= p_e else 1.0
        assert out[8] == pytest.approx(q * upstream, rel=1e-12) and out[10] == q
        assert out[9] == pytest.approx(k.control_valve_flow(p_r - p_e, 0.4, P)[1] * upstream, rel=1e-12)


@pytest.mark.parametrize("command", [0.0, 0.5, 1.0])
def test_quasi_static_and_dynamic_agree_at_low_frequency_at_every_command(cdc, command):
    """0.5 Hz, +-25 mm: the dynamic force is the quasi-static one delayed by the chambers' lag
    (under 3 ms), within 2 % of the peak force (see test_models.py)."""
    f = 0.5
    _, _, _, f_dyn = sine_run(DynamicDamper(cdc), 0.025, f, command=command)
    _, _, _, f_qs = sine_run(QuasiStaticDamper(cdc), 0.025, f, command=command)
    f_dyn, f_qs = last_cycle([f_dyn, f_qs], f)
    assert lagged_difference(f_dyn, f_qs, 3).max() <= 0.02 * np.abs(f_qs).max()


def test_quasi_static_with_a_cavitating_rebound_chamber_solves_c_s_balance(cdc):
    """An undersized piston intake: in compression R cannot fill and holds the vapour
    pressure. C's balance then sets p_C; the steady dynamic model agrees (within 1 %)."""
    p = cdc.replace(**{"piston.bypass_valve.port_area": 3e-6, "piston.bypass_valve.max_lift": 1e-4})
    v, x = -1.0, 0.03
    d = DynamicDamper(p)
    d.reset(x, v, 1.0)
    for _ in range(40):
        x += v * 1e-3
        f_dyn = d.step(x, v, 1e-3, 1.0)
    q = QuasiStaticDamper(p)
    q.reset(x, v, 1.0)
    f_qs = q.step(x, v, 1e-3, 1.0)
    assert q.pressures["rebound"] == cdc.oil.vapour_pressure
    flows = q.flows
    q_rc = flows["rebound"] - flows["bypass"]
    q_ce = flows["compression"] - flows["intake"]
    area = q._P[k.P_AP]
    assert q_rc - q_ce == pytest.approx(area * v, rel=1e-6)  # C's balance: dV_C/dt = A_p v
    assert f_qs == pytest.approx(f_dyn, rel=0.01)


@pytest.mark.parametrize("command", [0.5, 1.0])
@pytest.mark.parametrize("cls", [DynamicDamper, QuasiStaticDamper])
def test_heat_equals_loop_area_at_every_command(cdc, cls, command):
    """The control valve's heat is counted: the loop area equals the model's own heat within
    the trapezoidal quadrature and the throttled oil's expansion (< 0.3 %)."""
    frequency, amplitude = 4.0, 0.025
    dt = 1 / (frequency * 1000)
    d = cls(cdc)
    _, x, _, force = sine_run(d, amplitude, frequency, dt=dt, cycles=2, command=command)
    d1 = cls(cdc)
    sine_run(d1, amplitude, frequency, dt=dt, cycles=1, command=command)
    heat = d.dissipated_energy - d1.dissipated_energy
    n = len(x) // 2
    xs, fs = x[n - 1:], force[n - 1:]
    work = np.sum(0.5 * (fs[1:] + fs[:-1]) * np.diff(xs))
    assert work == pytest.approx(heat, rel=3e-3)


def test_oil_is_conserved_while_the_command_moves(cdc):
    """A command switching between hardest and softest at 7 Hz over 30 cycles at 5 Hz: the
    fill is kept to rounding, and at rest the damper returns to its static state."""
    d = DynamicDamper(cdc)
    start = d.oil_content()
    omega, dt = 2 * math.pi * 5.0, 1e-3
    for i in range(1, 6001):
        t = i * dt
        command = 1.0 if math.sin(2 * math.pi * 7.0 * t) > 0 else 0.0
        d.step(0.025 * math.sin(omega * t), 0.025 * omega * math.cos(omega * t), dt, command)
    assert abs(sum(d.oil_content().values()) - sum(start.values())) < 1e-14 * sum(start.values())
    for _ in range(3000):  # at rest with the widest bleed, through which the chambers settle
        d.step(0.0, 0.0, dt, 1.0)
    for name, content in d.oil_content().items():
        assert content == pytest.approx(start[name], rel=1e-9, abs=1e-15)
    assert d.pressures["rebound"] == pytest.approx(d.static_pressure(0.0), rel=1e-6)


def test_one_way_elements_never_pass_reverse_flow(cdc):
    """The piston intake and the two reliefs have no disc orifices, and the control valve's
    main stage is one-way: against a reverse drop each passes nothing (the control valve its
    bleed only)."""
    d = DynamicDamper(cdc)
    omega, reversed_seen = 2 * math.pi * 8.0, set()
    for i in range(1, 400):
        t = i * 5e-4
        u = 0.5 + 0.5 * math.sin(2 * math.pi * 3.0 * t)
        d.step(0.02 * math.sin(omega * t), 0.02 * omega * math.cos(omega * t), 5e-4, u)
        p, q = d.pressures, d.flows
        for name, drop in (("rebound", p["rebound"] - p["compression"]), ("bypass", p["compression"] - p["rebound"]),
                           ("compression", p["compression"] - p["reserve"])):
            if drop < -1e3:
                reversed_seen.add(name)
                assert q[name] == 0.0, name
            assert q[name] >= 0.0, name
    assert reversed_seen == {"rebound", "bypass", "compression"}


@pytest.mark.parametrize(("amplitude", "frequency"), [(0.025, 6.0), (0.001, 30.0)])
def test_halving_the_step_changes_peak_forces_below_half_percent_at_the_soft_end(cdc, amplitude, frequency):
    peaks = []
    for dt in (1e-3, 5e-4):
        _, _, _, force = sine_run(DynamicDamper(cdc, max_substep=dt), amplitude, frequency, dt=dt, command=1.0)
        (force,) = last_cycle([force], frequency, dt)
        peaks.append((force.max(), force.min()))
    (hi1, lo1), (hi2, lo2) = peaks
    assert abs(hi1 / hi2 - 1) < 5e-3 and abs(lo1 / lo2 - 1) < 5e-3


@pytest.mark.parametrize("fidelity", [DynamicDamper, QuasiStaticDamper])
def test_no_nan_to_3_m_s_and_30_hz_with_a_switching_command(cdc, fidelity):
    """The envelope (peak velocity up to 3 m/s, up to 30 Hz, +-60 mm: the car's travel between
    its bump stops) with the command jumping between its ends every 25 ms: finite forces, no
    pressure below vapour."""
    p_vap = cdc.oil.vapour_pressure
    for amplitude, frequency in ((0.06, 0.5), (0.06, 3.0 / (2 * math.pi * 0.06)), (0.016, 30.0), (0.002, 30.0),
                                 (0.03, 15.0)):
        d = fidelity(cdc)
        dt = min(1e-3, 1 / (frequency * 200))
        omega = 2 * math.pi * frequency
        d.reset(0.0, amplitude * omega)
        for i in range(1, int(round(2 / (frequency * dt))) + 1):
            t = i * dt
            command = float(int(t / 0.025) % 2)
            force = d.step(amplitude * math.sin(omega * t), amplitude * omega * math.cos(omega * t), dt, command)
            assert math.isfinite(force), (amplitude, frequency)
            assert min(d.pressures["rebound"], d.pressures["compression"]) >= p_vap * (1 - 1e-12)


def test_the_force_follows_the_lagged_command(cdc):
    """At a steady 0.3 m/s rebound the command steps from hardest to softest: the opening is
    the exact first-order lag of the solenoid (tau = 15 ms), and at every step the force is
    the quasi-static force at that opening, to within the chambers' own lag (the force falls
    at up to 66 kN/s; 1.5 ms of it is about 100 N) and 2 % of the hard force."""
    tau = cdc.semi_active.time_constant
    d = DynamicDamper(cdc)
    q = QuasiStaticDamper(cdc)
    v, dt, x = 0.3, 1e-3, -0.04
    d.reset(x, v, 0.0)
    for _ in range(30):
        x += v * dt
        hard = d.step(x, v, dt, 0.0)

    def steady(opening):
        """The quasi-static force with the valve held at ``opening``."""
        q.reset(x, v, opening)
        return q.step(x, v, dt, opening)

    settled = []
    for i in range(1, 101):
        x += v * dt
        force = d.step(x, v, dt, 1.0)
        opening = d.command_opening
        assert opening == pytest.approx(1 - math.exp(-i * dt / tau), rel=1e-12)
        now, before = steady(opening), steady(max(0.0, 1.0 - math.exp(-(i * dt - 1.5e-3) / tau)))
        assert min(now, before) - 0.02 * hard <= force <= max(now, before) + 0.02 * hard, i
        settled.append(abs(force - now))
    assert settled[-1] < 0.01 * hard  # after 6.7 time constants the opening and force have settled


@pytest.mark.parametrize(("change", "field"), [
    ({"control_valve.soft_pressure": 2.0e6}, "control_valve.soft_pressure"),
    ({"control_valve.soft_area": 1.0e-6}, "control_valve.soft_area"),
    ({"control_valve.soft_bleed_area": 1.0e-6}, "control_valve.soft_bleed_area"),
    ({"semi_active.time_constant": -0.01}, "semi_active.time_constant"),
    ({"control_valve.hard_area": 0.0}, "control_valve.hard_area"),
    ({"control_valve.opening_pressure": float("nan")}, "control_valve.opening_pressure"),
    ({"control_valve.hard_area": 1e-200}, "control_valve.hard_area"),
    ({"control_valve.opening_pressure": 1e300}, "control_valve.opening_pressure"),
])
def test_a_valve_that_cannot_be_is_a_named_error(cdc, change, field):
    with pytest.raises(ParameterError, match=field.replace(".", r"\.")):
        cdc.replace(**change)


def test_parameter_files_keep_the_control_valve_and_passive_ones_have_none(cdc, params, tmp_path):
    assert load_parameters(save_parameters(cdc, tmp_path / "cdc.toml")) == cdc
    save_parameters(params, tmp_path / "passive.toml")
    assert "control_valve" not in (tmp_path / "passive.toml").read_text()
    assert load_parameters(tmp_path / "passive.toml").control_valve is None
    with pytest.raises(ParameterError, match="unknown damper parameter 'control_valve.hard_area'"):
        params.replace(**{"control_valve.hard_area": 1e-5})


def test_qcar_dyno_draws_the_fan(tmp_path, capsys):
    out = tmp_path / "fan"
    code = main(["dyno", "--damper", "cdc_passenger_car", "--commands", "0,0.5,1", "--frequencies", "2",
                 "--velocities", "0.2,0.5", "--cycles", "2", "--out", str(out)])
    assert code == 0
    rows = (out / "characteristic.csv").read_text().splitlines()[1:]
    assert sorted({float(r.split(",")[0]) for r in rows}) == [0.0, 0.5, 1.0] and len(rows) == 6
    assert (out / "characteristic.png").stat().st_size > 10_000
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["dyno", "--commands", "0,1.5", "--out", str(out)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--commands" in err and "1.5" in err
    assert main(["dyno", "--damper", "nope", "--out", str(out)]) == 2
    assert "--damper nope: neither a file nor a shipped preset (cdc_passenger_car, passenger_car)" in \
        capsys.readouterr().err


def test_a_force_map_of_any_damper_model_the_linear_law_exactly():
    # the settled force of the linear damper is c(u) v with c(u) = c (1 - u (1 - r_soft)): the
    # map's entries are that law to round-off
    from qcar.damper import LinearDamper

    damper = LinearDamper(1500.0, 600.0, soft_ratio=0.2)
    fmap = tabulate_force_map(damper=damper, velocities=np.linspace(-1.0, 1.0, 9), commands=np.linspace(0, 1, 5))
    v, u = fmap.velocities[:, None], fmap.commands[None, :]
    expected = np.where(v > 0, 1500.0, 600.0) * v * (1.0 - u * 0.8)
    np.testing.assert_allclose(fmap.forces, expected, rtol=1e-12, atol=1e-9)
