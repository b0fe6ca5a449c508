"""``qcar export-fmu``: the damper as an FMI 2.0 co-simulation FMU, simulated with fmpy.

The FMU's force and pressures are compared with the Python damper driven by the same sine
stroke; the FMU tests are skipped where pythonfmu or fmpy is missing.
"""

import argparse
import importlib
import math
import sys
import zipfile
from xml.etree import ElementTree

import numpy as np
import pytest

from qcar.damper import DynamicDamper, QuasiStaticDamper, preset
from qcar.studies import fmu as fmu_module
from qcar.studies.commands import export_fmu as command
from qcar.studies.commands.common import execute
from qcar.studies.fmu import DamperCoSimulation, export_fmu, extrapolated_stroke


def _importable(name):
    try:
        importlib.import_module(name)
    except ImportError:
        return False
    return True


HAVE_FMU_TOOLS = _importable("pythonfmu") and _importable("fmpy")
needs_fmu = pytest.mark.skipif(not HAVE_FMU_TOOLS, reason="needs pythonfmu and fmpy (pip install pythonfmu fmpy)")

AMPLITUDE, FREQUENCY, STEP, CYCLES = 0.025, 2.0, 1e-3, 3  # 25 mm at 2 Hz, 1 ms communication step
OMEGA = 2.0 * math.pi * FREQUENCY


@pytest.fixture(scope="module")
def damper_fmu(tmp_path_factory):
    if not HAVE_FMU_TOOLS:
        pytest.skip("needs pythonfmu and fmpy")
    return export_fmu(preset("passenger_car"), tmp_path_factory.mktemp("fmu") / "damper.fmu")


def sine_input(cycles=CYCLES, command=0.0):
    """The sine stroke sampled at the communication points, as fmpy takes inputs."""
    n = int(round(cycles / (FREQUENCY * STEP)))
    t = STEP * np.arange(n + 1)
    signal = np.zeros(n + 1, dtype=[("time", float), ("stroke_position", float), ("stroke_velocity", float),
                                    ("valve_command", float)])
    signal["time"] = t
    signal["stroke_position"] = AMPLITUDE * np.sin(OMEGA * t)
    signal["stroke_velocity"] = AMPLITUDE * OMEGA * np.cos(OMEGA * t)
    signal["valve_command"] = command
    return signal


def simulate(path, signal, start_values=None, messages=None):
    """fmpy's co-simulation of the FMU over the signal, a communication point per sample."""
    from fmpy import simulate_fmu

    def logger(component, instance, status, category, message):
        messages.append(message.decode("utf-8", "replace"))

    # pythonfmu passes the FMU's messages on only with debug logging on
    return simulate_fmu(str(path), start_time=0.0, stop_time=float(signal["time"][-1]), step_size=STEP,
                        output_interval=STEP, input=signal, start_values=start_values or {},
                        debug_logging=messages is not None, logger=logger if messages is not None else None)


def python_run(model, signal, shift=0):
    """The Python damper on the same samples: reset at the first, each step ending at the
    next (``shift=1``: at the one before, as the FMU takes its inputs at a step's end).
    Returns the force and the three chamber pressures at each sample [N, Pa]."""
    from qcar.damper.compiled import PRESSURES

    x, v, u = (signal[k].tolist() for k in ("stroke_position", "stroke_velocity", "valve_command"))
    model.reset(x[0], v[0], u[0])
    state = model.compiled().state
    index = [PRESSURES[k] for k in ("rebound", "compression", "reserve")]
    out = [(model.force, *state[index])]
    for k in range(1, len(x)):
        j = k - shift
        out.append((model.step(x[j], v[j], STEP, u[j]), *state[index]))
    return np.array(out)


def fmu_columns(result):
    return np.column_stack([result[k] for k in ("rod_force", "pressure_rebound", "pressure_compression",
                                                "pressure_reserve")])


# ---- the FMU against the Python damper ----------------------------------------------


