"""Rating a measured recording: closed forms of sines, the simulated run's own figures, the
refusals of bad recordings, MDF and the command line.

Every recording here is written by the test itself: CSV into tmp_path, MDF by asammdf.
"""

import csv
import json
import math
import sys
from fractions import Fraction

import numpy as np
import pytest

from qcar.envs.metrics import weighting_response
from qcar.studies import commands
from qcar.studies.cli import main
from qcar.studies.commands import rate as rate_command
from qcar.studies.rate import (MDF_EXTRA, MIN_SAMPLING_RATE, RESULT_COLUMNS, STANDARD_GRAVITY, load_recording,
                               rate_recording)

G = 9.81  # a static 1 g on the vertical channel, as an accelerometer records it

# The weighting is applied exactly, bin by bin of an FFT (qcar.envs.metrics.weighted): a
# sine's weighted RMS carries no discretisation error of a digital filter at any frequency
# below Nyquist, at 250 Hz sampling up to 80 Hz as at 1 kHz. What remains is the start-up of
# the 0.4 Hz band limit (a Butterworth pair, decaying as exp(-0.707 * 2 pi 0.4 t)), of which
# 1.4e-4 is left after the 5 s skipped and less in the mean square: measured a_w and VDV
# within 3.3e-6, MTVV within 2.5e-5 (its first window still holds some), at 0.5-80 Hz.
SINE_RTOL = 1e-4


def write_csv(path, time, columns, fmt="%.17g"):
    """A CSV recording: a header row (time, then ``columns``' names), a row per sample; 17
    significant digits keep every float64 as it was."""
    names = ["time", *columns]
    np.savetxt(path, np.column_stack([time, *columns.values()]), delimiter=",", header=",".join(names), comments="",
               fmt=fmt)
    return path


def sine(t, amplitude, frequency):
    return amplitude * np.sin(2 * math.pi * frequency * t)


def times(rate, duration):
    return np.arange(int(round(duration * rate))) / rate


# ---- closed forms ------------------------------------------------------------------------------


@pytest.mark.parametrize("rate, frequency", [(1000.0, 0.5), (1000.0, 5.0), (1000.0, 16.0), (MIN_SAMPLING_RATE, 80.0)])
def test_a_sine_on_z_rates_to_the_weighting_times_its_rms(tmp_path, rate, frequency):
    amplitude, duration, skip = 1.2, 35.0, 5.0
    t = times(rate, duration)
    path = write_csv(tmp_path / "seat.csv", t, {"z": G + sine(t, amplitude, frequency)})
    rating = rate_recording(load_recording(path), skip=skip)
    z = rating.axes["z"]
    weighted_amplitude = abs(weighting_response(frequency, "Wk")) * amplitude
    assert z["weighting"] == "Wk" and rating.recording.sampling_rate == pytest.approx(rate, rel=1e-12)
    assert z["a_w"] == pytest.approx(weighted_amplitude / math.sqrt(2), rel=SINE_RTOL)
    # the 1 s running RMS of a steady sine is its RMS wherever the window lies
    assert z["mtvv"] == pytest.approx(weighted_amplitude / math.sqrt(2), rel=SINE_RTOL)
    # VDV = (int a_w^4 dt)^(1/4) = (3 T / 8)^(1/4) A_w over whole periods of the rated span T
    rated = duration - skip
    assert rating.rated_duration == pytest.approx(rated, rel=1e-12)
    assert z["vdv"] == pytest.approx((3 * rated / 8) ** 0.25 * weighted_amplitude, rel=SINE_RTOL)
    # a sine's crest factor is sqrt 2. Sampled at f / rate = p / q (lowest terms), the samples
    # fall on q phases 2 pi / q apart, so its peak is missed by at most 1 - cos(pi / q)
    q = Fraction(frequency / rate).limit_denominator(10**6).denominator
    assert z["crest_factor"] == pytest.approx(math.sqrt(2), rel=1 - math.cos(math.pi / q) + SINE_RTOL)
    assert z["basic_method_valid"] and z["mtvv_over_a_w"] == pytest.approx(1.0, abs=1e-4)
    # one axis, factor 1: a_v is its a_w
    assert rating.vibration_total_value == pytest.approx(z["a_w"], rel=1e-12)


