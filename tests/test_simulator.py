"""The quarter car against the closed-form 2-DOF model, conservation laws and its own inputs."""

import math

import mujoco
import numpy as np
import pytest

from qcar.damper import Damper, DynamicDamper, LinearDamper, QuasiStaticDamper
from qcar.damper.parameters import ParameterError
from qcar.envs.roads import RoadProfile, default_event, envelope, event_road, flat_road, iso8608_road
from qcar.envs.simulator import Drive, QuarterCar
from qcar.envs.vehicle import load_vehicle, vehicle_preset
from qcar.models import model_path


def closed_form(vehicle, c, f):
    """Steady-state complex amplitudes per unit road amplitude of the linear 2-DOF quarter car.

    m_s z_b'' = -k_s (z_b - z_w) - c (z_b' - z_w')
    m_u z_w'' =  k_s (z_b - z_w) + c (z_b' - z_w') - k_t (z_w - z_r) - c_t (z_w' - z_r')
    Returns body acceleration, stroke (z_b - z_w) and dynamic tyre force amplitudes.
    """
    w = 2 * math.pi * f
    ms, mu = vehicle.masses.sprung, vehicle.masses.unsprung
    ks, kt, ct = vehicle.suspension.spring_rate, vehicle.tyre.rate, vehicle.tyre.damping
    s = 1j * w
    A = np.array([[ms * s**2 + c * s + ks, -(c * s + ks)], [-(c * s + ks), mu * s**2 + (c + ct) * s + ks + kt]])
    zb, zw = np.linalg.solve(A, np.array([0.0, kt + ct * s]))
    return abs(s**2 * zb), abs(zb - zw), abs((kt + ct * s) * (1 - zw))


def fitted_amplitude(t, y, f):
    """Amplitude of the frequency-f component by least squares on whole periods."""
    w = 2 * math.pi * f
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return math.hypot(coef[0], coef[1])


@pytest.mark.parametrize("frequency", [0.5, 1.0, 1.2, 2.0, 5.0, 8.0, 11.0, 12.0, 15.0, 25.0])
def test_linear_car_matches_closed_form_2dof(frequency):
    vehicle = vehicle_preset()
    c = 1500.0
    car = QuarterCar(vehicle, LinearDamper(c))
    # a 1 mm sine: small enough to stay in contact and off the bump stops at every frequency
    amplitude, speed = 1e-3, 10.0
    settle = max(4.0, 6 / frequency)  # the body mode decays with time constant ~0.5 s
    periods = max(4, int(round(2.0 * frequency)))
    duration = settle + periods / frequency
    x = np.linspace(0.0, speed * (duration + 0.01), int(speed * (duration + 0.01) / 0.001) + 1)
    road = RoadProfile(x, amplitude * np.sin(2 * math.pi * frequency * x / speed), name="sine")
    r = car.run(road, speed, duration)
    keep = r.time >= duration - periods / frequency
    acc, stroke, tyre = closed_form(vehicle, c, frequency)
    got = [fitted_amplitude(r.time[keep], y[keep], frequency) / amplitude
           for y in (r.body_acceleration, r.stroke, r.tyre_force)]
    # 1 % in amplitude (the bar) at the preset's 1 ms step; measured at most 0.61 %
    # (tyre force at 25 Hz, where the step is 1/40 of a period)
    assert got[0] == pytest.approx(acc, rel=0.01)
    assert got[1] == pytest.approx(stroke, rel=0.01)
    assert got[2] == pytest.approx(tyre, rel=0.01)


def _energy(car, r):
    """Mechanical energy of every sample of a run minus that of static equilibrium [J]."""
    v, lay = car.vehicle, car.layout
    from qcar.envs.vehicle import GRAVITY, SUSPENSION_LENGTH

    kinetic = 0.5 * (v.masses.sprung * r.body_velocity**2 + v.masses.unsprung * r.wheel_velocity**2)
    gravity = GRAVITY * (v.masses.sprung * r.body_position + v.masses.unsprung * r.wheel_position)
    length = SUSPENSION_LENGTH + r.body_position - r.wheel_position
    spring = 0.5 * v.suspension.spring_rate * ((length - lay.suspension_free_length) ** 2
                                               - (SUSPENSION_LENGTH - lay.suspension_free_length) ** 2)
    compression = v.tyre.radius - (lay.hub_height + r.wheel_position - r.road_height)
    tyre = 0.5 * v.tyre.rate * (np.maximum(compression, 0.0) ** 2 - lay.tyre_deflection**2)
    return kinetic + gravity + spring + tyre - GRAVITY * 0.0


