"""The full car driven with a damper submodel at each corner: against the quarter car, the
closed-form linear 7-DOF response, the wheelbase filter, static equilibrium, its own inputs."""

import math

import numpy as np
import pytest

from qcar.damper import Damper, DynamicDamper, LinearDamper, QuasiStaticDamper
from qcar.envs import full_car_preset, vehicle_preset
from qcar.envs.full_car import CORNERS
from qcar.envs.full_car_simulator import FullCar, full_car_ride_summary
from qcar.envs.roads import RoadEvent, RoadProfile
from qcar.envs.simulator import QuarterCar
from qcar.envs.two_track import TwoTrackRoad, event_two_track, iso8608_two_track

G = 9.81


def _sine_road(wavelengths, amplitudes, length, dx=0.002, name="sines"):
    x = np.arange(0.0, length + dx, dx)
    z = sum(a * np.sin(2 * math.pi * x / w) for w, a in zip(wavelengths, amplitudes))
    return RoadProfile(x, z, name=name)


def _fit(t, y, f):
    """Complex amplitude of the frequency-f component (least squares over whole periods)."""
    w = 2 * math.pi * f
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    (s, c, _), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return complex(s, c)


def _linear_7dof(car, c, c_t):
    """M, C, K of the linear 7-DOF ride model (Gillespie 1992 ch. 5), q = (z, theta, phi,
    z_fl, z_fr, z_rl, z_rr), with a viscous damper c on each stroke and c_t in each tyre;
    roll about the road-level roll centre (inertia I_x + m h^2, gravity -m g h)."""
    b = car.body
    h = b.cg_height
    mass = np.diag([b.mass, b.pitch_inertia, b.roll_inertia + b.mass * h * h] +
                   [car.axle(k).unsprung_mass for k in CORNERS])
    stiffness, damping = np.zeros((7, 7)), np.zeros((7, 7))
    strokes = {}
    for i, corner in enumerate(CORNERS):
        x, y = car.corner_position(corner)
        g = np.zeros(7)
        g[:3] = 1.0, -x, y
        g[3 + i] = -1.0
        strokes[corner] = g
        stiffness += car.axle(corner).spring_rate * np.outer(g, g)
        damping += c * np.outer(g, g)
        stiffness[3 + i, 3 + i] += car.tyre.rate
        damping[3 + i, 3 + i] += c_t
    for left, right, k_b in (("fl", "fr", car.front.anti_roll_bar_rate), ("rl", "rr", car.rear.anti_roll_bar_rate)):
        g = strokes[left] - strokes[right]
        stiffness += k_b * np.outer(g, g)
    stiffness[2, 2] -= b.mass * G * h
    return mass, damping, stiffness


def _closed_form(car, c, f, wheel_phases):
    """Steady-state complex amplitudes of q per unit road amplitude, wheel i's road
    ``exp(j (w t + phase_i))`` (phases in CORNERS order)."""
    mass, damping, stiffness = _linear_7dof(car, c, car.tyre.damping)
    s = 2j * math.pi * f
    force = np.zeros(7, dtype=complex)
    for i, phase in enumerate(wheel_phases):
        force[3 + i] = (car.tyre.rate + car.tyre.damping * s) * np.exp(1j * phase)
    return np.linalg.solve(mass * s * s + damping * s + stiffness, force)


@pytest.fixture(scope="module")
def vehicle():
    return full_car_preset()


def test_a_corner_on_a_road_that_repeats_every_wheelbase_is_the_quarter_car(vehicle):
    # both tracks alike and the road periodic in the wheelbase: all four wheels meet the same
    # road, the symmetric car only heaves and each corner is the quarter car (same damper,
    # same masses, spring, stops and tyre); they differ by MuJoCo's rounding in a 7-DOF
    # rather than a 2-DOF solve, and the hydraulic damper amplifies nothing
    L = vehicle.geometry.wheelbase
    profile = _sine_road([L, L / 3], [0.008, 0.003], 120.0)
    full = FullCar(vehicle, DynamicDamper()).run(TwoTrackRoad(profile, profile), 12.0, 6.0, start=L)
    quarter = QuarterCar(vehicle_preset(), DynamicDamper()).run(profile, 12.0, 6.0, start=L)
    for name in ("stroke", "tyre_force", "body_acceleration", "damper_force"):
        expected = getattr(quarter, name)
        scale = np.abs(expected).max()
        for i, corner in enumerate(CORNERS):
            got = getattr(full, name)[i]
            assert np.abs(got - expected).max() < 1e-9 * scale, (name, corner)
    assert np.abs(full.pitch).max() < 1e-15 and np.abs(full.roll).max() < 1e-15
    assert np.abs(full.heave - quarter.body_position).max() < 1e-9 * np.abs(quarter.body_position).max()


