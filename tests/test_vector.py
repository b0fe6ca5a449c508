"""The native vector env: gymnasium's vector semantics, and the single env's rollouts bit for bit."""

import gymnasium as gym
import numpy as np
import pytest
from env_helpers import assert_same_steps, sync_and_native

import qcar.envs  # noqa: F401  (registers the env)
from qcar.envs import RoadEvent, event_road
from qcar.envs.vector import QuarterCarSemiActiveVectorEnv

KW = {"episode_duration": 0.3, "events": True, "sensor_noise": 0.01, "preview": (1.0,),
      "observe": ("body_velocity",)}


def _both(n, steps, seed, **kwargs):
    """The same seeds and actions through SyncVectorEnv (single envs) and the native vector env."""
    return sync_and_native(lambda: gym.make("qcar/QuarterCarSemiActive-v1", **kwargs),
                           lambda n: QuarterCarSemiActiveVectorEnv(n, **kwargs), n, steps, seed, width=1)


def test_rollouts_equal_sync_vector_env_over_autoresets():
    """30-step episodes, 80 steps: every car ends and autoresets twice (next-step mode)."""
    sync, native = _both(3, 80, seed=11, **KW)
    assert_same_steps(sync, native)
    for k, (a, b) in enumerate(zip(sync[1:], native[1:]), 1):
        for key in ("reward_comfort", "reward_road_holding", "reward_travel"):
            assert np.array_equal(a[4].get(key, np.zeros(3)), b[4].get(key, np.zeros(3))), (k, key)
    ended = np.array([step[2] | step[3] for step in native[1:]])
    assert np.all(ended.sum(axis=0) >= 2)  # every car ended (and was autoreset) at least twice
    k = next(k for k, step in enumerate(native) if k and (step[2][0] or step[3][0]))
    assert native[k][4]["ride_summary"]["a_w_m_s2"][0] == sync[k][4]["ride_summary"]["a_w_m_s2"][0]
    assert native[0][4]["road"].tolist() == sync[0][4]["road"].tolist()  # the same drawn roads


def test_terminations_equal_sync_vector_env():
    road = event_road([(2.0, RoadEvent("half_sine", 0.2, 0.3))], 80.0)  # bottoms every car out at 72 km/h
    sync, native = _both(2, 60, seed=0, road=road, speed_range=20.0, episode_duration=1.0)
    terminated = np.array([step[2] for step in native[1:]])
    assert terminated.any()
    for a, b in zip(sync[1:], native[1:]):
        for i in (0, 1, 2, 3):
            assert np.array_equal(a[i], b[i])


def test_spaces_and_make_vec():
    venv = gym.make_vec("qcar/QuarterCarSemiActive-v1", num_envs=4, vectorization_mode="vector_entry_point",
                        episode_duration=0.5)
    assert isinstance(venv.unwrapped, QuarterCarSemiActiveVectorEnv)
    assert venv.observation_space.shape == (4, 4) and venv.action_space.shape == (4, 1)
    obs, _ = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    obs, reward, terminated, truncated, _ = venv.step(venv.action_space.sample())
    assert venv.observation_space.contains(obs) and reward.shape == (4,) and reward.dtype == np.float64
    venv.close()


def test_vector_wrappers():
    venv = QuarterCarSemiActiveVectorEnv(2, episode_duration=0.2)
    venv = gym.wrappers.vector.RecordEpisodeStatistics(gym.wrappers.vector.NormalizeObservation(venv))
    venv.reset(seed=0)
    for _ in range(21):
        _, _, _, truncated, info = venv.step(np.full((2, 1), 0.5, np.float32))
        if truncated.any():
            break
    assert info["episode"]["l"].tolist() == [20, 20]


@pytest.mark.parametrize(("actions", "match"), [
    (np.zeros((3, 1)), "shape"),
    (np.array([[0.5], [np.nan]]), "env 1"),
    (np.array([[0.5], [1.5]]), "env 1"),
    (np.array([["0.5"], ["0.5"]]), "not text"),
    (np.array([[True], [False]]), "not bools"),
    (np.array([[0.5j], [0.5]]), "not complex"),
    (np.array([[None], [None]], dtype=object), r"not None \(missing\)"),
    (None, "actions = None: missing"),
])
def test_bad_actions(actions, match):
    venv = QuarterCarSemiActiveVectorEnv(2, damper="linear", episode_duration=0.2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=match) as caught:
        venv.step(actions)
    assert "\n" not in str(caught.value)  # one line, even for a 2-D array


@pytest.mark.parametrize(("seed", "match"), [
    (1.5, r"seed = 1.5 must be None, an integer >= 0 .*not float"),  # was "'float' object is not iterable"
    (-1, "seed = -1 must be an integer >= 0"),
    (True, "seed = True .*not bool"),
    ("3", "seed = '3' .*not str"),
    ([1], r"one per car, 2 \(got 1\)"),
    ([1, 2, 3], r"one per car, 2 \(got 3\)"),
    ([1, 1.5], "car 1's seed 1.5 must be None or an integer >= 0"),
    ([1, -1], "car 1's seed -1 must be"),
    ([[1, 2]], r"one per car, 2 \(got 1\)"),
    ([[1], [2, 3]], r"car 0's seed \[1\] must be None or an integer"),
    (np.array([[1], [2]]), r"car 0's seed array\(\[1\]\) must be"),
])
def test_bad_seeds_name_the_seed(seed, match):
    venv = QuarterCarSemiActiveVectorEnv(2, damper="linear", episode_duration=0.2)
    with pytest.raises(ValueError, match=match):
        venv.reset(seed=seed)
    # numpy integers, in a sequence or alone, are their values; None keeps a car's generator
    first, _ = venv.reset(seed=np.array([4, 5]))
    assert np.array_equal(first, venv.reset(seed=[4, 5])[0])
    assert np.array_equal(first, venv.reset(seed=np.int64(4))[0])
    venv.reset(seed=[None, 5])


@pytest.mark.parametrize("mode", ["human", "rgb_array"])
def test_render_mode_is_refused_naming_what_exists(mode):
    with pytest.raises(ValueError, match=f"render_mode = '{mode}': the vector env does not render") as caught:
        QuarterCarSemiActiveVectorEnv(2, damper="linear", render_mode=mode)
    assert "pygame" not in str(caught.value) and "rgb_array" in str(caught.value)
    with pytest.raises(ValueError, match="render_mode"):
        gym.make_vec("qcar/QuarterCarSemiActive-v1", num_envs=2, vectorization_mode="vector_entry_point",
                     render_mode=mode)


def test_bad_keywords():
    with pytest.raises(ValueError, match="num_envs"):
        QuarterCarSemiActiveVectorEnv(0)
    with pytest.raises(ValueError, match="road_classes"):
        QuarterCarSemiActiveVectorEnv(2, road_classes="Z")
