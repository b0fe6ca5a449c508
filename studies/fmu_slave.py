"""The damper FMU's slave: the FMI 2.0 variables and calls (Modelica Association, 2014).

:class:`DamperSlave` maps pythonfmu's slave interface onto
:class:`qcar.studies.fmu.DamperCoSimulation`. The module the FMU carries
(``resources/qcar_damper_fmu.py``, :data:`qcar.studies.fmu.SLAVE_TEMPLATE`) only finds qcar
and declares ``class QcarDamperSlave(DamperSlave, Fmi2Slave)``, the class pythonfmu's C
wrapper instantiates: so the slave's code is the installed qcar's, and this module imports
without pythonfmu (it takes pythonfmu's names when a slave is made; the FMU carries a copy).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import qcar
from qcar.studies import fmu as _fmu

__all__ = ["DamperSlave"]

_KEPT = []
"""References held for pythonfmu's wrapper, which releases more than it takes (see
:meth:`DamperSlave._refuse` and :meth:`DamperSlave.__init__`)."""


class DamperSlave:
    """The hydraulic twin-tube damper as an FMI 2.0 co-simulation slave: the part of the FMU's
    slave class before pythonfmu's ``Fmi2Slave`` (a mixin; it needs that base).

    Parameters
    ----------
    **kwargs
        What pythonfmu passes: ``instance_name``, ``resources`` (the FMU's resources folder,
        which holds the damper's parameter file and the export's settings), ...
    """

    def __init__(self, **kwargs):
        from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Variability, Integer, Real
        from pythonfmu.enums import Fmi2Status

        from qcar.damper import load_parameters

        super().__init__(**kwargs)
        # pythonfmu 0.7.0's wrapper releases a reference to the slave module's namespace at
        # each instantiation that it never took (findClass: Py_DECREF of PyModule_GetDict's
        # borrowed reference): take one for it, or the namespace is freed after a few instances
        module = sys.modules.get(type(self).__module__)
        if module is not None:
            _KEPT.append(vars(module))
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-3)

        resources = Path(kwargs["resources"])
        settings = json.loads((resources / _fmu.SETTINGS_FILE).read_text(encoding="utf-8"))
        params = load_parameters(resources / _fmu.PARAMETER_FILE)
        self.sim = _fmu.DamperCoSimulation(params, settings["fidelity"])
        self.modelName = settings["model_name"]
        self.author = settings.get("author")
        self.version = settings.get("version")
        self.license = settings.get("license")
        self.description = (f"Hydraulic twin-tube damper '{params.name}', {settings['fidelity']} model "
                            f"(qcar-ride {settings.get('qcar_version', '?')}): stroke in, rod force and chamber "
                            "pressures out. Runs in Python: needs Python "
                            f"{settings.get('python', '?')} with qcar-ride installed where it runs.")
        self.inputs = {name: 0.0 for name, *_ in _fmu.INPUTS}
        units, declared, starts = {}, {}, {}
        for name, unit, type_name, doc in _fmu.INPUTS:
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                        description=doc, getter=self._input_getter(name),
                                        setter=self._input_setter(name)))
            units[name], declared[name] = unit, type_name
        for index, (name, unit, type_name, doc) in enumerate(_fmu.OUTPUTS):
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        description=doc, getter=self._output_getter(index)))
            units[name], declared[name] = unit, type_name
        for p in self.sim.parameters:
            kind = Boolean if isinstance(p.start, bool) else Integer if isinstance(p.start, int) else Real
            self.register_variable(kind(p.name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed,
                                        description=p.description,
                                        getter=self._parameter_getter(p.name), setter=self._parameter_setter(p.name)),
                                   nested=False)
            if kind is Real:
                units[p.name], starts[p.name] = p.unit, repr(float(p.start))
        self._units, self._declared, self._starts = units, declared, starts
        if settings.get("qcar_version") not in (None, qcar.__version__):
            self.log(f"exported with qcar-ride {settings['qcar_version']}, running with {qcar.__version__}: the damper "
                     "model may differ", Fmi2Status.warning)

    # ---- variables ------------------------------------------------------------------

    def _input_getter(self, name):
        return lambda: self.inputs[name]

    def _input_setter(self, name):
        def set_input(value):
            self.inputs[name] = float(value)
        return set_input

    def _output_getter(self, index):
        def get_output():
            if not self.sim.initialised:  # initialisation mode: the outputs at the current inputs
                self._initialise()
            return (self.sim.force, *self.sim.pressures)[index]
        return get_output

    def _parameter_getter(self, name):
        return lambda: self.sim.values[name]

    def _parameter_setter(self, name):
        def set_parameter(value):
            try:
                self.sim.set(name, value)
            except _fmu.FMUError as exc:
                self._refuse(exc)
        return set_parameter

    def to_xml(self, model_options=None):
        root = super().to_xml(model_options or {})
        _fmu.complete_model_description(root, self._units, self._declared, self._starts)
        return root

    # ---- FMI calls ------------------------------------------------------------------

    def _refuse(self, exc):
        """Fail the FMI call with ``exc``, its message logged.

        pythonfmu 0.7.0's wrapper turns the exception into fmi2Fatal, releasing its
        references to this instance, its class and its log queue, and releases them once
        more when the instance is freed (``cleanPyObject`` runs twice): one more reference to
        each is held here, or the log queue would be freed while the instance uses it (a
        heap corruption some time later). The damper is let go first: what is held is small.
        """
        from pythonfmu.enums import Fmi2Status

        self.log(str(exc), Fmi2Status.error)
        self.sim.damper = None
        _KEPT.append((self, type(self), self.log_queue))
        raise exc

    def _initialise(self):
        try:
            self.sim.initialize(self.inputs["stroke_position"], self.inputs["stroke_velocity"],
                                self.inputs["valve_command"])
        except _fmu.FMUError as exc:
            self._refuse(exc)

    def exit_initialization_mode(self):
        self._initialise()
        self.sim.initialised = True

    def do_step(self, current_time, step_size):
        from pythonfmu.enums import Fmi2Status

        try:
            self.sim.step(step_size, self.inputs["stroke_position"], self.inputs["stroke_velocity"],
                          self.inputs["valve_command"])
        except _fmu.FMUError as exc:  # fmi2Discard with the reason logged; the state is kept
            self.log(f"t = {current_time!r} s: {exc}", Fmi2Status.discard)
            return False
        return True

    def _get_fmu_state(self):
        return {"inputs": dict(self.inputs), "sim": self.sim.get_state()}

    def _set_fmu_state(self, state):
        try:
            self.inputs = {k: float(v) for k, v in state["inputs"].items()}
            self.sim.set_state(state["sim"])
        except (KeyError, TypeError, ValueError, _fmu.FMUError) as exc:
            self._refuse(_fmu.FMUError(f"not a state of this FMU: {exc}"))