def _linear_7dof_per_corner(car, dampers, c_t):
    """:func:`_linear_7dof` with each corner's own damping coefficient (CORNERS order)."""
    mass, _, stiffness = _linear_7dof(car, 0.0, c_t)
    damping = np.zeros((7, 7))
    for i, corner in enumerate(CORNERS):
        x, y = car.corner_position(corner)
        g = np.zeros(7)
        g[:3] = 1.0, -x, y
        g[3 + i] = -1.0
        damping += dampers[i] * np.outer(g, g)
        damping[3 + i, 3 + i] += c_t
    return mass, damping, stiffness


ASYMMETRIC = {"body.cg_to_front_axle": 1.15, "front.spring_rate": 24000.0, "rear.unsprung_mass": 45.0,
              "rear.anti_roll_bar_rate": 0.0, "body.pitch_inertia": 2000.0}
"""A car whose bounce and pitch couple (CG ahead of mid-wheelbase, stiffer front)."""


@pytest.mark.parametrize("changes, front, rear", [({}, 1500.0, 1500.0), (ASYMMETRIC, 2000.0, 1200.0)],
                         ids=["preset", "asymmetric"])
@pytest.mark.parametrize("frequency", [0.5, 1.16, 2.0, 5.0, 8.0, 12.0, 20.0])
def test_heave_pitch_and_roll_response_match_the_closed_form_7dof(vehicle, changes, front, rear, frequency):
    """Sine roads in phase front to rear (wavelength = wheelbase), out of phase (twice it),
    and in opposition left to right: heave, pitch, roll and seat accelerations against the
    closed-form linear model with the same linear dampers (front and rear may differ)."""
    vehicle = vehicle.replace(**changes)
    L = vehicle.geometry.wheelbase
    car = FullCar(vehicle, front=LinearDamper(front), rear=LinearDamper(rear))
    mass, damping, stiffness = _linear_7dof_per_corner(vehicle, [front, front, rear, rear], vehicle.tyre.damping)
    settle = max(4.0, 6 / frequency)
    periods = max(4, int(round(2.0 * frequency)))
    duration = settle + periods / frequency
    amplitude = 1e-3  # in contact and off the stops at every frequency
    x_seat, y_seat, _ = car.seat_position
    s = 2j * math.pi * frequency
    cases = (("in phase", L, 1.0, [0, 0, 0, 0]), ("out of phase", 2 * L, 1.0, [0, 0, math.pi, math.pi]),
             ("left against right", L, -1.0, [0, math.pi, 0, math.pi]))
    for label, wavelength, right_sign, phases in cases:
        speed = frequency * wavelength
        # dx: the linear interpolation of the sampled sine loses (pi dx / wavelength)^2 / 6 < 1e-5
        left = _sine_road([wavelength], [amplitude], speed * duration + 2 * L, dx=wavelength / 800)
        right = RoadProfile(left.distance, right_sign * left.height)
        r = car.run(TwoTrackRoad(left, right), speed, duration, start=L)
        keep = r.time >= duration - periods / frequency
        t = r.time[keep]
        force = np.zeros(7, dtype=complex)
        for i, phase in enumerate(phases):
            force[3 + i] = (vehicle.tyre.rate + vehicle.tyre.damping * s) * np.exp(1j * phase) * amplitude
        q = np.linalg.solve(mass * s * s + damping * s + stiffness, force) * s * s  # accelerations
        expected = {"heave": q[0], "pitch": q[1], "roll": q[2], "seat": q[0] - x_seat * q[1] + y_seat * q[2]}
        got = {"heave": _fit(t, r.heave_acceleration[keep], frequency),
               "pitch": _fit(t, r.pitch_acceleration[keep], frequency),
               "roll": _fit(t, r.roll_acceleration[keep], frequency),
               "seat": _fit(t, r.seat_floor_acceleration(tilt=False)["z"][keep], frequency)}
        largest = max(abs(expected[k]) for k in ("heave", "pitch", "roll"))
        for key in expected:
            if abs(expected[key]) < 1e-9 * largest:
                # a mode the input does not excite (the symmetric car's wheelbase filter, the
                # roll of in-phase tracks): the run's is zero but for the model's own
                # second-order terms (MuJoCo's roll hinge lifts the CG by h (1 - cos phi), with
                # phi ~ 1e-3 rad here: ~1e-3 of the first-order motion, at twice the frequency)
                assert abs(got[key]) < 1e-5 * largest, (label, key)
                continue
            # 1 %: the bar, as the quarter car's against its closed form (there at
            # most 0.61 % up to 25 Hz: the damper force held over the 1 ms step, sampled at
            # mid-step)
            assert abs(got[key]) == pytest.approx(abs(expected[key]), rel=0.01), (label, key)


