"""Native vector environment: many semi-active quarter cars stepped in one call.

``QuarterCarSemiActiveVectorEnv(num_envs, **env_kwargs)`` is the batched counterpart of
:class:`qcar.envs.semi_active.QuarterCarSemiActiveEnv` (same keywords, spaces, reward and
episodes): all cars run on one :class:`qcar.envs.batch.CarBatch`, so a step is a few compiled
calls for every car instead of a Python loop per car. Autoreset is gymnasium's next-step
mode: the step after an episode ends resets that car (its action ignored, reward 0,
``terminated`` and ``truncated`` False, the reset's observation and info). With the same
seeds and actions it returns what ``gymnasium.vector.SyncVectorEnv`` over the single env
returns, bit for bit (``tests/test_vector.py``).

Seeding: ``reset(seed=s)`` seeds car ``i`` with ``s + i`` (as gymnasium's vector envs do);
a list gives one seed per car.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector.utils import batch_space
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv

from .batch import BatchDrive, CarBatch, copies
from .metrics import ride_summary
from .semi_active import QuarterCarSemiActiveEnv, _rewards, brief, check_seed, real_array

__all__ = ["QuarterCarSemiActiveVectorEnv"]


class _SemiActiveVectorEnv(VectorEnv):
    """What the quarter car's and the full car's vector envs share, in one place.

    The checks of ``num_envs``, ``max_episode_steps`` and ``render_mode``, the batched spaces
    of the single env, the per-car seeds of a reset, and the common info entries of a step
    with their masks. Each vector env runs its cars and autoresets them its own way, and names
    itself in its messages with ``_WHO``.
    """

    _WHO = "SemiActiveVectorEnv"

    def _check_count(self, name: str, value: Any, *, show: Callable[[Any], str]) -> None:
        """A count keyword (``num_envs``, ``max_episode_steps``): an integer >= 1; ``show``
        writes a bad one in the message."""
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{self._WHO}: {name} = {show(value)} must be an integer >= 1")

    def _check_num_envs_and_render_mode(self, num_envs: Any, env_kwargs: dict, *, single: str,
                                        show: Callable[[Any], str]) -> None:
        """``num_envs`` (an integer >= 1) and no ``render_mode`` among the cars' keywords (the
        message points to the single env ``single``, which renders)."""
        self._check_count("num_envs", num_envs, show=show)
        if env_kwargs.get("render_mode") is not None:
            raise ValueError(f"{self._WHO}: render_mode = {brief(env_kwargs['render_mode'])}: the vector env does "
                             f"not render (valid: None); render one car with {single}(render_mode='rgb_array')")

    def _set_spaces(self, single: gym.Env) -> None:
        """The spaces and observation names of ``num_envs`` cars like ``single``; no rendering."""
        self.single_observation_space = single.observation_space
        self.single_action_space = single.action_space
        self.observation_space = batch_space(single.observation_space, self.num_envs)
        self.action_space = batch_space(single.action_space, self.num_envs)
        self.observation_names = single.observation_names
        self.render_mode = None

    def _seeds(self, seed: Any) -> list[int | None]:
        """Each car's reset seed: ``seed + i`` for car ``i``, one per car from a sequence (None
        keeps that car's generator), or None for all."""
        who = f"{self._WHO}.reset"
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (list, tuple, np.ndarray)):
            if len(seed) != self.num_envs:
                raise ValueError(f"{who}: seed = {brief(seed)}: a sequence of seeds needs one per car, "
                                 f"{self.num_envs} (got {len(seed)})")
            seeds: list[int | None] = []
            for i, s in enumerate(seed):
                if s is not None and (isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, np.integer))
                                      or s < 0):
                    raise ValueError(f"{who}: seed = {brief(seed)}: car {i}'s seed {brief(s)} must be None or an "
                                     "integer >= 0")
                seeds.append(None if s is None else int(s))
            return seeds
        if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
            raise ValueError(f"{who}: seed = {brief(seed)} must be None, an integer >= 0 (car i gets seed + i) or a "
                             f"sequence of {self.num_envs} such seeds, one per car; not {type(seed).__name__}")
        first = check_seed(seed, who)
        return [first + i for i in range(self.num_envs)]

    @staticmethod
    def _step_info(stepping: np.ndarray, comfort: np.ndarray, holding: np.ndarray, travel: np.ndarray,
                   command: np.ndarray, time: np.ndarray) -> dict:
        """A step's common info entries as arrays, each with its mask ``stepping`` (the cars
        that stepped; the values of the autoresetting ones are 0)."""
        return {"reward_comfort": comfort, "_reward_comfort": stepping.copy(),
                "reward_road_holding": holding, "_reward_road_holding": stepping.copy(),
                "reward_travel": travel, "_reward_travel": stepping.copy(),
                "command": command, "_command": stepping.copy(), "time_s": time, "_time_s": stepping.copy()}