def test_energy_is_conserved_without_damping():
    """No damper force, no tyre damping, RK4: after a bump the energy stays within 0.1 %.

    The energy counted is kinetic + gravity + suspension and tyre springs, minus the static
    equilibrium's; over the flat road after the bump nothing adds or removes energy. RK4's
    error per step is (w h)^5 ~ 2e-6 at the 11.8 Hz wheel hop, so 10 s stay far inside.
    """
    vehicle = vehicle_preset().replace(**{"tyre.damping": 0.0, "simulation.integrator": "RK4"})
    car = QuarterCar(vehicle, LinearDamper(1e-9))  # 1e-9 N s/m: nothing
    road = event_road([(1.0, default_event("one_minus_cos", 0.01, 1.0))], 120.0)
    r = car.run(road, 10.0, 10.5)
    after = r.time >= 0.5  # the bump ends at 2 m = 0.2 s
    energy = _energy(car, r)[after]
    assert energy.min() > 1.0  # the bump did put energy in (joules)
    assert np.all(r.contact)  # no lift-off: the tyre spring stays smooth
    assert np.ptp(energy) <= 1e-3 * energy.mean()


def test_euler_energy_error_is_first_order():
    # the semi-implicit Euler preset oscillates its energy by ~ w h / 2; a sanity check of the
    # energy bookkeeping itself: halving h halves the swing
    swings = []
    for h in (1e-3, 5e-4):
        vehicle = vehicle_preset().replace(**{"tyre.damping": 0.0, "simulation.timestep": h})
        car = QuarterCar(vehicle, LinearDamper(1e-9))
        r = car.run(event_road([(1.0, default_event("one_minus_cos", 0.01, 1.0))], 40.0), 10.0, 3.0)
        e = _energy(car, r)[r.time >= 0.5]
        swings.append(np.ptp(e) / e.mean())
    assert swings[1] == pytest.approx(swings[0] / 2, rel=0.2)


@pytest.mark.parametrize("damper", [DynamicDamper, QuasiStaticDamper, lambda: LinearDamper(1500.0, 600.0)])
def test_starts_in_static_equilibrium(damper):
    car = QuarterCar(damper=damper())
    r = car.run(flat_road(100.0), 10.0, 5.0)
    # < 0.1 mm in 5 s (the bar); the static spring preload includes the gas force
    assert np.abs(r.body_position).max() < 1e-4 and np.abs(r.wheel_position).max() < 1e-4
    assert r.tyre_force == pytest.approx(np.full(r.time.size, car.static_tyre_force), rel=1e-9)


def test_large_bump_lifts_the_wheel_and_tyre_never_pulls():
    car = QuarterCar()
    road = event_road([(5.0, default_event("half_sine", 0.08, 0.3))], 60.0)
    r = car.run(road, 60 / 3.6, 2.0)
    assert (~r.contact).sum() >= 10  # airborne for at least 10 ms
    assert r.tyre_force.min() >= 0.0
    assert r.tyre_force.max() > 3 * car.static_tyre_force  # the impact


def test_same_seed_same_trajectory_bit_for_bit():
    runs = []
    for seed in (3, 3, 4):
        road = iso8608_road("D", 200.0, seed=seed)
        runs.append(QuarterCar().run(road, 15.0, 5.0))
    for name in ("body_acceleration", "stroke", "tyre_force", "damper_force"):
        np.testing.assert_array_equal(getattr(runs[0], name), getattr(runs[1], name))
    assert not np.array_equal(runs[0].road_height, runs[2].road_height)


def _ride_metrics(r):
    dlc = np.std(r.tyre_force) / r.static_tyre_force
    return np.std(r.body_acceleration), np.std(r.stroke), dlc


def test_halving_the_step_changes_ride_metrics_below_one_percent():
    road = iso8608_road("C", 800.0, seed=11)
    metrics = []
    for h in (1e-3, 5e-4):
        vehicle = vehicle_preset().replace(**{"simulation.timestep": h})
        metrics.append(_ride_metrics(QuarterCar(vehicle).run(road, 20.0, 30.0)))
    for a, b in zip(*metrics):
        assert a == pytest.approx(b, rel=0.01)


