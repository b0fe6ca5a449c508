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