def test_the_static_1_g_changes_no_figure(tmp_path):
    # the band-limiting high-pass takes the 1 g out; its step at t = 0 (the weighting takes
    # the record for zero before it) is taken off with the mean, so even MTVV and the crest
    # factor, which the start-up of a 1 g step would set, agree
    from qcar.envs.metrics import comfort_figures, weighted

    t = times(1000.0, 20.0)
    vibration = sine(t, 0.8, 4.0) + sine(t, 0.3, 11.0)
    with_g = rate_recording(load_recording(write_csv(tmp_path / "g.csv", t, {"z": G + vibration})))
    without = rate_recording(load_recording(write_csv(tmp_path / "no_g.csv", t, {"z": vibration})))
    for key in ("a_w", "mtvv", "vdv", "crest_factor"):
        assert with_g.axes["z"][key] == pytest.approx(without.axes["z"][key], rel=1e-9), key
    # weighted as recorded, the 1 g's step would rate as a shock at the start
    raw = comfort_figures(weighted(G + vibration, 1e-3, "Wk"), 1e-3)
    assert raw["mtvv_m_s2"] > 2 * with_g.axes["z"]["mtvv"] and not raw["basic_method_valid"]


def test_two_axes_combine_to_the_vibration_total_value(tmp_path):
    t = times(1000.0, 30.0)
    (ax, fx), (az, fz) = (0.6, 1.0), (1.0, 6.3)
    path = write_csv(tmp_path / "seat.csv", t, {"x": sine(t, ax, fx), "z": G + sine(t, az, fz)})
    recording = load_recording(path)
    expected = {"x": abs(weighting_response(fx, "Wd")) * ax / math.sqrt(2),
                "z": abs(weighting_response(fz, "Wk")) * az / math.sqrt(2)}
    for purpose, k in (("comfort", {"x": 1.0, "z": 1.0}), ("health", {"x": 1.4, "z": 1.0})):
        rating = rate_recording(recording, purpose=purpose, skip=5.0)
        for axis in "xz":
            f = rating.axes[axis]
            assert f["a_w"] == pytest.approx(expected[axis], rel=SINE_RTOL), (purpose, axis)
            assert f["factor"] == k[axis] and f["k_a_w_m_s2"] == pytest.approx(k[axis] * f["a_w"], rel=1e-12)
        # ISO 2631-1 8.2.3 / 7.2.3: a_v = sqrt(sum (k a_w)^2), from the figures and in closed form
        assert rating.vibration_total_value == pytest.approx(
            math.sqrt(sum((k[a] * rating.axes[a]["a_w"]) ** 2 for a in "xz")), rel=1e-12)
        assert rating.vibration_total_value == pytest.approx(
            math.sqrt(sum((k[a] * expected[a]) ** 2 for a in "xz")), rel=SINE_RTOL)
    comfort = rate_recording(recording, skip=5.0)
    # a_v = 0.86 m/s^2: in the overlap of two of Annex C's bands
    assert comfort.vibration_total_value == pytest.approx(0.861, abs=1e-3)
    assert comfort.reaction == "fairly uncomfortable / uncomfortable"
    assert rate_recording(recording, purpose="health").reaction is None


def test_rotational_axes_are_left_out_of_health(tmp_path):
    t = times(1000.0, 12.0)
    path = write_csv(tmp_path / "seat.csv", t, {"acc_z": sine(t, 1.0, 5.0), "pitch_acc": sine(t, 0.5, 1.0)})
    recording = load_recording(path, {"z": "acc_z", "pitch": "pitch_acc"})
    comfort, health = rate_recording(recording, skip=2.0), rate_recording(recording, purpose="health", skip=2.0)
    assert comfort.axes["pitch"]["weighting"] == "We" and comfort.axes["pitch"]["factor"] == 0.4
    assert comfort.vibration_total_value == pytest.approx(math.hypot(comfort.axes["z"]["a_w"],
                                                                     0.4 * comfort.axes["pitch"]["a_w"]), rel=1e-12)
    assert health.axes["pitch"]["factor"] is None and health.axes["pitch"]["k_a_w_m_s2"] is None
    assert health.vibration_total_value == pytest.approx(health.axes["z"]["a_w"], rel=1e-12)
    assert health.highest_axis == "z" and any("pitch left out" in n for n in health.notes)
    refused(path, "pitch only", "translational axes x, y, z", axes={"pitch": "pitch_acc"}, purpose="health")


