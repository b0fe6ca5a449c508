"""The hydraulic damper as an FMI 2.0 co-simulation FMU (Modelica Association, 2014).

:func:`export_fmu` writes a ``.fmu`` that tools speaking FMI (Simulink, Modelica tools,
CarMaker, Adams, fmpy) can load as a co-simulation slave. It is built with ``pythonfmu``:
the FMU holds pythonfmu's small C wrapper, a slave module (:data:`SLAVE_TEMPLATE`) that
declares the slave class on :class:`qcar.studies.fmu_slave.DamperSlave`, the damper's
parameter file and a note of where it was exported from. The wrapper runs the
slave in Python, and the slave runs the damper of the ``qcar`` installed there. Hence the
FMU's limits:

* it runs only where a Python of the version it was exported with (numpy's and numba's
  compiled parts are built for one) can import ``qcar`` (``pip install qcar-ride``). On the
  machine it was exported on it finds the exporting environment's packages by itself: the
  slave module puts the folders recorded in :data:`LOCATION_FILE` first on its Python's
  path when that Python cannot import qcar;
* pythonfmu's wrapper takes the Python C API from the process it is loaded into. A Python
  host (fmpy, PyFMI) has it. A host that is not Python must load Python's library first (on
  Linux ``LD_PRELOAD=libpython3.11.so.1.0``; on Windows, Python on ``PATH``): so driven, a
  plain C master runs the FMU and gets the same force as fmpy, but pythonfmu 0.7.0's
  wrapper then corrupts the heap when it shuts its Python down on unloading (its own
  example slave does too, once it imports numpy), so such a host may crash when it
  unloads the FMU;
* pythonfmu passes the FMU's log messages, errors included, to the host only with logging
  on (``fmi2Instantiate(..., loggingOn=fmi2True)``; fmpy: ``debug_logging=True``);
* a failed initialisation is ``fmi2Fatal`` (pythonfmu makes every exception fatal): the
  instance can only be freed. A step the damper refuses (an input outside its range) is
  ``fmi2Discard``, the reason logged and the damper's state kept;
* the binaries are pythonfmu's: Linux and Windows, x86-64.

The interface (FMI 2.0, chapter 4: co-simulation)
-------------------------------------------------
Inputs ``stroke_position`` [m] (extension positive, from mid-stroke), ``stroke_velocity``
[m/s] and ``valve_command`` [-] (0 hardest, 1 softest); outputs ``rod_force`` [N] (tension
positive) and the chamber pressures ``pressure_rebound``, ``pressure_compression`` and
``pressure_reserve`` [Pa, absolute]. Every number of the damper's parameter set is an FMU
parameter (variability fixed) of the same dotted name as in its TOML file and in
:meth:`qcar.damper.DamperParameters.replace` (``gas.charge_pressure``,
``piston.rebound_valve.spring_preload``, ...), its start value the file's; the values set
are applied when the FMU leaves initialisation mode, through ``replace``, so a value the
damper cannot take fails the initialisation with the project's own message in the log.
``solver.max_substep`` [s] (dynamic fidelity only) and ``solver.inputs_at_step_end`` are the
FMU's own two parameters.

How a communication step uses the inputs
----------------------------------------
FMI 2.0 (section 4.2) has the master set the inputs at the communication point ``t`` and
then call ``fmi2DoStep(t, h)``; the damper's step (:meth:`qcar.damper.Damper.step`) takes
the stroke at the *end* of its step. By default (:func:`extrapolated_stroke`) the stroke at
``t + h`` is extrapolated from the inputs at ``t`` and the velocity of the step before: the
velocity linearly, the position by the trapezoid of the two velocities (exact for a stroke
of constant acceleration: second order in ``h``). On a 25 mm, 2 Hz sine at a 1 ms step the
FMU's force stays within 0.005 % of the peak force of the damper driven by the true stroke;
taking the inputs as the step's end instead, a step late, is 3 % off. The damper follows
the extrapolated stroke with its own substeps (which handle the network's stiffness). With
``solver.inputs_at_step_end = true`` the inputs are taken as the stroke at ``t + h`` as they
are: for a master that sets them so (a sequential, Gauss-Seidel, coupling that advances the
vehicle first), or a stroke that jumps (a velocity step is extrapolated one step too far);
a master that sets them at ``t`` then gets a force one step late. The valve command is held
over the step in either mode (a controller's output is).

The FMU can save and restore its state (``fmi2GetFMUstate`` / ``fmi2SetFMUstate``, and
serialise it), for masters that repeat a step.
"""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import re
import shutil
import sys
import sysconfig
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from qcar.damper import DEFAULT_MAX_SUBSTEP, DamperParameters, ParameterError, make_damper, save_parameters, validate
from qcar.damper.compiled import PRESSURES

