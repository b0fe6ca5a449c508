"""The roll-in-cornering study (``qcar roll``): steady roll and load transfer against Milliken
& Milliken (1995, ch. 18) and Gillespie (1992, ch. 8), roll damping per valve command, the
sweep's quasi-static end, the roll skyhook against every fixed command, and the command line."""

import csv
import json
import math

import numpy as np
import pytest

import qcar.studies.commands as commands
import qcar.studies.roll as roll_study
from qcar.envs import full_car_preset
from qcar.envs.semi_active import default_damper_params
from qcar.envs.vehicle import GRAVITY
from qcar.studies.cli import main
from qcar.studies.commands import roll as roll_command
from qcar.studies.roll import gas_spring_rate, make_full_car, roll_theory, run_roll

PASSIVE = (0.0, 0.5, 1.0)


@pytest.fixture(scope="module")
def step_04g():
    """The default study at 0.4 g: the CDC damper at three fixed commands and the roll skyhook."""
    return run_roll(lateral_g=0.4, commands=PASSIVE)


@pytest.fixture(scope="module")
def step_01g():
    return run_roll(lateral_g=0.1, commands=(0.0,), controller=False)


def _textbook_gradient(car, extra_spring_rate=0.0):
    """phi / a_y = m_s h / (K_f + K_r - m_s g h) [rad s^2/m], written out here, not taken
    from the study: each axle's (k_s/2 + k_b) t^2 in series with its tyres' k_t t^2 / 2."""
    k_t, h = car.tyre.rate, car.body.cg_height

    def axle(a, t):
        k_susp = ((a.spring_rate + extra_spring_rate) / 2 + a.anti_roll_bar_rate) * t * t
        k_tyre = k_t * t * t / 2
        return k_susp * k_tyre / (k_susp + k_tyre)

    k_phi = axle(car.front, car.geometry.front_track) + axle(car.rear, car.geometry.rear_track)
    return car.body.mass * h / (k_phi - car.body.mass * GRAVITY * h)


def test_steady_roll_gradient_against_the_formula(step_01g, step_04g):
    car = full_car_preset()
    assert math.degrees(_textbook_gradient(car) * GRAVITY) == pytest.approx(5.0148, abs=1e-4)  # docs/full_car.md
    # the hydraulic damper's gas volume shrinks as its rod goes in: a spring of 243 N/m beside
    # each corner's 18 kN/m, which stiffens the roll by about 0.5 % (the formula without it
    # would be off by that much, the model is not)
    gas = gas_spring_rate(make_full_car(car, default_damper_params()).dampers[0])
    assert gas == pytest.approx(242.67, rel=1e-3)
    expected = _textbook_gradient(car, gas)
    for result, g, bound in ((step_01g, 0.1, 0.005), (step_04g, 0.4, 0.005)):
        case = result.cases[0]
        measured = math.radians(case.figures["roll_gradient_deg_g"]) / GRAVITY
        print(f"\nroll gradient at {g} g: {case.figures['roll_gradient_deg_g']:.4f} deg/g, formula with the gas spring "
              f"{math.degrees(expected * GRAVITY):.4f} deg/g ({measured / expected - 1:+.2e}), without "
              f"{math.degrees(_textbook_gradient(car) * GRAVITY):.4f} deg/g")
        # 0.5 %: the formula is the linear limit; the model's sin(phi), cos(phi) take 6e-4 off
        # at 0.4 g (2 deg of roll) and 4e-5 at 0.1 g
        assert measured == pytest.approx(expected, rel=bound)
        assert case.figures["settled"]
    assert math.degrees(expected * GRAVITY) == pytest.approx(result.theory["formula_with_gas_spring"]
                                                             ["roll_gradient_deg_g"], rel=1e-12)


def test_the_linear_damper_rolls_as_the_textbook_formula():
    """No gas spring: the formula as printed. 10 s: the linear damper's roll mode (damping
    ratio about 0.1) needs 8 s to come within 1e-4 of its steady state."""
    result = run_roll(fidelity="linear", lateral_g=0.1, duration=10.0, commands=(0.0,), controller=False)
    gradient = math.radians(result.cases[0].figures["roll_gradient_deg_g"]) / GRAVITY
    print(f"\nlinear damper: {math.degrees(gradient * GRAVITY):.4f} deg/g")
    assert gradient == pytest.approx(_textbook_gradient(full_car_preset()), rel=0.005)


