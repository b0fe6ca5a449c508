"""The classic semi-active laws on hand-made inputs (ride-standards.md definitions)."""

import pytest

from envs.controllers import Limits, acceleration_driven, groundhook, sh_add, skyhook, skyhook_continuous

LIM = Limits(300.0, 3000.0)


@pytest.mark.parametrize(("zs", "v", "c"), [(0.2, 0.1, 3000.0), (0.2, -0.1, 300.0), (-0.2, -0.1, 3000.0),
                                           (0.0, 0.3, 300.0)])
def test_skyhook_on_off(zs, v, c):
    assert skyhook(zs, v, LIM) == c


def test_skyhook_continuous_clips():
    assert skyhook_continuous(0.1, 0.5, LIM, c_sky=2500.0) == pytest.approx(500.0)  # 2500 x 0.1 / 0.5
    assert skyhook_continuous(0.1, 0.01, LIM, c_sky=2500.0) == 3000.0  # clipped to c_max
    assert skyhook_continuous(0.01, 0.5, LIM, c_sky=2500.0) == 300.0  # clipped to c_min
    assert skyhook_continuous(-0.1, 0.5, LIM, c_sky=2500.0) == 300.0  # the damper would have to push


@pytest.mark.parametrize(("zu", "v", "c"), [(-0.2, 0.1, 3000.0), (0.2, 0.1, 300.0), (0.2, -0.1, 3000.0)])
def test_groundhook(zu, v, c):
    assert groundhook(zu, v, LIM) == c


def test_add_and_sh_add_switch_at_the_crossover():
    assert acceleration_driven(2.0, 0.1, LIM) == 3000.0 and acceleration_driven(-2.0, 0.1, LIM) == 300.0
    alpha = 10.0  # rad/s
    # slow motion (|a| < alpha |v|): skyhook decides; fast motion: ADD decides
    assert sh_add(body_velocity=0.5, body_acceleration=-1.0, stroke_velocity=0.2, limits=LIM, crossover=alpha) == 3000.0
    assert sh_add(body_velocity=0.05, body_acceleration=-1.0, stroke_velocity=0.2, limits=LIM, crossover=alpha) == 300.0


def test_limits_are_checked():
    with pytest.raises(ValueError, match="need 0 < c_min < c_max"):
        Limits(3000.0, 300.0)


# ---- controllers: laws through the damper's own force map --------------------------

import numpy as np  # noqa: E402

from damper import preset, tabulate_force_map  # noqa: E402
from envs.controllers import (ADD, SHADD, Groundhook, HybridSkyGround, Passive, Skyhook,  # noqa: E402
                              SkyhookContinuous, classic_controllers, limits_from_map)
from envs.semi_active import QuarterCarSemiActiveEnv  # noqa: E402
from envs.vehicle import vehicle_preset  # noqa: E402


@pytest.fixture(scope="module")
def fmap():
    return tabulate_force_map(preset("passenger_car"))


def test_on_off_limits_reach_the_two_ends_of_the_valve(fmap):
    lim = limits_from_map(fmap)
    f0 = fmap.force(0.0, 0.0)
    for v in (-0.8, -0.3, -0.1, 0.1, 0.3, 0.8):
        # c_max asks at least the passive force, c_min at most the softest: commands 0 and 1
        assert fmap.command_for_force(v, f0 + lim.c_max * v) == 0.0
        assert fmap.command_for_force(v, f0 + lim.c_min * v) == 1.0


def test_skyhook_switches_between_hardest_and_softest(fmap):
    sky = Skyhook(fmap)
    assert sky.command({"body_velocity": 0.2, "stroke_velocity": 0.3}) == 0.0  # dissipating: hard
    assert sky.command({"body_velocity": -0.2, "stroke_velocity": 0.3}) == 1.0  # would push: soft
    assert sky.command({"body_velocity": -0.2, "stroke_velocity": -0.3}) == 0.0


