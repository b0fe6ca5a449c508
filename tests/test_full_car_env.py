"""The full car's semi-active gym env and its vector env: API conformance, determinism, the
seat reward against the offline signal, the passive dampers' order, bad input, the vector env
against single envs."""

import gymnasium as gym
import numpy as np
import pytest
from env_helpers import BAD_SEEDS, assert_renders_offscreen, assert_same_steps, rollout, sync_and_native
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils.env_checker import check_env
from scipy.signal import sosfilt

from qcar.envs import RoadEvent, event_two_track, full_car_preset, iso8608_two_track, vehicle_preset
from qcar.envs.full_car import CORNERS
from qcar.envs.full_car_env import (FULL_CAR_SENSORS, FullCarSemiActiveEnv, FullCarSemiActiveVectorEnv,
                                    make_full_car_env)

SHORT = {"episode_duration": 0.5}
# the registration the package gives it (qcar/FullCarSemiActive-v0), without touching gymnasium's registry
SPEC = EnvSpec(id="qcar-test/FullCarSemiActive-v0", entry_point="qcar.envs.full_car_env:make_full_car_env",
               vector_entry_point="qcar.envs.full_car_env:FullCarSemiActiveVectorEnv", max_episode_steps=1000)


def bump(height=0.2, length=0.3, track="both", at=3.0):
    """A flat two-track road with one half-sine bump; 0.2 m x 0.3 m at 20 m/s bottoms the car out."""
    return event_two_track([(at, RoadEvent("half_sine", height, length), track)], 60.0)


def test_spaces_names_and_registration_spec():
    env = gym.make(SPEC)
    assert env.spec.max_episode_steps == 1000
    unwrapped = env.unwrapped
    assert isinstance(unwrapped, FullCarSemiActiveEnv)
    assert unwrapped.episode_steps == 1000 and unwrapped.steps_per_action == 10
    assert env.action_space == gym.spaces.Box(0.0, 1.0, (4,), np.float32)
    assert unwrapped.observation_names == (
        "heave_acceleration", "pitch_rate", "roll_rate", *(f"stroke_{c}" for c in CORNERS),
        *(f"stroke_velocity_{c}" for c in CORNERS))
    assert unwrapped.car.dampers[0].params.name == "cdc_passenger_car"
    env.close()
    # optional sensors in the table's order, whatever the order asked
    env = FullCarSemiActiveEnv(observe=("wheel_acceleration", "roll_angle", "heave_velocity", "pitch_angle"),
                               damper="linear")
    assert env.observation_names[:6] == ("heave_acceleration", "pitch_rate", "roll_rate", "heave_velocity",
                                         "pitch_angle", "roll_angle")
    assert env.observation_names[-4:] == tuple(f"wheel_acceleration_{c}" for c in CORNERS)
    assert env.observation_space.shape == (18,)  # 6 body sensors, 3 per corner
    high = dict(zip(env.observation_names, env.observation_space.high.tolist()))
    assert high["pitch_rate"] == FULL_CAR_SENSORS["pitch_rate"][2] and high["wheel_acceleration_rr"] == 500.0
    venv = gym.make_vec(SPEC, num_envs=3, vectorization_mode="vector_entry_point", **SHORT)
    assert isinstance(venv.unwrapped, FullCarSemiActiveVectorEnv)
    assert venv.observation_space.shape == (3, 11) and venv.action_space.shape == (3, 4)
    obs, _ = venv.reset(seed=0)
    obs, reward, *_ = venv.step(venv.action_space.sample())
    assert venv.observation_space.contains(obs) and reward.shape == (3,) and reward.dtype == np.float64
    venv.close()


def test_gymnasium_env_checker_passes():
    env = FullCarSemiActiveEnv(**SHORT)
    check_env(env, skip_render_check=True)  # rendering: test_rgb_array_rendering
    env.close()


def test_rgb_array_rendering():
    assert_renders_offscreen("FullCar", (
        "import numpy as np\n"
        "from qcar.envs.full_car_env import make_full_car_env\n"
        "env = make_full_car_env(render_mode='rgb_array', render_size=(160, 120), damper='linear')\n"
        "env.reset(seed=0); env.step(np.full(4, 0.5, np.float32))\n"))


def test_observations_stay_in_their_space_on_rough_roads_with_events_and_noise():
    env = FullCarSemiActiveEnv(road_classes=("E", "F"), speed_range=(20.0, 30.0), events=True, sensor_noise=0.05,
                               observe=("heave_velocity", "pitch_angle", "roll_angle", "wheel_acceleration"),
                               episode_duration=2.0)
    for seed in (0, 1):
        obs, _, infos = rollout(env, seed, steps=200)
        assert obs.dtype == np.float32 and all(env.observation_space.contains(o) for o in obs)
        assert np.all(np.abs(obs) == np.minimum(np.abs(obs), env.observation_space.high))
    assert np.any(np.abs(obs) == env.observation_space.high)  # class F saturates some sensor


