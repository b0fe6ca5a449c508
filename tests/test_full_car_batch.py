"""Many full cars at once: each car of a batch is the same car driven alone, bit for bit."""

import numpy as np
import pytest

from qcar.damper import DynamicDamper, LinearDamper, QuasiStaticDamper
from qcar.envs import full_car_preset
from qcar.envs.full_car_batch import FullCarBatch
from qcar.envs.full_car_simulator import FullCar
from qcar.envs.roads import RoadEvent
from qcar.envs.two_track import event_two_track, iso8608_two_track


@pytest.fixture(scope="module")
def vehicle():
    return full_car_preset()


@pytest.mark.parametrize("damper", [DynamicDamper, QuasiStaticDamper, lambda: LinearDamper(1500.0, 600.0)])
def test_each_car_of_a_batch_is_the_car_alone_bit_for_bit(vehicle, damper):
    # different vehicles, commands, roads and speeds; 5 cars over 2 threads and 2 to a model,
    # so packing, padding and threads are all exercised; 0.6 s spans three road chunks
    vehicles = [vehicle, vehicle.replace(**{"body.mass": 1300.0, "geometry.wheelbase": 2.8}), vehicle,
                vehicle.replace(**{"front.spring_rate": 22000.0}), vehicle]
    cars = [FullCar(v, damper()) for v in vehicles]
    roads = [iso8608_two_track("C", 100.0, vehicle.geometry.front_track, seed=s) for s in (1, 2, 1, 3, 4)]
    speeds = [20.0, 15.0, 25.0, 20.0, 10.0]
    commands = np.array([[0.0] * 4, [0.3] * 4, [0.1, 0.2, 0.3, 0.4], [1.0] * 4, [0.5] * 4])
    batch = FullCarBatch(cars, per_model=2, threads=2).run(roads, speeds, 0.6, commands=commands)
    for i, car in enumerate(cars):
        alone = car.run(roads[i], speeds[i], 0.6, command=commands[i], record_pressures=False)
        for name in ("stroke", "damper_force", "tyre_force", "body_acceleration", "wheel_position"):
            assert np.array_equal(getattr(batch[i], name), getattr(alone, name)), (i, name)
        assert np.array_equal(batch[i].road_height, alone.road_height)


def test_a_failing_car_is_marked_and_the_others_go_on(vehicle):
    cars = [FullCar(vehicle, LinearDamper(1500.0)) for _ in range(3)]
    wall = event_two_track([(12.0, RoadEvent("step", 0.4, 0.05), "right")], 40.0)
    flat = event_two_track([], 40.0)
    out = FullCarBatch(cars).run([flat, wall, flat], 10.0, 1.5, on_error="mark")
    assert isinstance(out[1], str) and out[1].startswith("car 1: corner fr: the tyre is compressed")
    assert out[0].time.size == out[2].time.size == 1500
    with pytest.raises(ValueError, match="car 1: corner fr"):
        FullCarBatch(cars).run([flat, wall, flat], 10.0, 1.5)


@pytest.mark.parametrize("kwargs, message", [
    ({"commands": [0.2, 1.5, 0.0]}, r"commands\[1\]\[fl\] = 1.5 must be in \[0, 1\]"),
    ({"commands": np.zeros((3, 2))}, r"commands has shape \(3, 2\)"),
    ({"speeds": [10.0, -1.0, 10.0]}, r"speeds\[1\] = -1.0"),
    ({"roads": [None] * 3}, r"roads\[0\] must be a TwoTrackRoad"),
    ({"on_error": "ignore"}, r"on_error = 'ignore'"),
])
def test_bad_input_is_refused_naming_the_field(vehicle, kwargs, message):
    cars = [FullCar(vehicle, LinearDamper(1500.0)) for _ in range(3)]
    args = {"roads": event_two_track([], 40.0), "speeds": 10.0, "duration": 1.0}
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        FullCarBatch(cars).run(args.pop("roads"), args.pop("speeds"), args.pop("duration"), **args)


def test_mixed_batches_are_refused(vehicle):
    with pytest.raises(ValueError, match=r"cars\[1\] has a linear damper, cars\[0\] a dynamic one"):
        FullCarBatch([FullCar(vehicle, DynamicDamper()), FullCar(vehicle, LinearDamper(1500.0))])
    with pytest.raises(ValueError, match=r"cars\[0\] is a str"):
        FullCarBatch(["car"])
