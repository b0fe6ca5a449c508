"""Gymnasium environment for semi-active suspension control of the full car.

:class:`FullCarSemiActiveEnv` is the full-car counterpart of
:class:`qcar.envs.semi_active.QuarterCarSemiActiveEnv`: the 7-DOF car of
:mod:`qcar.envs.full_car_simulator` with a semi-active damper at each corner, driven over a
two-track road, rewarded at the driver's seat. The contract follows the quarter car's env
(same keywords where they mean the same, same reward structure, same handling of bad input);
what differs is listed here.

Action
------
``Box(0, 1, (4,), float32)``: one valve command per corner, in the order of
:data:`qcar.envs.full_car.CORNERS` (``fl, fr, rl, rr``), held over one control period; 0 is
the damper's hardest setting, 1 its softest (the default CDC damper's control valve acts in
rebound and compression alike). Each valve follows its command with its first-order lag, and
every damper stays passive. A NaN, a value outside [0, 1], a shape other than ``(4,)`` or a
non-numeric action (a string, a bool, a complex number, None) raises ``ValueError`` naming
the action (and the corner for a value out of range).

Observation
-----------
``Box(low, high, (n,), float32)``, each value clipped to its sensor's range (a saturating
sensor), so it always lies in the declared space. The body's IMU and the four dampers'
stroke sensors by default; more through ``observe`` (names of :data:`FULL_CAR_SENSORS`). The
observation lists its sensors in the order of the table, whatever the order of ``observe``;
a per-corner sensor gives four entries, ``<name>_fl`` ... ``<name>_rr``
(:attr:`FullCarSemiActiveEnv.observation_names`).

=====================  =========  ======  ======================================================
name                   unit       range   meaning
=====================  =========  ======  ======================================================
heave_acceleration     m/s^2      +-50    IMU: vertical acceleration at the CG (without g)
pitch_rate             rad/s      +-5     IMU gyro (nose down positive)
roll_rate              rad/s      +-5     IMU gyro (left side up positive)
heave_velocity         m/s        +-5     optional (``observe``): a real car estimates it
pitch_angle            rad        +-0.3   optional (``observe``): estimated as well
roll_angle             rad        +-0.3   optional (``observe``)
stroke                 m          +-0.15  per corner: damper position from mid-stroke, extension +
stroke_velocity        m/s        +-5     per corner: its rate
wheel_acceleration     m/s^2      +-500   optional (``observe``), per corner: hub accelerometer
=====================  =========  ======  ======================================================

The body signals are the rigid body's heave, pitch and roll (``FullCar.body_from_corners`` over the four
corners' body signals, exact for a rigid body). As in the quarter car's env the measurements
are the last physics sample of the control period (one physics step of sensor delay), and
optional Gaussian ``sensor_noise`` is drawn from the env's generator.

Reward
------
``reward = reward_comfort + reward_road_holding + reward_travel`` (each <= 0, each in
``info``), means over the control period's physics samples:

* comfort: ``-w_c mean(a_wk^2)`` with ``a_wk`` the ISO 2631-1 Wk-weighted vertical
  acceleration of the seat floor at the driver's seat mount (``car.seat_position``; the
  floor's ``z'' - x theta'' + y phi''``, :func:`qcar.envs.seat.seat_accelerations`), filtered
  online sample by sample with the biquads of :class:`qcar.envs.metrics.WeightingFilter`: the
  episode's mean comfort reward is ``-w_c`` times the square of the seat floor's a_w
  (``ride_summary["seat_floor_a_w_m_s2"]``, up to the digital filter's frequency warp);
* road holding: ``-w_r mean(((F_t - F_static) / F_static)^2)``, the mean over the physics
  samples and the four tyres; its episode mean is about ``-w_r`` times the mean of the four
  corners' DLC^2;
* travel: ``-w_t mean(e^2)`` over the samples and the four dampers, ``e`` the stroke past
  ``travel_margin`` of the travel to either bump stop as a fraction of the rest of that
  travel (``e = 1`` at the stop); a corner that leaves the model (a tyre through the road, a
  damper beyond its travel) stops the car and ends the episode (terminated) with
  ``-leave_penalty`` added to this term.

Episodes
--------
Each ``reset(seed=...)`` draws an ISO 8608 class from ``road_classes`` and a speed from
``speed_range``, and synthesises a two-track road (:func:`qcar.envs.two_track.iso8608_two_track`,
the front track apart, isotropic coherence) from a seed drawn from the env's generator; with
``events``, one event of a random kind at a random place that the front wheels reach in 20 %
to 70 % of the episode, under the left wheels, the right wheels or both (a speed hump always
lies across the lane). A fixed ``road`` (a :class:`qcar.envs.two_track.TwoTrackRoad`) replaces
the draw. All randomness comes from the env's generator: the same seed gives the same episode
bit for bit. An episode lasts ``episode_duration`` (default 10 s, 1000 control steps); at its
end ``info["ride_summary"]`` holds :func:`qcar.envs.full_car_simulator.full_car_ride_summary`
of the episode (seat a_w, VDV, a_v, pitch and roll, each corner's DLC, working space, damper
power, ...). Through ``gymnasium.make`` the registered ``max_episode_steps`` (1000) is a
TimeLimit around the env: for another length or control rate pass ``max_episode_steps`` to
``gymnasium.make`` too (``episode_duration=15.0, max_episode_steps=1500``). A TimeLimit
shorter than the episode cuts it without the summary (the env does not see its wrappers);
``env.unwrapped.episode_summary()`` gives it.

Rates: ``control_rate`` (default 100 Hz) and ``physics_rate`` (default 1 kHz, an integer
multiple of the control rate; it sets the MuJoCo timestep).

Vector env
----------
:class:`FullCarSemiActiveVectorEnv` steps ``num_envs`` full cars, each a
:class:`FullCarSemiActiveEnv`, one after the other in one process (gymnasium's next-step
autoreset); its cars return what the single envs return with the same seeds, bit for bit.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode

from qcar.damper import make_damper
from qcar.damper.parameters import DamperParameters, preset

from . import semi_active
from .full_car import CORNERS, FullCarParameters, full_car_preset
from .full_car_simulator import FullCar, FullCarResult, full_car_ride_summary
from .metrics import WeightingFilter
from .roads import EVENTS, ISO8608_CLASSES, default_event
from .semi_active import (_WIDTH, _full_car_reward_terms, _SemiActiveEnv, brief, default_damper_params,
                          make_semi_active_env, real_array)
from .simulator import RECORD
from .two_track import TRACKS, TwoTrackRoad, event_two_track, iso8608_two_track
from .vector import _SemiActiveVectorEnv

__all__ = ["FULL_CAR_SENSORS", "FullCarSemiActiveEnv", "FullCarSemiActiveVectorEnv", "make_full_car_env"]

_WHO = "FullCarSemiActive"

FULL_CAR_SENSORS = {
    # name: (signal of the physics sample (RECORD), body axis 0 heave / 1 pitch / 2 roll, or
    #        None for one sensor per corner, sensor range [SI])
    "heave_acceleration": ("body_acceleration", 0, 50.0),
    "pitch_rate": ("body_velocity", 1, 5.0),
    "roll_rate": ("body_velocity", 2, 5.0),
    "heave_velocity": ("body_velocity", 0, 5.0),
    "pitch_angle": ("body_position", 1, 0.3),
    "roll_angle": ("body_position", 2, 0.3),
    "stroke": ("stroke", None, 0.15),
    "stroke_velocity": ("stroke_velocity", None, 5.0),
    "wheel_acceleration": ("wheel_acceleration", None, 500.0),
}
"""Sensors by name: the physics signal they read, the body axis (or None: one per corner),
and their range [SI units: m, m/s, m/s^2, rad, rad/s]."""

DEFAULT_FULL_CAR_SENSORS = ("heave_acceleration", "pitch_rate", "roll_rate", "stroke", "stroke_velocity")
"""The sensors every observation holds; the others of :data:`FULL_CAR_SENSORS` are optional."""

_number = functools.partial(semi_active._number, who=_WHO)  # its messages name this env


class FullCarSemiActiveEnv(_SemiActiveEnv):
    """Semi-active control of the four dampers of a MuJoCo full car (7 DOF).

    See the module docstring for the action, observation, reward and episode definitions.

    Parameters
    ----------
    vehicle : FullCarParameters, optional
        Default: the ``passenger_car`` full-car preset (its timestep is replaced by
        ``1/physics_rate``).
    damper : {"dynamic", "quasi-static", "linear"}
        Damper fidelity (all four corners).
    damper_params : DamperParameters or str, optional
        Hydraulic damper parameters or a shipped preset's name (default: the semi-active CDC
        damper, :func:`qcar.envs.semi_active.default_damper_params`).
    road_classes : str or sequence of str
        ISO 8608 classes to draw from (default B, C, D).
    speed_range : float or (float, float)
        Speed [m/s], fixed or drawn uniformly (default 10 ... 25 m/s).
    events : bool, str or sequence of str
        Add one event per episode (of any kind with True, or of the kinds given).
    road : TwoTrackRoad, optional
        A fixed road for every episode; it must cover the episode (checked at reset).
    episode_duration : float
        [s] (default 10).
    control_rate, physics_rate : float
        [Hz] (default 100 and 1000; physics an integer multiple of control, >= 200 Hz).
    observe : sequence of str
        Optional sensors: ``"heave_velocity"``, ``"pitch_angle"``, ``"roll_angle"``,
        ``"wheel_acceleration"``.
    sensor_noise : float or mapping
        Gaussian noise: a float is a standard deviation as a fraction of each sensor's range;
        a mapping gives it in SI units per sensor name (a per-corner name such as ``"stroke"``
        sets all four corners, ``"stroke_fl"`` one).
    comfort_weight, road_holding_weight, travel_weight : float
        Reward weights (>= 0; defaults 1, 10, 10; w_c in 1/(m/s^2)^2).
    travel_margin : float
        Fraction of the travel to each bump stop beyond which the travel term starts (0.8).
    leave_penalty : float
        Added to the travel term when the car leaves its model (default 100).
    render_mode : {None, "rgb_array"}
        ``"rgb_array"`` renders the side view offscreen (``MUJOCO_GL=egl`` or ``osmesa`` on a
        machine without a display).
    render_size : (int, int)
        Image width and height [px] (default 480 x 320).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}
    _WHO = _WHO  # the module's name of the env, in its messages
    _ride_summary = staticmethod(full_car_ride_summary)

    def __init__(
        self,
        *,
        vehicle: FullCarParameters | None = None,
        damper: str = "dynamic",
        damper_params: DamperParameters | str | None = None,
        road_classes: str | Sequence[str] = ("B", "C", "D"),
        speed_range: float | tuple[float, float] = (10.0, 25.0),
        events: bool | str | Sequence[str] = False,
        road: TwoTrackRoad | None = None,
        episode_duration: float = 10.0,
        control_rate: float = 100.0,
        physics_rate: float = 1000.0,
        observe: Sequence[str] = (),
        sensor_noise: float | Mapping[str, float] = 0.0,
        comfort_weight: float = 1.0,
        road_holding_weight: float = 10.0,
        travel_weight: float = 10.0,
        travel_margin: float = 0.8,
        leave_penalty: float = 100.0,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 320),
    ) -> None:
        # ---- rates and episode
        self._set_rates(control_rate, physics_rate, episode_duration, wheels="the wheels hop")
        # ---- road and speed
        if not isinstance(road_classes, (str, tuple, list)):
            raise ValueError(f"{_WHO}: road_classes = {brief(road_classes)}: give a class or a sequence of classes "
                             f"({', '.join(ISO8608_CLASSES)})")
        classes = (road_classes,) if isinstance(road_classes, str) else tuple(road_classes)
        if not classes or any(not isinstance(c, str) or c not in ISO8608_CLASSES for c in classes):
            raise ValueError(f"{_WHO}: road_classes = {brief(road_classes)}: each must be one of "
                             f"{', '.join(ISO8608_CLASSES)}")
        self.road_classes = classes
        self._set_speed_range(speed_range, show=brief)
        if events is True:
            kinds: tuple[str, ...] = tuple(EVENTS)
        elif events is False or events is None:
            kinds = ()
        elif isinstance(events, (str, tuple, list)):
            kinds = (events,) if isinstance(events, str) else tuple(events)
            for kind in kinds:
                if not isinstance(kind, str) or kind not in EVENTS:
                    raise ValueError(f"{_WHO}: events: kind {brief(kind)} unknown (valid: {', '.join(EVENTS)})")
        else:
            raise ValueError(f"{_WHO}: events = {brief(events)}: give True, False or event kinds "
                             f"({', '.join(EVENTS)})")
        self.event_kinds = kinds
        if road is not None and not isinstance(road, TwoTrackRoad):
            raise ValueError(f"{_WHO}: road must be a qcar.envs.TwoTrackRoad (e.g. iso8608_two_track), got "
                             f"{type(road).__name__}")
        self.fixed_road = road
        # ---- observation
        if observe is None:
            observe = ()
        if not isinstance(observe, (str, tuple, list)):
            raise ValueError(f"{_WHO}: observe = {brief(observe)}: give sensor names, e.g. ('heave_velocity',)")
        extras = (observe,) if isinstance(observe, str) else tuple(observe)
        optional = [s for s in FULL_CAR_SENSORS if s not in DEFAULT_FULL_CAR_SENSORS]
        for name in extras:
            if not isinstance(name, str) or name not in optional:
                raise ValueError(f"{_WHO}: observe: {brief(name)} is not an optional sensor "
                                 f"(valid: {', '.join(optional)})")
        self.sensors = tuple(s for s in FULL_CAR_SENSORS if s in DEFAULT_FULL_CAR_SENSORS or s in extras)
        names, ranges, groups = [], [], []
        for sensor in self.sensors:
            _, axis, limit = FULL_CAR_SENSORS[sensor]
            expanded = [sensor] if axis is not None else [f"{sensor}_{c}" for c in CORNERS]
            names += expanded
            ranges += [limit] * len(expanded)
            groups += [sensor] * len(expanded)
        self.observation_names = tuple(names)
        self._high = np.array(ranges, dtype=np.float32)
        self._high64 = self._high.astype(float)
        self._low64 = -self._high64
        self.observation_space = spaces.Box(-self._high, self._high, dtype=np.float32)
        self.action_space = spaces.Box(0.0, 1.0, shape=(4,), dtype=np.float32)
        if isinstance(sensor_noise, Mapping):
            noise = np.zeros(len(names))
            for key, value in sensor_noise.items():
                rows = [i for i, (n, g) in enumerate(zip(names, groups)) if key in (n, g)]
                if not rows:
                    raise ValueError(f"{_WHO}: sensor_noise: {brief(key)} is not in the observation "
                                     f"({', '.join(self.sensors)}, or a corner's {', '.join(names[-4:])}, ...)")
                noise[rows] = _number(f"sensor_noise[{key!r}]", value, low=0.0)
        else:
            noise = _number("sensor_noise", sensor_noise, low=0.0) * self._high64
        self._noise = noise if np.any(noise > 0.0) else None
        # ---- reward
        self._set_reward_weights(comfort_weight, road_holding_weight, travel_weight, travel_margin, leave_penalty)
        # ---- the car
        base = full_car_preset() if vehicle is None else vehicle
        if not isinstance(base, FullCarParameters):
            raise ValueError(f"{_WHO}: vehicle must be qcar.envs.FullCarParameters (see full_car_preset), got "
                             f"{type(base).__name__}")
        self.vehicle = base.replace(**{"simulation.timestep": 1.0 / self.physics_rate})
        if damper_params is None and damper != "linear":
            damper_params = default_damper_params()
        elif isinstance(damper_params, str):
            try:
                damper_params = preset(damper_params)
            except ValueError as exc:
                raise ValueError(f"{_WHO}: damper_params: {exc}") from None
        elif damper_params is not None and not isinstance(damper_params, DamperParameters):
            raise ValueError(f"{_WHO}: damper_params = {brief(damper_params)} must be DamperParameters or a preset "
                             "name")
        try:
            model = make_damper(damper, damper_params)
        except ValueError as exc:
            raise ValueError(f"{_WHO}: damper = {brief(damper)}: {exc}") from None
        self.car = FullCar(self.vehicle, model)
        t = self.vehicle.travel
        self._h = self.car.timestep
        self._filter = WeightingFilter(self._h, "Wk")
        self._static_load = self.car.static_tyre_force
        m = self.travel_margin
        self._reward_geometry = np.concatenate([self._static_load, [m * t.compression_travel,
                                                                    (1.0 - m) * t.compression_travel,
                                                                    m * t.rebound_travel, (1.0 - m) * t.rebound_travel]])
        # the seat floor's vertical acceleration z'' - x theta'' + y phi'' over the corners'
        # body accelerations: fixed coefficients (qcar.envs.seat.seat_accelerations)
        x, y, _ = self.car.seat_position
        self._seat = np.array([1.0, -x, y]) @ self.car.body_from_corners
        # every sensor is linear in the last sample of the four corners: one matrix product
        self._sensor_matrix = np.zeros((len(names), 4 * _WIDTH))
        row = 0
        for sensor in self.sensors:
            signal, axis, _ = FULL_CAR_SENSORS[sensor]
            j = RECORD.index(signal)
            if axis is None:
                for c in range(4):
                    self._sensor_matrix[row + c, c * _WIDTH + j] = 1.0
                row += 4
            else:
                self._sensor_matrix[row, j::_WIDTH] = self.car.body_from_corners[axis]
                row += 1
        self._zeros = np.zeros(4)
        # ---- rendering
        self._set_render_mode(render_mode)
        if not (isinstance(render_size, (tuple, list)) and len(render_size) == 2
                and all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v > 0 for v in render_size)):
            raise ValueError(f"{_WHO}: render_size = {brief(render_size)} must be (width, height) in pixels")
        self.render_size = tuple(int(v) for v in render_size)
        self._no_episode()
        self._max_steps: int | None = None  # a vector env's limit (gymnasium's TimeLimit otherwise)

    # ---- episode ------------------------------------------------------------------

    def _random_road(self, rng: np.random.Generator, speed: float, road_class: str) -> TwoTrackRoad:
        wheelbase = self.vehicle.geometry.wheelbase
        # the front axle starts a wheelbase in (the rear wheels on the road's start)
        length = wheelbase + speed * (self.episode_duration + 0.5) + 5.0
        road = iso8608_two_track(road_class, length, self.vehicle.geometry.front_track, seed=int(rng.integers(2**31)))
        if self.event_kinds:
            kind = self.event_kinds[int(rng.integers(len(self.event_kinds)))]
            track = TRACKS[int(rng.integers(len(TRACKS)))]
            if kind == "speed_hump":  # a hump lies across the lane
                track = "both"
            position = wheelbase + float(rng.uniform(0.2, 0.7)) * speed * self.episode_duration
            length = float(road.distance[-1] - road.distance[0])
            road = event_two_track([(position, default_event(kind), track)], length, base=road)
        return road

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        duration = self._new_episode(seed)
        self._drive = None  # the last episode's log goes before the next one is allocated
        try:
            self._drive = self.car.drive(self.road, self.speed, duration, command=0.0, record_pressures=False)
        except ValueError as exc:  # a fixed road too short for the episode
            raise ValueError(f"{_WHO}: {exc}") from None
        return self._start(self._zeros)

    def _observe(self) -> np.ndarray:
        obs = self._sensor_matrix @ self._drive.last_corners.reshape(-1)
        if self._noise is not None:
            obs += self._noise * self.np_random.standard_normal(obs.size)
        # sensors saturate at their range, so the observation always lies in its space
        # (maximum and minimum in place: a third of np.clip's time)
        np.maximum(obs, self._low64, out=obs)
        np.minimum(obs, self._high64, out=obs)
        return obs.astype(np.float32)

    def _check_action(self, action: Any) -> np.ndarray:
        if type(action) is np.ndarray and action.shape == (4,) and action.dtype.kind == "f":  # the usual case, fast
            a, b, c, d = action.tolist()
            if 0.0 <= a <= 1.0 and 0.0 <= b <= 1.0 and 0.0 <= c <= 1.0 and 0.0 <= d <= 1.0:
                return action
        u = real_array(action, f"{_WHO}: action")
        if u.shape != (4,):
            raise ValueError(f"{_WHO}: action = {brief(action)} of shape {u.shape} must have shape (4,) (one valve "
                             f"command per corner, {', '.join(CORNERS)})")
        for corner, value in zip(CORNERS, u.tolist()):
            if not 0.0 <= value <= 1.0:  # False for NaN
                raise ValueError(f"{_WHO}: action[{corner}] = {value!r} must be a valve command in [0, 1] "
                                 f"(action = {brief(action)})")
        return u

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        u, taken, left = self._hold_action(action)  # left: a corner left its model, the car stopped there
        drive = self._drive
        if taken > 0:
            terms = _full_car_reward_terms(drive.corner_samples, drive.steps_done - taken, taken, self._seat,
                                           self._filter.sos, self._filter._state, self._reward_geometry)
        else:
            terms = (0.0, 0.0, 0.0)
        reward, terminated, truncated, info = self._end_step(terms, left, np.array(u, dtype=float))
        obs = self._observe()
        if terminated:  # the failing sample may hold no number
            obs = np.nan_to_num(obs, nan=0.0)
        return obs, reward, terminated, truncated, info

    def _episode_limit(self) -> int:
        """Steps the episode lasts: its own length, or the vector env's shorter limit (the
        episode ends there, with its summary). gymnasium's TimeLimit is outside the env's
        view: ``gymnasium.make`` leaves the env's own spec without a limit."""
        return min(self.episode_steps, self._max_steps) if self._max_steps else self.episode_steps


