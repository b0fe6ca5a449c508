"""Helpers that the env tests share: the quarter car's (test_env.py, test_vector.py) and the
full car's (test_full_car_env.py)."""

import functools
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

BAD_SEEDS = [
    (1.5, "seed = 1.5 must be None or an integer >= 0, not float"),
    (-1, "seed = -1 must be an integer >= 0"),
    (True, "seed = True .* not bool"),
    ("3", "seed = '3' .* not str"),
]
"""Bad reset seeds of a single env, with the message each must raise."""


def rollout(env, seed, steps, actions_seed=0):
    """Observations, rewards and infos of ``steps`` random actions after reset(seed)."""
    rng = np.random.default_rng(actions_seed)
    width = env.action_space.shape[0]  # valve commands per action
    obs, _ = env.reset(seed=seed)
    out, rewards, infos = [obs], [], []
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(0, 1, width).astype(np.float32))
        out.append(obs)
        rewards.append(reward)
        infos.append(info)
        if terminated or truncated:
            break
    return np.array(out), np.array(rewards), infos


def _gl_environment() -> dict:
    return {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}


@functools.lru_cache(maxsize=None)
def gl_works(car: str) -> bool:
    """Whether offscreen OpenGL works on this machine: a fresh interpreter renders the model
    of ``qcar.envs.<car>()`` (``"QuarterCar"``, ``"FullCar"``)."""
    code = (f"import mujoco; from qcar.envs import {car}; c = {car}(); r = mujoco.Renderer(c.model, 64, 64); "
            "r.update_scene(c.data); r.render()")
    return subprocess.run([sys.executable, "-c", code], env=_gl_environment(), capture_output=True,
                          timeout=120).returncode == 0


def assert_renders_offscreen(car, setup):
    """In a fresh interpreter with offscreen OpenGL, ``setup`` builds an ``env`` rendering
    160 x 120 px and steps it: its image must be a scene, not a blank frame (skipped where
    offscreen OpenGL does not work for ``car``, see :func:`gl_works`)."""
    if not gl_works(car):
        pytest.skip("no offscreen OpenGL (EGL/OSMesa) on this machine")
    code = setup + ("img = env.render(); assert img.shape == (120, 160, 3) and img.dtype == np.uint8, img.shape\n"
                    "assert img.std() > 1.0  # a scene, not a blank frame\n"
                    "env.close(); print('ok')\n")
    done = subprocess.run([sys.executable, "-c", code], env=_gl_environment(), capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0 and "ok" in done.stdout, done.stderr[-2000:]


def sync_and_native(single, vector, n, steps, seed, width):
    """The same seeds and actions (``width`` valve commands each) through SyncVectorEnv over
    ``n`` envs ``single()`` and through the vector env ``vector(n)``: each one's trace, the
    reset's ``(obs, None, None, None, info)`` and then every step's return."""
    actions = np.random.default_rng(1).uniform(0.0, 1.0, (steps, n, width)).astype(np.float32)
    out = []
    for venv in (gym.vector.SyncVectorEnv([single] * n), vector(n)):
        obs, info = venv.reset(seed=seed)
        trace = [(obs, None, None, None, info)]
        for a in actions:
            trace.append(venv.step(a))
        venv.close()
        out.append(trace)
    return out


def assert_same_steps(sync, native):
    """Two traces of :func:`sync_and_native`: the observations at every step, and the rewards,
    ``terminated`` and ``truncated`` of every step after the reset, equal bit for bit."""
    for k, (a, b) in enumerate(zip(sync, native)):
        assert np.array_equal(a[0], b[0]), k  # observations
        if k:
            for i in (1, 2, 3):  # rewards, terminated, truncated
                assert np.array_equal(a[i], b[i]), (k, i)
