"""The semi-active gym environment: API conformance, determinism, reward, physics, errors."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from env_helpers import BAD_SEEDS, assert_renders_offscreen, gl_works, rollout
from gymnasium.utils.env_checker import check_env

import qcar.envs
from qcar.envs import RoadEvent, event_road, iso8608_road
from qcar.envs.metrics import weighted_rms
from qcar.envs.semi_active import SENSORS, QuarterCarSemiActiveEnv

SHORT = {"episode_duration": 2.0}


def test_registered_and_made_with_a_time_limit():
    env = gym.make("qcar/QuarterCarSemiActive-v1")
    assert env.spec.max_episode_steps == 1000  # 10 s at 100 Hz
    unwrapped = env.unwrapped
    assert unwrapped.episode_steps == 1000 and unwrapped.steps_per_action == 10
    assert env.action_space == gym.spaces.Box(0.0, 1.0, (1,), np.float32)
    assert unwrapped.observation_names == ("body_acceleration", "wheel_acceleration", "stroke", "stroke_velocity")
    env.close()


def test_gymnasium_env_checker_passes():
    # the render check builds an rgb_array env, which needs an offscreen GL context: it runs
    # wherever one exists (tests/test_env.py::test_rgb_array_rendering checks the image)
    env = gym.make("qcar/QuarterCarSemiActive-v1", **SHORT)
    check_env(env.unwrapped, skip_render_check=not gl_works("QuarterCar"))
    env.close()


def test_rgb_array_rendering():
    assert_renders_offscreen("QuarterCar", (
        "import numpy as np, gymnasium as gym, qcar.envs\n"
        "env = gym.make('qcar/QuarterCarSemiActive-v1', render_mode='rgb_array', render_size=(160, 120))\n"
        "env.reset(seed=0); env.step(np.array([0.5], np.float32))\n"))


def test_no_rendering_by_default():
    env = QuarterCarSemiActiveEnv(**SHORT)
    env.reset(seed=0)
    assert env.render_mode is None and env.render() is None


def test_same_seed_same_rollout_bit_for_bit():
    a = rollout(QuarterCarSemiActiveEnv(**SHORT, sensor_noise=0.01, events=True), seed=7, steps=120)
    b = rollout(QuarterCarSemiActiveEnv(**SHORT, sensor_noise=0.01, events=True), seed=7, steps=120)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    c = rollout(QuarterCarSemiActiveEnv(**SHORT), seed=8, steps=120)
    assert not np.array_equal(a[0], c[0])  # another seed: another road


def test_reward_is_the_sum_of_its_terms_and_the_terms_add_up_to_the_ride_metrics():
    env = QuarterCarSemiActiveEnv(road_classes="D", speed_range=25.0, episode_duration=20.0)
    _, rewards, infos = rollout(env, seed=3, steps=10_000)
    terms = np.array([[i["reward_comfort"], i["reward_road_holding"], i["reward_travel"]] for i in infos])
    # the same floating-point sum the env forms: exact
    assert np.array_equal(rewards, terms[:, 0] + terms[:, 1] + terms[:, 2])
    assert np.all(terms <= 0.0)
    summary = infos[-1]["ride_summary"]
    # the comfort term is -w a_wk^2 per sample with the online Wk filter, so its episode mean
    # is -a_w^2. The offline a_w (exact weighting in frequency) differs only by the filter's
    # warp (< 0.2 % below 20 Hz where the energy is) and the first sample: 1 % is ample.
    online_aw = np.sqrt(-terms[:, 0].mean() / env.comfort_weight)
    assert online_aw == pytest.approx(summary["a_w_m_s2"], rel=0.01)
    # road holding: the mean of ((F - F_s)/F_s)^2 is DLC^2 plus the squared mean offset (~0)
    dlc = np.sqrt(-terms[:, 1].mean() / env.road_holding_weight)
    assert dlc == pytest.approx(summary["dlc"], rel=0.02)


def test_env_physics_is_the_simulators():
    """The same road and command sequence through the env and through QuarterCar.run."""
    env = QuarterCarSemiActiveEnv(road_classes="C", speed_range=20.0, episode_duration=1.0)
    _, _, infos = rollout(env, seed=11, steps=100)
    commands = [0.0] + [i["command"] for i in infos for _ in range(env.steps_per_action)]
    h = env.car.timestep
    run = env.car.run(env.road, env.speed, len(commands) * h, command=np.array(commands), record_pressures=False)
    mine = env.history()
    for name in ("body_acceleration", "wheel_acceleration", "stroke", "damper_force", "tyre_force", "command"):
        assert np.array_equal(getattr(mine, name), getattr(run, name)), name


def test_observation_table_and_options():
    road = iso8608_road("C", 400.0, seed=2)
    env = QuarterCarSemiActiveEnv(road=road, speed_range=15.0, observe=("body_velocity", "wheel_velocity"),
                                  preview=(0.5, 2.0), **SHORT)
    assert env.observation_names[4:] == ("body_velocity", "wheel_velocity", "road_preview_0.5m", "road_preview_2m")
    assert env.observation_space.shape == (8,)
    assert env.observation_space.high[0] == SENSORS["body_acceleration"][1]
    obs, _ = env.reset(seed=0)
    for _ in range(50):
        obs, *_ = env.step(np.array([0.3], np.float32))
    assert env.observation_space.contains(obs)
    last = env.history()
    assert obs[4] == np.float32(last.body_velocity[-1]) and obs[5] == np.float32(last.wheel_velocity[-1])
    x = road.distance[0] + env.speed * last.time[-1]
    expected = road.height_at(x + np.array([0.5, 2.0])) - road.height_at(x)
    assert np.allclose(obs[6:], expected, atol=1e-6)  # float32 of metre heights


def test_sensor_noise_has_the_asked_deviation():
    env = QuarterCarSemiActiveEnv(road=event_road([], 200.0), speed_range=10.0, episode_duration=10.0,
                                  sensor_noise={"stroke": 0.001})
    obs, _ = env.reset(seed=0)
    strokes = []
    for _ in range(999):
        obs, *_ = env.step(np.array([0.0], np.float32))
        strokes.append(obs[2])
    # flat road at rest: the stroke is 0, so its spread is the noise; 1000 samples give
    # the standard deviation within ~2.2 % (1/sqrt(2n)), so 10 % is safe
    assert np.std(strokes) == pytest.approx(0.001, rel=0.1)


def test_leaving_the_model_terminates_with_the_penalty():
    road = event_road([(5.0, RoadEvent("half_sine", 0.2, 0.3))], 60.0)  # a 200 mm bump at 72 km/h
    env = QuarterCarSemiActiveEnv(road=road, speed_range=20.0, episode_duration=2.0)
    env.reset(seed=0)
    for _ in range(200):
        obs, reward, terminated, truncated, info = env.step(np.array([1.0], np.float32))
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert "bottomed out" in info["left_model"]
    assert info["reward_travel"] <= -env.leave_penalty
    assert env.observation_space.contains(obs) and "ride_summary" in info
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([1.0], np.float32))


def test_episode_summary_at_the_end():
    env = QuarterCarSemiActiveEnv(road_classes="B", speed_range=(10.0, 20.0), **SHORT)
    _, _, infos = rollout(env, seed=1, steps=1000)
    assert len(infos) == env.episode_steps and "ride_summary" not in infos[-2]
    s = infos[-1]["ride_summary"]
    run = env.history()
    assert s["a_w_m_s2"] == pytest.approx(weighted_rms(run.body_acceleration, run.dt))
    for key in ("vdv_m_s1_75", "dlc", "peak_compression_m", "peak_rebound_m", "damper_energy_J"):
        assert np.isfinite(s[key])


@pytest.mark.parametrize("bad", [np.array([np.nan], np.float32), np.array([0.2, 0.3]), np.array([1.5]), "hard",
                                 np.array([-0.1]), "0.5", np.array(["0.5"]), True, np.array([True]), 0.5 + 0j,
                                 np.array([0.5 + 0j]), object(), [0.5, "x"], np.array([None], dtype=object),
                                 np.array([[0.2, 0.3], [0.4, 0.5]]), [[0.5], [0.5, 0.6]], None])
def test_invalid_actions_are_refused(bad):
    """Out of range, NaN, the wrong shape, or not a real number (a string that reads as one,
    a bool, a complex number, an object, None, ragged lists): refused, never cast, with a
    one-line ValueError naming the action (not a TypeError from inside numpy)."""
    env = QuarterCarSemiActiveEnv(damper="linear", episode_duration=0.1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action") as caught:
        env.step(bad)
    assert "\n" not in str(caught.value)


def test_a_missing_action_says_so():
    env = QuarterCarSemiActiveEnv(damper="linear", episode_duration=0.1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action = None: missing") as caught:
        env.step(None)
    assert "nan" not in str(caught.value)
    with pytest.raises(ValueError, match=r"action = array\(\[None\], dtype=object\).*not None \(missing\)"):
        env.step(np.array([None], dtype=object))


@pytest.mark.parametrize(("seed", "match"), BAD_SEEDS)
def test_bad_seeds_name_the_seed(seed, match):
    env = QuarterCarSemiActiveEnv(damper="linear", episode_duration=0.1)
    with pytest.raises(ValueError, match=match):
        env.reset(seed=seed)
    obs, _ = env.reset(seed=np.int64(3))  # a numpy integer is its value
    assert np.array_equal(obs, env.reset(seed=3)[0])


def test_human_rendering_is_refused_naming_the_modes_not_pygame():
    """gym.make(render_mode="human") used to wrap gymnasium's pygame window and fail at reset
    with "pygame is not installed": the env has no window, only rgb_array (and None)."""
    with pytest.raises(ValueError, match=r"render_mode = 'human'.*valid: None, 'rgb_array'") as caught:
        gym.make("qcar/QuarterCarSemiActive-v1", render_mode="human")
    assert "pygame" not in str(caught.value)
    with pytest.raises(ValueError, match="render_mode = 'ansi'"):
        gym.make("qcar/QuarterCarSemiActive-v1", render_mode="ansi")
    # rgb_array_list still is gymnasium's RenderCollection over the rgb_array env
    env = gym.make("qcar/QuarterCarSemiActive-v1", render_mode="rgb_array_list", damper="linear")
    assert env.unwrapped.render_mode == "rgb_array" and env.render_mode == "rgb_array_list"
    env.close()


def test_mujoco_warnings_write_no_log_file_into_the_working_folder(tmp_path):
    """MuJoCo's default handler appended each warning to MUJOCO_LOG.TXT in the current folder;
    after ``import qcar.envs`` the warning is on stderr only (not hidden), no file."""
    code = ("import numpy as np, mujoco\n"
            "from qcar.envs import build_model, vehicle_preset\n"
            "m = build_model(vehicle_preset()); d = mujoco.MjData(m)\n"
            "d.qvel[:] = np.nan\n"
            "mujoco.mj_step(m, d)  # MuJoCo warns: NaN in QVEL, the simulation is unstable\n"
            "assert d.warning[mujoco.mjtWarning.mjWARN_BADQVEL].number == 1\n"
            "print('ok')\n")
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "ok" in done.stdout, done.stderr[-2000:]
    assert "QVEL" in done.stderr  # the warning is still told
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert list(tmp_path.iterdir()) == []


def test_v1_drives_the_cdc_damper_and_v0_the_paper_s():
    import warnings

    assert gym.make("qcar/QuarterCarSemiActive-v1").unwrapped.car.damper.params.name == "cdc_passenger_car"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # gymnasium: "v0 is out of date"
        assert gym.make("qcar/QuarterCarSemiActive-v0").unwrapped.car.damper.params.name == "passenger_car"
    with pytest.raises(ValueError, match="unknown damper preset 'nope'"):
        QuarterCarSemiActiveEnv(damper_params="nope")


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"road_classes": "Z"}, "road_classes"),
    ({"speed_range": (20.0, 10.0)}, "low > high"),
    ({"speed_range": -3.0}, "speed_range"),
    ({"physics_rate": 1000.0, "control_rate": 300.0}, "integer multiple"),
    ({"physics_rate": 100.0, "control_rate": 100.0}, ">= 200 Hz"),
    ({"observe": ("body_jerk",)}, "optional sensor"),
    ({"sensor_noise": {"speedometer": 0.1}}, "sensor_noise"),
    ({"comfort_weight": float("nan")}, "comfort_weight"),
    ({"travel_margin": 1.2}, "travel_margin"),
    ({"events": ("meteor",)}, "events"),
    ({"render_mode": "human"}, "render_mode"),
    ({"preview": (50.0,)}, "preview"),
])
def test_bad_keywords_name_the_keyword(kwargs, match):
    with pytest.raises(ValueError, match=match):
        QuarterCarSemiActiveEnv(**kwargs)


def test_a_fixed_road_too_short_is_refused_at_reset():
    env = QuarterCarSemiActiveEnv(road=event_road([], 10.0), speed_range=20.0, **SHORT)
    with pytest.raises(ValueError, match="covers"):
        env.reset(seed=0)


def test_vector_envs_give_the_single_envs_rollouts():
    seeds = [5, 6]
    actions = np.random.default_rng(0).uniform(0, 1, (30, 2, 1)).astype(np.float32)
    singles = []
    for k, seed in enumerate(seeds):
        env = QuarterCarSemiActiveEnv(**SHORT)
        obs, _ = env.reset(seed=seed)
        trace = [obs]
        for a in actions[:, k]:
            trace.append(env.step(a)[0])
        singles.append(np.array(trace))
    for vector in (gym.vector.SyncVectorEnv, gym.vector.AsyncVectorEnv):
        venv = vector([lambda: gym.make("qcar/QuarterCarSemiActive-v1", **SHORT) for _ in seeds])
        obs, _ = venv.reset(seed=seeds)
        trace = [obs]
        for a in actions:
            trace.append(venv.step(a)[0])
        venv.close()
        trace = np.array(trace)
        for k in range(len(seeds)):
            assert np.array_equal(trace[:, k], singles[k]), vector.__name__


def test_common_wrappers():
    env = gym.make("qcar/QuarterCarSemiActive-v1", **SHORT)
    env = gym.wrappers.RecordEpisodeStatistics(gym.wrappers.NormalizeObservation(gym.wrappers.ClipAction(env)))
    env.reset(seed=0)
    while True:
        _, _, terminated, truncated, info = env.step(np.array([2.0], np.float32))  # clipped to 1 by ClipAction
        if terminated or truncated:
            break
    assert info["episode"]["l"] == 200  # 2 s at 100 Hz
    env.close()


def test_events_are_placed_on_the_road():
    env = QuarterCarSemiActiveEnv(events=("cleat",), **SHORT)
    _, info = env.reset(seed=4)
    assert "cleat" in info["road"]


def test_a_longer_episode_through_gym_make_passes_its_limit():
    """gym.make wraps TimeLimit(1000) (10 s at 100 Hz); another length passes its own
    max_episode_steps (docstring), and the episode ends there with its ride summary."""
    env = gym.make("qcar/QuarterCarSemiActive-v1", episode_duration=12.0, max_episode_steps=1200, damper="linear")
    env.reset(seed=0)
    for step in range(1, 1201):
        _, _, terminated, truncated, info = env.step(np.array([0.5], np.float32))
        if terminated or truncated:
            break
    assert step == 1200 and truncated and "ride_summary" in info


def test_keyword_shapes_and_preview_coverage():
    env = QuarterCarSemiActiveEnv(observe=None, preview=2.0, **SHORT)
    assert env.observation_names[-1] == "road_preview_2m"
    with pytest.raises(ValueError, match="road_classes"):
        QuarterCarSemiActiveEnv(road_classes=None)
    with pytest.raises(ValueError, match="preview"):
        QuarterCarSemiActiveEnv(preview="far")
    # a fixed road that covers the episode but not the look-ahead: refused at reset
    env = QuarterCarSemiActiveEnv(road=event_road([], 42.0), speed_range=20.0, episode_duration=2.0, preview=(5.0,))
    with pytest.raises(ValueError, match="preview 5 m ahead"):
        env.reset(seed=0)


def test_a_shorter_time_limit_cuts_the_episode_and_the_summary_is_still_there():
    # gymnasium hides make's max_episode_steps from the env: its TimeLimit truncates, and the
    # summary of the steps taken is the unwrapped env's (as the docstring says)
    env = gym.make("qcar/QuarterCarSemiActive-v1", max_episode_steps=30, damper="linear")
    env.reset(seed=1)
    for step in range(1, 31):
        *_, truncated, info = env.step(np.array([0.5], dtype=np.float32))
    assert truncated and "ride_summary" not in info
    summary = env.unwrapped.episode_summary()
    assert summary["a_w_m_s2"] > 0.0