def test_iso8608_psd_and_rms():
    from scipy.signal import welch

    from qcar.envs.roads import ISO8608_CLASSES, band_rms, iso8608_psd

    band = (0.01, 10.0)  # the default band, its top at the 0.05 m grid's Nyquist
    road = iso8608_road("C", 10000.0, dx=0.05, band=band, seed=5)
    # Welch one-sided PSD in cycles/m: segments of 1638 m resolve 0.0006 cycles/m
    n, psd = welch(road.height, fs=1 / 0.05, nperseg=32768)
    gd = ISO8608_CLASSES["C"]
    for lo in 0.01 * 2.0 ** np.arange(9):  # every octave of the band: 0.01-0.02 ... 2.56-5.12, and up
        sel = (n >= lo) & (n < min(2 * lo, band[1]))
        ratio = psd[sel].mean() / iso8608_psd(n[sel], gd).mean()
        # 15 % per octave: Welch's estimate averages ~20 segments x bins (a few % scatter)
        assert ratio == pytest.approx(1.0, rel=0.15), lo
    assert np.std(road.height) == pytest.approx(band_rms(gd, band), rel=0.10)


def test_road_does_not_repeat_within_its_length():
    road = iso8608_road("C", 400.0, seed=1)
    half = road.height.size // 2
    assert not np.allclose(road.height[:half], road.height[half:2 * half])


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: iso8608_road("Z", 100.0), "unknown ISO 8608 class"),
        (lambda: iso8608_road("C", -5.0), "length = -5.0"),
        (lambda: RoadProfile(np.arange(3.0), np.array([0.0, np.nan, 0.0])), r"height\[1\] = nan"),
        (lambda: RoadProfile(np.array([0.0, 1.0, 1.0]), np.zeros(3)), "must increase strictly"),
        (lambda: QuarterCar().run(flat_road(10.0), -3.0, 1.0), "speed = -3.0"),
        (lambda: QuarterCar().run(flat_road(10.0), 30.0, 1.0), "needs"),
        (lambda: QuarterCar().run(flat_road(10.0), 1.0, 0.0), "duration = 0.0"),
        (lambda: QuarterCar().run(flat_road(10.0), 1.0, 1.0, command=1.5), r"command\[0\] = 1.5"),
        (lambda: default_event("ramp"), "unknown"),
    ],
)
def test_bad_input_is_a_clear_error(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_measured_profile_csv(tmp_path):
    from qcar.envs.roads import load_profile_csv

    good = tmp_path / "p.csv"
    good.write_text("distance_m,height_m\n0,0\n0.1,0.001\n0.25,0.002\n0.3,0.0\n")
    road = load_profile_csv(good, dx=0.05)
    assert road.distance[-1] == pytest.approx(0.3) and road.height_at(0.1) == pytest.approx(0.001)
    bad = tmp_path / "bad.csv"
    bad.write_text("0,0\n0.1,nan\n")
    with pytest.raises(ValueError, match="height = nan"):
        load_profile_csv(bad)
    bad.write_text("0,0\n0.1,0\n0.05,0\n")
    with pytest.raises(ValueError, match="does not increase"):
        load_profile_csv(bad)
    with pytest.raises(ValueError, match="the run needs 5 m"):
        load_profile_csv(good, min_length=5.0)


def test_bad_vehicle_file_names_file_field_and_value(tmp_path):
    from importlib import resources

    from qcar.envs.vehicle import VehicleParameters

    bad = tmp_path / "car.toml"
    base = (resources.files("qcar.envs") / "presets" / "passenger_car.toml").read_text()
    bad.write_text(base.replace("sprung = 310.0", "sprung = -310.0").replace('integrator = "Euler"',
                                                                            'integrator = "Verlet"'))
    with pytest.raises(ParameterError) as err:
        load_vehicle(bad)
    assert str(bad) in str(err.value) and "masses.sprung = -310.0" in str(err.value)
    assert "simulation.integrator = 'Verlet'" in str(err.value)
    bad.write_text(base.replace("[tyre]", "[tyre]\nwidth = 0.2"))
    with pytest.raises(ParameterError, match="unknown key 'width'"):
        load_vehicle(bad)
    with pytest.raises(ParameterError, match="passenger_car"):
        vehicle_preset("lorry")
    # a parameter set built in code gets the same checks
    import dataclasses

    v = vehicle_preset()
    broken = dataclasses.replace(v, suspension=dataclasses.replace(v.suspension, spring_rate=-1.0))
    with pytest.raises(ParameterError, match="suspension.spring_rate = -1.0"):
        QuarterCar(broken, LinearDamper(1000.0))
    assert isinstance(v, VehicleParameters)


def test_model_file_loads_and_every_element_is_named():
    m = mujoco.MjModel.from_xml_path(str(model_path("quarter_car.xml")))
    for kind, count in ((mujoco.mjtObj.mjOBJ_BODY, m.nbody), (mujoco.mjtObj.mjOBJ_JOINT, m.njnt),
                        (mujoco.mjtObj.mjOBJ_GEOM, m.ngeom), (mujoco.mjtObj.mjOBJ_SITE, m.nsite),
                        (mujoco.mjtObj.mjOBJ_TENDON, m.ntendon), (mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu)):
        for i in range(1 if kind == mujoco.mjtObj.mjOBJ_BODY else 0, count):  # body 0 is the world
            assert mujoco.mj_id2name(m, kind, i), (kind, i)
    assert m.nu == 2 and mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "damper") == 0