def test_a_corner_leaving_the_model_terminates_with_the_penalty():
    env = FullCarSemiActiveEnv(road=bump(), speed_range=20.0, episode_duration=2.0)
    obs, rewards, infos = rollout(env, seed=0, steps=200)
    last = infos[-1]
    assert len(infos) < 200 and "left_model" in last  # terminated, not truncated
    assert last["reward_travel"] <= -env.leave_penalty and "ride_summary" in last
    assert np.all(np.isfinite(rewards)) and last["ride_summary"]["a_w_m_s2"] > 0.0
    assert all(env.observation_space.contains(o) for o in obs)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(4, np.float32))


def test_same_seed_same_episode_bit_for_bit():
    kw = {"episode_duration": 1.0, "sensor_noise": 0.01, "events": True, "observe": ("roll_angle",)}
    a_env, b_env = FullCarSemiActiveEnv(**kw), FullCarSemiActiveEnv(**kw)
    a, b = rollout(a_env, seed=7, steps=100), rollout(b_env, seed=7, steps=100)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    ha, hb = a_env.history(), b_env.history()
    for name in ("stroke", "damper_force", "tyre_force", "body_acceleration", "command"):
        assert np.array_equal(getattr(ha, name), getattr(hb, name)), name
    assert a[2][-1]["ride_summary"] == b[2][-1]["ride_summary"]
    c = rollout(FullCarSemiActiveEnv(**kw), seed=8, steps=100)
    assert not np.array_equal(a[0], c[0])  # another seed: another road


def test_comfort_reward_is_the_seat_floor_wk_signal_and_the_terms_add_up():
    env = FullCarSemiActiveEnv(road_classes="D", speed_range=25.0, events=True, episode_duration=10.0)
    _, rewards, infos = rollout(env, seed=3, steps=10_000)
    assert len(infos) == 1000 and not any("left_model" in i for i in infos)
    terms = np.array([[i["reward_comfort"], i["reward_road_holding"], i["reward_travel"]] for i in infos])
    assert np.array_equal(rewards, terms[:, 0] + terms[:, 1] + terms[:, 2])  # the env's own sum: exact
    assert np.all(terms <= 0.0)
    run = env.history()
    # offline: the seat floor's z from the result's heave, pitch and roll (seat_accelerations),
    # through the same Wk biquads from rest, over the samples after the reset's first. The
    # online signal is the same sum in another order (corner coefficients folded with the
    # rigid-body inverse) through the same recursion: only rounding differs, ~1e-16 per
    # operation over 10^4 samples; measured 1.5e-14, so 1e-10 leaves room and still catches
    # any sample left out or weighted twice (1e-4).
    floor = run.seat_floor_acceleration()["z"]
    offline = np.mean(sosfilt(env._filter.sos, floor[1:]) ** 2)
    assert -terms[:, 0].mean() / env.comfort_weight == pytest.approx(offline, rel=1e-10)
    # against the ride summary's seat floor a_w (exact weighting in frequency): the bilinear
    # filter's warp (< 0.2 % below 20 Hz) and the start-up differ; 1 % as the quarter car's env
    summary = infos[-1]["ride_summary"]
    online_aw = np.sqrt(-terms[:, 0].mean() / env.comfort_weight)
    assert online_aw == pytest.approx(summary["seat_floor_a_w_m_s2"], rel=0.01)
    # road holding: the mean over the corners of ((F - F_s)/F_s)^2 is their mean DLC^2 (plus
    # the squared mean offsets, ~0)
    dlc = np.sqrt(-terms[:, 1].mean() / env.road_holding_weight)
    assert dlc == pytest.approx(np.sqrt(np.mean([summary[f"dlc_{c}"] ** 2 for c in CORNERS])), rel=0.02)
    assert summary["a_w_m_s2"] > 0.0 and np.isfinite(summary["vdv_m_s1_75"])


def test_env_physics_is_the_full_cars():
    """The same road and per-corner command sequence through the env and FullCar.run."""
    env = FullCarSemiActiveEnv(road_classes="C", speed_range=20.0, episode_duration=0.5)
    _, _, infos = rollout(env, seed=11, steps=50)
    commands = np.array([np.zeros(4)] + [i["command"] for i in infos for _ in range(env.steps_per_action)])
    run = env.car.run(env.road, env.speed, commands.shape[0] * env.car.timestep, command=commands,
                      record_pressures=False)
    mine = env.history()
    for name in ("body_acceleration", "wheel_acceleration", "stroke", "damper_force", "tyre_force", "command"):
        assert np.array_equal(getattr(mine, name), getattr(run, name)), name


