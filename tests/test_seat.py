"""At the seat: the We weighting, seat kinematics, the cushion-occupant model and the seat figures."""

import math

import mujoco
import numpy as np
import pytest

from qcar.envs import build_full_car_model, full_car_preset
from qcar.envs.metrics import WeightingFilter, weighting_response
from qcar.envs.seat import (SeatParameters, seat_accelerations, seat_apparent_mass,
                            seat_effective_amplitude_transmissibility, seat_response, seat_ride_summary,
                            seat_state_space, seat_transmissibility)
from qcar.envs.vehicle import GRAVITY

# ISO 2631-1:1997 Table 4 (additional weightings), factors x 1000 at the one-third-octave centres
ISO_TABLE_4 = {
    "We": {0.1: 62.5, 0.2: 245, 0.5: 862, 0.8: 941, 1.0: 880, 1.6: 632, 2.0: 512, 4.0: 253, 6.3: 160, 8.0: 125,
           10.0: 100, 16.0: 62.5, 31.5: 31.6, 63.0: 14.8, 80.0: 10.5},
    "Wc": {0.1: 62.4, 0.5: 843, 1.0: 991, 2.0: 1012, 4.0: 1024, 8.0: 891, 10.0: 776, 16.0: 512, 31.5: 256,
           63.0: 118, 80.0: 84.4},
}


@pytest.mark.parametrize("kind", ["We", "Wc"])
def test_additional_weightings_match_the_standards_table(kind):
    for f, factor in ISO_TABLE_4[kind].items():
        # 3 significant figures at the nominal frequencies, as for Wk and Wd in test_metrics
        assert 1000 * abs(weighting_response(f, kind)) == pytest.approx(factor, rel=4e-3), f


def test_we_has_the_wd_shape_an_octave_lower():
    # same sections as Wd with f3 = f4 = 1 Hz instead of 2 Hz: the a-v transition of We at f
    # equals Wd's at 2 f where both band limits are far (2-10 Hz)
    for f in (2.0, 4.0, 5.0):
        ratio = abs(weighting_response(f, "We")) / abs(weighting_response(2 * f, "Wd"))
        assert ratio == pytest.approx(1.0, rel=2e-3)


def test_we_weighting_filter_follows_the_analog_one():
    filt = WeightingFilter(1e-3, "We")
    f = np.array([0.5, 1.0, 4.0, 10.0, 20.0])
    np.testing.assert_allclose(np.abs(filt.response(f)), np.abs(weighting_response(f, "We")), rtol=1.5e-3)


def test_seat_accelerations_hand_computed():
    # r = (0.25, 0.37, 0.10) from the CG, roll axis 0.55 m below the CG
    a = seat_accelerations(1.0, 2.0, 3.0, (0.25, 0.37, 0.10), roll_axis_depth=0.55)
    assert a["x"] == pytest.approx(0.10 * 2.0)
    assert a["y"] == pytest.approx(-(0.10 + 0.55) * 3.0)
    assert a["z"] == pytest.approx(1.0 - 0.25 * 2.0 + 0.37 * 3.0)
    # the same point given in another frame with the CG at (1, 0, 0.5)
    b = seat_accelerations(1.0, 2.0, 3.0, (1.25, 0.37, 0.60), (1.0, 0.0, 0.5), roll_axis_depth=0.55)
    assert b == pytest.approx(a)
    # tilt: a body pitched nose down by 0.01 rad and rolled left up by 0.02 rad, at rest
    t = seat_accelerations(0.0, 0.0, 0.0, (0.25, 0.37, 0.1), pitch_angle=0.01, roll_angle=0.02)
    assert t["x"] == pytest.approx(-GRAVITY * 0.01) and t["y"] == pytest.approx(GRAVITY * 0.02)
    with pytest.raises(ValueError, match="both"):
        seat_accelerations(0.0, 0.0, 0.0, (0, 0, 0), pitch_angle=0.01)