def test_model_file_rests_at_equilibrium_undamped():
    """The file as it is (the viewer's model) starts at rest in equilibrium: spring and tyre
    carry the masses. Its numbers have 7 digits: a 1e-7 m rounding on the tyre (200 kN/m)
    leaves ~0.02 N, 5e-4 m/s^2 on the 40 kg wheel."""
    m = mujoco.MjModel.from_xml_path(str(model_path("quarter_car.xml")))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert np.all(np.abs(d.qacc) < 1e-3), d.qacc


def test_suspension_tendons_measure_the_extension_from_the_design_position():
    """Fixed tendons on the suspension: length = body_z - wheel_z (its extension from the
    design position); the tyre's is the wheel joint itself. Exact for vertical slides."""
    car = QuarterCar(damper=LinearDamper(1000.0))
    m, d = car.model, car.data
    rng = np.random.default_rng(3)
    for _ in range(5):
        d.qpos[:] = rng.uniform(-0.05, 0.05, m.nq)
        mujoco.mj_forward(m, d)
        zb, zw = d.qpos[car._jb], d.qpos[car._jw]
        for name in ("suspension", "bump_stop", "bump_stop_progressive"):
            tendon = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, name)
            assert d.ten_length[tendon] == pytest.approx(zb - zw, abs=1e-15)
        assert d.ten_length[car._tyre] == zw


def test_tyre_spring_is_the_point_follower_law_over_the_road():
    """The road enters as the tyre spring's lower length (gap + z_r, set each step): MuJoCo's
    spring force on the wheel must then be the point-follower tyre, k_t max(0, r0 - (hub +
    z_w - z_r)), plus the suspension's springs, which pull on the wheel with the opposite sign
    of the body (its Jacobian is -1). Checked over wheel positions in and out of contact, to
    rounding of the ~3.4 kN static load (1e-9 N)."""
    car = QuarterCar(damper=LinearDamper(1000.0))
    m, d, v = car.model, car.data, car.vehicle
    rng = np.random.default_rng(5)
    lift = 0
    for _ in range(40):
        zr = rng.uniform(-0.05, 0.05)
        d.qpos[:] = rng.uniform(-0.05, 0.05, m.nq)
        m.tendon_lengthspring[car._tyre, 0] = car._tyre_gap + zr
        mujoco.mj_forward(m, d)
        zb, zw = d.qpos[car._jb], d.qpos[car._jw]
        tyre = v.tyre.rate * max(0.0, v.tyre.radius - (car.layout.hub_height + zw - zr))
        lift += tyre == 0.0
        body_spring = d.qfrc_spring[car._vb]  # the suspension's springs on the body
        assert d.qfrc_spring[car._vw] == pytest.approx(tyre - body_spring, abs=1e-9)
    assert 0 < lift < 40  # both branches of the dead band were visited
    car.reset()
    assert m.tendon_lengthspring[car._tyre, 0] == car._tyre_gap  # the flat road again


def test_preset_modes_are_realistic():
    v = vehicle_preset()
    assert 1.0 <= v.body_frequency <= 1.5 and 10.0 <= v.wheel_hop_frequency <= 12.0


