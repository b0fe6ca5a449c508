"""OpenCRG road files (qcar.envs.crg) and roads of one's own in the ride, road and bump studies.

The CRG files are written here, by pycrg's own writer, with a known surface: a sine along the
reference line plus a linear cross-slope, z(u, v) = A sin(2 pi u / L) + s v. OpenCRG keeps the
grid in single precision, so heights at the grid's nodes match the formula to its round-off
(about 1e-9 m here); between nodes OpenCRG interpolates linearly, which is exact across the
road (z is linear in v) and along it within A (2 pi / L)^2 du^2 / 8.
"""

import csv
import json
import math
import re
import sys

import numpy as np
import pytest

from qcar.envs.roads import RoadProfile
from qcar.envs.two_track import TwoTrackRoad
from qcar.studies.bump import own_road, read_road_file, run_bump
from qcar.studies.cli import main
from qcar.studies.ride import run_ride

AMPLITUDE, WAVELENGTH, CROSS_SLOPE = 0.01, 5.0, 0.02  # m, m, m/m
DU = 0.05  # m between cross sections
V = np.linspace(-1.5, 1.5, 31)  # long sections every 0.1 m, a 3 m wide road
TRACK = 1.56  # m: the tracks at v = +-0.78 m lie between long sections


def surface(u, v):
    return AMPLITUDE * np.sin(2.0 * math.pi * np.asarray(u) / WAVELENGTH) + CROSS_SLOPE * np.asarray(v)


def write_crg(path, length=40.0, *, fmt="LDFI", u0=0.0, z=None, **kwargs):
    """A CRG file of the known surface (or of ``z``) by pycrg's writer; returns the path."""
    pycrg = pytest.importorskip("pycrg")
    u = u0 + DU * np.arange(int(round(length / DU)) + 1)
    grid = surface(u[:, None], V[None, :]) if z is None else z
    pycrg.write(path, grid, DU, V, u0=u0, fmt=fmt, comment="qcar test surface", mods={}, **kwargs)
    return path


def text_crg(tmp_path, name, edit):
    """A text (LDFI) CRG file of the known surface with ``edit`` applied to its text."""
    path = write_crg(tmp_path / "good.crg")
    bad = tmp_path / name
    bad.write_text(edit(path.read_text()))
    return bad


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# ---- the reader -------------------------------------------------------------------------------


@pytest.mark.parametrize("fmt", ["LDFI", "KRBI"])
def test_centre_line_and_tracks_match_the_surface(tmp_path, fmt):
    from qcar.envs.crg import load_crg

    path = write_crg(tmp_path / f"road_{fmt}.crg", fmt=fmt, u0=100.0)
    centre = load_crg(path)
    assert isinstance(centre, RoadProfile)
    # distances from the data's start on the file's own u increment
    np.testing.assert_allclose(centre.distance, DU * np.arange(801), atol=1e-9)
    u = 100.0 + centre.distance
    assert np.max(np.abs(centre.height - surface(u, 0.0))) < 1e-8
    tracks = load_crg(path, track_width=TRACK)
    assert isinstance(tracks, TwoTrackRoad)
    # OpenCRG's v is positive to the left: the left track is the higher on this cross-slope
    assert np.max(np.abs(tracks.left.height - surface(u, +TRACK / 2))) < 1e-8
    assert np.max(np.abs(tracks.right.height - surface(u, -TRACK / 2))) < 1e-8
    np.testing.assert_allclose(tracks.left.height - tracks.right.height, CROSS_SLOPE * TRACK, atol=1e-8)


def test_resampled_between_cross_sections(tmp_path):
    from qcar.envs.crg import load_crg

    road = load_crg(write_crg(tmp_path / "road.crg"), track_width=TRACK, dx=0.02)
    assert road.distance[1] - road.distance[0] == pytest.approx(0.02)
    assert road.distance[-1] == pytest.approx(40.0)
    # linear interpolation along u: within A (2 pi / L)^2 du^2 / 8 (4.9e-6 m) of the sine
    bound = AMPLITUDE * (2 * math.pi / WAVELENGTH) ** 2 * DU**2 / 8 + 1e-8
    assert np.max(np.abs(road.left.height - surface(road.distance, TRACK / 2))) < bound


