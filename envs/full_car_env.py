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

import numbers
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numba import njit

from qcar.damper import make_damper
from qcar.damper.parameters import DamperParameters, preset

from . import semi_active
from .full_car import CORNERS, FullCarParameters, full_car_preset
from .full_car_simulator import FullCar, FullCarResult, full_car_ride_summary
from .metrics import WeightingFilter
from .roads import EVENTS, ISO8608_CLASSES, default_event
from .semi_active import brief, check_seed, default_damper_params, real_array
from .simulator import RECORD, Drive
from .two_track import TRACKS, TwoTrackRoad, event_two_track, iso8608_two_track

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

_I_ACC, _I_STROKE, _I_TYRE = RECORD.index("body_acceleration"), RECORD.index("stroke"), RECORD.index("tyre_force")
_WIDTH = len(RECORD)


@njit(cache=True)
def _full_car_reward_terms(log, start, n, seat, sos, state, geometry):
    """Mean squared comfort, road-holding and travel terms of ``n`` physics samples.

    ``log`` is a full-car drive's ``(4, steps, RECORD)`` log, read in place from sample
    ``start``. The seat floor's vertical acceleration is ``seat @`` the four corners' body
    accelerations (fixed coefficients: rigid-body kinematics to the seat mount), weighted by
    the Wk biquads ``sos`` whose ``state`` advances in place (as
    :class:`qcar.envs.metrics.WeightingFilter`). ``geometry``: the four static tyre loads [N],
    then the compression start and span and the rebound start and span of the travel term
    [m]. Road holding and travel are means over the samples and the four corners.
    """
    c_start, c_span, r_start, r_span = geometry[4], geometry[5], geometry[6], geometry[7]
    comfort = holding = travel = 0.0
    for k in range(start, start + n):
        y = (seat[0] * log[0, k, _I_ACC] + seat[1] * log[1, k, _I_ACC] + seat[2] * log[2, k, _I_ACC]
             + seat[3] * log[3, k, _I_ACC])
        for s in range(sos.shape[0]):
            out = sos[s, 0] * y + state[s, 0]
            state[s, 0] = sos[s, 1] * y - sos[s, 4] * out + state[s, 1]
            state[s, 1] = sos[s, 2] * y - sos[s, 5] * out
            y = out
        comfort += y * y
        for c in range(4):
            static = geometry[c]
            load = (log[c, k, _I_TYRE] - static) / static
            holding += load * load
            x = log[c, k, _I_STROKE]
            over = max(-x - c_start, 0.0) / c_span + max(x - r_start, 0.0) / r_span
            travel += over * over
    return comfort / n, holding / (4 * n), travel / (4 * n)


def _number(name: str, value: Any, **kwargs: Any) -> float:
    """:func:`qcar.envs.semi_active._number`, its messages naming this env."""
    try:
        return semi_active._number(name, value, **kwargs)
    except ValueError as exc:
        raise ValueError(str(exc).replace("QuarterCarSemiActive:", f"{_WHO}:", 1)) from None