class QuarterCarSemiActiveVectorEnv(_SemiActiveVectorEnv):
    """``num_envs`` semi-active quarter cars in one batch (see the module docstring).

    Parameters
    ----------
    num_envs : int
        Number of cars, >= 1.
    threads : int, optional
        Threads of the batch (default: all cores).
    max_episode_steps : int, optional
        Truncate episodes after this many steps (as gymnasium's TimeLimit; ``make_vec``
        passes the registered 1000); the episode's own length applies when shorter.
    **env_kwargs
        Keywords of :class:`qcar.envs.semi_active.QuarterCarSemiActiveEnv` (``render_mode`` must
        be None: render a single env instead).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}
    _WHO = "QuarterCarSemiActiveVectorEnv"

    def __init__(self, num_envs: int, *, threads: int | None = None, max_episode_steps: int | None = None,
                 **env_kwargs: Any) -> None:
        self._check_num_envs_and_render_mode(num_envs, env_kwargs, single="QuarterCarSemiActiveEnv", show=repr)
        self.template = template = QuarterCarSemiActiveEnv(**env_kwargs)  # checks every keyword
        self.num_envs = int(num_envs)
        self._set_spaces(template)
        self.batch = CarBatch(copies(template.car, self.num_envs), threads=threads)
        self._k = template.steps_per_action
        # gymnasium.make_vec passes the registered limit: it acts as a TimeLimit would
        if max_episode_steps is not None:
            self._check_count("max_episode_steps", max_episode_steps, show=repr)
        self._limit = min(template.episode_steps, max_episode_steps or template.episode_steps)
        self._h = template._h
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._drive: BatchDrive | None = None
        self._filters = np.zeros((self.num_envs, *template._filter._state.shape))
        self._count = np.zeros(self.num_envs, dtype=np.int64)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._sensor_index = np.array(template._sensor_index)
        self._terms = np.zeros((self.num_envs, 3))

    # ---- episodes -------------------------------------------------------------------

    def _seed(self, seed: Any) -> None:
        seeds = self._seeds(seed)
        for i, s in enumerate(seeds):
            if s is not None or self._rngs[i] is None:  # as gymnasium.Env.reset: keep the generator without a seed
                self._rngs[i], _ = seeding.np_random(s)

    def reset(self, *, seed: Any = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        self._seed(seed)
        t = self.template
        episodes = [t._draw_road(rng) for rng in self._rngs]
        roads = [road for road, _ in episodes]
        speeds = [speed for _, speed in episodes]
        physics_steps = t.episode_steps * self._k + 1
        self._drive = None  # the last episode's log goes before the next one is allocated
        self._drive = BatchDrive(self.batch, roads, speeds, physics_steps * self._h, commands=0.0, record=True,
                                 on_error="mark")
        self._filters[:] = 0.0
        self._count[:] = 0
        self._autoreset[:] = False
        self._drive.hold(0.0, 1)
        everyone = np.ones(self.num_envs, dtype=bool)
        return self._observe(), self._reset_info(everyone)

    def _reset_info(self, mask: np.ndarray) -> dict:
        info: dict = {}
        drive = self._drive
        for c in np.flatnonzero(mask):
            info = self._add_info(info, {"road": drive.roads[c].name, "speed_m_s": float(drive.speeds[c])}, int(c))
        return info

    def _restart(self, cars: np.ndarray) -> None:
        t = self.template
        for c in cars:
            road, speed = t._draw_road(self._rngs[c])
            self._drive.restart(int(c), road, speed, command=0.0)
            self._filters[c] = 0.0
            self._count[c] = 0
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[cars] = True
        self._drive.hold(0.0, 1, cars=mask)

    def _observe(self) -> np.ndarray:
        t, drive = self.template, self._drive
        obs = drive.last[:, self._sensor_index]
        if t.preview:
            ahead = np.array(t.preview)
            extra = np.empty((self.num_envs, ahead.size))
            for c in range(self.num_envs):
                road = drive.roads[c]
                x = drive.starts[c] + drive.speeds[c] * (drive.steps[c] - 1) * self._h
                extra[c] = road.height_at(x + ahead) - float(road.height_at(x))
            obs = np.concatenate([obs, extra], axis=1)
        if t._noise is not None:
            for c in range(self.num_envs):
                obs[c] = obs[c] + t._noise * self._rngs[c].standard_normal(obs.shape[1])
        np.clip(obs, -t._high64, t._high64, out=obs)
        return obs.astype(np.float32)

    # ---- stepping -------------------------------------------------------------------

    def _check_actions(self, actions: Any) -> np.ndarray:
        a = real_array(actions, "QuarterCarSemiActiveVectorEnv: actions")
        if a.shape not in ((self.num_envs, 1), (self.num_envs,)):
            raise ValueError(f"QuarterCarSemiActiveVectorEnv: actions of shape {a.shape} must have shape "
                             f"({self.num_envs}, 1) (one valve command per car)")
        u = a.reshape(self.num_envs)
        bad = ~((u >= 0.0) & (u <= 1.0))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"QuarterCarSemiActiveVectorEnv: action of env {i} = {u[i]!r} must be a valve command "
                             "in [0, 1]")
        return u

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        if self._drive is None:
            raise RuntimeError("QuarterCarSemiActiveVectorEnv: call reset() before step()")
        u = self._check_actions(actions)
        t, drive = self.template, self._drive
        resetting = self._autoreset.copy()
        stepping = ~resetting
        before = drive.steps.copy()
        alive_before = drive.alive.copy()
        if resetting.any():
            self._restart(np.flatnonzero(resetting))
        if stepping.any():
            drive.hold(u, self._k, cars=stepping)
        taken = np.where(stepping, drive.steps - before, 0)
        self._terms[:] = 0.0
        _rewards(drive._log, drive.steps, taken, stepping, t._filter.sos, self._filters, t._travel_geometry,
                 self._terms)
        left = stepping & alive_before & ~drive.alive
        r_comfort = -t.comfort_weight * self._terms[:, 0]
        r_holding = -t.road_holding_weight * self._terms[:, 1]
        r_travel = -t.travel_weight * self._terms[:, 2] - np.where(left, t.leave_penalty, 0.0)
        rewards = np.where(stepping, r_comfort + r_holding + r_travel, 0.0)
        self._count[stepping] += 1
        terminated = left
        truncated = stepping & ~left & (self._count >= self._limit)
        info = self._step_info(stepping, np.where(stepping, r_comfort, 0.0), np.where(stepping, r_holding, 0.0),
                               np.where(stepping, r_travel, 0.0), np.where(stepping, u, 0.0),
                               np.where(stepping, drive.steps * self._h, 0.0))
        if resetting.any():
            info.update(self._reset_info(resetting))
        ended = terminated | truncated
        # the rare per-car entries go through gymnasium's own merge (dicts of arrays + masks)
        for c in np.flatnonzero(ended):
            extra = {}
            if left[c]:
                extra["left_model"] = drive.errors.get(int(c), "")
            run = drive.result(int(c))
            extra["ride_summary"] = ride_summary(run, t.vehicle) if run.time.size >= 2 else {}
            info = self._add_info(info, extra, int(c))
        self._autoreset = ended
        return self._observe(), rewards, terminated, truncated, info

    def history(self, env: int):
        """Physics-rate time histories of car ``env``'s current (or last) episode."""
        if self._drive is None:
            raise RuntimeError("QuarterCarSemiActiveVectorEnv: no episode yet (call reset())")
        return self._drive.result(env)

    def close_extras(self, **kwargs: Any) -> None:
        self._drive = None

