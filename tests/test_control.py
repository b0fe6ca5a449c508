"""The controller comparison (`qcar control`): files, the passive reference, what theory says."""

import json
import math

import numpy as np
import pytest

from damper import preset, tabulate_force_map
from envs.controllers import ADD, Groundhook, Passive, SkyhookContinuous
from envs.vehicle import vehicle_preset
from studies.cli import main
from studies.control import ControlCase, default_cases, improvements, run_control


@pytest.fixture(scope="module")
def fmap():
    return tabulate_force_map(preset("passenger_car"))


def test_default_cases():
    cases = default_cases(("B", "C"), (50.0, 90.0), 10.0, seed=3)
    assert [c.name for c in cases] == ["class B 50 km/h", "class B 90 km/h", "class C 50 km/h", "class C 90 km/h",
                                       "half_sine 50 mm 40 km/h"]
    assert cases[0].seed == cases[1].seed == 3 and cases[2].seed == 4  # one road per class
    with pytest.raises(ValueError, match="road class"):
        default_cases(("Q",))
    with pytest.raises(ValueError, match="bump"):
        default_cases(bump="meteor")


def test_improvements_against_the_best_passive_per_figure():
    def row(name, aw, dlc):
        return {"case": "c", "controller": name, "a_w_m_s2": aw, "vdv_m_s1_75": aw, "dlc": dlc, "peak_stroke_m": 0.03,
                "damper_energy_J": 100.0}

    rows = [row("passive soft", 1.0, 0.30), row("passive hard", 1.5, 0.20), row("law", 0.9, 0.22)]
    (imp,) = improvements(rows)
    assert imp["a_w_m_s2_change_pct"] == pytest.approx(-10.0) and imp["a_w_m_s2_best_passive"] == "passive soft"
    assert imp["dlc_change_pct"] == pytest.approx(10.0) and imp["dlc_best_passive"] == "passive hard"
    assert math.isnan(imp["dlc_at_equal_comfort_change_pct"])  # a_w below the passive family's range
    (imp,) = improvements(rows[:2] + [row("law", 1.25, 0.2)])
    assert imp["dlc_at_equal_comfort_change_pct"] == pytest.approx(-20.0)  # the family gives 0.25 at a_w 1.25


def test_theory_checks_hold_on_the_transmissibilities(fmap):
    """Skyhook lowers the body-resonance peak, groundhook the wheel-hop peak, ADD the body gain
    above resonance (each against the passive settings named in the check)."""
    vehicle = vehicle_preset()
    c_sky = 2.0 * math.sqrt(vehicle.suspension.spring_rate * vehicle.masses.sprung)
    controllers = [Passive(1.0, "passive soft"), Passive(0.5, "passive medium"), Passive(0.0, "passive hard"),
                   SkyhookContinuous(fmap, c_sky), Groundhook(fmap), ADD(fmap)]
    result = run_control(cases=[], controllers=controllers, transmissibility_duration=40.0)
    checks = {c["controller"]: c for c in result.checks}
    assert set(checks) == {"skyhook continuous", "groundhook", "ADD"}
    for c in checks.values():
        assert c["holds"], c


def test_qcar_control_writes_its_files(tmp_path, capsys):
    out = tmp_path / "control"
    code = main(["control", "--classes", "C", "--speeds", "60", "--duration", "4", "--bump", "cleat",
                 "--transmissibility-duration", "10", "--no-tuning", "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "what the theory says" in printed and "class C 60 km/h" in printed
    for name in ("results.csv", "improvements.csv", "transmissibility.csv", "summary.json", "tradeoff.png",
                 "transmissibility.png"):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "summary.json").read_text())
    rows = summary["rows"]
    assert len(rows) == 2 * 11  # two cases x (5 passive + 6 laws)
    assert {r["controller"] for r in rows} >= {"passive soft", "skyhook", "SH-ADD", "groundhook"}
    assert not summary["interrupted"] and summary["theory_checks"]
    # the passive family is monotone in the valve command on comfort: softer valve, lower a_w
    passive = [r["a_w_m_s2"] for r in rows if r["case"] == "class C 60 km/h" and r["controller"].startswith("passive")]
    assert np.all(np.diff(passive) > 0)  # soft (command 1) ... hard (command 0)


@pytest.mark.parametrize(("argv", "match"), [
    (["--fidelity", "linear"], "semi-active valve"),
    (["--bump", "meteor"], "bump"),
    (["--control-rate", "300"], "integer multiple"),
    (["--classes", "Q"], "road class"),
])
def test_qcar_control_bad_options(tmp_path, capsys, argv, match):
    assert main(["control", *argv, "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err


def test_a_case_that_breaks_the_car_is_an_error_not_a_traceback(tmp_path):
    case = ControlCase("huge", 20.0, 2.0, 0, "H")  # class H at 72 km/h: far beyond the car's travel
    with pytest.raises(ValueError, match="left its model"):
        run_control(cases=[case], controllers=[Passive(1.0)], transmissibility_duration=0.0)


def test_the_vehicle_physics_step_is_kept_and_short_transmissibility_runs_refused():
    from studies.control import make_env

    fine = vehicle_preset().replace(**{"simulation.timestep": 5e-4})
    assert make_env(ControlCase("c", 15.0, 4.0, 0, "C"), fine).physics_rate == 2000.0
    with pytest.raises(ValueError, match="transmissibility duration"):
        run_control(cases=[], controllers=[Passive(1.0)], transmissibility_duration=3.5)