def test_event_shapes_have_their_defining_values():
    from qcar.envs.roads import EVENTS

    for kind in EVENTS:
        e = default_event(kind)
        s = np.array([-0.1, 0.0, 0.5 * e.length, e.length, e.length + 1.0])
        z = e.shape(s)
        assert z[0] == 0.0 and z[1] == pytest.approx(0.0, abs=1e-15)
        if kind == "step":
            assert z[-1] == pytest.approx(e.height) and z[2] == pytest.approx(0.5 * e.height)
        else:  # every bump and dip peaks at mid-length with its height and ends at zero
            assert z[2] == pytest.approx(e.height) and z[-1] == 0.0 and z[3] == pytest.approx(0.0, abs=1e-15)
    hump = default_event("speed_hump")
    assert hump.shape(np.array([0.25 * hump.length]))[0] == pytest.approx(0.75 * hump.height)  # 4 u (1 - u)


def test_events_in_sequence_on_a_random_base():
    base = iso8608_road("B", 60.0, seed=2)
    road = event_road([(10.0, default_event("step", 0.05)), (30.0, default_event("pothole"))], 50.0, base=base)
    flat = event_road([(10.0, default_event("step", 0.05)), (30.0, default_event("pothole"))], 50.0)
    np.testing.assert_allclose(road.height - flat.height, base.height_at(road.distance), atol=1e-15)
    assert flat.height_at(20.0) == pytest.approx(0.05)  # the kerb keeps the new level
    assert flat.height_at(30.25) == pytest.approx(0.05 - 0.05)  # the pothole's bottom below it


def test_tyre_envelope_is_a_moving_average():
    x = 0.005 * np.arange(4000)
    wavelength = 41 * 0.005  # the centred window is an odd number of samples: 41
    sine = RoadProfile(x, 0.01 * np.sin(2 * math.pi * x / wavelength))
    # a moving average over exactly one wavelength removes that wave (away from the ends)
    smooth = envelope(sine, contact_length=wavelength)
    assert np.abs(smooth.height[200:-200]).max() < 1e-12
    with pytest.raises(ValueError, match="under 2 samples"):
        envelope(sine, contact_length=0.005)
    step = event_road([(10.0, default_event("step", 0.1, 0.02))], 20.0)
    ramp = envelope(step, 0.2)
    # a step becomes a ramp as long as the contact patch
    rising = ramp.distance[(ramp.height > 0.001) & (ramp.height < 0.099)]
    assert rising.max() - rising.min() == pytest.approx(0.2, abs=0.011)


def test_time_signal_follows_the_speed():
    road = iso8608_road("C", 100.0, seed=3)
    t = np.linspace(0.0, 2.0, 11)
    np.testing.assert_allclose(road.time_signal(25.0, t), road.height_at(25.0 * t))
    with pytest.raises(ValueError, match="speed = 0.0"):
        road.time_signal(0.0, t)


@pytest.mark.parametrize(("height", "speed_kmh"), [(0.1, 10.0), (-0.1, 50.0)])
def test_default_car_drives_up_and_down_a_kerb(height, speed_kmh):
    # the default kerb's ramp is the path of the rigid wheel over its edge; up at parking
    # speeds, down at town speed
    car = QuarterCar()
    road = event_road([(3.0, default_event("step", height))], 40.0)
    r = car.run(road, speed_kmh / 3.6, 2.0)
    assert np.all(np.isfinite(r.damper_force))
    assert np.abs(r.stroke).max() < 0.5 * car.damper.params.geometry.stroke


def test_run_starts_level_with_the_road():
    car = QuarterCar()
    road = iso8608_road("C", 300.0, seed=2)
    r = car.run(road, 20.0, 0.5, start=100.0)
    assert r.road_height[0] == 0.0 and r.body_position[0] == 0.0 and r.wheel_position[0] == 0.0
    # at rest on the road's level: the tyre spring carries the static load; only the tyre
    # damping sees the road's rate at the first step
    damping = car.vehicle.tyre.damping * abs(r.road_velocity[0])
    assert abs(r.tyre_force[0] - car.static_tyre_force) <= damping + 1e-9
    np.testing.assert_allclose(r.road_height + road.height_at(100.0), road.height_at(100.0 + 20.0 * r.time))


