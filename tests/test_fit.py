"""qcar fit: the damper identified from dyno data made by the model itself, its recordings'
checks, the characteristic table, the command line."""

import csv
import json
import math

import numpy as np
import pytest

from qcar.damper import load_parameters, preset
from qcar.studies.cli import main
from qcar.studies.fit import (Characteristic, _steady_forces, _value, fit_damper, load_characteristic_csv,
                              load_dyno_csv, synthetic_recording)

# a short fit: three parameters a dyno test shows clearly, four tests from 5 to 50 mm
NAMES = ("piston.rebound_valve.spring_preload", "piston.rebound_disc_orifices.diameter", "friction.coulomb_force")
TESTS = ((0.005, 1.0), (0.025, 1.0), (0.025, 3.0), (0.05, 3.0))


@pytest.fixture(scope="module")
def truth():
    base = preset()
    factors = (1.25, 0.8, 1.3)  # up to 30 % off the start, as the benchmark's
    return base.replace(**{n: _value(base, n) * f for n, f in zip(NAMES, factors)})


@pytest.fixture(scope="module")
def recordings(truth):
    return [synthetic_recording(truth, a, f, noise=0.02, seed=i) for i, (a, f) in enumerate(TESTS)]


def test_the_fit_recovers_the_parameters_and_reproduces_the_loops_within_the_noise(truth, recordings):
    result = fit_damper(preset(), recordings, names=NAMES)
    assert result.success
    for name, fitted, error in zip(NAMES, result.fitted, result.relative_standard_error):
        true = _value(truth, name)
        # the 5 % for identifiable parameters; each here is determined to < 1 %
        # (its standard error), so 5 % is some 5 standard errors
        assert fitted == pytest.approx(true, rel=0.05), name
        assert error < 0.01, name
        assert abs(fitted / true - 1) < 4 * error + 1e-3, name  # the error bar means what it says
    for test in result.tests:
        # the 2 % noise is all that is left: an RMS residual of 2 % of the peak force
        # (the noise's own RMS over ~1000 samples is known to +-5 %)
        assert test["rms_residual_share"] == pytest.approx(0.02, rel=0.1), test
    assert result.poorly_determined() == []


def test_two_parameters_that_act_alike_show_as_correlated():
    # the rebound disc's and the by-pass disc's bleeds both open the piston in both strokes:
    # only their total area shows, a fit of both cannot tell them apart, and it says so
    names = ("piston.rebound_disc_orifices.diameter", "piston.bypass_disc_orifices.diameter")
    truth = preset().replace(**{names[0]: 0.72e-3})
    recordings = [synthetic_recording(truth, a, f, noise=0.02, seed=i) for i, (a, f) in enumerate(TESTS[:2])]
    result = fit_damper(preset(), recordings, names=names, max_evaluations=80)
    assert abs(result.correlation[0, 1]) > 0.99
    assert any("correlation" in item for item in result.poorly_determined())
    # the loops are reproduced all the same: the total bleed is right
    assert all(t["rms_residual_share"] < 0.022 for t in result.tests)


def test_standard_errors_count_correlated_residuals_by_their_effective_number():
    # the same 2 % noise, white or smoothed over 25 samples (a smooth model error): the fits
    # scatter some 5 times wider with the smoothed noise, and the standard errors must say so
    from scipy.ndimage import uniform_filter1d

    from qcar.studies.fit import _correlation_time

    rng = np.random.default_rng(0)
    white = rng.standard_normal(20000)
    smooth = uniform_filter1d(rng.standard_normal(20000), 25)
    assert _correlation_time(white) == pytest.approx(1.0, abs=0.2)
    # a moving average of 25 samples: tau = 25 (its autocorrelation falls linearly to 0 at lag 25)
    assert _correlation_time(smooth) == pytest.approx(25.0, rel=0.15)


def test_a_parameter_pushed_to_its_bound_is_named(recordings):
    # a test in which nothing but friction is free, from data whose bleed is 20 % smaller:
    # friction runs to its bound and the fit says so, with the test it cannot reproduce
    result = fit_damper(preset(), recordings[:1], names=("friction.coulomb_force",),
                        bounds={"friction.coulomb_force": (35.0, 45.0)})
    assert result.at_bound == (True,)
    assert any("on its bound" in item for item in result.poorly_determined())
    assert result.poor_tests(share=0.03)


def test_a_characteristic_table_is_fitted_with_the_quasi_static_model():
    base = preset()
    names = ("piston.rebound_valve.spring_preload", "base.compression_disc_orifices.diameter")
    true = base.replace(**{names[0]: 70.0, names[1]: 0.7e-3})
    v = np.array([0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0])
    rebound, compression = _steady_forces(true, v)
    result = fit_damper(base, characteristic=Characteristic("exact", v, rebound, compression), names=names,
                        fidelity="quasi-static")
    # noise-free: the start is off by 17 %; the fit lands on the truth to the solver's tolerance
    assert result.fitted == pytest.approx([70.0, 0.7e-3], rel=1e-4)