def test_steady_load_transfer_per_axle(step_04g, step_01g):
    """Each axle's steady load transfer against ``K_axle phi / t_axle``.

    Derivation: the roll centre is on the road, so no load goes through the links (no
    geometric transfer); all of it goes through the springs, bar and tyres. At steady state
    each wheel is in vertical equilibrium, so the roll moment the axle's springs and bar put
    on the body, K_susp (phi - phi_axle), is the moment its tyres carry, K_tyre phi_axle, with
    phi_axle = (z_wl - z_wr) / t: the two in series, K_axle phi. The tyres carry it as the
    left-right difference of their loads at +-t/2: (F_r - F_l)/2 * t. So dF = K_axle phi / t,
    with phi the body's measured roll (exact in the model, whose springs are linear in the
    joint coordinates) and K_axle including the dampers' gas spring.
    """
    car = full_car_preset()
    for result, g in ((step_01g, 0.1), (step_04g, 0.4)):
        theory = roll_theory(car, result.theory["formula_with_gas_spring"]["gas_spring_rate_N_m"])
        for case in result.cases:
            f = case.figures
            phi = math.radians(f["steady_roll_deg"])
            front, rear = theory.load_transfer(phi)
            print(f"\n{case.name} at {g} g: front {f['load_transfer_front_N']:.2f} N (formula {front:.2f}), rear "
                  f"{f['load_transfer_rear_N']:.2f} N (formula {rear:.2f})")
            # 1e-4: exact but for the residual motion in the steady window (measured 1e-6 to 2e-5)
            assert f["load_transfer_front_N"] == pytest.approx(front, rel=1e-4)
            assert f["load_transfer_rear_N"] == pytest.approx(rear, rel=1e-4)
            # moment balance about the roll centre: the tyres carry m_s a_y h cos(phi) + m_s g h sin(phi)
            moment = car.body.mass * car.body.cg_height * (g * GRAVITY * math.cos(phi) + GRAVITY * math.sin(phi))
            carried = f["load_transfer_front_N"] * car.geometry.front_track + \
                f["load_transfer_rear_N"] * car.geometry.rear_track
            assert carried == pytest.approx(moment, rel=1e-4)
            static_front = result.cases[0].run.static_tyre_force[0]
            assert f["load_transfer_ratio_front"] == pytest.approx(f["load_transfer_front_N"] / static_front)
    # the front's share of the load transfer is its share of the roll stiffness: 58.5 %
    f = step_04g.cases[0].figures
    share = f["load_transfer_front_N"] * car.geometry.front_track / carried
    assert share == pytest.approx(theory.front_share, rel=1e-4)
    assert 0.58 < share < 0.59


def test_a_harder_valve_overshoots_less(step_04g):
    passive = [c for c in step_04g.cases if c.command is not None]
    overshoot = [c.figures["overshoot_pct"] for c in passive]
    settle = [c.figures["settling_time_s"] for c in passive]
    rate = [c.figures["peak_roll_rate_deg_s"] for c in passive]
    print("\n" + ", ".join(f"u={c.command:g}: {o:.1f} % overshoot, settles in {s:.3f} s"
                           for c, o, s in zip(passive, overshoot, settle)))
    assert [c.command for c in passive] == list(PASSIVE)
    assert overshoot[0] < overshoot[1] < overshoot[2]
    assert settle[0] < settle[1] < settle[2]
    assert rate[0] < rate[1] < rate[2]
    # the steady roll is the springs': the valve changes only the way there (1e-6: the
    # seal friction's smoothed Coulomb force fades with the velocity)
    steady = [c.figures["steady_roll_deg"] for c in passive]
    assert np.ptp(steady) < 1e-6 * steady[0]