def test_pressures_and_command_are_recorded_and_act():
    road = iso8608_road("C", 300.0, seed=4)
    car = QuarterCar()
    hard = car.run(road, 20.0, 6.0, command=0.0)
    soft = car.run(road, 20.0, 6.0, command=1.0)
    for name in ("rebound", "compression", "reserve"):
        p = hard.pressures[name]
        assert p.shape == hard.time.shape and np.all(p >= car.damper.params.oil.vapour_pressure)
    # rebound chamber above compression chamber while extending fast (rebound valve loaded)
    fast = hard.stroke_velocity > 0.3
    assert np.all(hard.pressures["rebound"][fast] > hard.pressures["compression"][fast])
    # the open bypass halves the damping: more stroke, less damper force at the same speeds
    assert np.std(soft.stroke) > 1.2 * np.std(hard.stroke)
    assert np.all(soft.command == 1.0)


def test_bottoming_out_is_an_error_that_says_where():
    car = QuarterCar()
    road = event_road([(3.0, default_event("step", 0.3, 0.05))], 40.0)
    with pytest.raises(ValueError, match=r"at t = .* s, .* m along road"):
        car.run(road, 20.0, 1.0)


def test_start_and_types_are_checked():
    car = QuarterCar()
    with pytest.raises(ValueError, match="start = nan"):
        car.run(flat_road(50.0), 10.0, 1.0, start=float("nan"))
    with pytest.raises(ValueError, match="speed = True must be a real number"):
        car.run(flat_road(50.0), True, 1.0)
    r = car.run(flat_road(50.0), np.float32(10.0), np.int64(1))
    assert r.time.size == 1000
    with pytest.raises(TypeError, match="damper must be a damper model"):
        QuarterCar(damper="linear")


@pytest.mark.parametrize("height, length", [(0.08, 0.3), (0.12, 0.5)])
def test_recorded_forces_satisfy_the_wheels_equation_of_motion(height, length):
    """Newton's second law of the wheel from the recorded signals, sample by sample.

    m_u a_w = F_tyre - F_spring - F_stops + F_damper - m_u g, with the spring and stops
    evaluated from the recorded stroke and the damper's rod force pulling the wheel up in
    tension. MuJoCo's acceleration at t_n comes from its forces at t_n, so this holds to
    rounding when the recorded tyre force is the one MuJoCo applied (over a bump with
    lift-off). The 120 mm bump drives the suspension into both stops' second stages.
    """
    from qcar.envs.vehicle import GRAVITY, SUSPENSION_LENGTH

    car = QuarterCar()
    v, lay = car.vehicle, car.layout
    road = event_road([(5.0, default_event("half_sine", height, length))], 60.0)
    r = car.run(road, 60 / 3.6, 2.0)
    length = SUSPENSION_LENGTH + r.stroke
    spring = v.suspension.spring_rate * (lay.suspension_free_length - length)  # push apart
    s, b = v.suspension, v.bump_stops
    stops = np.zeros_like(length)
    for depth, sign in ((SUSPENSION_LENGTH - s.compression_travel - length, 1.0),
                        (length - SUSPENSION_LENGTH - s.rebound_travel, -1.0)):
        stops += sign * (b.rate * np.maximum(depth, 0.0) + b.progressive_rate * np.maximum(depth - b.progressive_after, 0.0))
        if height > 0.1:  # both ends, both stages
            assert depth.max() > b.progressive_after
    net = r.tyre_force - spring - stops + r.damper_force - v.masses.unsprung * GRAVITY
    assert (~r.contact).sum() > 0
    np.testing.assert_allclose(v.masses.unsprung * r.wheel_acceleration, net, atol=1e-6 * car.static_tyre_force * 10)


class _PythonDamper(Damper):
    """A damper with no compiled step: the car steps it through its Python ``step``. It wraps a
    linear damper, so a car driving it must follow the linear damper's car bit for bit."""

    fidelity = "python"
    params = None

    def __init__(self, fail_beyond: float = math.inf, answer_nan: bool = False):
        self.inner = LinearDamper(1500.0, 600.0)
        self.fail_beyond, self.answer_nan, self.calls = fail_beyond, answer_nan, 0

    def reset(self, position=0.0, velocity=0.0, command=0.0):
        self.inner.reset(position, velocity, command)

    def step(self, position, velocity, dt, command=0.0):
        self.calls += 1
        if abs(position) > self.fail_beyond:
            raise ValueError(f"position {position:.3g} m is beyond this damper's travel")
        force = self.inner.step(position, velocity, dt, command)
        return math.nan if self.answer_nan and abs(position) > 0.01 else force

    @property
    def force(self):
        return self.inner.force

    @property
    def dissipated_energy(self):
        return self.inner.dissipated_energy


