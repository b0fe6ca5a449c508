"""The MuJoCo world: the quarter car, its roads, the ride measurements, the batch engine, the gym
env (single and vector) and the semi-active controllers.

Quick start::

    from qcar.envs import QuarterCar, iso8608_road
    car = QuarterCar()                                  # passenger car, dynamic hydraulic damper
    run = car.run(iso8608_road("C", 500.0, seed=1), speed=20.0, duration=20.0)
    run.body_acceleration, run.tyre_force               # named time histories (SI units)

Dependency arrows: ``damper`` <- ``envs`` <- ``studies``.
"""

import mujoco as _mujoco

from .roads import (
    EVENTS,
    ISO8608_CLASSES,
    RoadEvent,
    RoadProfile,
    band_rms,
    default_event,
    envelope,
    event_road,
    flat_road,
    iso8608_psd,
    iso8608_road,
    load_profile_csv,
)
from .simulator import RECORD, Drive, QuarterCar, RunResult
from .vehicle import VehicleParameters, build_model, load_vehicle, vehicle_preset, vehicle_preset_names
from .full_car import FullCarParameters, build_full_car_model, full_car_preset, load_full_car
from .full_car_simulator import FullCar, FullCarResult, full_car_ride_summary
from .crg import load_crg
from .two_track import (
    TwoTrackRoad,
    envelope_two_track,
    event_two_track,
    iso8608_two_track,
    isotropic_coherence,
    load_two_track_csv,
)
from .seat import (
    SeatParameters,
    seat_accelerations,
    seat_effective_amplitude_transmissibility,
    seat_response,
    seat_ride_summary,
    seat_transmissibility,
)

__all__ = [
    "EVENTS",
    "ISO8608_CLASSES",
    "Drive",
    "QuarterCar",
    "RECORD",
    "RoadEvent",
    "RoadProfile",
    "RunResult",
    "VehicleParameters",
    "band_rms",
    "build_model",
    "default_event",
    "envelope",
    "event_road",
    "flat_road",
    "iso8608_psd",
    "iso8608_road",
    "load_profile_csv",
    "load_vehicle",
    "vehicle_preset",
    "vehicle_preset_names",
    "FullCarParameters",
    "build_full_car_model",
    "FullCar",
    "load_crg",
    "FullCarResult",
    "full_car_ride_summary",
    "full_car_preset",
    "load_full_car",
    "TwoTrackRoad",
    "envelope_two_track",
    "event_two_track",
    "iso8608_two_track",
    "isotropic_coherence",
    "load_two_track_csv",
    "SeatParameters",
    "seat_accelerations",
    "seat_effective_amplitude_transmissibility",
    "seat_response",
    "seat_ride_summary",
    "seat_transmissibility",
]

# the semi-active control environment, registered once per process
from gymnasium.envs.registration import register as _register
from gymnasium.envs.registration import registry as _registry

# v1: the semi-active CDC damper (the env's default); v0: the paper's passive damper, whose
# adjustable element is its R-C bypass (it softens the rebound only)
for _version, _damper in (("v1", None), ("v0", "passenger_car")):
    if f"qcar/QuarterCarSemiActive-{_version}" not in _registry:
        _register(
            id=f"qcar/QuarterCarSemiActive-{_version}",
            entry_point="qcar.envs.semi_active:make_env",  # the env; it refuses render_mode="human" itself
            # gymnasium.make_vec(..., vectorization_mode="vector_entry_point")
            vector_entry_point="qcar.envs.vector:QuarterCarSemiActiveVectorEnv",
            max_episode_steps=1000,  # 10 s at the default 100 Hz control rate (the env's episode_duration)
            kwargs={} if _damper is None else {"damper_params": _damper},
        )


# the full car: one command per corner (the CDC damper at each), reward at the driver's seat
if "qcar/FullCarSemiActive-v0" not in _registry:
    _register(
        id="qcar/FullCarSemiActive-v0",
        entry_point="qcar.envs.full_car_env:make_full_car_env",
        vector_entry_point="qcar.envs.full_car_env:FullCarSemiActiveVectorEnv",
        max_episode_steps=1000,  # 10 s at the default 100 Hz control rate
    )


def _keep_mujoco_log_out_of_the_working_folder() -> None:
    """Stop MuJoCo writing ``MUJOCO_LOG.TXT`` into the current folder.

    MuJoCo's default log handler prints each warning (a NaN or a huge value in the state, an
    unstable step, a full contact buffer, ...) on stderr *and* appends it to
    ``MUJOCO_LOG.TXT`` in whatever folder the user runs from. The warning stays on stderr (it
    is not hidden); only the file goes. Errors are not affected: the Python bindings raise
    them as exceptions. A log file the user configured (another ``logfile`` in
    ``mujoco.MjLogConfig``) is left as it is; MuJoCo's config is per process.
    """
    config = getattr(_mujoco, "MjLogConfig", None)  # MuJoCo >= 4's logging API
    if config is None:
        return
    log = config.get()
    if log.logto_file and log.logfile == "MUJOCO_LOG.TXT":  # MuJoCo's default: the current folder
        log.logto_file = False
        log.set()


_keep_mujoco_log_out_of_the_working_folder()
