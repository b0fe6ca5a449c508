"""Gymnasium environment for semi-active suspension control of the quarter car.

``gymnasium.make("qcar/QuarterCarSemiActive-v1")`` after ``import qcar.envs`` (the CDC damper, whose
control valve acts in both strokes); ``qcar/QuarterCarSemiActive-v0`` is the same env with the
paper's passive damper and its R-C bypass as the adjustable element.

Action
------
``Box(0, 1, (1,), float32)``: the command of the damper's adjustable valve, held over one
control period; 0 is its hardest setting, 1 its softest. With the default CDC damper it sets
the control valve's blow-off pressure and opening, in rebound and compression alike (at
0.5 m/s: 1.27 kN to 0.22 kN in rebound, -0.51 to -0.20 kN in compression); with the paper's
damper (``damper_params="passenger_car"``, the v0 id) it opens the R-C bypass, which softens
the rebound only. The valve follows the command with its first-order lag (15 ms in the CDC
preset, 10 ms in the passive one), and the damper stays passive whatever the command: it can
only dissipate, as a real semi-active damper. A NaN, a value outside [0, 1], a wrong shape or
a non-numeric action (a string, a bool, a complex number) raises ``ValueError``.

Observation
-----------
``Box(low, high, (n,), float32)``, sensors as a real car has them; every value is clipped
to its sensor's range (a saturating sensor), so it always lies in the declared space.

=====================  =========  =============  ==========================================
name                   unit       range          meaning
=====================  =========  =============  ==========================================
body_acceleration      m/s^2      +-50           sprung-mass accelerometer (without g)
wheel_acceleration     m/s^2      +-500          unsprung-mass accelerometer (without g)
stroke                 m          +-0.15         damper position from mid-stroke, extension +
stroke_velocity        m/s        +-5            its rate (differentiated stroke sensor)
body_velocity          m/s        +-5            optional (``observe``): a real car estimates it
wheel_velocity         m/s        +-10           optional (``observe``)
road_preview_<d>m      m          +-0.5          optional (``preview``): road height ``d`` m
                                                 ahead of the tyre, relative to the road
                                                 under it now (a look-ahead sensor)
=====================  =========  =============  ==========================================

The measurements are the last physics sample of the control period (the state at the start
of its last physics step, with MuJoCo's acceleration there): a sensor delay of one physics
step. Optional Gaussian sensor noise (``sensor_noise``) is drawn from the env's generator.

Reward
------
``reward = reward_comfort + reward_road_holding + reward_travel`` (each <= 0, each in
``info``), means over the control period's physics samples:

* comfort: ``-w_c mean(a_wk^2)``, the ISO 2631-1 Wk-weighted body acceleration filtered
  online (:class:`qcar.envs.metrics.WeightingFilter`), so the episode's mean comfort reward is
  ``-w_c a_w^2`` [w_c in 1/(m/s^2)^2];
* road holding: ``-w_r mean(((F_t - F_static) / F_static)^2)``, whose episode mean is about
  ``-w_r DLC^2``;
* travel: ``-w_t mean(e^2)`` with ``e`` the stroke past ``travel_margin`` of the travel to
  either bump stop, as a fraction of the rest of that travel (``e = 1`` at the stop); a run
  that leaves the model (bottoming out through the stop) ends the episode (terminated) with
  ``-leave_penalty`` added to this term.

Episodes
--------
Each ``reset(seed=...)`` draws an ISO 8608 road class from ``road_classes`` and a speed from
``speed_range`` (a fixed value if one is given), a road seed, and (with ``events``) one
event of a random kind at a random place; a fixed ``road`` replaces the draw. All randomness
comes from the env's generator. An episode lasts ``episode_duration`` (default 10 s, 1000
control steps: the registered ``max_episode_steps``; for another length or control rate pass
``max_episode_steps`` to ``gymnasium.make`` too, e.g. ``episode_duration=15.0,
max_episode_steps=1500``, or the TimeLimit cuts at 1000 without the summary, which
``env.unwrapped.episode_summary()`` then gives: gymnasium hides its limit from the env); at
its end ``info["ride_summary"]``
holds the episode's ride metrics (:func:`qcar.envs.metrics.ride_summary`: a_w, VDV, DLC, peak
strokes, damper energy, ...).

Rates: ``control_rate`` (default 100 Hz) and ``physics_rate`` (default 1 kHz, an integer
multiple of the control rate; it sets the MuJoCo timestep).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numba import njit

from qcar.damper import make_damper
from qcar.damper.parameters import DamperParameters, preset
from qcar.parameter_files import finite_positive

from .metrics import WeightingFilter, ride_summary
from .roads import EVENTS, ISO8608_CLASSES, RoadProfile, default_event, event_road, iso8608_road
from .simulator import RECORD, Drive, QuarterCar, RunResult
from .vehicle import VehicleParameters, vehicle_preset

if TYPE_CHECKING:
    from .full_car_simulator import FullCarResult

__all__ = ["QuarterCarSemiActiveEnv", "SENSORS", "make_env"]

SENSORS = {
    # name: (index in the physics sample, sensor range [SI])
    "body_acceleration": (RECORD.index("body_acceleration"), 50.0),
    "wheel_acceleration": (RECORD.index("wheel_acceleration"), 500.0),
    "stroke": (RECORD.index("stroke"), 0.15),
    "stroke_velocity": (RECORD.index("stroke_velocity"), 5.0),
    "body_velocity": (RECORD.index("body_velocity"), 5.0),
    "wheel_velocity": (RECORD.index("wheel_velocity"), 10.0),
}
"""Sensors by observation name: where they read in the physics sample, and their range."""

DEFAULT_SENSORS = ("body_acceleration", "wheel_acceleration", "stroke", "stroke_velocity")
PREVIEW_RANGE = 0.5  # m
_I_ACC, _I_STROKE, _I_TYRE = RECORD.index("body_acceleration"), RECORD.index("stroke"), RECORD.index("tyre_force")
_WIDTH = len(RECORD)


@njit(cache=True)
def _wk_sample(y: float, sos: np.ndarray, state: np.ndarray) -> float:
    """``y`` through the Wk filter's biquads ``sos`` (transposed direct form II, the same as
    :class:`WeightingFilter`), its ``state`` advanced in place: the weighted sample. For the
    reward kernels of both envs, all in this file (numba's cache of a function notices edits
    to its own file only, not to the files of the functions it calls)."""
    for s in range(sos.shape[0]):
        out = sos[s, 0] * y + state[s, 0]
        state[s, 0] = sos[s, 1] * y - sos[s, 4] * out + state[s, 1]
        state[s, 1] = sos[s, 2] * y - sos[s, 5] * out
        y = out
    return y


@njit(cache=True)
def _reward_terms(samples, start: int, n: int, sos: np.ndarray, state: np.ndarray, geometry: np.ndarray) -> tuple:
    """Mean squared comfort, road-holding and travel terms of ``n`` physics samples.

    ``samples`` is flat, one sample after the other in the order of :data:`RECORD`, the
    first at ``start``: a drive's log (:attr:`Drive.samples`, read in place: no copy per step)
    or a car's rows of the batch's log. The Wk filter's ``state`` advances in place (the same
    biquads as :class:`WeightingFilter`). One compiled call per control step keeps the env's
    own cost small beside the physics steps it runs; the vector env calls it per car.
    """
    static, c_start, c_span, r_start, r_span = geometry[0], geometry[1], geometry[2], geometry[3], geometry[4]
    comfort = holding = travel = 0.0
    for k in range(n):
        row = start + k * _WIDTH
        y = _wk_sample(samples[row + _I_ACC], sos, state)
        comfort += y * y
        load = (samples[row + _I_TYRE] - static) / static
        holding += load * load
        x = samples[row + _I_STROKE]
        over = max(-x - c_start, 0.0) / c_span + max(x - r_start, 0.0) / r_span
        travel += over * over
    return comfort / n, holding / n, travel / n


@njit(cache=True)
def _rewards(log, stop, taken, mask, sos, states, geometry, out):
    """Reward terms of each car in ``mask`` over its last ``taken`` logged samples (one
    thread: the work is small beside the physics, and a thread pool costs more to wake). For
    the vector env; here, beside :func:`_reward_terms`, because numba's cache of a function
    notices edits to its own file only, not to the files of the functions it calls."""
    for c in range(mask.size):
        if mask[c] and taken[c] > 0:
            rows = log[c].reshape(log.shape[1] * log.shape[2])
            comfort, holding, travel = _reward_terms(rows, (stop[c] - taken[c]) * log.shape[2], taken[c], sos,
                                                     states[c], geometry)
            out[c, 0] = comfort
            out[c, 1] = holding
            out[c, 2] = travel


@njit(cache=True)
def _full_car_reward_terms(log, start, n, seat, sos, state, geometry):
    """Mean squared comfort, road-holding and travel terms of ``n`` physics samples.

    ``log`` is a full-car drive's ``(4, steps, RECORD)`` log, read in place from sample
    ``start``. The seat floor's vertical acceleration is ``seat @`` the four corners' body
    accelerations (fixed coefficients: rigid-body kinematics to the seat mount), weighted by
    the Wk biquads ``sos`` whose ``state`` advances in place (as
    :class:`qcar.envs.metrics.WeightingFilter`). ``geometry``: the four static tyre loads [N],
    then the compression start and span and the rebound start and span of the travel term
    [m]. Road holding and travel are means over the samples and the four corners. For
    :class:`qcar.envs.full_car_env.FullCarSemiActiveEnv`; here, beside :func:`_wk_sample`, as
    :func:`_rewards` is.
    """
    c_start, c_span, r_start, r_span = geometry[4], geometry[5], geometry[6], geometry[7]
    comfort = holding = travel = 0.0
    for k in range(start, start + n):
        y = _wk_sample(seat[0] * log[0, k, _I_ACC] + seat[1] * log[1, k, _I_ACC] + seat[2] * log[2, k, _I_ACC]
                       + seat[3] * log[3, k, _I_ACC], sos, state)
        comfort += y * y
        for c in range(4):
            static = geometry[c]
            load = (log[c, k, _I_TYRE] - static) / static
            holding += load * load
            x = log[c, k, _I_STROKE]
            over = max(-x - c_start, 0.0) / c_span + max(x - r_start, 0.0) / r_span
            travel += over * over
    return comfort / n, holding / (4 * n), travel / (4 * n)


SEMI_ACTIVE_PRESET = "cdc_passenger_car"
"""The damper preset the semi-active env and the controller studies use by default: the CDC
twin-tube, whose control valve acts in both strokes."""


def default_damper_params() -> DamperParameters:
    """The default damper of semi-active control: :data:`SEMI_ACTIVE_PRESET`."""
    return preset(SEMI_ACTIVE_PRESET)


def brief(value: Any, width: int = 80) -> str:
    """``repr(value)`` on one line and at most ``width`` characters (an array's rows joined),
    for error messages."""
    if isinstance(value, np.ndarray):
        text = (f"array({np.array2string(value, separator=', ', threshold=8, edgeitems=2)}"
                + ("" if value.dtype.kind in "fiub" else f", dtype={value.dtype}") + ")")
    else:
        try:
            text = repr(value)
        except Exception:  # a hostile __repr__
            text = f"<{type(value).__name__}>"
    text = " ".join(text.split())
    return text if len(text) <= width else text[:width - 3] + "..."


def real_array(values: Any, who: str) -> np.ndarray:
    """``values`` as a float array if they are real numbers (integers or floats); a string, a
    bool, a complex number or an object is a ``ValueError`` naming it, not a silent cast."""
    if values is None:
        raise ValueError(f"{who} = None: missing (give valve commands in [0, 1])")
    try:
        a = np.asarray(values)
    except Exception:  # ragged nesting, a hostile __array__, ...
        a = np.array(None, dtype=object)
    if a.dtype.kind not in "fiu":
        kind = {"b": "bools", "c": "complex numbers", "U": "text", "S": "text"}.get(a.dtype.kind, "objects")
        if a.dtype.kind == "O" and a.size and all(v is None for v in a.ravel()):
            kind = "None (missing)"
        raise ValueError(f"{who} = {brief(values)}: must be real numbers (valve commands in [0, 1]), not {kind}")
    return a.astype(float, copy=False)


def check_seed(seed: Any, who: str) -> int | None:
    """A reset seed: None or an integer >= 0 (a numpy integer is taken as its value); a
    float, a bool, text or a negative number is a ``ValueError`` naming ``seed``."""
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"{who}: seed = {brief(seed)} must be None or an integer >= 0, not "
                         f"{type(seed).__name__}")
    if seed < 0:
        raise ValueError(f"{who}: seed = {int(seed)} must be an integer >= 0 (numpy's SeedSequence takes no "
                         "negative seeds)")
    return int(seed)


def _number(name: str, value: Any, *, low: float | None = None, positive: bool = False,
            who: str = "QuarterCarSemiActive") -> float:
    """A keyword's number, checked (finite; ``> 0`` with ``positive``, ``>= low``), its
    messages naming the env ``who``."""
    if positive:
        value = finite_positive(f"{who}: {name}", value)
    elif isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
        raise ValueError(f"{who}: {name} = {value!r} must be a finite number")
    value = float(value)
    if low is not None and value < low:
        raise ValueError(f"{who}: {name} = {value!r} must be >= {low:g}")
    return value


def make_semi_active_env(cls: type[gym.Env], kwargs: dict) -> gym.Env:
    """The env ``cls(**kwargs)`` of a gymnasium entry point; ``render_mode="rgb_array_list"``
    is the ``"rgb_array"`` env in gymnasium's ``RenderCollection``, as ``gymnasium.make``
    would build it."""
    if kwargs.get("render_mode") == "rgb_array_list":
        return gym.wrappers.RenderCollection(cls(**{**kwargs, "render_mode": "rgb_array"}))
    return cls(**kwargs)


class _SemiActiveEnv(gym.Env):
    """What the quarter car's and the full car's semi-active envs share, in one place.

    The checks of the rates, the speed range, the reward weights and the render mode; the
    draw of an episode's speed and road class; the start of an episode; a control step's hold
    of the action and its end (the reward of the step's mean squared terms, the truncation,
    the info and the ride summary); the results, rendering and closing. Each env brings its
    car and sensors, its road (:meth:`_random_road`), its action check (``_check_action``)
    and reward kernel, its ``_observe`` and its ride summary (``_ride_summary``), and names
    itself in its messages with ``_WHO``.
    """

    _WHO = "SemiActive"
    _ride_summary: Callable[..., dict]  # the ride metrics of an episode's run and vehicle

    # ---- keyword checks (the constructors call them in their own order) ----------------

    def _set_rates(self, control_rate: Any, physics_rate: Any, episode_duration: Any, *, wheels: str) -> None:
        """``control_rate``, ``physics_rate`` (an integer multiple of it, >= 200 Hz),
        ``steps_per_action``, ``episode_duration`` and ``episode_steps``; ``wheels`` names the
        wheel hop in the physics rate's message."""
        who = self._WHO
        self.control_rate = _number("control_rate", control_rate, positive=True, who=who)
        self.physics_rate = _number("physics_rate", physics_rate, positive=True, who=who)
        ratio = self.physics_rate / self.control_rate
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ValueError(f"{who}: physics_rate = {physics_rate!r} Hz must be an integer multiple of "
                             f"control_rate = {control_rate!r} Hz")
        if self.physics_rate < 200.0:
            raise ValueError(f"{who}: physics_rate = {physics_rate!r} Hz must be >= 200 Hz (the comfort "
                             f"weighting reaches 100 Hz, and {wheels} at ~12 Hz)")
        self.steps_per_action = int(round(ratio))
        self.episode_duration = _number("episode_duration", episode_duration, positive=True, who=who)
        self.episode_steps = int(round(self.episode_duration * self.control_rate))
        if self.episode_steps < 1:
            raise ValueError(f"{who}: episode_duration = {episode_duration!r} s is shorter than one control period")

    def _set_speed_range(self, speed_range: Any, *, show: Callable[[Any], str]) -> None:
        """``speed_range`` as ``(low, high)`` [m/s] (a single speed: both); ``show`` writes the
        value in the messages."""
        who = self._WHO
        if isinstance(speed_range, numbers.Real) and not isinstance(speed_range, bool):
            speed_range = (speed_range, speed_range)
        if not (isinstance(speed_range, (tuple, list)) and len(speed_range) == 2):
            raise ValueError(f"{who}: speed_range = {show(speed_range)} must be a speed [m/s] or (low, high)")
        low, high = (_number("speed_range", s, positive=True, who=who) for s in speed_range)
        if low > high:
            raise ValueError(f"{who}: speed_range = {show(speed_range)}: low > high")
        self.speed_range = (low, high)

    def _set_reward_weights(self, comfort_weight: Any, road_holding_weight: Any, travel_weight: Any,
                            travel_margin: Any, leave_penalty: Any) -> None:
        """The reward's weights (>= 0), its travel margin (in [0, 1)) and leave penalty (>= 0)."""
        who = self._WHO
        self.comfort_weight = _number("comfort_weight", comfort_weight, low=0.0, who=who)
        self.road_holding_weight = _number("road_holding_weight", road_holding_weight, low=0.0, who=who)
        self.travel_weight = _number("travel_weight", travel_weight, low=0.0, who=who)
        self.travel_margin = _number("travel_margin", travel_margin, low=0.0, who=who)
        if self.travel_margin >= 1.0:
            raise ValueError(f"{who}: travel_margin = {travel_margin!r} must be < 1")
        self.leave_penalty = _number("leave_penalty", leave_penalty, low=0.0, who=who)

    def _set_render_mode(self, render_mode: Any) -> None:
        """``render_mode``: None or ``"rgb_array"`` (offscreen); no renderer until the first image."""
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"{self._WHO}: render_mode = {brief(render_mode)}: the env renders offscreen only "
                             "(valid: None, 'rgb_array': render() returns the image to show or save)")
        self.render_mode = render_mode
        self._renderer = None

    def _no_episode(self) -> None:
        """The state before the first reset: no drive, road or speed; step() asks for a reset."""
        self._drive: Drive | None = None
        self.road = None
        self.speed = 0.0
        self._step_count = 0
        self._over = True

    # ---- episode ------------------------------------------------------------------

    def _draw_road(self, rng: np.random.Generator | None = None) -> tuple[Any, float]:
        """An episode's road and speed from ``rng`` (default: the env's generator)."""
        rng = self.np_random if rng is None else rng
        low, high = self.speed_range
        speed = low if low == high else float(rng.uniform(low, high))
        if self.fixed_road is not None:
            return self.fixed_road, speed
        road_class = self.road_classes[int(rng.integers(len(self.road_classes)))]
        return self._random_road(rng, speed, road_class), speed

    def _random_road(self, rng: np.random.Generator, speed: float, road_class: str) -> Any:
        """An episode's road of ISO 8608 class ``road_class`` at ``speed``, its seed and any
        event drawn from ``rng`` (the env's own)."""
        raise NotImplementedError

    def _new_episode(self, seed: Any) -> float:
        """Seed the env's generator (as :meth:`gymnasium.Env.reset`) and draw the episode's road
        and speed; the duration [s] of its drive: the episode's control steps plus the one
        physics step before the first observation."""
        super().reset(seed=check_seed(seed, f"{self._WHO}.reset"))
        self.road, self.speed = self._draw_road()
        return (self.episode_steps * self.steps_per_action + 1) * self._h

    def _start(self, rest_command: Any) -> tuple[np.ndarray, dict]:
        """The start of the episode on its new drive: the comfort filter and the step count
        reset, then one physics step at ``rest_command`` so that every sensor has a sample (the
        car at rest on the road); reset's observation and info."""
        self._filter.reset()
        self._step_count = 0
        self._over = False
        self._drive._hold(rest_command, 1)
        return self._observe(), {"road": self.road.name, "speed_m_s": self.speed}

    def _hold_action(self, action: Any) -> tuple[Any, int, str | None]:
        """A control step's action, checked, held over its control period: the valve commands,
        the physics steps taken, and why the car left its model (None while it is in it; the
        car stops where it leaves it)."""
        if self._over:
            raise RuntimeError(f"{self._WHO}: call reset() before step() (the episode is over)")
        u = self._check_action(action)
        k = self.steps_per_action
        drive = self._drive
        try:
            drive._hold(u, k)
            return u, k, None
        except ValueError as exc:
            return u, drive.steps_done - (self._step_count * k + 1), str(exc)

    def _end_step(self, terms: tuple[float, float, float], left: str | None,
                  command: Any) -> tuple[float, bool, bool, dict]:
        """A control step's reward, ``terminated``, ``truncated`` and info, from the mean
        squared comfort, road-holding and travel ``terms`` of its physics samples and why the
        car left its model (``left``, None if it did not: the episode goes on or truncates);
        at the episode's end the info holds its ride summary."""
        comfort, holding, travel = terms
        terminated = left is not None
        r_comfort = -self.comfort_weight * comfort
        r_holding = -self.road_holding_weight * holding
        r_travel = -self.travel_weight * travel - (self.leave_penalty if terminated else 0.0)
        reward = r_comfort + r_holding + r_travel
        self._step_count += 1
        truncated = not terminated and self._step_count >= self._episode_limit()
        info = {"reward_comfort": r_comfort, "reward_road_holding": r_holding, "reward_travel": r_travel,
                "command": command, "time_s": self._drive.steps_done * self._h}
        if terminated:
            info["left_model"] = left
        if terminated or truncated:
            self._over = True
            info["ride_summary"] = self.episode_summary()
        return reward, terminated, truncated, info

    def _episode_limit(self) -> int:
        """Steps the episode lasts: its own length. A shorter ``max_episode_steps`` of
        ``gymnasium.make`` truncates it in the TimeLimit wrapper, which the env cannot see
        (gymnasium gives the env a spec without it)."""
        return self.episode_steps

    # ---- results and rendering -------------------------------------------------------

    def history(self) -> RunResult | FullCarResult:
        """Time histories of the current (or last) episode at the physics rate (the first
        sample is the car at rest, before the first action)."""
        if self._drive is None:
            raise RuntimeError(f"{self._WHO}: no episode yet (call reset())")
        return self._drive.result()

    def episode_summary(self) -> dict:
        """Ride metrics of the episode so far (:func:`qcar.envs.metrics.ride_summary` of the
        quarter car, :func:`qcar.envs.full_car_simulator.full_car_ride_summary` of the full
        car); empty before the first action."""
        run = self.history()
        if run.time.size < 2:
            return {}
        return self._ride_summary(run, self.vehicle)

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            import mujoco

            width, height = self.render_size
            try:
                self._renderer = mujoco.Renderer(self.car.model, height, width)
            except Exception as exc:  # no GL context on this machine
                raise RuntimeError(f"{self._WHO}: offscreen rendering needs OpenGL (set MUJOCO_GL=egl or osmesa "
                                   f"before importing mujoco): {exc}") from None
        self._renderer.update_scene(self.car.data, camera="side")
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()