__all__ = [
    "FIDELITIES",
    "FMU_EXTRA",
    "FMUError",
    "INPUTS",
    "INPUTS_AT_STEP_END",
    "LOCATION_FILE",
    "MAX_SUBSTEP",
    "MissingDependency",
    "OUTPUTS",
    "PARAMETER_FILE",
    "SETTINGS_FILE",
    "SLAVE_MODULE",
    "SLAVE_TEMPLATE",
    "DamperCoSimulation",
    "FmuParameter",
    "complete_model_description",
    "export_fmu",
    "extrapolated_stroke",
    "fmu_parameters",
    "fmu_summary",
    "model_identifier",
]

FIDELITIES = ("dynamic", "quasi-static")
"""The damper models an FMU can hold (the linear reference has no parameters or pressures)."""

FMU_EXTRA = "pip install 'qcar-ride[fmu]'"
"""How to install what exporting needs (pythonfmu)."""

SLAVE_MODULE = "qcar_damper_fmu"
"""The slave's module name inside the FMU (``resources/qcar_damper_fmu.py``)."""

SLAVE_TEMPLATE = '''"""The qcar damper's FMI 2.0 co-simulation slave, for pythonfmu's wrapper (written by
qcar.studies.fmu.export_fmu). It finds qcar and declares the slave class; the slave's code
is qcar.studies.fmu_slave.DamperSlave of the qcar that this Python imports.
"""

import json
import site
import sys
from pathlib import Path

from pythonfmu import Fmi2Slave


def _import_slave():
    """qcar's slave; when this Python cannot import qcar, after putting the exporting
    environment's package folders (qcar_location.json, beside this file) first on its path."""
    try:
        from qcar.studies.fmu_slave import DamperSlave
        return DamperSlave
    except ImportError as exc:
        problem = exc
    try:
        location = json.loads((Path(__file__).resolve().parent / "qcar_location.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        location = {}
    here = f"{sys.version_info[0]}.{sys.version_info[1]}"
    if location.get("python") == here:  # numpy's and numba's compiled parts are built for one version
        before = list(sys.path)
        for folder in location.get("site_folders", []):
            if Path(folder).is_dir():
                site.addsitedir(folder)  # runs their .pth files too (an editable install)
        # first: the damper runs on the packages it was exported with
        sys.path[:] = [p for p in sys.path if p not in before] + before
        try:
            from qcar.studies.fmu_slave import DamperSlave
            return DamperSlave
        except ImportError as exc:
            problem = exc
    raise ImportError(
        f"the qcar damper FMU runs the damper of the qcar Python package, and this Python ({here}, "
        f"{sys.executable}) cannot import it ({problem}): install qcar-ride into it (pip install qcar-ride), or "
        f"run the FMU where Python {location.get('python', '?')} has it (it was exported from "
        f"{location.get('executable', '?')})")


class QcarDamperSlave(_import_slave(), Fmi2Slave):
    """The hydraulic twin-tube damper (qcar.studies.fmu_slave.DamperSlave)."""
'''
"""The slave module the FMU carries: it finds qcar (see :data:`LOCATION_FILE`) and declares
the class pythonfmu's wrapper instantiates, :class:`qcar.studies.fmu_slave.DamperSlave`
on pythonfmu's ``Fmi2Slave``."""