def test_a_simulated_run_rates_as_its_ride_summary(tmp_path):
    import dataclasses

    from qcar.envs import QuarterCar, iso8608_road, vehicle_preset
    from qcar.envs.metrics import ride_summary

    run = QuarterCar().run(iso8608_road("C", 400.0, seed=7), 20.0, 8.0)
    keys = (("a_w", "a_w_m_s2"), ("vdv", "vdv_m_s1_75"), ("mtvv", "mtvv_m_s2"), ("crest_factor", "crest_factor"))
    # rate_recording takes a channel's mean off before weighting (a recording's level before
    # it began is unknown); the run's body acceleration with its mean off is a signal both
    # weight as it is. One implementation: the same weighting and figures of the same
    # samples, equal to round-off (dt is the mean step of the written time column)
    signal = run.body_acceleration - np.mean(run.body_acceleration)
    path = write_csv(tmp_path / "run.csv", run.time, {"body_acceleration_m_s2": signal})
    z = rate_recording(load_recording(path, {"z": "body_acceleration_m_s2"}), skip=2.0).axes["z"]
    expected = ride_summary(dataclasses.replace(run, body_acceleration=signal), vehicle_preset(), skip=2.0)
    for key, theirs in keys:
        assert z[key] == pytest.approx(expected[theirs], rel=1e-10), key
    assert z["basic_method_valid"] == expected["basic_method_valid"]
    # the run as simulated starts from rest and its mean (-0.018 m/s^2 here) is vibration, not
    # a static level: taken off, it starts the weighting with a step, whose start-up has all
    # but died out after the 2 s skipped (measured: a_w 1.6e-9, VDV 6.3e-7, MTVV 1.1e-7 and
    # the crest factor, a single sample's peak, 2.2e-5 apart)
    path = write_csv(tmp_path / "raw.csv", run.time, {"z": run.body_acceleration})
    rating = rate_recording(load_recording(path), skip=2.0)
    expected = ride_summary(run, vehicle_preset(), skip=2.0)
    for key, theirs in keys:
        assert rating.axes["z"][key] == pytest.approx(expected[theirs], rel=1e-4), key
    assert rating.reaction == expected["comfort"]


# ---- bad recordings ----------------------------------------------------------------------------


def write_lines(path, lines):
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def good_lines(rate=1000.0, duration=2.0):
    t = times(rate, duration)
    return ["time,z"] + [f"{ti:.6f},{0.1 * math.sin(20 * ti):.6f}" for ti in t]


def refused(path, *words, **kwargs):
    """``path`` is refused by load_recording (then rate_recording) in one line holding ``words``."""
    with pytest.raises(ValueError) as caught:
        rate_recording(load_recording(path, **{k: v for k, v in kwargs.items() if k not in ("skip", "purpose")}),
                       skip=kwargs.get("skip", 0.0), purpose=kwargs.get("purpose", "comfort"))
    message = str(caught.value)
    assert "\n" not in message
    for word in words:
        assert word in message, (word, message)
    return message


def test_bad_cells_are_refused_naming_the_line_and_the_value(tmp_path):
    for cell, words in (("abc", ("line 5", "column 'z'", "'abc' is not a number")),
                        ("", ("line 5", "column 'z'", "an empty cell")),
                        ("nan", ("line 5", "'nan' is not a finite number")),
                        ("-inf", ("line 5", "'-inf' is not a finite number"))):
        lines = good_lines()
        lines[4] = lines[4].split(",")[0] + "," + cell
        refused(write_lines(tmp_path / "bad.csv", lines), str(tmp_path / "bad.csv"), *words)
    lines = good_lines()
    lines[6] = "abc,0.1"
    refused(write_lines(tmp_path / "bad.csv", lines), "line 7", "column 'time'", "'abc'")
    lines = good_lines()
    lines[3] += ",7"
    refused(write_lines(tmp_path / "bad.csv", lines), "line 4", "3 cells, the header has 2")


def test_bad_time_columns_are_refused_naming_the_time(tmp_path):
    lines = good_lines()
    lines[10], lines[11] = lines[11], lines[10]  # unsorted
    refused(write_lines(tmp_path / "t.csv", lines), "line 12", "time 0.009 s is before", "0.01 s")
    lines = good_lines()
    lines[11] = "0.009000," + lines[11].split(",")[1]  # repeated
    refused(write_lines(tmp_path / "t.csv", lines), "line 12", "0.009 s repeats")
    lines = good_lines()
    del lines[500:520]  # 20 samples lost after t = 0.498 s
    refused(write_lines(tmp_path / "t.csv", lines), "line 501", "a gap of 0.021 s after t = 0.498 s",
            "median step is 0.001 s")
    lines = good_lines()
    lines[300] = "0.299050," + lines[300].split(",")[1]  # one sample 5 % of a step late
    message = refused(write_lines(tmp_path / "t.csv", lines), "line 301", "not uniform", "not resampled")
    assert "5 % off the median step 0.001 s" in message


def test_a_rate_too_low_for_the_band_is_refused(tmp_path):
    path = write_lines(tmp_path / "slow.csv", good_lines(rate=200.0, duration=5.0))
    refused(path, "sampled at 200 Hz", "below the 250 Hz", "80 Hz")
    load_recording(write_lines(tmp_path / "ok.csv", good_lines(rate=250.0, duration=5.0)))  # the limit is rated