def test_seat_accelerations_against_the_full_cars_driver_seat_site():
    # move the MuJoCo full car's body (heave, pitch, roll joints) and difference the world
    # position of its driver_seat site twice: the rigid body and the joint conventions as built
    car = full_car_preset()
    model = build_full_car_model(car)
    data = mujoco.MjData(model)
    dt = 1e-3
    t = dt * np.arange(int(2.0 / dt))
    amp = {"body_z": (0.01, 1.3), "body_pitch": (2e-4, 1.7), "body_roll": (2e-4, 2.1)}
    q = {j: a * np.sin(2 * math.pi * f * t) for j, (a, f) in amp.items()}
    qdd = {j: -(2 * math.pi * f) ** 2 * q[j] for j, (a, f) in amp.items()}
    site = model.site("driver_seat").id
    pos = np.empty((t.size, 3))
    for i in range(t.size):
        for j in amp:
            data.qpos[model.joint(j).qposadr[0]] = q[j][i]
        mujoco.mj_kinematics(model, data)
        pos[i] = data.site_xpos[site]
    fd = (pos[2:] - 2 * pos[1:-1] + pos[:-2]) / dt**2
    seat = model.site("driver_seat").pos  # in the body frame, relative to the CG
    a = seat_accelerations(qdd["body_z"], qdd["body_pitch"], qdd["body_roll"], seat,
                           roll_axis_depth=car.body.cg_height)
    scale = np.abs(fd).max()  # the seat's fore-aft motion is second order (it is at CG height)
    for k, axis in enumerate("xyz"):
        err = np.abs(a[axis][1:-1] - fd[:, k]).max() / scale
        # second-order terms in the angles (2e-4 rad) and the difference's (w dt)^2/12
        assert err < 2e-3, (axis, err)
    # a seat above the CG (0.3 m): fore-aft z theta'' and lateral -(z + h) phi''
    raised = seat + np.array([0.0, 0.0, 0.3])
    model.site("driver_seat").pos[:] = raised
    for i in range(t.size):
        for j in amp:
            data.qpos[model.joint(j).qposadr[0]] = q[j][i]
        mujoco.mj_kinematics(model, data)
        pos[i] = data.site_xpos[site]
    fd = (pos[2:] - 2 * pos[1:-1] + pos[:-2]) / dt**2
    a = seat_accelerations(qdd["body_z"], qdd["body_pitch"], qdd["body_roll"], raised,
                           roll_axis_depth=car.body.cg_height)
    for k, axis in enumerate("xyz"):
        err = np.abs(a[axis][1:-1] - fd[:, k]).max() / np.abs(fd[:, k]).max()
        assert err < 2e-3, (axis, err)


def test_seat_ride_summary_of_sines():
    dt = 1e-3
    t = dt * np.arange(int(30.0 / dt))
    sine = lambda a, f: a * np.sin(2 * math.pi * f * t)  # noqa: E731
    out = seat_ride_summary(dt, skip=5.0, x=sine(0.5, 1.0), y=sine(0.4, 2.0), z=sine(1.0, 5.0), pitch=sine(0.3, 1.0))
    for axis, (amp, f, kind) in {"x": (0.5, 1.0, "Wd"), "y": (0.4, 2.0, "Wd"), "z": (1.0, 5.0, "Wk"),
                                 "pitch": (0.3, 1.0, "We")}.items():
        expected = abs(weighting_response(f, kind)) * amp / math.sqrt(2)
        assert out["axes"][axis]["weighting"] == kind
        assert out["axes"][axis]["a_w"] == pytest.approx(expected, rel=2e-3), axis
        # VDV of a sine over 25 s: (3 T / 8)^(1/4) times its amplitude
        assert out["axes"][axis]["vdv"] == pytest.approx((3 * 25.0 / 8) ** 0.25 * expected * math.sqrt(2), rel=5e-3)
    total = math.sqrt(sum((out["axes"][a]["factor"] * out["axes"][a]["a_w"]) ** 2 for a in out["axes"]))
    assert out["axes"]["pitch"]["factor"] == 0.4
    assert out["vibration_total_value_m_s2"] == pytest.approx(total, rel=1e-12)
    health = seat_ride_summary(dt, purpose="health", skip=5.0, x=sine(0.5, 1.0), z=sine(1.0, 5.0),
                               pitch=sine(0.3, 1.0))
    assert health["axes"]["pitch"]["factor"] is None
    assert health["vibration_total_value_m_s2"] == pytest.approx(
        math.hypot(1.4 * health["axes"]["x"]["a_w"], health["axes"]["z"]["a_w"]), rel=1e-12)
    with pytest.raises(ValueError, match="unknown"):
        seat_ride_summary(dt, purpose="sleep", z=sine(1.0, 5.0))
    with pytest.raises(ValueError, match="give any of"):
        seat_ride_summary(dt, heave=sine(1.0, 5.0))