def test_reference_line_slope_banking_and_curvature(tmp_path):
    from qcar.envs.crg import load_crg

    # a 100 m radius curve with a 3 % grade and 1 % banking: heights are OpenCRG's elevation
    heading = np.full(800, DU / 100.0).cumsum()
    path = write_crg(tmp_path / "curve.crg", phi=heading, slope=0.03, banking=0.01)
    road = load_crg(path, track_width=TRACK)
    u = road.distance
    for track, v in ((road.left, TRACK / 2), (road.right, -TRACK / 2)):
        assert np.max(np.abs(track.height - (surface(u, v) + 0.03 * u + 0.01 * v))) < 1e-6


def test_crg_roads_drive_in_the_studies(tmp_path):
    from qcar.envs import full_car_preset, vehicle_preset

    path = write_crg(tmp_path / "road.crg")
    quarter, note = own_road(vehicle_preset(), read_road_file(path, vehicle_preset()))
    assert quarter.name == "road.crg centre line" and "quarter car" in note
    full, note = own_road(full_car_preset(), read_road_file(path, full_car_preset()))
    assert isinstance(full, TwoTrackRoad) and "left wheels drive its left track" in note
    half = full_car_preset().geometry.front_track / 2
    assert np.max(np.abs(full.left.height - surface(full.distance, half))) < 1e-8


# ---- bad files ------------------------------------------------------------------------------------


def _drop_block(name):
    return lambda text: re.sub(rf"\${name}\n.*?\n\$\n", "", text, flags=re.S | re.I)