def test_a_record_too_short_for_mtvv_is_refused_and_a_short_one_noted(tmp_path):
    refused(write_lines(tmp_path / "short.csv", good_lines(duration=0.8)), "0.8 s", "1 s window of MTVV")
    path = write_lines(tmp_path / "ok.csv", good_lines(duration=3.0))
    refused(path, "0.5 s after a skip of 2.5 s", "1 s window of MTVV", skip=2.5)
    rating = rate_recording(load_recording(path))
    assert any("shorter than this tool's 227 s guideline" in n for n in rating.notes)


def test_a_z_channel_in_g_is_refused_unless_said(tmp_path):
    t = times(1000.0, 12.0)
    in_g = write_csv(tmp_path / "g.csv", t, {"z": 1.0 + sine(t, 0.1, 5.0)})
    refused(in_g, "column 'z'", "mean 1", "looks like", "--units g")
    converted = rate_recording(load_recording(in_g, units="g"), skip=2.0)
    assert converted.recording.units == {"z": "g"}
    # converted with g_n: the a_w of 0.1 g at 5 Hz
    assert converted.axes["z"]["a_w"] == pytest.approx(
        abs(weighting_response(5.0, "Wk")) * 0.1 * STANDARD_GRAVITY / math.sqrt(2), rel=SINE_RTOL)
    in_ms2 = write_csv(tmp_path / "ms2.csv", t, {"z": G + sine(t, 1.0, 5.0)})
    refused(in_ms2, "mean 9.8", "about 1 g in m/s^2", units="g")
    # an m/s^2 channel whose mean happens to be about 1 is taken as said
    assert load_recording(in_g, units="m/s2").units == {"z": "m/s^2"}


def test_bad_files_columns_and_options_are_refused(tmp_path):
    good = write_lines(tmp_path / "ok.csv", good_lines())
    refused(tmp_path / "missing.csv", "missing.csv: no such file")
    refused(write_lines(tmp_path / "ok.xlsx", good_lines()), "unknown format '.xlsx'")
    refused(write_lines(tmp_path / "empty.csv", ["# only a comment"]), "empty (no header row)")
    refused(write_lines(tmp_path / "header.csv", ["time,z"]), "0 data rows")
    refused(write_lines(tmp_path / "one.csv", ["time"] + ["0.0"] * 5), "has one column")
    refused(write_lines(tmp_path / "no_time.csv", ["when,z", "0,0", "1,0"]), "no time column", "--time")
    refused(write_lines(tmp_path / "no_axis.csv", ["time,acc", "0,0", "1,0"]), "no channel named x, y, z",
            "'acc'", "--axis")
    refused(good, "no column 'acc_z' for axis z", "'time', 'z'", axes={"z": "acc_z"})
    refused(good, "axis 'w': unknown", axes={"w": "z"})
    refused(good, "is the time", axes={"z": "time"})
    refused(good, "units 'kg': unknown", units="kg")
    with pytest.raises(ValueError, match="purpose 'sleep': unknown"):
        rate_recording(load_recording(good), purpose="sleep")
    # a logger's export: a comment, semicolons, a time column with its unit, a delimiter at
    # each line's end, Windows line ends
    t = times(1000.0, 2.0)
    lines = ["# logger v1", "Time [s];acc_z;"] + [f"{ti:.6f};{math.sin(30 * ti):.6f};" for ti in t]
    (tmp_path / "semi.csv").write_bytes(("\r\n".join(lines) + "\r\n").encode())
    recording = load_recording(tmp_path / "semi.csv", {"z": "acc_z"})
    assert recording.samples == t.size and recording.start_time == 0.0 and recording.dt == pytest.approx(1e-3)


# ---- MDF ---------------------------------------------------------------------------------------


def test_mdf_without_asammdf_names_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "asammdf", None)  # an import of it fails, as where it is missing
    path = tmp_path / "run.mf4"
    path.write_bytes(b"not read")
    message = refused(path, "asammdf", MDF_EXTRA)
    assert message.startswith(str(path))