def test_wheelbase_filter_heave_doubles_and_pitch_peaks(vehicle):
    # closed form, the same model: a wavelength equal to the wheelbase puts both axles in
    # phase (heave twice one axle's, no pitch); twice the wheelbase puts them in opposition
    # (pitch twice one axle's, no heave)
    c, f = 1500.0, 1.5
    front_only = _closed_form(vehicle, c, f, [0, 0, math.nan, math.nan].copy())
    front_only = np.nan_to_num(front_only)
    one_axle = _closed_form_one_axle(vehicle, c, f)
    in_phase = _closed_form(vehicle, c, f, [0, 0, 0, 0])
    opposed = _closed_form(vehicle, c, f, [0, 0, math.pi, math.pi])
    assert abs(in_phase[0]) == pytest.approx(2 * abs(one_axle[0]), rel=1e-12)
    assert abs(in_phase[1]) < 1e-12 * abs(one_axle[1])
    assert abs(opposed[1]) == pytest.approx(2 * abs(one_axle[1]), rel=1e-12)
    assert abs(opposed[0]) < 1e-12 * abs(one_axle[0])
    del front_only


def _closed_form_one_axle(car, c, f):
    mass, damping, stiffness = _linear_7dof(car, c, car.tyre.damping)
    s = 2j * math.pi * f
    force = np.zeros(7, dtype=complex)
    force[3] = force[4] = car.tyre.rate + car.tyre.damping * s
    return np.linalg.solve(mass * s * s + damping * s + stiffness, force)


@pytest.mark.parametrize("damper", [DynamicDamper, QuasiStaticDamper, lambda: LinearDamper(1500.0, 600.0)])
def test_starts_in_static_equilibrium_with_each_damper(vehicle, damper):
    car = FullCar(vehicle, damper())
    r = car.run(event_two_track([], 100.0), 10.0, 5.0)
    # the quarter car's bar: < 0.1 mm in 5 s
    assert np.abs(r.heave).max() < 1e-4 and np.abs(r.stroke).max() < 1e-4
    assert np.abs(r.pitch).max() < 1e-4 and np.abs(r.roll).max() < 1e-4
    # the tyres carry the car's weight: corner loads sum to (m_s + 4 m_u) g
    total = vehicle.body.mass + 2 * vehicle.front.unsprung_mass + 2 * vehicle.rear.unsprung_mass
    assert r.tyre_force[:, -1].sum() == pytest.approx(total * G, rel=1e-9)