def test_hardest_command_is_stiffer_than_softest():
    """Passive front check: command 0 on every corner (hardest valve) against 1 (softest) on
    the same road. At every corner: a larger peak damper force, an effective damping
    RMS(F)/RMS(v) over twice the soft one's (measured 5.4-6.0x; the CDC valve's range at
    0.5 m/s is 5.8x in rebound, 2.6x in compression) and less stroke."""
    figures = {}
    for u in (0.0, 1.0):
        env = FullCarSemiActiveEnv(road_classes="C", speed_range=20.0, episode_duration=2.0)
        env.reset(seed=5)
        for _ in range(env.episode_steps):
            *_, terminated, truncated, _ = env.step(np.full(4, u, np.float32))
        assert truncated and not terminated
        run = env.history()
        rms = lambda x: np.sqrt(np.mean(x**2, axis=1))  # noqa: E731
        figures[u] = (np.abs(run.damper_force).max(axis=1), rms(run.damper_force) / rms(run.stroke_velocity),
                      run.stroke.std(axis=1))
    hard, soft = figures[0.0], figures[1.0]
    assert np.all(hard[0] > soft[0]) and np.all(hard[1] > 2.0 * soft[1]) and np.all(hard[2] < soft[2]), figures


@pytest.mark.parametrize("bad", [np.array([np.nan, 0, 0, 0], np.float32), np.array([0.2, 0.3]), np.full(4, 1.5),
                                 np.array([0.5, 0.5, -0.1, 0.5]), "hard", "0.5", np.array(["0.5"] * 4), True,
                                 np.array([True] * 4), 0.5, 0.5 + 0j, np.full(4, 0.5 + 0j), object(),
                                 [0.5, 0.5, 0.5, "x"], np.array([None] * 4, dtype=object), np.full((2, 4), 0.5),
                                 [[0.5], [0.5, 0.6]], None, np.full(4, np.inf)])
def test_invalid_actions_are_refused(bad):
    env = FullCarSemiActiveEnv(damper="linear", **SHORT)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action") as caught:
        env.step(bad)
    assert "\n" not in str(caught.value)


def test_action_messages_name_the_corner_and_the_missing_value():
    env = FullCarSemiActiveEnv(damper="linear", **SHORT)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action\[rl\] = 1.5 must be a valve command in \[0, 1\]"):
        env.step([0.0, 0.0, 1.5, 0.0])
    with pytest.raises(ValueError, match=r"action\[fl\] = nan"):
        env.step(np.array([np.nan, 0, 0, 0]))
    with pytest.raises(ValueError, match=r"action = None: missing"):
        env.step(None)
    with pytest.raises(ValueError, match=r"shape \(2,\) must have shape \(4,\)"):
        env.step([0.5, 0.5])
    env.step([0, 1, 0, 1])  # integers and lists are real numbers


@pytest.mark.parametrize(("seed", "match"), BAD_SEEDS)
def test_bad_seeds_name_the_seed(seed, match):
    env = FullCarSemiActiveEnv(damper="linear", **SHORT)
    with pytest.raises(ValueError, match=match):
        env.reset(seed=seed)
    obs, _ = env.reset(seed=np.int64(3))
    assert np.array_equal(obs, env.reset(seed=3)[0])


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"road_classes": "Z"}, "road_classes = 'Z'"),
    ({"road_classes": None}, "road_classes = None"),
    ({"speed_range": (20.0, 10.0)}, "low > high"),
    ({"speed_range": -3.0}, "speed_range = -3.0"),
    ({"speed_range": "fast"}, "speed_range = 'fast'"),
    ({"physics_rate": 1000.0, "control_rate": 300.0}, "integer multiple"),
    ({"physics_rate": 100.0, "control_rate": 100.0}, ">= 200 Hz"),
    ({"episode_duration": 0.001}, "episode_duration = 0.001"),
    ({"episode_duration": True}, "episode_duration = True"),
    ({"observe": ("body_jerk",)}, "observe: 'body_jerk' is not an optional sensor"),
    ({"observe": ("stroke",)}, "observe: 'stroke' is not an optional sensor"),
    ({"observe": 3}, "observe = 3"),
    ({"sensor_noise": {"speedometer": 0.1}}, "sensor_noise: 'speedometer'"),
    ({"sensor_noise": -0.1}, "sensor_noise = -0.1"),
    ({"sensor_noise": {"stroke": float("nan")}}, r"sensor_noise\['stroke'\]"),
    ({"comfort_weight": float("nan")}, "comfort_weight = nan"),
    ({"road_holding_weight": "10"}, "road_holding_weight = '10'"),
    ({"travel_margin": 1.2}, "travel_margin = 1.2"),
    ({"leave_penalty": -1.0}, "leave_penalty = -1.0"),
    ({"events": ("meteor",)}, "events: kind 'meteor'"),
    ({"events": 5}, "events = 5"),
    ({"render_mode": "human"}, "render_mode = 'human'"),
    ({"render_size": (0, 10)}, "render_size"),
    ({"vehicle": "passenger_car"}, r"vehicle must be qcar.envs.FullCarParameters .*got str"),
    ({"damper": "magic"}, "damper = 'magic'"),
    ({"damper_params": "nope"}, "damper_params: .*'nope'"),
    ({"damper_params": 3.0}, "damper_params = 3.0"),
])
def test_bad_keywords_name_the_keyword(kwargs, match):
    with pytest.raises(ValueError, match=match) as caught:
        FullCarSemiActiveEnv(**kwargs)
    assert str(caught.value).startswith("FullCarSemiActive: ")


