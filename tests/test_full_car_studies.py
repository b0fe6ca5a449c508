"""The studies qcar ride, bump, road and freq with the full car: their files, the vehicle
selection by name and by a file's content, the freq study against its closed form, and bad
input as one line."""

import csv
import json
import math
from importlib import resources

import numpy as np
import pytest

from qcar.envs import full_car_preset, iso8608_road, vehicle_preset
from qcar.envs.full_car import CORNERS
from qcar.studies import bump, freq, ride, road
from qcar.studies.cli import main
from qcar.studies.freq import closed_form_full_car, closed_form_transmissibility, run_freq

PRESETS = resources.files("qcar.envs") / "presets"
PRESET = str(PRESETS / "full_car" / "passenger_car.toml")  # the installed package's files


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def _refused(argv, capsys, *words):
    """``qcar ARGV`` exits 2 with one error line holding every one of ``words``."""
    try:
        code = main(argv)
    except SystemExit as stop:  # argparse's own errors
        code = stop.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    line = err[-1]
    assert "error:" in line and "Traceback" not in "\n".join(err)
    for word in words:
        assert word in line, (word, line)
    return line


def _check_files(out, columns, corner_columns, cases, figures):
    """results.csv a row per case with ``columns``, corners.csv a row per case and corner with
    ``corner_columns`` (finite numbers), summary.json with both, and the PNGs."""
    rows = _rows(out / "results.csv")
    assert len(rows) == cases and list(rows[0]) == list(columns)
    corners = _rows(out / "corners.csv")
    assert list(corners[0]) == list(corner_columns)
    assert [r["corner"] for r in corners] == list(CORNERS) * cases
    first = corner_columns.index("corner") + 1
    for r in corners:
        for key in corner_columns[first:]:
            assert math.isfinite(float(r[key])), key
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is False and len(summary["corners"]) == 4 * cases
    for name in figures:
        png = (out / name).read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000, name
    return rows, corners, summary


def test_ride_with_the_full_car_reports_the_seat_and_each_corner(tmp_path, capsys):
    out = tmp_path / "ride"
    assert main(["ride", "--vehicle", "full_car", "--duration", "4", "--histories", "--out", str(out)]) == 0
    table = capsys.readouterr().out
    assert "vehicle full_car" in table and "a_v" in table and "SEAT" in table and "DLC rr" in table
    rows, corners, summary = _check_files(out, ride.FULL_CAR_COLUMNS, ride.CORNER_COLUMNS, 4,
                                          ("ride.png", "ride_corners.png"))
    assert [r["case"] for r in rows] == ["speed hump", "class B", "class C", "class D"]
    for r in rows:
        for key in ("a_w_m_s2", "a_v_m_s2", "vdv_m_s1_75", "seat_effective_amplitude_transmissibility",
                    "rms_pitch_deg", "rms_roll_deg", "iri_left_m_km"):
            assert float(r[key]) >= 0.0 and math.isfinite(float(r[key])), (r["case"], key)
        # a_v adds the floor's fore-aft and lateral and the pitch and roll axes to a_w
        assert float(r["a_v_m_s2"]) >= float(r["a_w_m_s2"])
    hump, class_c = rows[0], rows[2]
    # the hump across the lane: the symmetric car pitches but does not roll, left and right
    # alike; the rear wheels meet it a wheelbase later (a shorter record after it)
    assert float(hump["rms_pitch_deg"]) > 0.1 and float(hump["rms_roll_deg"]) < 1e-9
    fl, fr, rl, rr = (float(r["dlc"]) for r in corners[:4])
    assert fl == fr and rl == rr and rl == pytest.approx(fl, rel=1e-3)
    # two decorrelated tracks roll the body
    assert float(class_c["rms_roll_deg"]) > 0.05
    assert summary["settings"]["vehicle"] == "full_car"
    names = {p.name for p in (out / "histories").glob("*.csv")}
    assert {f"class_B_100_km_h_{c}.csv" for c in (*CORNERS, "body")} <= names
    body = np.genfromtxt(out / "histories" / "class_B_100_km_h_body.csv", delimiter=",", names=True)
    assert {"pitch_rad", "roll_rad", "seat_surface_acceleration_m_s2"} <= set(body.dtype.names)


def test_the_full_cars_left_track_is_the_quarter_cars_road():
    car = bump.make_car(full_car_preset(), None, "linear")
    two = bump.random_road(car, "C", 300.0, seed=2)
    assert np.array_equal(two.left.height, iso8608_road("C", 300.0, seed=2).height)
    assert not np.array_equal(two.left.height, two.right.height)