PARAMETER_FILE = "damper.toml"
"""The damper's parameter set in the FMU's resources: the parameters' start values."""

SETTINGS_FILE = "qcar_fmu.json"
"""The fidelity, the model's name and the version of qcar the FMU was exported with."""

LOCATION_FILE = "qcar_location.json"
"""Where the exporting Python found its packages: the slave adds these folders to its
Python's path when that Python cannot import qcar by itself (the same machine only)."""

INPUTS = (
    ("stroke_position", "m", "Length", "damper length change from mid-stroke, extension (rebound) positive"),
    ("stroke_velocity", "m/s", "Velocity", "rate of the stroke, rebound positive"),
    ("valve_command", "1", "Command", "semi-active valve command in [0, 1]: 0 hardest, 1 softest"),
)
"""The FMU's inputs: name, unit, declared type and description."""

OUTPUTS = (
    ("rod_force", "N", "Force", "axial force of the rod, tension positive"),
    ("pressure_rebound", "Pa", "Pressure", "absolute pressure of the rebound chamber (rod side)"),
    ("pressure_compression", "Pa", "Pressure", "absolute pressure of the compression chamber (below the piston)"),
    ("pressure_reserve", "Pa", "Pressure", "absolute pressure of the reserve chamber (gas and oil)"),
)
"""The FMU's outputs: name, unit, declared type and description."""

_OUTPUT_PRESSURES = tuple(PRESSURES[name.split("_", 1)[1]] for name, *_ in OUTPUTS[1:])

MAX_SUBSTEP = "solver.max_substep"
"""The FMU parameter of the dynamic damper's longest substep [s]."""
INPUTS_AT_STEP_END = "solver.inputs_at_step_end"
"""The FMU parameter that takes the inputs as the stroke at a step's end (see the module docstring)."""

# FMI 2.0 section 2.2.2: units by their exponents of the SI base units (kg, m, s), and the
# display units tools offer (display value = factor * value)
_UNITS = {
    "m": ({"m": 1}, (("mm", 1e3),)),
    "m/s": ({"m": 1, "s": -1}, (("mm/s", 1e3),)),
    "N": ({"kg": 1, "m": 1, "s": -2}, (("kN", 1e-3),)),
    "Pa": ({"kg": 1, "m": -1, "s": -2}, (("bar", 1e-5), ("MPa", 1e-6))),
    "N/m": ({"kg": 1, "s": -2}, (("N/mm", 1e-3),)),
    "m2": ({"m": 2}, (("mm2", 1e6),)),
    "m3": ({"m": 3}, (("cm3", 1e6),)),
    "kg/m3": ({"kg": 1, "m": -3}, ()),
    "m2/s": ({"m": 2, "s": -1}, (("mm2/s", 1e6),)),
    "s": ({"s": 1}, (("ms", 1e3),)),
    "1": ({}, ()),
}
_TYPES = {"Length": ("Length", "m"), "Velocity": ("Velocity", "m/s"), "Command": ("", "1"),
          "Force": ("Force", "N"), "Pressure": ("Pressure", "Pa")}


class MissingDependency(ImportError):
    """Exporting needs a package that is not installed; the message says how to install it."""


class FMUError(RuntimeError):
    """What made the FMU refuse a call. Its ``repr`` is its message: pythonfmu's wrapper logs
    an exception by its ``repr``, and the log should read as the message alone."""

    def __repr__(self) -> str:
        return str(self)


@dataclasses.dataclass(frozen=True)
class FmuParameter:
    """One FMU parameter.

    Attributes
    ----------
    name : str
        Dotted name (``gas.charge_pressure``), as in the damper's TOML file.
    start : float, int or bool
        Start value [SI].
    unit : str
        FMI unit name (``Pa``, ``m2``; ``1`` for a pure number); empty for a Boolean.
    description : str
    """

    name: str
    start: float | int | bool
    unit: str
    description: str