def _write(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    return path


@pytest.mark.parametrize("rows, message", [
    ([(0.0, 0.0, 1.0), (0.001, "x", 2.0)], r"line 3: position = 'x' is not a number"),
    ([(0.0, 0.0, 1.0), (0.001, 0.0, float("nan"))], r"line 3: force = nan is not finite"),
    ([(0.001 * i, 0.0, 1.0) for i in range(60)][::-1], r"line 3: time 0.058 s is before the previous sample's"),
    ([(0.001 * i + (0.01 if i > 30 else 0.0), 0.0, 1.0) for i in range(60)], r"a gap of 0.011 s after t = 0.03 s"),
    ([(0.001 * i + (0.0002 if i % 2 else 0.0), 0.0, 1.0) for i in range(60)], r"the sampling is not uniform"),
    ([(0.001 * i, 25.0 * math.sin(i / 5), 1.0) for i in range(60)], r"looks like millimetres"),
    ([(0.001 * i, 0.0, 1.0) for i in range(10)], r"10 samples; at least 50"),
])
def test_bad_recordings_are_refused_naming_the_line_and_value(tmp_path, rows, message):
    path = _write(tmp_path / "dyno.csv", ["time", "position", "force"], rows)
    with pytest.raises(ValueError, match=message):
        load_dyno_csv(path)


def test_a_recording_without_a_force_column_and_a_split_test(tmp_path):
    with pytest.raises(ValueError, match=r"no force \[N\] column \(the header has time, position, load"):
        load_dyno_csv(_write(tmp_path / "a.csv", ["time", "position", "load"], [(0, 0, 0)] * 3))
    rows = [("a", 0.001 * i, 0.0, 1.0) for i in range(60)] + [("b", 0.001 * i, 0.0, 1.0) for i in range(60)] + \
        [("a", 1.0, 0.0, 1.0)]
    with pytest.raises(ValueError, match=r"test 'a' continues after another test"):
        load_dyno_csv(_write(tmp_path / "b.csv", ["test", "time", "position", "force"], rows))
    two = load_dyno_csv(_write(tmp_path / "c.csv", ["test", "time", "position", "force"], rows[:-1]))
    assert [r.name for r in two] == ["a", "b"] and two[1].time.size == 60


def test_characteristic_tables_take_magnitudes_or_signed_compression(tmp_path):
    signed = load_characteristic_csv(_write(tmp_path / "s.csv", ["velocity", "rebound", "compression"],
                                            [(0.1, 500, -300), (0.5, 1300, -600)]))
    magnitudes = load_characteristic_csv(_write(tmp_path / "m.csv", ["velocity", "rebound", "compression"],
                                                [(0.5, 1300, 600), (0.1, 500, 300)]))
    assert np.array_equal(signed.compression, magnitudes.compression) and np.all(signed.compression < 0)
    with pytest.raises(ValueError, match="compression forces of both signs"):
        load_characteristic_csv(_write(tmp_path / "x.csv", ["velocity", "rebound", "compression"],
                                       [(0.1, 500, -300), (0.5, 1300, 600)]))
    with pytest.raises(ValueError, match=r"line 2: velocity = 0.0 m/s must be > 0"):
        load_characteristic_csv(_write(tmp_path / "y.csv", ["velocity", "rebound", "compression"], [(0, 1, 1)]))


def test_bad_fit_settings_are_refused():
    rec = synthetic_recording(preset(), 0.01, 2.0)
    with pytest.raises(ValueError, match="unknown"):
        fit_damper(preset(), [rec], names=("piston.no_such_valve.spring_rate",))
    with pytest.raises(ValueError, match="is a count"):
        fit_damper(preset(), [rec], names=("piston.circular_holes.count",))
    with pytest.raises(ValueError, match="do not hold its start value"):
        fit_damper(preset(), [rec], names=NAMES[:1], bounds={NAMES[0]: (70.0, 90.0)})
    with pytest.raises(ValueError, match="give dyno recordings, a characteristic, or both"):
        fit_damper(preset())


def test_the_command_line_writes_a_damper_every_study_takes(tmp_path, truth, recordings, capsys):
    # the 1 and 3 Hz tests at 25 mm: below and above the rebound valve's knee (0.18 m/s)
    rows = [(rec.name, t, x, f) for rec in recordings[1:3] for t, x, f in zip(rec.time, rec.position, rec.force)]
    data = _write(tmp_path / "dyno.csv", ["test", "time", "position", "force"], rows)
    out = tmp_path / "fit"
    code = main(["fit", str(data), "--param", "piston.rebound_valve.spring_preload=30:120",
                 "--param", NAMES[1], "--param", "friction.coulomb_force", "--out", str(out)])
    assert code == 0
    fitted = load_parameters(out / "damper_fitted.toml")
    assert fitted.piston.rebound_valve.spring_preload == pytest.approx(75.0, rel=0.05)
    summary = json.loads((out / "summary.json").read_text())
    assert [p["name"] for p in summary["parameters"]] == list(NAMES)
    assert {f.name for f in out.iterdir()} >= {"parameters.csv", "correlation.csv", "tests.csv", "fit.png"}
    # the fitted file drives the dyno study
    assert main(["dyno", "--damper", str(out / "damper_fitted.toml"), "--amplitudes", "25", "--frequencies", "1",
                 "--no-characteristic", "--out", str(tmp_path / "dyno")]) == 0


@pytest.mark.parametrize("argv, words", [
    (["fit"], "give dyno recordings"),
    (["fit", "missing.csv"], "no such dyno recording file"),
    (["fit", "--characteristic", "x.csv", "--fidelity", "linear"], "--fidelity linear"),
    (["fit", "--characteristic", "x.csv", "--param", "friction.coulomb_force=5:1"], "must be positive and increasing"),
])
def test_bad_command_lines_are_refused_in_one_line(tmp_path, capsys, argv, words):
    try:
        code = main([*argv, "--out", str(tmp_path / "o")])
    except SystemExit as exc:  # argparse's own refusal: its usage, then one error line
        code = exc.code
    err = capsys.readouterr().err
    assert code != 0 and "Traceback" not in err
    assert words in err.strip().splitlines()[-1]


def test_headers_may_name_their_units_and_a_spreadsheet_bom_is_read(tmp_path):
    rows = [(1e3 * 0.001 * i, 1e3 * 0.01 * math.sin(i / 10), 1e-3 * 100.0 * math.cos(i / 10)) for i in range(60)]
    path = tmp_path / "units.csv"
    with open(path, "w", newline="", encoding="utf-8-sig") as f:  # with a byte-order mark
        w = csv.writer(f)
        w.writerow(["time [ms]", "position [mm]", "force [kN]"])
        w.writerows(rows)
    rec = load_dyno_csv(path)[0]
    assert rec.time[1] == pytest.approx(0.001) and rec.position.max() == pytest.approx(0.01, rel=1e-3)
    assert rec.force[0] == pytest.approx(100.0)
    with pytest.raises(ValueError, match=r"unit 'lbf' unknown"):
        load_dyno_csv(_write(tmp_path / "lbf.csv", ["time", "position", "force [lbf]"], [(0, 0, 0)] * 60))
    # time in ms without saying so: one sample every "1 s"
    with pytest.raises(ValueError, match=r"sampled at 1 Hz, below the 50 Hz of any dyno .* is the time in ms\?"):
        load_dyno_csv(_write(tmp_path / "ms.csv", ["time", "position", "force"], [(i, 0.0, 1.0) for i in range(60)]))
    (tmp_path / "latin1.csv").write_bytes("time,position,force\n0,0,1\n".encode() + "\xe9".encode("latin-1"))
    with pytest.raises(ValueError, match="not a UTF-8 text file"):
        load_dyno_csv(tmp_path / "latin1.csv")


def test_a_semi_active_damper_is_fitted_from_tests_at_its_valve_commands(tmp_path):
    # the CDC damper's control valve at its hardest and softest command: its blow-off
    # pressure shows in the hard tests, its soft bleed in the soft ones; the recorded command
    # is replayed (a CSV column), and the two parameters come back within 5 %
    cdc = preset("cdc_passenger_car")
    names = ("control_valve.hard_pressure", "control_valve.soft_bleed_area")
    truth = cdc.replace(**{names[0]: 1.7e6 * 1.2, names[1]: 4.0e-6 * 0.8})
    recordings = [synthetic_recording(truth, 0.025, f, command=u, noise=0.01, seed=k)
                  for k, (f, u) in enumerate(((1.0, 0.0), (3.0, 0.0), (1.0, 1.0), (3.0, 1.0)))]
    rows = [(rec.name, t, x, f, u) for rec in recordings
            for t, x, f, u in zip(rec.time, rec.position, rec.force, rec.command)]
    loaded = load_dyno_csv(_write(tmp_path / "cdc.csv", ["test", "time", "position", "force", "command"], rows))
    assert [r.command[0] for r in loaded] == [0.0, 0.0, 1.0, 1.0]
    result = fit_damper(cdc, loaded, names=names)
    assert result.fitted == pytest.approx([1.7e6 * 1.2, 4.0e-6 * 0.8], rel=0.05)
    with pytest.raises(ValueError, match=r"line 2: command = 1.5 must be in \[0, 1\]"):
        load_dyno_csv(_write(tmp_path / "bad.csv", ["time", "position", "force", "command"],
                             [(0.001 * i, 0.0, 1.0, 1.5) for i in range(60)]))