class QuarterCarSemiActiveEnv(_SemiActiveEnv):
    """Semi-active damper control of a MuJoCo quarter car with the hydraulic damper model.

    See the module docstring for the action, observation, reward and episode definitions.

    Parameters
    ----------
    vehicle : VehicleParameters, optional
        Default: the ``passenger_car`` preset (its timestep is replaced by ``1/physics_rate``).
    damper : {"dynamic", "quasi-static", "linear"}
        Damper fidelity.
    damper_params : DamperParameters or str, optional
        Hydraulic damper parameters, or a shipped preset's name (default
        :data:`SEMI_ACTIVE_PRESET`, the semi-active CDC damper; ``"passenger_car"`` is the
        paper's passive damper with its R-C bypass as the adjustable element).
    road_classes : str or sequence of str
        ISO 8608 classes to draw from (default B, C, D).
    speed_range : float or (float, float)
        Speed [m/s], fixed or drawn uniformly (default 10 ... 25 m/s).
    events : bool or sequence of str
        Add one event per episode (of any kind with True, or of the kinds given).
    road : RoadProfile, optional
        A fixed road for every episode (replaces the drawn one); it must cover the episode.
    episode_duration : float
        [s] (default 10).
    control_rate, physics_rate : float
        [Hz] (default 100 and 1000; physics an integer multiple of control).
    observe : sequence of str
        Extra sensors: ``"body_velocity"``, ``"wheel_velocity"``.
    preview : sequence of float
        Look-ahead distances [m] (0 < d <= 20) for road preview observations.
    sensor_noise : float or mapping
        Gaussian noise: a float is a standard deviation as a fraction of each sensor's range;
        a mapping gives it per sensor name in SI units.
    comfort_weight, road_holding_weight, travel_weight : float
        Reward weights (>= 0; defaults 1, 10, 10).
    travel_margin : float
        Fraction of the travel to each bump stop beyond which the travel term starts (0.8).
    leave_penalty : float
        Added to the travel term when the car leaves its model (default 100).
    render_mode : {None, "rgb_array"}
        ``"rgb_array"`` renders the side view offscreen (set ``MUJOCO_GL=egl`` or ``osmesa``
        before importing mujoco on a machine without a display).
    render_size : (int, int)
        Image width and height [px] (default 480 x 320).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}
    _WHO = "QuarterCarSemiActive"
    _ride_summary = staticmethod(ride_summary)

    def __init__(
        self,
        *,
        vehicle: VehicleParameters | None = None,
        damper: str = "dynamic",
        damper_params: DamperParameters | str | None = None,
        road_classes: str | Sequence[str] = ("B", "C", "D"),
        speed_range: float | tuple[float, float] = (10.0, 25.0),
        events: bool | Sequence[str] = False,
        road: RoadProfile | None = None,
        episode_duration: float = 10.0,
        control_rate: float = 100.0,
        physics_rate: float = 1000.0,
        observe: Sequence[str] = (),
        preview: Sequence[float] = (),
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
        self._set_rates(control_rate, physics_rate, episode_duration, wheels="the wheel hops")
        # ---- road and speed
        if road_classes is None or not isinstance(road_classes, (str, tuple, list)):
            raise ValueError(f"QuarterCarSemiActive: road_classes = {road_classes!r}: give a class or a sequence of "
                             f"classes ({', '.join(ISO8608_CLASSES)})")
        classes = (road_classes,) if isinstance(road_classes, str) else tuple(road_classes)
        if not classes or any(c not in ISO8608_CLASSES for c in classes):
            raise ValueError(f"QuarterCarSemiActive: road_classes = {road_classes!r}: each must be one of "
                             f"{', '.join(ISO8608_CLASSES)}")
        self.road_classes = classes
        self._set_speed_range(speed_range, show=repr)
        if events is True:
            kinds: tuple[str, ...] = tuple(EVENTS)
        elif events is False or events is None:
            kinds = ()
        else:
            kinds = (events,) if isinstance(events, str) else tuple(events)
            for kind in kinds:
                if kind not in EVENTS:
                    raise ValueError(f"QuarterCarSemiActive: events: kind {kind!r} unknown "
                                     f"(valid: {', '.join(EVENTS)})")
        self.event_kinds = kinds
        if road is not None and not isinstance(road, RoadProfile):
            raise ValueError(f"QuarterCarSemiActive: road must be an qcar.envs.RoadProfile, got {type(road).__name__}")
        self.fixed_road = road
        # ---- observation
        if observe is None:
            observe = ()
        if not isinstance(observe, (str, tuple, list)):
            raise ValueError(f"QuarterCarSemiActive: observe = {observe!r}: give sensor names, e.g. ('body_velocity',)")
        extras = (observe,) if isinstance(observe, str) else tuple(observe)
        for name in extras:
            if name not in SENSORS or name in DEFAULT_SENSORS:
                optional = [s for s in SENSORS if s not in DEFAULT_SENSORS]
                raise ValueError(f"QuarterCarSemiActive: observe: {name!r} is not an optional sensor "
                                 f"(valid: {', '.join(optional)})")
        if preview is None:
            preview = ()
        elif isinstance(preview, numbers.Real) and not isinstance(preview, bool):
            preview = (preview,)
        if not isinstance(preview, (tuple, list, np.ndarray)):
            raise ValueError(f"QuarterCarSemiActive: preview = {preview!r}: give distances ahead [m], e.g. (1.0, 2.0)")
        self.preview = tuple(_number("preview", d, positive=True) for d in preview)
        if any(d > 20.0 for d in self.preview):
            raise ValueError(f"QuarterCarSemiActive: preview = {tuple(preview)!r} m: at most 20 m ahead")
        sensors = list(DEFAULT_SENSORS) + [s for s in extras if s not in DEFAULT_SENSORS]
        self.observation_names = tuple(sensors) + tuple(f"road_preview_{d:g}m" for d in self.preview)
        self._sensor_index = [SENSORS[s][0] for s in sensors]
        ranges = [SENSORS[s][1] for s in sensors] + [PREVIEW_RANGE] * len(self.preview)
        self._high = np.array(ranges, dtype=np.float32)
        self._high64 = self._high.astype(float)
        self._high_list = self._high64.tolist()
        self.observation_space = spaces.Box(-self._high, self._high, dtype=np.float32)
        self.action_space = spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float32)
        if isinstance(sensor_noise, Mapping):
            noise = np.zeros(len(ranges))
            for key, value in sensor_noise.items():
                if key not in self.observation_names:
                    raise ValueError(f"QuarterCarSemiActive: sensor_noise: {key!r} is not in the observation "
                                     f"({', '.join(self.observation_names)})")
                noise[self.observation_names.index(key)] = _number(f"sensor_noise[{key!r}]", value, low=0.0)
        else:
            noise = _number("sensor_noise", sensor_noise, low=0.0) * self._high64
        self._noise = noise if np.any(noise > 0.0) else None
        # ---- reward
        self._set_reward_weights(comfort_weight, road_holding_weight, travel_weight, travel_margin, leave_penalty)
        # ---- the car
        base = vehicle_preset() if vehicle is None else vehicle
        if not isinstance(base, VehicleParameters):
            raise ValueError(f"QuarterCarSemiActive: vehicle must be qcar.envs.VehicleParameters, got {type(base).__name__}")
        self.vehicle = base.replace(**{"simulation.timestep": 1.0 / self.physics_rate})
        if damper_params is None and damper != "linear":
            damper_params = default_damper_params()
        elif isinstance(damper_params, str):
            damper_params = preset(damper_params)
        self.car = QuarterCar(self.vehicle, make_damper(damper, damper_params))
        s = self.vehicle.suspension
        self._compression_start = self.travel_margin * s.compression_travel
        self._compression_span = (1.0 - self.travel_margin) * s.compression_travel
        self._rebound_start = self.travel_margin * s.rebound_travel
        self._rebound_span = (1.0 - self.travel_margin) * s.rebound_travel
        self._static_load = self.car.static_tyre_force
        self._travel_geometry = np.array([self._static_load, self._compression_start, self._compression_span,
                                          self._rebound_start, self._rebound_span])
        self._h = self.car.timestep
        self._filter = WeightingFilter(self.car.timestep, "Wk")
        # ---- rendering
        self._set_render_mode(render_mode)
        self.render_size = tuple(int(v) for v in render_size)
        self._no_episode()
        self._distance0 = 0.0

    # ---- episode ------------------------------------------------------------------

    def _random_road(self, rng: np.random.Generator, speed: float, road_class: str) -> RoadProfile:
        length = speed * (self.episode_duration + 0.5) + max(self.preview, default=0.0) + 5.0
        road = iso8608_road(road_class, length, seed=int(rng.integers(2**31)))
        if self.event_kinds:
            event = default_event(self.event_kinds[int(rng.integers(len(self.event_kinds)))])
            travelled = speed * self.episode_duration
            position = float(rng.uniform(0.2, 0.7)) * travelled
            road = event_road([(position, event)], float(road.distance[-1] - road.distance[0]), base=road)
        return road

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        duration = self._new_episode(seed)
        if self.preview:
            need = float(self.road.distance[0]) + self.speed * (self.episode_duration + self._h) + max(self.preview)
            if need > self.road.distance[-1] + 1e-9:
                raise ValueError(f"QuarterCarSemiActive: road '{self.road.name}' ends at {self.road.distance[-1]:g} m; "
                                 f"the episode at {self.speed:g} m/s with preview {max(self.preview):g} m ahead needs "
                                 f"{need:g} m")
        self._drive = Drive(self.car, self.road, self.speed, duration, command=0.0, record_pressures=False)
        self._distance0 = float(self.road.distance[0])
        return self._start(0.0)

    def _observe(self) -> np.ndarray:
        sample = self._drive.last
        obs = [sample[i] for i in self._sensor_index]
        if self.preview:
            x = self._distance0 + self.speed * (self._drive.steps_done - 1) * self._h
            ahead = self.road.height_at(x + np.array(self.preview))
            obs.extend((ahead - float(self.road.height_at(x))).tolist())
        if self._noise is not None:
            obs = (np.array(obs) + self._noise * self.np_random.standard_normal(len(obs))).tolist()
        # sensors saturate at their range (so the observation is always in its space); the
        # conditional form is a third of builtin min/max's time (NaN passes through either way)
        return np.array([high if value > high else -high if value < -high else value
                         for value, high in zip(obs, self._high_list)], dtype=np.float32)

    def _check_action(self, action: Any) -> float:
        if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":  # the usual case, fast
            u = float(action[0])
            if 0.0 <= u <= 1.0:
                return u
        a = real_array(action, "QuarterCarSemiActive: action")
        if a.size != 1 or a.ndim > 1:
            raise ValueError(f"QuarterCarSemiActive: action = {brief(action)} of shape {a.shape} must have shape (1,) "
                             "(the valve command)")
        u = float(a.reshape(()))
        if not 0.0 <= u <= 1.0:  # False for NaN
            raise ValueError(f"QuarterCarSemiActive: action = {u!r} must be a valve command in [0, 1]")
        return u

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        u, taken, left = self._hold_action(action)  # left: the car bottomed out through a stop
        drive = self._drive
        if taken > 0:
            terms = _reward_terms(drive.samples, (drive.steps_done - taken) * _WIDTH, taken, self._filter.sos,
                                  self._filter._state, self._travel_geometry)
        else:
            terms = (0.0, 0.0, 0.0)
        reward, terminated, truncated, info = self._end_step(terms, left, u)
        obs = self._observe() if drive.steps_done else np.zeros(self._high.size, dtype=np.float32)
        return obs, reward, terminated, truncated, info


def make_env(**kwargs: Any) -> gym.Env:
    """gymnasium's entry point of ``qcar/QuarterCarSemiActive-v*``: the env of ``kwargs``.

    A plain function rather than the class, so that ``gymnasium.make`` does not read the
    class's render modes and answer ``render_mode="human"`` with its pygame window wrapper
    (whose error, at the first reset, is that pygame is not installed): the env itself
    refuses it, naming the modes it has. ``"rgb_array_list"`` is the ``"rgb_array"`` env in
    gymnasium's ``RenderCollection``, as ``gymnasium.make`` would build it.
    """
    return make_semi_active_env(QuarterCarSemiActiveEnv, kwargs)