class FullCarSemiActiveEnv(gym.Env):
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
        self.control_rate = _number("control_rate", control_rate, positive=True)
        self.physics_rate = _number("physics_rate", physics_rate, positive=True)
        ratio = self.physics_rate / self.control_rate
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ValueError(f"{_WHO}: physics_rate = {physics_rate!r} Hz must be an integer multiple of "
                             f"control_rate = {control_rate!r} Hz")
        if self.physics_rate < 200.0:
            raise ValueError(f"{_WHO}: physics_rate = {physics_rate!r} Hz must be >= 200 Hz (the comfort "
                             "weighting reaches 100 Hz, and the wheels hop at ~12 Hz)")
        self.steps_per_action = int(round(ratio))
        self.episode_duration = _number("episode_duration", episode_duration, positive=True)
        self.episode_steps = int(round(self.episode_duration * self.control_rate))
        if self.episode_steps < 1:
            raise ValueError(f"{_WHO}: episode_duration = {episode_duration!r} s is shorter than one control period")
        # ---- road and speed
        if not isinstance(road_classes, (str, tuple, list)):
            raise ValueError(f"{_WHO}: road_classes = {brief(road_classes)}: give a class or a sequence of classes "
                             f"({', '.join(ISO8608_CLASSES)})")
        classes = (road_classes,) if isinstance(road_classes, str) else tuple(road_classes)
        if not classes or any(not isinstance(c, str) or c not in ISO8608_CLASSES for c in classes):
            raise ValueError(f"{_WHO}: road_classes = {brief(road_classes)}: each must be one of "
                             f"{', '.join(ISO8608_CLASSES)}")
        self.road_classes = classes
        if isinstance(speed_range, numbers.Real) and not isinstance(speed_range, bool):
            speed_range = (speed_range, speed_range)
        if not (isinstance(speed_range, (tuple, list)) and len(speed_range) == 2):
            raise ValueError(f"{_WHO}: speed_range = {brief(speed_range)} must be a speed [m/s] or (low, high)")
        low, high = (_number("speed_range", s, positive=True) for s in speed_range)
        if low > high:
            raise ValueError(f"{_WHO}: speed_range = {brief(speed_range)}: low > high")
        self.speed_range = (low, high)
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
        self.comfort_weight = _number("comfort_weight", comfort_weight, low=0.0)
        self.road_holding_weight = _number("road_holding_weight", road_holding_weight, low=0.0)
        self.travel_weight = _number("travel_weight", travel_weight, low=0.0)
        self.travel_margin = _number("travel_margin", travel_margin, low=0.0)
        if self.travel_margin >= 1.0:
            raise ValueError(f"{_WHO}: travel_margin = {travel_margin!r} must be < 1")
        self.leave_penalty = _number("leave_penalty", leave_penalty, low=0.0)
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
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"{_WHO}: render_mode = {brief(render_mode)}: the env renders offscreen only (valid: "
                             "None, 'rgb_array': render() returns the image to show or save)")
        if not (isinstance(render_size, (tuple, list)) and len(render_size) == 2
                and all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v > 0 for v in render_size)):
            raise ValueError(f"{_WHO}: render_size = {brief(render_size)} must be (width, height) in pixels")
        self.render_mode = render_mode
        self.render_size = tuple(int(v) for v in render_size)
        self._renderer = None
        self._drive: Drive | None = None
        self._max_steps: int | None = None  # a vector env's limit (gymnasium's TimeLimit otherwise)
        self.road: TwoTrackRoad | None = None
        self.speed = 0.0
        self._step_count = 0
        self._over = True

    # ---- episode ------------------------------------------------------------------

    def _draw_road(self, rng: np.random.Generator | None = None) -> tuple[TwoTrackRoad, float]:
        """An episode's road and speed from ``rng`` (default: the env's generator)."""
        rng = self.np_random if rng is None else rng
        low, high = self.speed_range
        speed = low if low == high else float(rng.uniform(low, high))
        if self.fixed_road is not None:
            return self.fixed_road, speed
        wheelbase = self.vehicle.geometry.wheelbase
        # the front axle starts a wheelbase in (the rear wheels on the road's start)
        length = wheelbase + speed * (self.episode_duration + 0.5) + 5.0
        road_class = self.road_classes[int(rng.integers(len(self.road_classes)))]
        road = iso8608_two_track(road_class, length, self.vehicle.geometry.front_track, seed=int(rng.integers(2**31)))
        if self.event_kinds:
            kind = self.event_kinds[int(rng.integers(len(self.event_kinds)))]
            track = TRACKS[int(rng.integers(len(TRACKS)))]
            if kind == "speed_hump":  # a hump lies across the lane
                track = "both"
            position = wheelbase + float(rng.uniform(0.2, 0.7)) * speed * self.episode_duration
            length = float(road.distance[-1] - road.distance[0])
            road = event_two_track([(position, default_event(kind), track)], length, base=road)
        return road, speed

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=check_seed(seed, f"{_WHO}.reset"))
        self.road, self.speed = self._draw_road()
        # the episode's control steps plus the one physics step before the first observation
        physics_steps = self.episode_steps * self.steps_per_action + 1
        self._drive = None  # the last episode's log goes before the next one is allocated
        try:
            self._drive = self.car.drive(self.road, self.speed, physics_steps * self._h, command=0.0,
                                         record_pressures=False)
        except ValueError as exc:  # a fixed road too short for the episode
            raise ValueError(f"{_WHO}: {exc}") from None
        self._filter.reset()
        self._step_count = 0
        self._over = False
        # one physics step so that every sensor has a sample (the car at rest on the road)
        self._drive._hold(self._zeros, 1)
        return self._observe(), {"road": self.road.name, "speed_m_s": self.speed}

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
        if self._over:
            raise RuntimeError(f"{_WHO}: call reset() before step() (the episode is over)")
        u = self._check_action(action)
        k = self.steps_per_action
        drive = self._drive
        terminated = False
        try:
            drive._hold(u, k)
            taken = k
        except ValueError as exc:  # a corner left its model: the car stops there
            terminated = True
            taken = drive.steps_done - (self._step_count * k + 1)
            reason = str(exc)
        if taken > 0:
            comfort, holding, travel = _full_car_reward_terms(drive._loop.log, drive.steps_done - taken, taken,
                                                              self._seat, self._filter.sos, self._filter._state,
                                                              self._reward_geometry)
        else:
            comfort = holding = travel = 0.0
        r_comfort = -self.comfort_weight * comfort
        r_holding = -self.road_holding_weight * holding
        r_travel = -self.travel_weight * travel - (self.leave_penalty if terminated else 0.0)
        reward = r_comfort + r_holding + r_travel
        self._step_count += 1
        truncated = not terminated and self._step_count >= self._episode_limit()
        info = {"reward_comfort": r_comfort, "reward_road_holding": r_holding, "reward_travel": r_travel,
                "command": np.array(u, dtype=float), "time_s": drive.steps_done * self._h}
        if terminated:
            info["left_model"] = reason
        if terminated or truncated:
            self._over = True
            info["ride_summary"] = self.episode_summary()
        obs = self._observe()
        if terminated:  # the failing sample may hold no number
            obs = np.nan_to_num(obs, nan=0.0)
        return obs, reward, terminated, truncated, info

    def _episode_limit(self) -> int:
        """Steps the episode lasts: its own length, or the vector env's shorter limit (the
        episode ends there, with its summary). gymnasium's TimeLimit is outside the env's
        view: ``gymnasium.make`` leaves the env's own spec without a limit."""
        return min(self.episode_steps, self._max_steps) if self._max_steps else self.episode_steps

    # ---- results and rendering -------------------------------------------------------

    def history(self) -> FullCarResult:
        """Time histories of the current (or last) episode at the physics rate (the first
        sample is the car at rest, before the first action)."""
        if self._drive is None:
            raise RuntimeError(f"{_WHO}: no episode yet (call reset())")
        return self._drive.result()

    def episode_summary(self) -> dict:
        """Ride metrics of the episode so far (:func:`qcar.envs.full_car_simulator.full_car_ride_summary`)."""
        run = self.history()
        if run.time.size < 2:
            return {}
        return full_car_ride_summary(run, self.vehicle)

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            import mujoco

            width, height = self.render_size
            try:
                self._renderer = mujoco.Renderer(self.car.model, height, width)
            except Exception as exc:  # no GL context on this machine
                raise RuntimeError(f"{_WHO}: offscreen rendering needs OpenGL (set MUJOCO_GL=egl or osmesa before "
                                   f"importing mujoco): {exc}") from None
        self._renderer.update_scene(self.car.data, camera="side")
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()