def _fmi_unit(unit: str) -> str:
    """The project's unit written as an FMI unit name (``m^2`` -> ``m2``)."""
    return unit.replace("^", "")


def fmu_parameters(params: DamperParameters, fidelity: str = "dynamic") -> list[FmuParameter]:
    """The FMU parameters of a damper: each number of the parameter set, walked in the
    dataclasses' order, with its unit and meaning from the fields' metadata, then the
    solver's. Optional sections the set leaves out (``control_valve``) have none."""
    out: list[FmuParameter] = []

    def walk(node: Any, prefix: str) -> None:
        for f in dataclasses.fields(node):
            value = getattr(node, f.name)
            if value is None or isinstance(value, str):
                continue
            if dataclasses.is_dataclass(value):
                walk(value, f"{prefix}{f.name}.")
            else:
                out.append(FmuParameter(f"{prefix}{f.name}", value, _fmi_unit(f.metadata.get("unit", "1")),
                                        f.metadata.get("doc", "")))

    walk(params, "")
    if fidelity == "dynamic":
        out.append(FmuParameter(MAX_SUBSTEP, DEFAULT_MAX_SUBSTEP, "s",
                                "longest substep of the damper's integrator (from 1e-6 to 0.01 s)"))
    out.append(FmuParameter(INPUTS_AT_STEP_END, False, "",
                            "true: the inputs are the stroke at the end of the communication step; false: they are "
                            "the stroke at its start, extrapolated to its end"))
    return out


def extrapolated_stroke(position: float, velocity: float, step: float,
                        previous: tuple[float, float] | None) -> tuple[float, float]:
    """The stroke at the end of a communication step from the inputs at its start.

    Parameters
    ----------
    position, velocity : float
        The inputs at the step's start ``t`` [m, m/s].
    step : float
        The communication step ``h`` [s].
    previous : (float, float) or None
        The velocity input at the previous communication point [m/s] and the time from it
        to ``t`` [s]; None at the first step (no acceleration is then assumed).

    Returns
    -------
    (float, float)
        Position [m] and velocity [m/s] at ``t + h``: the velocity extrapolated linearly
        from the two velocity inputs, the position advanced by the trapezoid of the start
        and end velocities (exact for constant acceleration).
    """
    acceleration = 0.0
    if previous is not None and previous[1] > 0.0:
        acceleration = (velocity - previous[0]) / previous[1]
    end_velocity = velocity + acceleration * step
    return position + 0.5 * step * (velocity + end_velocity), end_velocity