def test_sweep_low_frequency_gain_is_the_steady_gradient(step_04g):
    """At 0.1 Hz, 1/15 of the roll mode, the dynamic amplification 1/(1 - (f/f_n)^2) is
    0.4 %: the gain is the steady gradient within 1 %. 0.4 g: at 0.1 g the seal friction's
    share of the roll moment takes 0.9 % off the gain (and lags it by 7 deg)."""
    result = run_roll(input_kind="sweep", lateral_g=0.4, frequencies=(0.1,), duration=3.0, commands=(0.0, 1.0),
                      controller=False)
    for case in result.cases:
        steady = next(c for c in step_04g.cases if c.command == case.command).figures["roll_gradient_deg_g"]
        gain = case.figures["low_frequency_gain_deg_g"]
        print(f"\n{case.name}: {gain:.4f} deg/g at 0.1 Hz, steady {steady:.4f} deg/g")
        assert gain == pytest.approx(steady, rel=0.01)
        assert -10.0 < case.sweep[0]["roll_phase_deg"] < 0.0  # lagging, a little


def test_roll_skyhook_is_judged_against_every_passive_command(step_04g):
    comparison = step_04g.comparison["roll skyhook"]
    law = next(c for c in step_04g.cases if c.command is None)
    passive_names = {c.name for c in step_04g.cases if c.command is not None}
    for metric, figures in comparison.items():
        assert set(figures["passive"]) == passive_names and figures["passive_cases"] == len(PASSIVE)
        assert math.isfinite(figures["controller"]), metric
        print(f"\n{metric}: skyhook {figures['controller']:.4g}, "
              + ", ".join(f"{k} {v:.4g}" for k, v in figures["passive"].items()))
    assert all(math.isfinite(v) for v in law.figures.values())
    u = law.run.command
    assert np.all((u >= 0.0) & (u <= 1.0)) and np.ptp(u) > 0.5  # it switches
    # in pure roll on a flat road the stroke follows the body (the wheels hardly move), so
    # y_i phi' v_i > 0 nearly always and the law asks for the hardest valve: it rolls as the
    # hardest fixed command (within 0.5 % of its overshoot) and beats every softer one
    hard = comparison["overshoot_pct"]["passive"]["passive u=0"]
    assert comparison["overshoot_pct"]["controller"] == pytest.approx(hard, rel=0.005)
    assert comparison["overshoot_pct"]["passive_beaten"] >= len(PASSIVE) - 1


# ---- the command line ------------------------------------------------------------------------


@pytest.fixture
def qcar(monkeypatch):
    """``qcar ARGV`` with the roll command registered (whether or not the CLI lists it yet)."""
    monkeypatch.setitem(commands.COMMANDS, "roll", roll_command)

    def run(argv):
        try:
            return main(argv)
        except SystemExit as stop:
            return stop.code

    return run


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_cli_writes_its_files(qcar, tmp_path, capsys):
    out = tmp_path / "step"
    assert qcar(["roll", "--duration", "2", "--commands", "0,1", "--out", str(out), "--histories"]) == 0
    printed = capsys.readouterr().out
    assert "roll skyhook" in printed and "deg/g" in printed
    rows = _rows(out / "results.csv")
    assert [r["case"] for r in rows] == ["passive u=0", "passive u=1", "roll skyhook"]
    for r in rows:
        assert math.isfinite(float(r["overshoot_pct"]))
        if r["settled"] == "True":  # 2 s is too short for the softest valve to settle
            assert 4.9 < float(r["roll_gradient_deg_g"]) < 5.1
    assert rows[0]["settled"] == "True" and rows[1]["settled"] == "False" and rows[1]["settling_time_s"] == ""
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is False and summary["settings"]["input"] == "step"
    assert set(summary["comparison"]["roll skyhook"]["overshoot_pct"]["passive"]) == {"passive u=0", "passive u=1"}
    for name in ("roll.png", "load_transfer.png"):
        assert (out / name).stat().st_size > 20_000
    assert not (out / "sweep.csv").exists()
    body = np.genfromtxt(out / "histories" / "roll_skyhook_body.csv", delimiter=",", names=True)
    assert body.size == 2000 and body["lateral_acceleration_m_s2"][-1] == pytest.approx(0.4 * GRAVITY)
    corner = np.genfromtxt(out / "histories" / "roll_skyhook_rr.csv", delimiter=",", names=True)
    assert corner.size == 2000 and "tyre_force_N" in corner.dtype.names

    sweep = tmp_path / "sweep"
    assert qcar(["roll", "--input", "sweep", "--f-min", "0.5", "--f-max", "2", "--f-points", "2", "--duration", "1",
                 "--commands", "0,1", "--no-controller", "--out", str(sweep)]) == 0
    points = _rows(sweep / "sweep.csv")
    assert [(p["case"], float(p["frequency_Hz"])) for p in points] == [
        ("passive u=0", 0.5), ("passive u=0", 2.0), ("passive u=1", 0.5), ("passive u=1", 2.0)]
    assert (sweep / "sweep.png").stat().st_size > 20_000
    assert len(json.loads((sweep / "summary.json").read_text())["sweep"]) == 4