def make_full_car_env(**kwargs: Any) -> gym.Env:
    """gymnasium's entry point of ``qcar/FullCarSemiActive-v0``: the env of ``kwargs``.

    A plain function rather than the class, as :func:`qcar.envs.semi_active.make_env`: the env
    itself refuses ``render_mode="human"`` (no pygame window); ``"rgb_array_list"`` is the
    ``"rgb_array"`` env in gymnasium's ``RenderCollection``.
    """
    if kwargs.get("render_mode") == "rgb_array_list":
        return gym.wrappers.RenderCollection(FullCarSemiActiveEnv(**{**kwargs, "render_mode": "rgb_array"}))
    return FullCarSemiActiveEnv(**kwargs)


class FullCarSemiActiveVectorEnv(VectorEnv):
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
        who = self._WHO
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"{who}: num_envs = {brief(num_envs)} must be an integer >= 1")
        if env_kwargs.get("render_mode") is not None:
            raise ValueError(f"{who}: render_mode = {brief(env_kwargs['render_mode'])}: the vector env does not "
                             "render (valid: None); render one car with FullCarSemiActiveEnv(render_mode='rgb_array')")
        if max_episode_steps is not None and (isinstance(max_episode_steps, bool) or not isinstance(
                max_episode_steps, (int, np.integer)) or max_episode_steps < 1):
            raise ValueError(f"{who}: max_episode_steps = {brief(max_episode_steps)} must be an integer >= 1")
        self.num_envs = int(num_envs)
        self.envs = [FullCarSemiActiveEnv(**env_kwargs)]  # the first checks every keyword
        self.envs += [FullCarSemiActiveEnv(**env_kwargs) for _ in range(self.num_envs - 1)]
        for env in self.envs:
            env._max_steps = None if max_episode_steps is None else int(max_episode_steps)
        first = self.envs[0]
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(first.observation_space, self.num_envs)
        self.action_space = batch_space(first.action_space, self.num_envs)
        self.observation_names = first.observation_names
        self.render_mode = None
        self._obs = np.zeros((self.num_envs, first.observation_space.shape[0]), dtype=np.float32)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._started = False

    def _seeds(self, seed: Any) -> list[int | None]:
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
        info = {"reward_comfort": terms[0], "_reward_comfort": stepping.copy(),
                "reward_road_holding": terms[1], "_reward_road_holding": stepping.copy(),
                "reward_travel": terms[2], "_reward_travel": stepping.copy(),
                "command": commands, "_command": stepping.copy(), "time_s": times, "_time_s": stepping.copy()}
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