def test_roads_refused_with_the_reason():
    with pytest.raises(ValueError, match="road must be a qcar.envs.TwoTrackRoad .* got RoadProfile"):
        FullCarSemiActiveEnv(road=iso8608_two_track("C", 100.0, seed=0).left)
    with pytest.raises(ValueError, match="vehicle must be .* got VehicleParameters"):
        FullCarSemiActiveEnv(vehicle=vehicle_preset())
    env = FullCarSemiActiveEnv(road=bump(at=5.0), speed_range=20.0, episode_duration=5.0)  # 60 m: too short
    with pytest.raises(ValueError, match="FullCarSemiActive: road .* covers"):
        env.reset(seed=0)


def test_events_and_fixed_roads():
    env = FullCarSemiActiveEnv(events="cleat", **SHORT)
    _, info = env.reset(seed=4)
    assert "cleat" in info["road"]
    env = FullCarSemiActiveEnv(events=("speed_hump",), **SHORT)
    _, info = env.reset(seed=1)
    assert info["road"].count("speed_hump") == 2  # across the lane: both tracks
    road = iso8608_two_track("B", 200.0, full_car_preset().geometry.front_track, seed=9)
    env = FullCarSemiActiveEnv(road=road, speed_range=(10.0, 20.0), **SHORT)
    _, info = env.reset(seed=0)
    assert info["road"] == road.name and 10.0 <= info["speed_m_s"] <= 20.0


def test_time_limits_and_wrappers():
    """The env's own end carries the summary; a TimeLimit cuts where it is told (the env
    does not see it: its summary is episode_summary())."""
    env = gym.make(SPEC, episode_duration=0.4, max_episode_steps=1000, damper="linear")
    env.reset(seed=0)
    for step in range(1, 100):
        _, _, terminated, truncated, info = env.step(np.full(4, 0.5, np.float32))
        if terminated or truncated:
            break
    assert step == 40 and truncated and "ride_summary" in info
    env = gym.make(SPEC, episode_duration=12.0, max_episode_steps=30, damper="linear")
    env.reset(seed=0)
    for step in range(1, 100):
        _, _, terminated, truncated, info = env.step(np.full(4, 0.5, np.float32))
        if terminated or truncated:
            break
    assert step == 30 and truncated and "ride_summary" not in info
    assert env.unwrapped.episode_summary()["a_w_m_s2"] > 0.0
    env = gym.wrappers.RecordEpisodeStatistics(gym.wrappers.ClipAction(
        make_full_car_env(episode_duration=0.2, damper="linear")))
    env.reset(seed=0)
    while True:
        *_, terminated, truncated, info = env.step(np.full(4, 2.0, np.float32))  # ClipAction: 1
        if terminated or truncated:
            break
    assert info["episode"]["l"] == 20


# ---- the vector env ---------------------------------------------------------------


def _sync_and_native(n, steps, seed, **kwargs):
    """The same seeds and actions through SyncVectorEnv over single envs and the vector env."""
    return sync_and_native(lambda: FullCarSemiActiveEnv(**kwargs), lambda n: FullCarSemiActiveVectorEnv(n, **kwargs),
                           n, steps, seed, width=4)