def test_same_seed_same_run_and_pieces_equal_one_go(vehicle):
    road = iso8608_two_track("C", 200.0, vehicle.geometry.front_track, seed=3)
    commands = np.tile([0.2, 0.4, 0.6, 0.8], (1500, 1))
    one = FullCar(vehicle, DynamicDamper()).run(road, 20.0, 1.5, command=commands)
    again = FullCar(vehicle, DynamicDamper()).run(road, 20.0, 1.5, command=commands)
    assert np.array_equal(one.stroke, again.stroke) and np.array_equal(one.tyre_force, again.tyre_force)
    car = FullCar(vehicle, DynamicDamper())
    drive = car.drive(road, 20.0, 1.5, command=[0.2, 0.4, 0.6, 0.8])
    for _ in range(3):
        drive.hold([0.2, 0.4, 0.6, 0.8], 500)
    pieces = drive.result()
    assert np.array_equal(pieces.stroke, one.stroke) and np.array_equal(pieces.pressures["rebound"],
                                                                          one.pressures["rebound"])
    assert np.array_equal(pieces.command, one.command.T if one.command.shape[0] != 4 else one.command)


class _PythonLinear(Damper):
    """A Python damper around a linear one: the car steps it from Python at every corner."""

    fidelity = "python"
    params = None

    def __init__(self):
        self.inner = LinearDamper(1500.0, 600.0)

    def reset(self, position=0.0, velocity=0.0, command=0.0):
        self.inner.reset(position, velocity, command)

    def step(self, position, velocity, dt, command=0.0):
        if abs(position) > 0.05:
            raise ValueError(f"position {position:.3g} m is beyond this damper's travel")
        return self.inner.step(position, velocity, dt, command)

    @property
    def force(self):
        return self.inner.force

    def copy(self):
        return _PythonLinear()


def test_a_python_damper_at_each_corner_is_the_linear_damper_bit_for_bit(vehicle):
    road = iso8608_two_track("C", 200.0, vehicle.geometry.front_track, seed=2)
    compiled = FullCar(vehicle, LinearDamper(1500.0, 600.0)).run(road, 20.0, 1.0)
    python = FullCar(vehicle, _PythonLinear()).run(road, 20.0, 1.0)
    assert np.array_equal(compiled.stroke, python.stroke)
    assert np.array_equal(compiled.damper_force, python.damper_force)


def test_a_failure_names_the_corner_and_stops_the_car(vehicle):
    # a 0.4 m step under the left wheels only: the front left tyre goes through the road
    wall = RoadEvent("step", 0.4, 0.05)
    road = event_two_track([(12.0, wall, "left")], 40.0)
    car = FullCar(vehicle, LinearDamper(1500.0))
    with pytest.raises(ValueError, match=r"corner fl: the tyre is compressed by .* at t = .* m along road"):
        car.run(road, 10.0, 2.0)
    # a Python damper's own refusal, at the corner that raised
    with pytest.raises(ValueError, match=r"corner f[lr]: position .* beyond this damper's travel"):
        FullCar(vehicle, _PythonLinear()).run(event_two_track([(12.0, RoadEvent("step", 0.2, 0.05), "both")], 40.0),
                                              10.0, 2.0)


@pytest.mark.parametrize("call, message", [
    (lambda car, road: car.run(road, 10.0, 1.0, command=1.5), r"command = 1.5 must be in \[0, 1\]"),
    (lambda car, road: car.run(road, 10.0, 1.0, command=[0, 0, math.nan, 0]), r"command\[rl\] = nan"),
    (lambda car, road: car.run(road, 10.0, 1.0, command=[0, 0, 0]), r"command has shape \(3,\)"),
    (lambda car, road: car.run(road, 10.0, 1.0, command=np.zeros((1000, 3))), r"command has shape \(1000, 3\)"),
    (lambda car, road: car.run(road.left, 10.0, 1.0), r"road must be a TwoTrackRoad"),
    (lambda car, road: car.run(road, 10.0, 10.0), r"needs .* \(the rear axle, a wheelbase of 2.7 m behind\)"),
    (lambda car, road: car.run(road, 10.0, 1.0, start=1.0), r"needs -1.7 \(the rear axle"),
    (lambda car, road: car.run(road, -1.0, 1.0), r"speed = -1.0"),
    (lambda car, road: car.drive(road, 10.0, 1.0).hold([0, 2, 0, 0], 10), r"command\[fr\] = 2.0"),
    (lambda car, road: car.run(road, 10.0, 1.0, command=None), r"command = None must be a real number"),
    (lambda car, road: car.run(road, 10.0, 1.0, command="0.5"), r"command = '0.5' must be a real number"),
    (lambda car, road: car.run(road, 10.0, 1.0, command=np.r_[np.zeros(499), 2.0, np.zeros(500)]),
     r"command\[499\] = 2.0 must be in \[0, 1\] \(physics step 499\)"),
    (lambda car, road: car.run(road, 10.0, 1.0, command=np.tile([0, 0, 0, 1.5], (1000, 1))),
     r"command\[0\]\[rr\] = 1.5"),
    (lambda car, road: car.reset([0.1, 0.2, 0.3]), r"command has shape \(3,\)"),
    (lambda car, road: car.run(road, 10.0, 10.0005), r"10.0005 s at 10 m/s"),
])
def test_bad_input_is_refused_naming_the_field_and_value(vehicle, call, message):
    car = FullCar(vehicle, LinearDamper(1500.0))
    with pytest.raises((ValueError, TypeError), match=message):
        call(car, event_two_track([], 40.0))