def test_bump_with_the_full_car_on_one_track_and_both(tmp_path, capsys):
    out = tmp_path / "bump"
    assert main(["bump", "--vehicle", "full_car", "--events", "pothole", "--speeds", "30", "--track", "left",
                 "--out", str(out)]) == 0
    assert "F_t max fl" in capsys.readouterr().out
    rows, corners, summary = _check_files(out, bump.FULL_CAR_COLUMNS, bump.CORNER_COLUMNS, 1,
                                          ("bump.png", "bump_corners.png"))
    assert rows[0]["track"] == "left" and summary["settings"]["track"] == "left"
    load = {r["corner"]: float(r["peak_tyre_load_N"]) for r in corners}
    stroke = {r["corner"]: float(r["peak_compression_m"]) for r in corners}
    # a pothole under the left wheels: they hit harder and travel further; the body rolls
    assert load["fl"] > 1.5 * load["fr"] and load["rl"] > 1.5 * load["rr"]
    assert stroke["fl"] > 2 * stroke["fr"] and stroke["rl"] > 2 * stroke["rr"]
    assert float(rows[0]["peak_roll_deg"]) > 0.1
    # across the lane (the default): no roll, left and right alike
    cases = bump.run_bump(full_car_preset(), events=["pothole"], speeds=[30.0])
    (case,) = cases
    assert case.track == "both" and case.figures["peak_roll_deg"] < 1e-9
    assert case.corners["fl"]["peak_tyre_load_N"] == pytest.approx(case.corners["fr"]["peak_tyre_load_N"], rel=1e-9)


def test_road_with_the_full_car(tmp_path, capsys):
    out = tmp_path / "road"
    assert main(["road", "--vehicle", "full_car", "--classes", "B", "--speeds", "40,80", "--duration", "4",
                 "--out", str(out)]) == 0
    assert "DLC fl" in capsys.readouterr().out
    rows, corners, _ = _check_files(out, road.FULL_CAR_COLUMNS, road.CORNER_COLUMNS, 2,
                                    ("road_psd.png", "road_speed.png", "road_corners.png"))
    assert [(r["road_class"], r["speed_km_h"]) for r in rows] == [("B", "40.0"), ("B", "80.0")]
    # faster on the same road: every corner's tyre load varies more
    for corner in CORNERS:
        slow, fast = (float(r["dlc"]) for r in corners if r["corner"] == corner)
        assert fast > slow, corner


def test_freq_with_the_full_car_writes_seat_and_corner_files(tmp_path, capsys):
    out = tmp_path / "freq"
    assert main(["freq", "--vehicle", "full_car", "--frequencies", "1.2,6", "--amplitudes", "2",
                 "--out", str(out)]) == 0
    assert "out_of_phase" in capsys.readouterr().out
    rows = _rows(out / "results.csv")
    assert list(rows[0]) == freq.FULL_CAR_COLUMNS
    assert [(r["input"], r["frequency_Hz"]) for r in rows] == [("in_phase", "1.2"), ("in_phase", "6.0"),
                                                                ("out_of_phase", "1.2"), ("out_of_phase", "6.0")]
    corners = _rows(out / "corners.csv")
    assert len(corners) == 16 and list(corners[0]) == freq.CORNER_COLUMNS
    for name in ("freq.png", "freq_corners.png"):
        assert (out / name).stat().st_size > 20_000


def test_the_full_car_closed_form_in_phase_is_the_quarter_car():
    # the preset's corners are the quarter car: a road that meets all four wheels in phase
    # heaves the car as the 2-DOF quarter car, whatever the bars and the pitch inertia
    full, quarter = full_car_preset(), vehicle_preset()
    for f in (0.7, 1.16, 4.0, 11.7, 25.0):
        got = closed_form_full_car(full, 1500.0, f, full.geometry.wheelbase)
        body, stroke, tyre = closed_form_transmissibility(quarter, 1500.0, f)
        assert got["heave_acceleration"] == pytest.approx(body, rel=1e-9)
        assert got["stroke"] == pytest.approx((stroke,) * 4, rel=1e-9)
        assert got["tyre_load"] == pytest.approx((tyre,) * 4, rel=1e-9)
        assert got["pitch_acceleration"] < 1e-9 * body


def test_full_car_freq_matches_its_closed_form_within_one_percent():
    """The linear fidelity is the reference damper at each corner: the simulated seat, heave
    (in phase) and pitch (out of phase) accelerations and each corner's stroke and tyre load
    against the closed-form linear 7-DOF car, 0.5-20 Hz."""
    points = run_freq(full_car_preset(), fidelity="linear", frequencies=[0.5, 1.16, 3.0, 8.0, 12.0, 20.0],
                      amplitudes=[0.001])
    assert len(points) == 12 and {p.input for p in points} == {"in_phase", "out_of_phase"}
    worst = 0.0
    for p in points:
        ref = p.reference
        main_axis = "heave_acceleration" if p.input == "in_phase" else "pitch_acceleration"
        pairs = [(p.seat_acceleration, ref["seat_acceleration"]), (getattr(p, main_axis), ref[main_axis]),
                 *zip(p.stroke, ref["stroke"]), *zip(p.tyre_load, ref["tyre_load"])]
        for got, expected in pairs:
            worst = max(worst, abs(got / expected - 1.0))
            assert got == pytest.approx(expected, rel=0.01), (p.input, p.frequency)
        # the wheelbase filter: in phase the symmetric car does not pitch, out of phase it does not heave
        other = "pitch_acceleration" if p.input == "in_phase" else "heave_acceleration"
        assert getattr(p, other) < 1e-9 * getattr(p, main_axis) and ref[other] < 1e-9 * ref[main_axis]
    assert worst < 0.01