def test_vector_cars_equal_single_envs_over_autoresets():
    """0.2 s episodes, 45 steps: every car ends and autoresets twice (next-step mode)."""
    kw = {"episode_duration": 0.2, "events": True, "sensor_noise": 0.01, "observe": ("pitch_angle",),
          "damper": "quasi-static"}
    sync, native = _sync_and_native(3, 45, seed=11, **kw)
    assert_same_steps(sync, native)
    for k, (a, b) in enumerate(zip(sync[1:], native[1:]), 1):
        for key in ("reward_comfort", "reward_road_holding", "reward_travel", "command", "time_s"):
            # the native env fills the autoresetting cars' entries with 0 (masked out)
            mask = b[4][f"_{key}"]
            assert np.array_equal(a[4].get(f"_{key}", np.zeros(3, bool)), mask), (k, key)
            if mask.any():
                assert np.array_equal(a[4][key][mask], b[4][key][mask]), (k, key)
    ended = np.array([step[2] | step[3] for step in native[1:]])
    assert np.all(ended.sum(axis=0) == 2)
    k = next(k for k, step in enumerate(native) if k and step[3][0])
    assert native[k][4]["ride_summary"]["a_w_m_s2"][0] == sync[k][4]["ride_summary"]["a_w_m_s2"][0]
    assert native[0][4]["road"].tolist() == sync[0][4]["road"].tolist()
    assert native[k + 1][4]["_road"].tolist() == sync[k + 1][4]["_road"].tolist()  # the autoreset's info


def test_vector_terminations_equal_single_envs():
    sync, native = _sync_and_native(2, 40, seed=0, road=bump(), speed_range=20.0, episode_duration=0.5)
    assert np.array([step[2] for step in native[1:]]).any()
    for a, b in zip(sync[1:], native[1:]):
        for i in (0, 1, 2, 3):
            assert np.array_equal(a[i], b[i])


def test_vector_max_episode_steps_and_wrappers():
    venv = FullCarSemiActiveVectorEnv(2, max_episode_steps=7, damper="linear", episode_duration=1.0)
    venv = gym.wrappers.vector.RecordEpisodeStatistics(venv)
    venv.reset(seed=0)
    for _ in range(7):
        _, _, _, truncated, info = venv.step(np.full((2, 4), 0.5, np.float32))
    assert truncated.all() and info["episode"]["l"].tolist() == [7, 7]


@pytest.mark.parametrize(("actions", "match"), [
    (np.zeros((3, 4)), r"shape \(3, 4\) must have shape \(2, 4\)"),
    (np.zeros(8), r"shape \(8,\)"),
    (np.array([[0.5] * 4, [0.5, np.nan, 0.5, 0.5]]), "env 1 at fr = nan"),
    (np.array([[0.5] * 4, [0.5, 0.5, 0.5, 1.5]]), "env 1 at rr = 1.5"),
    (np.full((2, 4), "0.5"), "not text"),
    (np.full((2, 4), True), "not bools"),
    (np.full((2, 4), 0.5j), "not complex"),
    (None, "actions = None: missing"),
])
def test_vector_bad_actions(actions, match):
    venv = FullCarSemiActiveVectorEnv(2, damper="linear", **SHORT)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=match) as caught:
        venv.step(actions)
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize(("seed", "match"), [
    (1.5, r"seed = 1.5 must be None, an integer >= 0 .*not float"),
    (-1, "seed = -1 must be an integer >= 0"),
    ("3", "seed = '3' .*not str"),
    ([1], r"one per car, 2 \(got 1\)"),
    ([1, -1], "car 1's seed -1 must be"),
])
def test_vector_bad_seeds(seed, match):
    venv = FullCarSemiActiveVectorEnv(2, damper="linear", **SHORT)
    with pytest.raises(ValueError, match=match):
        venv.reset(seed=seed)
    first, _ = venv.reset(seed=np.array([4, 5]))
    assert np.array_equal(first, venv.reset(seed=4)[0])


def test_vector_bad_arguments():
    for n in (0, 1.5, True):
        with pytest.raises(ValueError, match="num_envs"):
            FullCarSemiActiveVectorEnv(n)
    with pytest.raises(ValueError, match="render_mode = 'rgb_array': the vector env does not render"):
        FullCarSemiActiveVectorEnv(2, render_mode="rgb_array")
    with pytest.raises(ValueError, match="max_episode_steps = 0"):
        FullCarSemiActiveVectorEnv(2, max_episode_steps=0)
    with pytest.raises(ValueError, match="FullCarSemiActive: road_classes"):
        FullCarSemiActiveVectorEnv(2, road_classes="Z")
    with pytest.raises(RuntimeError, match="reset"):
        FullCarSemiActiveVectorEnv(1, damper="linear").step(np.zeros((1, 4)))