def test_state_space_frequency_response_is_the_closed_form():
    a, b, c, d = seat_state_space()
    f = np.array([0.3, 1.0, 2.0, 3.7, 5.0, 8.0, 20.0, 60.0])
    h = np.array([(c @ np.linalg.solve(2j * math.pi * fi * np.eye(4) - a, b) + d)[0, 0] for fi in f])
    np.testing.assert_allclose(h, seat_transmissibility(f), rtol=1e-12)
    assert seat_transmissibility(1e-6) == pytest.approx(1.0, abs=1e-9)  # rigid at low frequency


def test_occupant_resonance_is_the_published_one():
    seat = SeatParameters()
    m0, m1, k1, c1 = seat.masses_springs
    assert math.sqrt(k1 / m1) / (2 * math.pi) == pytest.approx(5.0, rel=1e-12)  # Fairley & Griffin 1989
    assert c1 / (2 * math.sqrt(k1 * m1)) == pytest.approx(0.475, rel=1e-12)
    f = np.linspace(0.5, 20.0, 19501)
    am = np.abs(seat_apparent_mass(f, seat))
    # the seated body's principal resonance: apparent-mass peak at 4-5 Hz (4.17 Hz, 1.38 times
    # the static mass)
    assert 4.0 < f[am.argmax()] < 5.0
    assert seat_apparent_mass(1e-6, seat) == pytest.approx(seat.occupant_mass)


def test_seat_of_a_rigid_seat_is_one():
    rng = np.random.default_rng(3)
    floor = rng.standard_normal(20000)
    assert seat_effective_amplitude_transmissibility(floor, floor, 1e-3) == 1.0


@pytest.mark.parametrize("frequency", [1.0, 3.7, 5.0, 10.0])
def test_lsim_sine_at_steady_state_is_the_closed_form(frequency):
    dt = 1e-3
    # 6 s of start-up (the slowest pole decays as exp(-5.2 t)), then whole periods
    t = dt * np.arange(int(round((6.0 + round(6.0 * frequency) / frequency) / dt)))
    base = np.sin(2 * math.pi * frequency * t)
    out = seat_response(base, dt)
    h = complex(seat_transmissibility(frequency))
    expected = abs(h) * np.sin(2 * math.pi * frequency * t + np.angle(h))
    steady = t >= 6.0
    # lsim interpolates the input linearly between samples: a sine's error ~ (w dt)^2 / 12
    bound = 0.1 * (2 * math.pi * frequency * dt) ** 2 + 1e-6
    assert np.abs(out[steady] - expected[steady]).max() < bound * abs(h)
    # SEAT of a sine is |T(f)| (Wk cancels at one frequency)
    seat = seat_effective_amplitude_transmissibility(base, out, dt, skip=6.0)
    assert seat == pytest.approx(abs(h), rel=2e-3)


@pytest.mark.parametrize("dt", [1e-3, 1e-5])
def test_seat_response_is_lsim_of_the_state_space_from_rest(dt):
    # the compiled first-order-hold step against scipy's own integration of the same state
    # space (both exact for an input linear between samples, to round-off: measured 1e-14 to
    # 8e-14), a rough input with an offset so the start from rest matters, at the longest and
    # the shortest physics step a vehicle may have
    from scipy.signal import lsim

    from qcar.envs.seat import seat_state_space

    x = np.random.default_rng(3).normal(size=int(round(1.0 / dt))) + 2.0
    _, expected, _ = lsim(seat_state_space(), x, dt * np.arange(x.size))
    got = seat_response(x, dt)
    assert np.abs(got - expected).max() < 1e-11 * np.abs(expected).max()