BAD_TEXT = [
    ("no_road.crg", _drop_block("ROAD_CRG"), r"no \$ROAD_CRG block"),
    ("no_increment.crg", lambda t: re.sub(r"reference_line_increment.*\n", "", t), "REFERENCE_LINE_INCREMENT"),
    ("no_definition.crg", _drop_block("KD_DEFINITION"), r"no \$KD_DEFINITION block"),
    ("no_v_increment.crg", lambda t: re.sub(r"long_section_v_increment.*\n", "", t), "LONG_SECTION_V_INCREMENT"),
    ("truncated.crg", lambda t: t[: len(t) * 2 // 3], "REFERENCE_LINE_END_U = 40 m"),
    ("garbage.crg", lambda t: "distance,height\n0,0\n1,0\n", "not an OpenCRG file"),
]


@pytest.mark.parametrize("name, edit, problem", BAD_TEXT, ids=[b[0] for b in BAD_TEXT])
def test_bad_files_are_refused_naming_file_and_problem(tmp_path, name, edit, problem):
    from qcar.envs.crg import load_crg

    path = text_crg(tmp_path, name, edit)
    with pytest.raises(ValueError, match=problem) as info:
        load_crg(path)
    assert str(path) in str(info.value)


def test_no_data_under_a_track_is_refused(tmp_path):
    from qcar.envs.crg import load_crg

    u = DU * np.arange(801)
    z = surface(u[:, None], V[None, :])
    z[200:220, -4:] = np.nan  # v = 1.2 ... 1.5 m: beside the tracks, OpenCRG's "no data"
    path = write_crg(tmp_path / "border.crg", z=z)
    assert np.isfinite(load_crg(path, track_width=TRACK).left.height).all()
    z[200:220, -8:] = np.nan  # from v = 0.8 m: under the left wheel path at 0.78 m
    path = write_crg(tmp_path / "nan.crg", z=z)
    with pytest.raises(ValueError, match=r"nan.crg: no data \(NaN\) under the left track at v = \+0.78 m from "
                                         r"u = 9.95 m"):
        load_crg(path, track_width=TRACK)
    assert np.isfinite(load_crg(path).height).all()  # the centre line has its data


def test_tracks_outside_the_road_and_folding_curves_are_refused(tmp_path):
    from qcar.envs.crg import load_crg

    path = write_crg(tmp_path / "road.crg")
    with pytest.raises(ValueError, match=r"road.crg: the left track at v = \+1.6 m .* outside the road's data"):
        load_crg(path, track_width=3.2)
    # a turn of 0.1 rad every 5 cm, about a 0.5 m radius (the writer's own check refuses it;
    # written anyway): the left wheel path, 0.78 m inside, would fold
    tight = write_crg(tmp_path / "tight.crg", length=2.0, phi=np.full(40, 0.1).cumsum(), check=False)
    with pytest.raises(ValueError, match=r"tight.crg: the reference line turns with a radius of 0\.\d+ m at u = .* "
                                         r"inside the left track"):
        load_crg(tight, track_width=TRACK)


def test_missing_extra_names_it(tmp_path, monkeypatch):
    from qcar.envs.crg import load_crg

    monkeypatch.setitem(sys.modules, "pycrg", None)  # import pycrg raises ImportError
    with pytest.raises(ValueError, match=r"road.crg: reading an OpenCRG file needs pycrg, the \[crg\] extra"):
        load_crg(tmp_path / "road.crg")


# ---- --road in the studies ------------------------------------------------------------------------


@pytest.fixture
def csv_roads(tmp_path):
    """A one-track and a two-track CSV road of 60 m, 5 cm apart, with a header row."""
    x = 0.05 * np.arange(1201)
    one, two = tmp_path / "one.csv", tmp_path / "two.csv"
    np.savetxt(one, np.c_[x, 0.01 * np.sin(2 * np.pi * x / 7.0)], delimiter=",", header="distance_m,height_m",
               comments="")
    np.savetxt(two, np.c_[x, 0.01 * np.sin(2 * np.pi * x / 7.0), 0.008 * np.sin(2 * np.pi * x / 4.0)],
               delimiter=",", header="distance_m,left_m,right_m", comments="")
    return one, two


def test_ride_rates_a_csv_road_as_the_python_api_does(tmp_path, csv_roads, capsys):
    one, _ = csv_roads
    out = tmp_path / "ride"
    assert main(["ride", "--road", str(one), "--speeds", "40,70", "--fidelity", "linear", "--out", str(out)]) == 0
    assert "road: one.csv (the quarter car drives it)" in capsys.readouterr().out
    rows = _rows(out / "results.csv")
    result = run_ride(fidelity="linear", road=read_road_file(one), speeds=[40.0, 70.0])
    assert [(r["case"], float(r["speed_km_h"])) for r in rows] == [("road", 40.0), ("road", 70.0)]
    for row, case in zip(rows, result.cases):
        assert float(row["iri_m_km"]) == case.iri
        for key in ("a_w_m_s2", "vdv_m_s1_75", "dlc", "min_tyre_load_N", "peak_compression_m"):
            assert float(row[key]) == case.figures[key]
        # the whole road: 60 m less two physics steps
        assert case.time[-1] == pytest.approx(60.0 / case.speed, abs=5e-3)
    settings = json.loads((out / "summary.json").read_text())["settings"]
    assert settings["road_file"] == str(one) and settings["road_tracks"] == "the quarter car drives it"
    assert (out / "ride.png").stat().st_size > 10_000


def test_ride_road_bump_with_a_crg_file_for_both_cars(tmp_path, capsys):
    path = write_crg(tmp_path / "road.crg", length=60.0, fmt="KRBI")
    for command, files in (("ride", ["results.csv", "summary.json", "ride.png"]),
                           ("road", ["results.csv", "summary.json", "road_psd.png", "road_speed.png"]),
                           ("bump", ["results.csv", "summary.json", "bump.png"])):
        for vehicle in ([], ["--vehicle", "full_car"]):
            out = tmp_path / f"{command}{len(vehicle)}"
            args = [command, "--road", str(path), "--speeds", "50", "--fidelity", "linear", "--out", str(out)]
            assert main(args + vehicle) == 0
            printed = capsys.readouterr().out
            names = files + (["corners.csv"] if vehicle else [])
            assert all((out / f).is_file() for f in names), (command, vehicle)
            rows = _rows(out / "results.csv")
            assert len(rows) == 1 and next(iter(rows[0].values())) == "road"
            if vehicle:
                assert "road: road.crg, wheel tracks at v = +/-0.78 m (the full car's left wheels" in printed
                # the crossfall is constant: no roll input, and both sides' IRI alike
                assert float(rows[0]["iri_left_m_km"]) == pytest.approx(float(rows[0]["iri_right_m_km"]), rel=1e-6)
            else:
                assert "road: road.crg centre line (the quarter car drives it)" in printed
    bump = _rows(tmp_path / "bump0" / "results.csv")[0]
    assert float(bump["height_mm"]) == pytest.approx(20.0, abs=1e-3)  # the sine's 2 A, peak to valley
    assert float(bump["length_m"]) == 60.0


def test_road_and_bump_with_csv_files(tmp_path, csv_roads, capsys):
    one, two = csv_roads
    assert main(["road", "--road", str(two), "--speeds", "40", "--fidelity", "linear", "--out",
                 str(tmp_path / "road")]) == 0
    assert "the quarter car drives its left track (of two)" in capsys.readouterr().out
    assert main(["bump", "--road", str(one), "--vehicle", "full_car", "--speeds", "30", "--fidelity", "linear",
                 "--out", str(tmp_path / "bump")]) == 0
    assert "one track: the full car's left and right wheels both drive it" in capsys.readouterr().out
    corners = _rows(tmp_path / "bump" / "corners.csv")
    assert {r["track"] for r in corners} == {"both"}
    # the same profile under both tracks: the left and right corners alike
    by_corner = {r["corner"]: float(r["peak_tyre_load_N"]) for r in corners}
    assert by_corner["fl"] == pytest.approx(by_corner["fr"], rel=1e-9)
    summary = json.loads((tmp_path / "bump" / "summary.json").read_text())
    assert summary["settings"]["events"] == [] and summary["cases"][0]["track"] == "both"


def test_bump_drives_the_whole_road_between_flat_leads(csv_roads):
    one, _ = csv_roads
    (case,) = run_bump(fidelity="linear", road=read_road_file(one), speeds=[36.0])
    # 5 m of flat road, the 60 m road, then 3 s of settling at 10 m/s
    assert case.time[-1] == pytest.approx((5.0 + 60.0) / 10.0 + 3.0, abs=2e-3)
    assert case.event == "road" and case.length == pytest.approx(60.0)


WRONG = [
    (["ride", "--road", "{dir}/missing.csv"], "no such file"),
    (["ride", "--road", "{dir}/four.csv"], "four.csv: 4 columns in its first row"),
    (["road", "--road", "{dir}/badline.csv"], "badline.csv, line 3:"),
    (["bump", "--road", "{dir}/bad.crg"], r"bad.crg: \$ROAD_CRG has no REFERENCE_LINE_INCREMENT"),
    (["ride", "--speeds", "50"], "--speeds: the speeds to rate --road at"),
    (["road", "--road", "{dir}/one.csv", "--classes", "C"], "give --classes or --road, not both"),
    (["bump", "--road", "{dir}/one.csv", "--events", "pothole"], "--events: with --road that road is the event"),
    (["road", "--road", "{dir}/one.csv", "--speeds", "120"], "the road study .* needs more than 3 s"),
    (["ride", "--road", "{dir}/one.csv", "--road-dx", "0.3"], "resample it with --road-dx"),
]


@pytest.mark.parametrize("args, message", WRONG, ids=[" ".join(w[0][:3]) for w in WRONG])
def test_a_wrong_road_is_one_clear_line(tmp_path, csv_roads, capsys, args, message):
    (tmp_path / "four.csv").write_text("d,a,b,c\n0,1,2,3\n1,2,3,4\n")
    (tmp_path / "badline.csv").write_text("distance,height\n0,0\n1,x\n2,0\n")
    if any("bad.crg" in a for a in args):
        text_crg(tmp_path, "bad.crg", lambda t: re.sub(r"reference_line_increment.*\n", "", t))
    out = tmp_path / "out"
    code = main([a.format(dir=tmp_path) for a in args] + ["--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert re.search(message, err), err
    assert not (out / "results.csv").exists()  # refused before any work