def test_mdf_is_read_as_its_csv(tmp_path):
    asammdf = pytest.importorskip("asammdf", reason="the [mdf] extra (asammdf) is not installed")
    t = times(500.0, 12.0)
    z, x = G + sine(t, 1.0, 5.0), sine(t, 0.05, 1.0)  # x declared in g
    mdf = asammdf.MDF(version="4.10")
    mdf.append([asammdf.Signal(z, t, name="acc_z", unit="m/s^2"), asammdf.Signal(x, t, name="acc_x", unit="g")])
    slow = t[::2]
    mdf.append([asammdf.Signal(np.sin(slow), slow, name="slow", unit="m/s^2")])
    path = tmp_path / "run.mf4"
    mdf.save(path, overwrite=True)
    mdf.close()
    recording = load_recording(path, {"z": "acc_z", "x": "acc_x"})
    assert recording.units == {"z": "m/s^2", "x": "g"} and recording.sampling_rate == pytest.approx(500.0)
    from_csv = load_recording(write_csv(tmp_path / "run.csv", t, {"acc_z": z, "acc_x": x}),
                              {"z": "acc_z", "x": "acc_x"}, units="m/s2")
    mdf_rating, csv_rating = rate_recording(recording, skip=2.0), rate_recording(from_csv, skip=2.0)
    assert mdf_rating.axes["z"]["a_w"] == pytest.approx(csv_rating.axes["z"]["a_w"], rel=1e-12)
    # the declared g converted with g_n
    assert mdf_rating.axes["x"]["a_w"] == pytest.approx(STANDARD_GRAVITY * csv_rating.axes["x"]["a_w"], rel=1e-12)
    refused(path, "'acc_z'", "'slow'", "not sampled alike", axes={"z": "acc_z", "x": "slow"})
    refused(path, "no channel 'nope' for axis z", axes={"z": "nope"})
    bad = tmp_path / "bad.mf4"
    bad.write_text("time,z\n0,0\n", encoding="utf-8")
    refused(bad, "not an MDF file asammdf can read")


# ---- the command line --------------------------------------------------------------------------


@pytest.fixture
def qcar(monkeypatch):
    """``qcar ARGV`` with the rate command registered (whether or not the CLI lists it yet)."""
    monkeypatch.setitem(commands.COMMANDS, "rate", rate_command)

    def run(argv):
        try:
            return main(argv)
        except SystemExit as stop:
            return stop.code

    return run


def test_cli_writes_its_files(qcar, tmp_path, capsys):
    t = times(1000.0, 20.0)
    path = write_csv(tmp_path / "seat.csv", t, {"acc_x": sine(t, 0.4, 2.0), "acc_z": G + sine(t, 1.0, 5.0)})
    out = tmp_path / "out"
    assert qcar(["rate", str(path), "--axis", "z=acc_z", "--axis", "x=acc_x", "--skip", "2",
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "vibration total value a_v" in printed and "Annex C" in printed and "acc_z" in printed
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == RESULT_COLUMNS and [r["axis"] for r in rows] == ["z", "x"]
    assert float(rows[0]["a_w_m_s2_or_rad_s2"]) == pytest.approx(
        abs(weighting_response(5.0, "Wk")) / math.sqrt(2), rel=SINE_RTOL)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["purpose"] == "comfort" and summary["skip_s"] == 2.0 and not summary["interrupted"]
    assert summary["recording"]["channels"] == {"z": "acc_z", "x": "acc_x"}
    assert summary["vibration_total_value_m_s2"] == pytest.approx(
        math.hypot(*(float(r["k_a_w_m_s2"]) for r in rows)), rel=1e-12)
    assert (out / "rate.png").stat().st_size > 10_000


def test_cli_refuses_in_one_line(qcar, tmp_path, capsys):
    good = write_lines(tmp_path / "ok.csv", good_lines())
    slow = write_lines(tmp_path / "slow.csv", good_lines(rate=100.0, duration=5.0))
    for argv, words in ((["rate", str(tmp_path / "none.csv")], ["RECORDING", "none.csv", "no such file"]),
                        (["rate", str(good), "--axis", "z"], ["--axis", "'z' is not AXIS=CHANNEL"]),
                        (["rate", str(good), "--axis", "q=z"], ["--axis", "unknown axis 'q'"]),
                        (["rate", str(good), "--axis", "z=z", "--axis", "z=time"], ["--axis z=time", "already"]),
                        (["rate", str(good), "--skip", "-1"], ["--skip", "-1"]),
                        (["rate", str(good), "--skip", "1.5"], ["--skip 1.5 s", "1 s window of MTVV"]),
                        (["rate", str(slow)], ["slow.csv", "sampled at 100 Hz"]),
                        (["rate", str(good), "--units", "mg"], ["--units", "mg"])):
        assert qcar([*argv, "--out", str(tmp_path / "out")]) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert err[-1].startswith("qcar rate: error:") and "Traceback" not in "".join(err), err
        for word in words:
            assert word in err[-1], (word, err[-1])
    assert not (tmp_path / "out" / "results.csv").exists()  # nothing written for a refused recording
