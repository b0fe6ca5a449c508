"""Sweeps and Monte-Carlo plans of full cars: rows with the seat's and the corners' figures,
each the same car driven alone; names checked against the full car's fields."""

import csv
import dataclasses

import numpy as np
import pytest

from qcar.envs import full_car_preset
from qcar.envs.full_car_simulator import full_car_ride_summary
from qcar.studies.bump import make_car
from qcar.studies.sweep import FULL_CAR_FIGURES, case_parameters, make_plan, plan_road, run_sweep
from qcar.studies.uncertainty import plan_monte_carlo

BASE = {"vehicle_base": dataclasses.asdict(full_car_preset())}


def test_a_full_car_sweep_writes_rows_equal_to_each_car_alone(tmp_path):
    plan = make_plan([("vehicle.front.anti_roll_bar_rate", 0.0, 30000.0, 2), ("damper.gas.charge_pressure", 3e5, 6e5, 2)],
                     road_class="C", speed_kmh=72.0, duration=3.0, **BASE)
    assert plan.full_car and plan.figures == FULL_CAR_FIGURES
    rows = run_sweep(plan, tmp_path, workers=2)
    with open(tmp_path / "results.csv") as f:
        written = list(csv.DictReader(f))
    assert len(written) == 4 and set(FULL_CAR_FIGURES) <= set(written[0])
    # case 3 driven alone: the batch's row is its figures exactly
    damper, vehicle = case_parameters(plan, 3)
    alone = make_car(vehicle, damper, plan.fidelity).run(plan_road(plan), 20.0, 3.0)
    figures = full_car_ride_summary(alone, vehicle, skip=2.0)
    assert all(rows[3][k] == figures[k] for k in FULL_CAR_FIGURES)
    # the stiffer front bar: the seat feels more roll (a_v), the road holding changes little
    assert rows[1]["a_v_m_s2"] > rows[0]["a_v_m_s2"]
    # the worst corner's DLC is the row's
    assert figures["dlc"] == max(figures[f"dlc_{c}"] for c in ("fl", "fr", "rl", "rr"))


def test_full_car_names_are_checked_against_the_full_car():
    with pytest.raises(ValueError, match=r"--param vehicle.suspension.spring_rate=.*unknown parameter"):
        make_plan([("vehicle.suspension.spring_rate", 1e4, 3e4, 2)], **BASE)
    with pytest.raises(ValueError, match=r"body.cg_to_front_axle = 3.0: must be < geometry.wheelbase"):
        make_plan([("vehicle.body.cg_to_front_axle", 1.0, 3.0, 2)], **BASE)
    plan = make_plan([("vehicle.geometry.wheelbase", 2.6, 2.9, 2)], **BASE)
    assert len(plan.values) == 2


def test_a_monte_carlo_plan_of_full_cars():
    distributions = [{"name": "vehicle.body.mass", "distribution": "normal", "mean": 1240.0, "std": 40.0}]
    plan = plan_monte_carlo(distributions, 8, seed=1, **BASE)
    masses = np.array([row[0] for row in plan.values])
    assert plan.full_car and masses.std() > 0.0 and np.all(np.abs(masses - 1240.0) < 200.0)