@needs_fmu
def test_fmu_force_and_pressures_match_the_python_damper_on_a_sine_stroke(damper_fmu):
    signal = sine_input()
    result = simulate(damper_fmu, signal)
    np.testing.assert_allclose(result["time"], signal["time"], rtol=0, atol=1e-12)
    fmu_out = fmu_columns(result)
    # the project's convention: each step ends at the true stroke of its end
    reference = python_run(DynamicDamper(preset("passenger_car")), signal)
    peak = np.abs(reference).max(axis=0)
    residual = np.abs(fmu_out - reference).max(axis=0) / peak
    # the FMU takes the inputs at each step's start (FMI) and extrapolates them to its end:
    # second order in the step, measured 5e-5 of the peak force (0.005 %)
    assert residual[0] < 5e-3, f"force residual {residual[0]:.2e} of the peak force {peak[0]:.0f} N"
    assert residual[0] < 5e-4  # what the extrapolation gives, with margin
    assert np.all(residual[1:] < 5e-3), f"pressure residuals {residual[1:]} of their peaks"
    assert peak[0] > 500.0  # a real damping force, not a damper at rest


@needs_fmu
def test_inputs_at_the_step_end_reproduce_the_python_damper_to_rounding(damper_fmu):
    signal = sine_input(cycles=1)
    result = simulate(damper_fmu, signal, {"solver.inputs_at_step_end": True})
    # fmpy sets the inputs of t before the step to t + h: the FMU's step ends at them
    reference = python_run(DynamicDamper(preset("passenger_car")), signal, shift=1)
    np.testing.assert_allclose(fmu_columns(result), reference, rtol=1e-12, atol=1e-9)


@needs_fmu
def test_a_changed_parameter_changes_the_force_as_in_the_python_damper(damper_fmu):
    signal = sine_input(cycles=1)
    changes = {"gas.charge_pressure": 8.0e5, "piston.rebound_valve.spring_preload": 90.0,
               "piston.rebound_disc_orifices.count": 3}
    result = simulate(damper_fmu, signal, {**changes, "solver.inputs_at_step_end": True})
    changed = python_run(DynamicDamper(preset("passenger_car").replace(**changes)), signal, shift=1)
    unchanged = python_run(DynamicDamper(preset("passenger_car")), signal, shift=1)
    np.testing.assert_allclose(fmu_columns(result), changed, rtol=1e-12, atol=1e-9)
    # 3 bar more gas pushes ~37 N harder; the stiffer valve and the bleed change the loop
    assert np.abs(changed[:, 0] - unchanged[:, 0]).max() > 30.0


@needs_fmu
def test_a_bad_parameter_fails_the_initialisation_with_the_projects_message(damper_fmu):
    from fmpy.fmi1 import FMICallException

    messages = []
    with pytest.raises(FMICallException, match="fmi2ExitInitializationMode"):
        simulate(damper_fmu, sine_input(cycles=0.01), {"gas.charge_pressure": 1.0e3}, messages)
    log = "\n".join(messages)
    assert "gas.charge_pressure = 1000.0: must be in [5e4, 1e7]" in log, log
    messages.clear()
    with pytest.raises(FMICallException):
        simulate(damper_fmu, sine_input(cycles=0.01), {"geometry.rod_diameter": 0.05}, messages)
    assert "geometry.rod_diameter = 0.05: must be < geometry.bore = 0.032" in "\n".join(messages)
    # the FMU is usable afterwards in the same process
    assert simulate(damper_fmu, sine_input(cycles=0.01))["rod_force"].size > 1


@needs_fmu
def test_a_bad_input_discards_the_step_with_the_reason(damper_fmu):
    from fmpy.fmi1 import FMICallException

    signal = sine_input(cycles=0.01, command=1.5)
    messages = []
    with pytest.raises(FMICallException):
        simulate(damper_fmu, signal, {}, messages)
    assert any("command = 1.5 must be in [0, 1]" in m for m in messages), messages