class DamperCoSimulation:
    """The FMU's behaviour in plain Python: parameters, initialisation and communication steps.

    The pythonfmu slave (:mod:`qcar.studies.fmu_slave`) only maps FMI calls onto this.

    Parameters
    ----------
    params : DamperParameters
        The start values of the damper's parameters.
    fidelity : {"dynamic", "quasi-static"}
    """

    def __init__(self, params: DamperParameters, fidelity: str = "dynamic") -> None:
        if fidelity not in FIDELITIES:
            raise ValueError(f"fidelity {fidelity!r}: an FMU holds a hydraulic damper (valid: {', '.join(FIDELITIES)})")
        self.base = validate(params)
        self.fidelity = fidelity
        self.parameters = fmu_parameters(self.base, fidelity)
        self._start = {p.name: p.start for p in self.parameters}
        self.values = dict(self._start)
        self.damper = None
        self.initialised = False
        """True once the FMU has left initialisation mode (the slave sets it)."""
        self._built: dict[str, Any] | None = None  # the values the damper was built from
        self._previous: tuple[float, float] | None = None
        self.force = 0.0
        self.pressures = (0.0, 0.0, 0.0)

    # ---- parameters -------------------------------------------------------------------

    def set(self, name: str, value: Any) -> None:
        """Set a parameter before initialisation (their variability is fixed: FMI 2.0, 2.2.7).

        Raises
        ------
        FMUError
            An unknown name, or the FMU is initialised already.
        """
        if name not in self.values:
            raise FMUError(f"unknown parameter {name!r}")
        if self.initialised:
            raise FMUError(f"parameter {name} = {value!r}: fixed, so set only before the FMU is initialised")
        self.values[name] = type(self._start[name])(value)

    def damper_parameters(self) -> DamperParameters:
        """The damper's parameters with the values set applied, checked as a parameter file
        is (:meth:`DamperParameters.replace`; a :class:`ParameterError` names a bad one)."""
        changes = {name: value for name, value in self.values.items()
                   if not name.startswith("solver.") and value != self._start[name]}
        return self.base.replace(**changes) if changes else self.base

    # ---- initialisation and steps -----------------------------------------------------

    def initialize(self, position: float, velocity: float, command: float) -> None:
        """Put the damper at rest at the inputs, built anew if a parameter changed since
        (FMI 2.0 initialisation mode; the slave calls it on leaving it, and for outputs
        asked for in it).

        Raises
        ------
        FMUError
            A parameter the damper cannot take, or inputs outside its range: the project's message.
        """
        try:
            if self.damper is None or self._built != self.values:
                params = self.damper_parameters()
                options = {"max_substep": float(self.values[MAX_SUBSTEP])} if self.fidelity == "dynamic" else {}
                self.damper, self._built = make_damper(self.fidelity, params, **options), dict(self.values)
            self.damper.reset(float(position), float(velocity), float(command))
        except (ParameterError, ValueError, TypeError) as exc:
            raise FMUError(f"initialisation failed: {exc}") from None
        self._previous = None
        self._read()

    def step(self, step: float, position: float, velocity: float, command: float) -> None:
        """Advance the damper over a communication step of ``step`` [s] from the inputs at
        its start (or its end, with ``solver.inputs_at_step_end``); a failed step leaves the
        damper as it was.

        Raises
        ------
        FMUError
            An input outside the damper's range, or a step the model could not take.
        """
        if self.damper is None:
            raise FMUError("fmi2DoStep before the FMU was initialised")
        position, velocity, command = float(position), float(velocity), float(command)
        if self.values[INPUTS_AT_STEP_END]:
            end = (position, velocity)
        else:
            end = extrapolated_stroke(position, velocity, step, self._previous)
            # near the end of the travel, the extrapolation must not leave the admissible range
            lo, hi = self.damper.position_limits
            end = (min(max(end[0], lo), hi), end[1])
        state = self.damper.compiled().state
        saved = state.copy()
        try:
            self.damper.step(end[0], end[1], float(step), command)
        except (ValueError, TypeError, RuntimeError) as exc:
            state[:] = saved
            raise FMUError(f"a step of {step!r} s failed: {exc}") from None
        self._previous = (velocity, float(step))
        self._read()

    def _read(self) -> None:
        state = self.damper.compiled().state
        self.force = float(self.damper.force)
        self.pressures = tuple(float(state[i]) for i in _OUTPUT_PRESSURES)

    def outputs(self) -> dict[str, float]:
        """The outputs at the last communication point [N, Pa]."""
        return dict(zip((name for name, *_ in OUTPUTS), (self.force, *self.pressures)))

    # ---- FMU state (fmi2GetFMUstate / fmi2SetFMUstate) --------------------------------

    def get_state(self) -> dict[str, Any]:
        """Everything a later :meth:`set_state` needs, as JSON-able values."""
        return {"values": dict(self.values), "initialised": self.initialised, "previous": self._previous,
                "force": self.force,
                "pressures": list(self.pressures),
                "damper": None if self.damper is None else self.damper.compiled().state.tolist()}

    def set_state(self, saved: dict[str, Any]) -> None:
        """Return to a state :meth:`get_state` gave (of this FMU instance's parameters)."""
        self.values = {name: type(self._start[name])(value) for name, value in saved["values"].items()}
        if saved["damper"] is None:
            self.damper = None
        else:
            self.initialize(0.0, 0.0, 0.0)  # the damper of those parameters, then its state
            self.damper.compiled().state[:] = np.asarray(saved["damper"], dtype=float)
        self.initialised = bool(saved["initialised"])
        previous = saved["previous"]
        self._previous = None if previous is None else (float(previous[0]), float(previous[1]))
        self.force, self.pressures = float(saved["force"]), tuple(float(p) for p in saved["pressures"])


