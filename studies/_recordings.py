"""Checks of measured time series that the readers of dyno and acceleration recordings share
(:mod:`qcar.studies.fit`, :mod:`qcar.studies.rate`)."""

from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ["GAP_FACTOR", "STEP_TOLERANCE", "sample_interval"]

GAP_FACTOR = 1.5
"""A step longer than this many median steps is a gap (a lost block of samples) [-]."""

STEP_TOLERANCE = 0.01
"""The most a time step may differ from the median step, as a fraction of it [-]: a clock
that jitters more is not uniform sampling (a time column written to too few digits looks the
same: write it to at least 1 % of the step)."""


def sample_interval(time: np.ndarray, where: Callable[[int], str], name: str, min_rate: float,
                    why_rate: str) -> float:
    """The sample interval [s] of strictly increasing, uniformly spaced time stamps [s].

    Raises
    ------
    ValueError
        Naming the sample (``where(i)``, e.g. the file and line) where the time repeats,
        goes back, jumps by more than :data:`GAP_FACTOR` median steps (a gap: never bridged)
        or strays from the median step by more than :data:`STEP_TOLERANCE` (never
        resampled), or naming ``name`` when the rate is below ``min_rate`` [Hz] (``why_rate``
        says why that rate is needed).
    """
    if time.size < 2:
        raise ValueError(f"{name}: {time.size} sample; a recording needs many")
    steps = np.diff(time)
    bad = np.flatnonzero(steps <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        if steps[i - 1] == 0.0:
            raise ValueError(f"{where(i)}: time {time[i]:.9g} s repeats the previous sample's")
        raise ValueError(f"{where(i)}: time {time[i]:.9g} s is before the previous sample's {time[i - 1]:.9g} s "
                         "(the time must increase)")
    median = float(np.median(steps))
    gaps = np.flatnonzero(steps > GAP_FACTOR * median)
    if gaps.size:
        i = int(gaps[0])
        raise ValueError(f"{where(i + 1)}: a gap of {steps[i]:.6g} s after t = {time[i]:.9g} s (the median step is "
                         f"{median:.6g} s): gaps are not bridged; use the parts before and after it separately")
    off = np.flatnonzero(np.abs(steps - median) > STEP_TOLERANCE * median)
    if off.size:
        i = int(off[0])
        raise ValueError(f"{where(i + 1)}: a step of {steps[i]:.6g} s after t = {time[i]:.9g} s, "
                         f"{100 * abs(steps[i] / median - 1):.3g} % off the median step {median:.6g} s (at most "
                         f"{100 * STEP_TOLERANCE:g} %): the sampling is not uniform, and a recording is not resampled "
                         "here; resample it to a uniform rate first")
    dt = float(time[-1] - time[0]) / (time.size - 1)
    if 1.0 / dt < min_rate:
        raise ValueError(f"{name}: sampled at {1.0 / dt:.4g} Hz, below the {min_rate:g} Hz {why_rate}")
    return dt