@needs_fmu
def test_the_fmu_state_can_be_saved_restored_and_serialised(damper_fmu, tmp_path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(damper_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(damper_fmu), str(tmp_path / "unzipped"))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="damper")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["stroke_velocity"]], [AMPLITUDE * OMEGA])
        # outputs asked for in initialisation mode: the damper at rest at the inputs
        at_rest = DynamicDamper(preset("passenger_car"))
        at_rest.reset(0.0, AMPLITUDE * OMEGA, 0.0)
        assert fmu.getReal([vr["rod_force"]])[0] == at_rest.force
        fmu.exitInitializationMode()
        inputs = [vr["stroke_position"], vr["stroke_velocity"]]
        outputs = [vr["rod_force"], vr["pressure_rebound"]]

        def run(k0, k1):
            out = []
            for k in range(k0, k1):
                t = k * STEP
                fmu.setReal(inputs, [AMPLITUDE * math.sin(OMEGA * t), AMPLITUDE * OMEGA * math.cos(OMEGA * t)])
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)
                out.append(fmu.getReal(outputs))
            return np.array(out)

        run(0, 100)
        state = fmu.getFMUstate()
        first = run(100, 150)
        fmu.setFMUstate(state)
        np.testing.assert_array_equal(run(100, 150), first)
        serialised = fmu.serializeFMUstate(state)
        fmu.freeFMUstate(state)
        state = fmu.deSerializeFMUstate(serialised)
        fmu.setFMUstate(state)
        np.testing.assert_array_equal(run(100, 150), first)
        fmu.freeFMUstate(state)
        fmu.terminate()
    finally:
        fmu.freeInstance()


@needs_fmu
def test_a_quasi_static_fmu_matches_its_python_damper(tmp_path):
    path = export_fmu(preset("passenger_car"), tmp_path / "qs.fmu", fidelity="quasi-static")
    signal = sine_input(cycles=1)
    result = simulate(path, signal, {"solver.inputs_at_step_end": True})
    np.testing.assert_allclose(fmu_columns(result), python_run(QuasiStaticDamper(preset("passenger_car")), signal,
                                                               shift=1), rtol=1e-12, atol=1e-9)


# ---- the model description ----------------------------------------------------------


@needs_fmu
def test_the_model_description_names_units_parameters_and_origin(damper_fmu):
    import qcar
    from fmpy import read_model_description

    md = read_model_description(str(damper_fmu), validate=True)  # FMI 2.0 schema and rules
    assert md.fmiVersion == "2.0" and md.coSimulation is not None and md.modelExchange is None
    assert md.modelName == md.coSimulation.modelIdentifier == "qcar_damper_passenger_car"
    assert md.author == "The qcar developers" and md.version == qcar.__version__
    assert "passenger_car" in md.description and "Python" in md.description
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.needsExecutionTool
    variables = {v.name: v for v in md.modelVariables}
    units = {n: v.unit or (v.declaredType.unit if v.declaredType else None) for n, v in variables.items()}
    assert [v.name for v in md.modelVariables if v.causality == "input"] == [
        "stroke_position", "stroke_velocity", "valve_command"]
    assert [v.name for v in md.modelVariables if v.causality == "output"] == [
        "rod_force", "pressure_rebound", "pressure_compression", "pressure_reserve"]
    assert (units["stroke_position"], units["stroke_velocity"], units["rod_force"], units["pressure_reserve"]) == (
        "m", "m/s", "N", "Pa")
    p = preset("passenger_car")
    for name, value, unit in (("gas.charge_pressure", p.gas.charge_pressure, "Pa"),
                              ("friction.coulomb_force", p.friction.coulomb_force, "N"),
                              ("piston.rebound_valve.spring_preload", p.piston.rebound_valve.spring_preload, "N"),
                              ("piston.rebound_valve.spring_rate", p.piston.rebound_valve.spring_rate, "N/m"),
                              ("base.compression_valve.preload_pressure", p.base.compression_valve.preload_pressure,
                               "Pa"),
                              ("piston.rebound_disc_orifices.diameter", p.piston.rebound_disc_orifices.diameter, "m"),
                              ("semi_active.max_area", p.semi_active.max_area, "m2")):
        v = variables[name]
        assert (v.causality, v.variability, float(v.start), v.unit) == ("parameter", "fixed", value, unit), name
    count = variables["piston.rebound_disc_orifices.count"]
    assert count.type == "Integer" and int(count.start) == p.piston.rebound_disc_orifices.count
    assert variables["solver.inputs_at_step_end"].type == "Boolean"
    with zipfile.ZipFile(damper_fmu) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
        names = set(archive.namelist())
    pa = root.find("UnitDefinitions/Unit[@name='Pa']")
    assert pa.find("BaseUnit").attrib == {"kg": "1", "m": "-1", "s": "-2"}
    assert pa.find("DisplayUnit[@name='bar']").get("factor") == "1e-05"
    assert {"resources/damper.toml", "resources/qcar_damper_fmu.py", "binaries/linux64/qcar_damper_passenger_car.so",
            "modelDescription.xml"} <= names