# ---- the model description ----------------------------------------------------------


def model_identifier(params: DamperParameters, fidelity: str) -> str:
    """The FMU's model name and identifier (a C identifier, FMI 2.0 section 4.3):
    ``qcar_damper_<name>``, ``_quasi_static`` added for that fidelity."""
    # FMI 2.0 asks for a C identifier: ASCII letters, digits and underscores
    name = re.sub(r"\W", "_", params.name.strip(), flags=re.ASCII) or "custom"
    return f"qcar_damper_{name}" + ("_quasi_static" if fidelity == "quasi-static" else "")


def complete_model_description(root, units: dict[str, str], declared: dict[str, str], starts: dict[str, str]) -> None:
    """Add what pythonfmu's model description lacks: units (with their SI base units and
    display units), declared types, the command's range, start values in full and the
    initial unknowns.

    Parameters
    ----------
    root : xml.etree.ElementTree.Element
        ``fmiModelDescription`` as pythonfmu built it.
    units : dict
        Variable name: FMI unit name (variables without one are left as they are).
    declared : dict
        Variable name: declared type (a key of the types defined here).
    starts : dict
        Variable name: its start value written in full (pythonfmu writes 16 digits).
    """
    from xml.etree.ElementTree import Element, SubElement

    used = set(units.values()) | {_TYPES[t][1] for t in declared.values()}
    unit_node = Element("UnitDefinitions")
    for name in sorted(used):
        exponents, displays = _UNITS[name]
        unit = SubElement(unit_node, "Unit", name=name)
        SubElement(unit, "BaseUnit", {k: str(v) for k, v in exponents.items()})
        for display, factor in displays:
            SubElement(unit, "DisplayUnit", name=display, factor=repr(factor))
    type_node = Element("TypeDefinitions")
    for type_name in sorted(set(declared.values())):
        quantity, unit = _TYPES[type_name]
        simple = SubElement(type_node, "SimpleType", name=type_name)
        SubElement(simple, "Real", {"quantity": quantity, "unit": unit} if quantity else {"unit": unit})
    # FMI 2.0 section 2.2: UnitDefinitions and TypeDefinitions follow CoSimulation
    position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, unit_node)
    root.insert(position + 1, type_node)
    for variable in root.find("ModelVariables"):
        name = variable.get("name")
        value = variable[0]
        if name in declared:
            value.set("declaredType", declared[name])
        if name in units:
            value.set("unit", units[name])
        if name in starts and value.get("start") is not None:
            value.set("start", starts[name])
        if name == "valve_command":
            value.set("min", "0")
            value.set("max", "1")
    # FMI 2.0 section 2.2.8: the outputs are unknowns in initialisation mode too
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    if outputs is not None and structure.find("InitialUnknowns") is None:
        initial = SubElement(structure, "InitialUnknowns")
        for unknown in outputs:
            SubElement(initial, "Unknown", index=unknown.get("index"))


# ---- export -------------------------------------------------------------------------


def _package_metadata() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, metadata

    import qcar

    try:
        meta = metadata("qcar-ride")
        author, licence = meta.get("Author") or "", meta.get("License-Expression") or meta.get("License") or ""
    except PackageNotFoundError:
        author, licence = "", ""
    return {"version": qcar.__version__, "author": author or "The qcar developers", "license": licence or "MIT"}


def _site_folders() -> list[str]:
    """The folders this Python imports installed packages from (the exporting environment)."""
    folders = []
    for key in ("purelib", "platlib"):
        folder = sysconfig.get_paths().get(key)
        if folder and folder not in folders and Path(folder).is_dir():
            folders.append(folder)
    return folders