def make_full_car_env(**kwargs: Any) -> gym.Env:
    """gymnasium's entry point of ``qcar/FullCarSemiActive-v0``: the env of ``kwargs``.

    A plain function rather than the class, as :func:`qcar.envs.semi_active.make_env`: the env
    itself refuses ``render_mode="human"`` (no pygame window); ``"rgb_array_list"`` is the
    ``"rgb_array"`` env in gymnasium's ``RenderCollection``.
    """
    return make_semi_active_env(FullCarSemiActiveEnv, kwargs)


class FullCarSemiActiveVectorEnv(_SemiActiveVectorEnv):
    """``num_envs`` semi-active full cars, stepped one after the other in this process.

    Each car is a :class:`FullCarSemiActiveEnv` of ``env_kwargs`` (spaces, reward and episodes
    are its own); a step runs the cars' control periods in turn (no batched physics: a car's
    10 physics steps are one compiled call already, so the loop's own cost is small beside
    them). Autoreset is gymnasium's next-step mode: the step after a car's episode ends resets
    it (its action ignored, reward 0, ``terminated`` and ``truncated`` False, the reset's
    observation and info). With the same seeds and actions it returns what
    ``gymnasium.vector.SyncVectorEnv`` over the single env returns, bit for bit.

    Seeding: ``reset(seed=s)`` seeds car ``i`` with ``s + i``; a list gives one seed per car
    (None keeps that car's generator).

    Parameters
    ----------
    num_envs : int
        Number of cars, >= 1.
    max_episode_steps : int, optional
        Truncate episodes after this many steps (as gymnasium's TimeLimit; ``make_vec``
        passes the registered one); the episode's own length applies when shorter.
    **env_kwargs
        Keywords of :class:`FullCarSemiActiveEnv` (``render_mode`` must be None: render a
        single env instead).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}
    _WHO = "FullCarSemiActiveVectorEnv"

    def __init__(self, num_envs: int, *, max_episode_steps: int | None = None, **env_kwargs: Any) -> None:
        self._check_num_envs_and_render_mode(num_envs, env_kwargs, single="FullCarSemiActiveEnv", show=brief)
        if max_episode_steps is not None:
            self._check_count("max_episode_steps", max_episode_steps, show=brief)
        self.num_envs = int(num_envs)
        self.envs = [FullCarSemiActiveEnv(**env_kwargs)]  # the first checks every keyword
        self.envs += [FullCarSemiActiveEnv(**env_kwargs) for _ in range(self.num_envs - 1)]
        for env in self.envs:
            env._max_steps = None if max_episode_steps is None else int(max_episode_steps)
        self._set_spaces(self.envs[0])
        self._obs = np.zeros((self.num_envs, self.single_observation_space.shape[0]), dtype=np.float32)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._started = False

    def reset(self, *, seed: Any = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        seeds = self._seeds(seed)
        info: dict = {}
        for i, (env, s) in enumerate(zip(self.envs, seeds)):
            self._obs[i], env_info = env.reset(seed=s, options=options)
            info = self._add_info(info, env_info, i)
        self._autoreset[:] = False
        self._started = True
        return self._obs.copy(), info

    def _check_actions(self, actions: Any) -> np.ndarray:
        who = self._WHO
        a = real_array(actions, f"{who}: actions")
        if a.shape != (self.num_envs, 4):
            raise ValueError(f"{who}: actions of shape {a.shape} must have shape ({self.num_envs}, 4) (one valve "
                             f"command per car and corner, {', '.join(CORNERS)})")
        bad = ~((a >= 0.0) & (a <= 1.0))
        if bad.any():
            i, c = (int(v) for v in np.argwhere(bad)[0])
            raise ValueError(f"{who}: action of env {i} at {CORNERS[c]} = {float(a[i, c])!r} must be a valve command "
                             "in [0, 1]")
        return a

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        if not self._started:
            raise RuntimeError(f"{self._WHO}: call reset() before step()")
        u = self._check_actions(actions)
        n = self.num_envs
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        stepping = ~self._autoreset
        terms = np.zeros((3, n))
        commands = np.zeros((n, 4))
        times = np.zeros(n)
        rare: list[tuple[int, dict]] = []
        for i, env in enumerate(self.envs):
            if self._autoreset[i]:
                self._obs[i], env_info = env.reset()
                rare.append((i, env_info))
                continue
            self._obs[i], rewards[i], terminated[i], truncated[i], env_info = env.step(u[i])
            terms[0, i], terms[1, i], terms[2, i] = (env_info["reward_comfort"], env_info["reward_road_holding"],
                                                     env_info["reward_travel"])
            commands[i] = env_info["command"]
            times[i] = env_info["time_s"]
            if terminated[i] or truncated[i]:
                rare.append((i, {key: env_info[key] for key in ("left_model", "ride_summary") if key in env_info}))
        # the common entries as arrays with their masks; the rare ones through gymnasium's merge
        info = self._step_info(stepping, terms[0], terms[1], terms[2], commands, times)
        for i, extra in rare:
            info = self._add_info(info, extra, i)
        self._autoreset = terminated | truncated
        return self._obs.copy(), rewards, terminated, truncated, info

    def history(self, env: int) -> FullCarResult:
        """Physics-rate time histories of car ``env``'s current (or last) episode."""
        return self.envs[env].history()

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()