def test_mixed_damper_kinds_and_a_short_damper_are_refused(vehicle):
    with pytest.raises(ValueError, match="front .* and rear .* dampers must be of one kind"):
        FullCar(vehicle, front=DynamicDamper(), rear=LinearDamper(1500.0))
    with pytest.raises(ValueError, match=r"travel.compression_travel = 0.12 m .* exceeds the damper's half stroke"):
        FullCar(vehicle.replace(**{"travel.compression_travel": 0.12}), DynamicDamper())


def test_ride_summary_at_the_seat_and_per_corner(vehicle):
    car = FullCar(vehicle, DynamicDamper())
    road = iso8608_two_track("C", 300.0, vehicle.geometry.front_track, seed=1)
    r = car.run(road, 20.0, 8.0)
    s = full_car_ride_summary(r, vehicle, skip=2.0)
    for corner in CORNERS:
        assert 0.0 < s[f"dlc_{corner}"] < 1.0
        assert s[f"damper_mean_power_W_{corner}"] > 0.0  # a damper only dissipates
    # the seat's figures: a_v over its axes is at least the vertical's alone
    assert s["a_v_m_s2"] >= s["a_w_m_s2"] > 0.0 and 0.0 < s["seat_effective_amplitude_transmissibility"] < 2.0
    assert s["rms_roll_deg"] > 0.0 and s["rms_pitch_deg"] > 0.0
    # one corner as a quarter-car record
    fl = r.corner("fl")
    assert np.array_equal(fl.stroke, r.stroke[0]) and fl.static_tyre_force == r.static_tyre_force[0]


def test_every_wheel_starts_on_its_own_road_and_the_rear_meets_the_front_road(vehicle):
    # each wheel's road relative to its own start height: no step under any tyre at t = 0
    # (a class D road rises some 2-7 cm over a wheelbase), and the rear wheels meet the front
    # wheels' road a wheelbase later, plus a constant
    road = iso8608_two_track("D", 200.0, vehicle.geometry.front_track, seed=4)
    speed, h = 13.5, vehicle.simulation.timestep  # 2.7 m in 200 steps of 1 ms
    r = FullCar(vehicle, LinearDamper(1500.0)).run(road, speed, 2.0)
    assert np.all(r.road_height[:, 0] == 0.0)
    delay = int(round(vehicle.geometry.wheelbase / speed / h))
    for front, rear in ((0, 2), (1, 3)):
        offset = r.road_height[rear, delay:] - r.road_height[front, :-delay]
        assert np.ptp(offset) < 1e-12
    # every tyre starts at its static load: the first sample is the static spring load plus
    # the tyre damping of the road's first rise (a road level taken elsewhere would add
    # k_t x 2-7 cm, 1.2-4 times the load)
    spring = r.tyre_force[:, 0] - vehicle.tyre.damping * r.road_velocity[:, 0]
    np.testing.assert_allclose(spring, r.static_tyre_force, rtol=1e-9)