def _refused(qcar, capsys, argv, *words):
    """``argv`` is refused with exit code 2 in one line holding each of ``words``."""
    code = qcar(argv)
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2, lines
    assert len(lines) == 1 or lines[-1].startswith("qcar roll: error:"), lines
    for word in words:
        assert word in lines[-1], (word, lines[-1])
    assert "Traceback" not in lines[-1]


@pytest.mark.parametrize(("options", "words"), [
    (["--lateral-g", "0"], ("--lateral-g", "0.0 g", "> 0")),
    (["--lateral-g=-0.3"], ("--lateral-g", "-0.3 g")),
    (["--lateral-g", "1.5"], ("--lateral-g", "1.5 g", "1.2 g")),
    (["--lateral-g", "nan"], ("--lateral-g", "nan")),
    (["--lateral-g", "lots"], ("--lateral-g", "'lots'")),
    (["--input", "chirp"], ("--input", "chirp")),
    (["--duration", "0.5"], ("--duration 0.5 s", "0.6 s")),
    (["--input", "ramp", "--ramp-time", "3", "--duration", "3"], ("--duration 3 s", "--ramp-time 3 s")),
    (["--ramp-time", "0"], ("--ramp-time", "0.0")),
    (["--input", "sweep", "--f-min", "2", "--f-max", "1"], ("--f-min 2 Hz", "--f-max 1 Hz")),
    (["--input", "sweep", "--f-max", "50"], ("--f-max 50 Hz", "10 Hz")),
    (["--input", "sweep", "--f-min", "1e-6"], ("--f-min 1e-06 Hz", "0.02 Hz")),
    (["--input", "sweep", "--f-min", "0.02", "--duration", "1e5"], ("--f-min 0.02 Hz", "longer than one run")),
    (["--f-points", "1"], ("--f-points", "1 must be from 2")),
    (["--commands", "0,2"], ("--commands",)),
    (["--vehicle", "no_such_car.toml"], ("--vehicle no_such_car.toml", "no such file")),
])
def test_bad_cli_input_is_refused_in_one_line(qcar, tmp_path, capsys, monkeypatch, options, words):
    monkeypatch.setattr(roll_study, "run_roll", lambda *a, **k: pytest.fail("the study started"))
    _refused(qcar, capsys, ["roll", *options, "--out", str(tmp_path / "o")], *words)


def test_a_bad_full_car_file_names_field_and_value(qcar, tmp_path, capsys):
    from importlib import resources

    text = (resources.files("qcar.envs") / "presets" / "full_car" / "passenger_car.toml").read_text()
    bad = tmp_path / "bad_car.toml"
    bad.write_text(text.replace("mass = 1240.0", "mass = -1240.0", 1))
    _refused(qcar, capsys, ["roll", "--vehicle", str(bad), "--out", str(tmp_path / "o")], "bad_car.toml",
             "body.mass = -1240.0")


def test_a_quarter_car_is_refused(qcar, tmp_path, capsys):
    from importlib import resources

    quarter = tmp_path / "quarter.toml"
    quarter.write_text((resources.files("qcar.envs") / "presets" / "passenger_car.toml").read_text())
    _refused(qcar, capsys, ["roll", "--vehicle", str(quarter), "--out", str(tmp_path / "o")], "quarter.toml",
             "qcar roll takes a full car")


def test_run_roll_refuses_settings_out_of_range():
    with pytest.raises(ValueError, match=r"lateral_g = 1.3 g must be > 0 and at most 1.2 g"):
        run_roll(lateral_g=1.3)
    with pytest.raises(ValueError, match="input 'chirp': unknown"):
        run_roll(input_kind="chirp")
    with pytest.raises(ValueError, match=r"frequency = 12.0 Hz"):
        run_roll(input_kind="sweep", frequencies=(1.0, 12.0))
    with pytest.raises(ValueError, match="duration = 0.5 s must be longer than 0.6 s"):
        run_roll(duration=0.5)