def test_a_python_damper_runs_through_the_same_car_step():
    road = iso8608_road("C", 200.0, seed=2)
    commands = np.linspace(0.0, 1.0, 2000)  # a command per step: the kernel's command series
    python = QuarterCar(damper=_PythonDamper())
    run = python.run(road, 20.0, 2.0, command=commands)
    reference = QuarterCar(damper=LinearDamper(1500.0, 600.0)).run(road, 20.0, 2.0, command=commands)
    # the same law through the same compiled car step: every signal bit for bit
    for name in ("body_acceleration", "wheel_position", "stroke", "damper_force", "tyre_force", "command"):
        np.testing.assert_array_equal(getattr(run, name), getattr(reference, name), err_msg=name)
    assert python.damper.calls == run.time.size - 1  # sampled once per step after the first
    assert python.damper.dissipated_energy > 0.0


def test_a_python_damper_s_failure_says_where():
    road = event_road([(3.0, default_event("step", 0.08, 0.05))], 40.0)
    with pytest.raises(ValueError, match=r"beyond this damper's travel at t = .* s, .* m along road") as info:
        QuarterCar(damper=_PythonDamper(fail_beyond=0.01)).run(road, 10.0, 1.5)
    # 10 mm is inside the suspension's travel: the damper refused for its own reasons, and the
    # message does not say the suspension bottomed out
    assert "bottomed out" not in str(info.value)
    with pytest.raises(ValueError, match=r"the damper returned a force of NaN at stroke .* m along road"):
        QuarterCar(damper=_PythonDamper(answer_nan=True)).run(road, 10.0, 1.5)


def test_a_drive_runs_in_pieces_as_in_one_go():
    # the env's and controllers' way (a control period at a time) against run(): bit for bit
    road = iso8608_road("C", 200.0, seed=3)
    car = QuarterCar()
    whole = car.run(road, 20.0, 1.0, command=0.4)
    drive = Drive(car, road, 20.0, 1.0, command=0.4)
    for _ in range(100):
        drive.hold(0.4, 10)
    pieces = drive.result()
    for name in ("body_acceleration", "stroke", "damper_force", "tyre_force"):
        np.testing.assert_array_equal(getattr(pieces, name), getattr(whole, name), err_msg=name)
    np.testing.assert_array_equal(pieces.pressures["rebound"], whole.pressures["rebound"])
    assert drive.last == tuple(drive.samples[-10:].tolist())
    with pytest.raises(ValueError, match="beyond the drive's 1000"):
        drive.hold(0.4, 1)


def test_a_damper_s_own_error_ends_the_drive_and_keeps_its_samples():
    class Breaks(_PythonDamper):
        def step(self, position, velocity, dt, command=0.0):
            if self.calls == 49:
                raise ZeroDivisionError("the damper's own bug")
            return super().step(position, velocity, dt, command)

    car = QuarterCar(damper=Breaks())
    drive = Drive(car, iso8608_road("C", 100.0, seed=1), 20.0, 1.0)
    with pytest.raises(ZeroDivisionError):
        drive.hold(0.0, 200)
    assert drive.steps_done == 50 and drive.result().time.size == 50  # the samples before it stay
    with pytest.raises(ValueError, match="this drive is over: ZeroDivisionError: the damper's own bug"):
        drive.hold(0.0, 10)  # never a hang on a half-advanced drive


def test_a_library_damper_whose_step_is_overridden_runs_its_own_step():
    class Doubled(LinearDamper):
        def step(self, position, velocity, dt, command=0.0):
            return 2.0 * super().step(position, velocity, dt, command)

    road = iso8608_road("C", 100.0, seed=1)
    plain = QuarterCar(damper=LinearDamper(1500.0, 600.0)).run(road, 20.0, 1.0)
    doubled = QuarterCar(damper=Doubled(1500.0, 600.0)).run(road, 20.0, 1.0)
    assert np.std(doubled.stroke) < 0.9 * np.std(plain.stroke)  # twice the damping moves less