def test_a_full_car_file_is_taken_by_its_tables(tmp_path, capsys):
    text = open(PRESET, encoding="utf-8").read().replace("anti_roll_bar_rate = 16000.0", "anti_roll_bar_rate = 0.0")
    path = tmp_path / "soft_bar.toml"
    path.write_text(text.replace('name = "full_car"\n', ""), encoding="utf-8")
    out = tmp_path / "bump"
    assert main(["bump", "--vehicle", str(path), "--events", "pothole", "--speeds", "30", "--track", "right",
                 "--out", str(out)]) == 0
    capsys.readouterr()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"]["vehicle"] == "soft_bar" and (out / "corners.csv").exists()
    # a quarter-car file is still the quarter car; its run clears the full car's files
    quarter = tmp_path / "quarter.toml"
    quarter.write_text((PRESETS / "passenger_car.toml").read_text(encoding="utf-8"), encoding="utf-8")
    assert main(["bump", "--vehicle", str(quarter), "--events", "pothole", "--speeds", "30", "--out", str(out)]) == 0
    capsys.readouterr()
    assert list(_rows(out / "results.csv")[0]) == bump.COLUMNS
    assert not (out / "corners.csv").exists() and not (out / "bump_corners.png").exists()


def test_a_wrong_vehicle_file_is_refused_naming_it_and_the_problem(tmp_path, capsys):
    neither = tmp_path / "neither.toml"
    neither.write_text("[tyre]\nrate = 2e5\n[wheels]\ncount = 4\n", encoding="utf-8")
    _refused(["ride", "--vehicle", str(neither), "--out", str(tmp_path / "o")], capsys, str(neither),
             "neither a quarter-car nor a full-car parameter file", "[body] and [geometry]", "[tyre], [wheels]")
    bad = tmp_path / "bad_full.toml"
    bad.write_text(open(PRESET, encoding="utf-8").read().replace("cg_to_front_axle = 1.35", "cg_to_front_axle = 3.0"),
                   encoding="utf-8")
    _refused(["road", "--vehicle", str(bad), "--out", str(tmp_path / "o")], capsys, str(bad),
             "body.cg_to_front_axle = 3.0", "geometry.wheelbase")
    _refused(["freq", "--vehicle", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")], capsys,
             "missing.toml", "no such file", "full_car")


@pytest.mark.parametrize(("argv", "words"), [
    (["bump", "--track", "left"], ("--track left", "quarter car", "full car")),
    (["bump", "--vehicle", "full_car", "--track", "middle"], ("--track", "invalid choice: 'middle'")),
    (["control", "--vehicle", "full_car"], ("--vehicle full_car", "qcar control takes a quarter car")),
    (["view", "--vehicle", PRESET], (PRESET, "qcar view takes a quarter car")),
])
def test_bad_input_is_one_line(argv, words, tmp_path, capsys, monkeypatch):
    import qcar.studies.bump

    monkeypatch.setattr(qcar.studies.bump, "run_bump", lambda *a, **k: pytest.fail("the study started"))
    out = [] if argv[0] == "view" else ["--out", str(tmp_path / "o")]
    _refused([*argv, *out], capsys, *words)


def test_bump_puts_the_event_ahead_of_the_front_axle_whatever_the_wheelbase():
    # a long wheelbase (5.6 m) must not start the front axle on the event: the front wheels
    # meet it 5 m after their start, as the quarter car's wheel does, the rear a wheelbase later
    from qcar.envs import full_car_preset
    from qcar.studies.bump import run_bump

    long = full_car_preset().replace(**{"geometry.wheelbase": 5.6, "body.cg_to_front_axle": 2.8})
    case = run_bump(vehicle=long, fidelity="linear", events=("speed_hump",), speeds=(36.0,), contact_length=0.0)[0]
    speed = 10.0  # 36 km/h
    for corner, reach in ((0, 5.0), (2, 5.0 + 5.6)):
        rising = case.run.time[np.flatnonzero(case.run.road_height[corner] > 0.0)[0]]
        assert rising == pytest.approx(reach / speed, abs=2e-3)  # one physics step of road sampling