def export_fmu(damper_params: DamperParameters, out_path: str | Path, fidelity: str = "dynamic") -> Path:
    """Write the damper as an FMI 2.0 co-simulation FMU (see the module docstring).

    Parameters
    ----------
    damper_params : DamperParameters
        The damper; its values are the FMU parameters' start values.
    out_path : str or Path
        The ``.fmu`` file to write (its folder is created; a file there is replaced).
    fidelity : {"dynamic", "quasi-static"}
        The damper model the FMU runs.

    Returns
    -------
    Path
        ``out_path``.

    Raises
    ------
    MissingDependency
        pythonfmu is not installed (the message says how to install it).
    ValueError
        An unknown fidelity, or ``out_path`` not a ``.fmu`` file.
    ParameterError
        ``damper_params`` fails the damper's checks.
    OSError
        ``out_path`` cannot be written.
    """
    if fidelity not in FIDELITIES:
        raise ValueError(f"fidelity {fidelity!r}: an FMU holds a hydraulic damper (valid: {', '.join(FIDELITIES)}; the "
                         "linear reference has no parameters or pressures to export)")
    out = Path(out_path)
    if out.suffix.lower() != ".fmu" or not out.stem:
        raise ValueError(f"{str(out)!r}: must be a .fmu file")
    if not isinstance(damper_params, DamperParameters):
        raise TypeError(f"damper_params must be a DamperParameters (see qcar.damper.load_parameters), got "
                        f"{type(damper_params).__name__}")
    params = validate(damper_params)
    try:
        from pythonfmu import FmuBuilder
    except ImportError:
        raise MissingDependency(f"exporting an FMU needs pythonfmu, which is not installed: {FMU_EXTRA}") from None
    if not FmuBuilder.has_binary():
        raise MissingDependency(f"pythonfmu has no FMU binary for this platform ({platform.system()} "
                                f"{platform.machine()}): it ships Linux and Windows x86-64 only")
    name = model_identifier(params, fidelity)
    package = _package_metadata()
    settings = {"fidelity": fidelity, "model_name": name, "qcar_version": package["version"],
                "python": f"{sys.version_info[0]}.{sys.version_info[1]}", **package}
    location = {"python": settings["python"], "executable": sys.executable, "site_folders": _site_folders()}
    out.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=".qcar-fmu-", dir=out.parent))
    saved_path, saved_module = list(sys.path), sys.modules.get(SLAVE_MODULE)
    try:
        source = work / "src"
        source.mkdir()
        script = source / f"{SLAVE_MODULE}.py"
        script.write_text(SLAVE_TEMPLATE, encoding="utf-8")
        save_parameters(params, source / PARAMETER_FILE)
        (source / SETTINGS_FILE).write_text(json.dumps(settings, indent=1), encoding="utf-8")
        (source / LOCATION_FILE).write_text(json.dumps(location, indent=1), encoding="utf-8")
        sys.modules.pop(SLAVE_MODULE, None)
        built = FmuBuilder.build_FMU(script, dest=work / f"{name}.fmu",
                                     project_files=[source / PARAMETER_FILE, source / SETTINGS_FILE,
                                                    source / LOCATION_FILE],
                                     canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        os.replace(built, out)
    finally:
        # pythonfmu leaves the script's folder on the path and its module imported
        sys.path[:] = saved_path
        if saved_module is None:
            sys.modules.pop(SLAVE_MODULE, None)
        else:
            sys.modules[SLAVE_MODULE] = saved_module
        shutil.rmtree(work, ignore_errors=True)
    return out


def fmu_summary(path: str | Path) -> dict[str, Any]:
    """What an exported FMU holds, read back from its model description: model name,
    FMI version and the counts of inputs, outputs and parameters."""
    import zipfile
    from xml.etree import ElementTree

    with zipfile.ZipFile(path) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    variables = list(root.find("ModelVariables"))
    count = {c: sum(1 for v in variables if v.get("causality") == c) for c in ("input", "output", "parameter")}
    return {"model_name": root.get("modelName"), "fmi_version": root.get("fmiVersion"), **count}