# ---- the pieces, without pythonfmu ----------------------------------------------------


def test_the_extrapolation_is_exact_for_a_constant_acceleration():
    a, h, h0 = 3.0, 1e-3, 2e-3
    x0, v0 = 0.01, 0.2
    assert extrapolated_stroke(x0, v0, h, None) == pytest.approx((x0 + v0 * h, v0), abs=1e-15)
    x1, v1 = extrapolated_stroke(x0, v0, h, (v0 - a * h0, h0))
    assert (x1, v1) == pytest.approx((x0 + v0 * h + 0.5 * a * h * h, v0 + a * h), rel=1e-12)


def test_the_co_simulation_refuses_parameters_after_initialisation_and_unknown_names():
    sim = DamperCoSimulation(preset("passenger_car"))
    with pytest.raises(fmu_module.FMUError, match="unknown parameter 'gas.charge'"):
        sim.set("gas.charge", 1e5)
    sim.set("friction.coulomb_force", 60.0)
    sim.initialize(0.0, 0.0, 0.0)
    assert sim.damper.params.friction.coulomb_force == 60.0
    sim.initialised = True
    with pytest.raises(fmu_module.FMUError, match="fixed"):
        sim.set("friction.coulomb_force", 50.0)
    # a failed step keeps the damper's state
    before = sim.damper.compiled().state.copy()
    with pytest.raises(fmu_module.FMUError, match="command"):
        sim.step(STEP, 0.0, 0.1, 2.0)
    np.testing.assert_array_equal(sim.damper.compiled().state, before)


def test_export_refuses_a_linear_damper_and_a_file_that_is_not_an_fmu(tmp_path):
    with pytest.raises(ValueError, match="linear reference"):
        export_fmu(preset("passenger_car"), tmp_path / "d.fmu", fidelity="linear")
    with pytest.raises(ValueError, match="must be a .fmu file"):
        export_fmu(preset("passenger_car"), tmp_path / "d.zip")


# ---- the command line ---------------------------------------------------------------


def run_cli(argv):
    parser = argparse.ArgumentParser(prog="qcar")
    command.add_parser(parser.add_subparsers(dest="command", required=True))
    return execute(parser.parse_args(["export-fmu", *argv]))


@needs_fmu
def test_the_command_writes_the_fmu(tmp_path, capsys):
    out = tmp_path / "new" / "cdc.fmu"
    assert run_cli(["--damper", "cdc_passenger_car", "--fidelity", "quasi-static", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "qcar_damper_cdc_passenger_car_quasi_static" in printed and f"wrote {out}" in printed
    with zipfile.ZipFile(out) as archive:
        text = archive.read("modelDescription.xml").decode()
    assert 'name="control_valve.hard_pressure"' in text  # the semi-active damper's own valve
    assert not list(out.parent.glob(".qcar-fmu-*"))  # no work folder left


def one_line_error(capsys, argv, code):
    assert run_cli(argv) == code
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("qcar export-fmu: error:"), captured.err
    return lines[0]


def test_the_command_refuses_bad_input_in_one_line(tmp_path, capsys):
    out = str(tmp_path / "d.fmu")
    assert "neither a file nor a shipped preset" in one_line_error(capsys, ["--damper", "nope.toml", "--out", out], 2)
    assert "linear reference" in one_line_error(capsys, ["--fidelity", "linear", "--out", out], 2)
    from qcar.damper import save_parameters

    bad = save_parameters(preset("passenger_car"), tmp_path / "bad.toml")
    bad.write_text(bad.read_text().replace("charge_pressure = 500000.0", "charge_pressure = -1.0"))
    line = one_line_error(capsys, ["--damper", str(bad), "--out", out], 2)
    assert str(bad) in line and "gas.charge_pressure = -1.0" in line
    assert not (tmp_path / "d.fmu").exists()


def test_the_command_names_the_extra_when_pythonfmu_is_missing(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "pythonfmu", None)  # import pythonfmu now fails
    line = one_line_error(capsys, ["--out", str(tmp_path / "d.fmu")], 1)
    assert "pip install 'qcar-ride[fmu]'" in line


def test_the_out_option_must_name_an_fmu(tmp_path, capsys):
    with pytest.raises(SystemExit):
        run_cli(["--out", str(tmp_path / "d.zip")])
    assert "must be a .fmu file" in capsys.readouterr().err