def test_continuous_skyhook_gives_the_skyhook_force_where_reachable(fmap):
    ctl = SkyhookContinuous(fmap, c_sky=2500.0)
    f0 = fmap.force(0.0, 0.0)
    v, zs = 0.4, 0.1  # rebound: reachable range at 0.4 m/s is wide (bypass in the rebound path)
    u = ctl.command({"body_velocity": zs, "stroke_velocity": v})
    assert 0.0 < u < 1.0
    # the map at the chosen command gives F_0 + c_sky z_s' (inverse of linear interpolation: exact)
    assert fmap.force(v, u) == pytest.approx(f0 + 2500.0 * zs, abs=1e-6)
    assert ctl.command({"body_velocity": -zs, "stroke_velocity": v}) == 1.0


def test_groundhook_add_hybrid_and_sh_add_on_hand_made_inputs(fmap):
    assert Groundhook(fmap).command({"wheel_velocity": -0.2, "stroke_velocity": 0.3}) == 0.0
    assert Groundhook(fmap).command({"wheel_velocity": 0.2, "stroke_velocity": 0.3}) == 1.0
    assert ADD(fmap).command({"body_acceleration": 3.0, "stroke_velocity": 0.3}) == 0.0
    assert ADD(fmap).command({"body_acceleration": -3.0, "stroke_velocity": 0.3}) == 1.0
    hybrid = HybridSkyGround(fmap, c_sky=3000.0, c_ground=1000.0, alpha=1.0)  # alpha 1: skyhook alone
    sky = SkyhookContinuous(fmap, c_sky=3000.0)
    s = {"body_velocity": 0.05, "wheel_velocity": -0.3, "stroke_velocity": 0.35}
    assert hybrid.command(s) == sky.command(s)
    shadd = SHADD(fmap, crossover=10.0)
    slow = {"body_velocity": 0.5, "body_acceleration": -1.0, "stroke_velocity": 0.2}  # skyhook decides: hard
    fast = {"body_velocity": 0.05, "body_acceleration": -1.0, "stroke_velocity": 0.2}  # ADD decides: soft
    assert shadd.command(slow) == 0.0 and shadd.command(fast) == 1.0


def test_a_controller_says_which_signal_the_observation_lacks(fmap):
    names = ("body_acceleration", "wheel_acceleration", "stroke", "stroke_velocity")
    with pytest.raises(ValueError, match=r"needs body_velocity.*observe=\('body_velocity',\)"):
        Skyhook(fmap).policy(names)
    act = ADD(fmap).policy(names)  # ADD needs only a real car's default sensors
    assert act(np.array([3.0, 0.0, 0.0, 0.3], np.float32)).tolist() == [0.0]
    assert Passive(0.5).policy(names)(np.zeros(4)).dtype == np.float32


def test_bad_controller_settings():
    with pytest.raises(ValueError, match="command"):
        Passive(1.5)
    with pytest.raises(TypeError, match="force_map"):
        Skyhook("map")


def test_classic_set(fmap):
    names = [c.name for c in classic_controllers(vehicle_preset(), fmap)]
    assert names == ["passive soft", "passive medium", "passive hard", "skyhook", "skyhook continuous",
                     "groundhook", "hybrid sky-ground", "ADD", "SH-ADD"]


def _a_w(controller, seed=5):
    env = QuarterCarSemiActiveEnv(road_classes="C", speed_range=20.0, episode_duration=20.0,
                                  observe=("body_velocity", "wheel_velocity"))
    act = controller.policy(env.observation_names)
    obs, _ = env.reset(seed=seed)
    while True:
        obs, _, terminated, truncated, info = env.step(act(obs))
        if terminated or truncated:
            return info["ride_summary"]["a_w_m_s2"]


def test_skyhook_beats_passive_medium_on_comfort(fmap):
    """Same class C road at 72 km/h. The continuous skyhook and an on-off skyhook whose "on"
    state is tuned to 1500 N s/m ride better than the fixed medium valve; the on-off law
    switching to the damper's hardest rebound (~5.7 kN s/m) does not (README: results)."""
    medium = _a_w(Passive(0.5))
    assert _a_w(SkyhookContinuous(fmap, c_sky=2.0 * np.sqrt(18e3 * 310.0))) < 0.97 * medium
    assert _a_w(Skyhook(fmap, Limits(100.0, 1500.0))) < medium
