"""The FMU's Python side: the chain drive (``cosim.DriveCosim``) behind
pythonfmu's slave class, its variables from ``fmi_variables``.

``chain-model fmu`` packs this file as the FMU's script, beside a copy of
chain_model_py and the parameter file it was built with.  pythonfmu's
launcher turns any Python exception into fmi2Fatal, after which a host may
not touch the instance again; so nothing here raises.  A refusal is logged
and kept as the call's status, which the FMU's entry points (``fmu_shim.c``)
read back through :data:`STATUS_REFERENCE` and return: fmi2Error for a value
not taken or a call out of order, the instance unchanged and still usable;
fmi2Discard for a step on held inputs that lowered limits refuse (nothing
stepped) and fmi2Warning for the step the coupled chain breaks on.
"""

from __future__ import annotations

import os
import traceback
from collections.abc import Callable, Iterable
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

try:
    from chain_model_py.cosim import DriveCosim
    from chain_model_py.fmi_variables import UNITS, VARIABLES, FmiVariable, fmi_unit
    from chain_model_py.parameters import ChainParams
    from chain_model_py.paramfile import load_params
except ImportError as exc:  # the host's Python lacks numpy, scipy or PyYAML
    # An exception at instantiation would crash the host in pythonfmu's
    # launcher: the instance is made and every call says what is missing.
    MISSING: str | None = (
        f"the FMU's Python cannot import {exc.name or exc} (pip install -r resources/requirements.txt, "
        "or pythonfmu deploy)"
    )
else:
    MISSING = None

PARAMETER_FILE = "parameters.yaml"
"""The parameter file in the FMU's resources: its values are the start values."""
STATUS_REFERENCE = 0x7FFF_FFFF
"""A value reference outside the model description: fmi2GetInteger on it
gives the status of the call before (0 fmi2OK, 3 fmi2Error)."""

_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
_CONVERT: dict[str, Callable[[Any], Any]] = {"Real": float, "Integer": int, "Boolean": bool, "String": str}
_SETTABLE = (Fmi2Causality.parameter, Fmi2Causality.input)


def _params(resources: str | None) -> ChainParams:
    path = os.path.join(resources, PARAMETER_FILE) if resources else ""
    if path and os.path.exists(path):
        return load_params(path)
    return ChainParams.defaults()


class ChainDrive(Fmi2Slave):
    """Roller-chain final drive: the paper's efficiency and tension model, the coupled chain, the swingarm loads."""

    author = "chain_drive maintainers"
    license = "Apache-2.0"
    version = "0.1.0"
    description = (
        "Roller-chain final drive (chain_drive): system and tension efficiency, span tensions, losses, wheel "
        "torque; kinematic or coupled (compliant chain, lash, cush drive) by drive.mode; swingarm loads."
    )
    default_experiment = DefaultExperiment(start_time=0.0, step_size=1e-3)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.status = Fmi2Status.ok
        self.terminated = False
        if MISSING is not None:
            return
        try:
            params = _params(self.resources)
        except Exception as exc:  # a parameter file edited in the FMU: the defaults, said why
            self._say(f"{exc}; the built-in defaults are used", Fmi2Status.warning)
            params = ChainParams.defaults()
        self.drive = DriveCosim(params)
        for variable in VARIABLES:
            self._register(variable)

    def _register(self, v: FmiVariable) -> None:
        causality = getattr(Fmi2Causality, v.causality)
        variability = getattr(Fmi2Variability, v.variability)
        convert = _CONVERT[v.fmi_type]
        drive, name = self.drive, v.name

        def getter() -> Any:
            return convert(drive.value(name))

        # Values are set by _set, a call's all together, not one by one.
        var = _TYPES[v.fmi_type](
            name, causality=causality, variability=variability, description=v.description, getter=getter
        )
        self.register_variable(var, nested=False)

    def _refused(self, error: str | None) -> None:
        if error is not None:
            self._say(error, Fmi2Status.error)

    def _say(self, message: str, status: Fmi2Status) -> None:
        """Log ``message`` and make ``status`` this call's (the worse one wins)."""
        # The host's logger takes the message as a printf format.
        self.log(message.replace("%", "%%"), status)
        self.status = max(self.status, status)

    def _guarded(self, call: str, work: Callable[[], Any], fallback: Any = None) -> Any:
        """``work()``, with the status of this call; an exception is logged
        as an error, never passed to the launcher."""
        self.status = Fmi2Status.ok
        if MISSING is not None:
            self._refused(f"{call}: {MISSING}")
            return fallback
        try:
            return work()
        except Exception as exc:
            lines = traceback.format_exception_only(type(exc), exc)
            self._refused(f"{call}: {''.join(lines).strip()}")
            return fallback

    # -- FMI entry points --------------------------------------------------------

    def enter_initialization_mode(self) -> None:
        self._guarded("fmi2EnterInitializationMode", lambda: None)

    def exit_initialization_mode(self) -> None:
        self._guarded("fmi2ExitInitializationMode", lambda: self._refused(self.drive.initialize()))

    def terminate(self) -> None:
        self._guarded("fmi2Terminate", lambda: setattr(self, "terminated", True))

    def do_step(self, current_time: float, step_size: float) -> bool:
        """False (fmi2Discard: the last successful time is the step's start)
        when nothing was stepped."""

        def step() -> bool:
            if self.terminated:
                self._refused("the FMU has terminated: fmi2Reset or fmi2FreeInstance")
                return True
            outcome = self.drive.step(step_size)
            self._refused(outcome.error)
            for said in (outcome.nothing, outcome.warning):
                if said is not None:
                    self._say(said, Fmi2Status.warning)
            return outcome.nothing is None

        return bool(self._guarded("fmi2DoStep", step, True))

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        self._guarded("fmi2SetReal", lambda: self._set(vrs, values, "Real"))

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._guarded("fmi2SetInteger", lambda: self._set(vrs, values, "Integer"))

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._guarded("fmi2SetBoolean", lambda: self._set(vrs, values, "Boolean"))

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        self._guarded("fmi2SetString", lambda: self._set(vrs, values, "String"))

    def _set(self, vrs: Iterable[int], values: Iterable[Any], fmi_type: str) -> None:
        """One call's values, all of them or none (``DriveCosim.set_values``)."""
        if self.terminated:
            self._refused("the FMU has terminated: fmi2Reset or fmi2FreeInstance")
            return
        changes = {}
        for vr, value in zip(vrs, values, strict=False):
            var = self.vars.get(vr)
            if var is None or not isinstance(var, _TYPES[fmi_type]) or var.causality not in _SETTABLE:
                self._refused(f"value reference {vr} is no {fmi_type} input or parameter of the FMU; nothing set")
                return
            changes[var.name] = _CONVERT[fmi_type](value)
        self._refused(self.drive.set_values(changes))

    def get_real(self, vrs: list[int]) -> list[float]:
        return self._get("fmi2GetReal", vrs, "Real", 0.0)

    def get_integer(self, vrs: list[int]) -> list[int]:
        if list(vrs) == [STATUS_REFERENCE]:
            return [int(self.status)]  # read by the entry points, not a call of the master's
        return self._get("fmi2GetInteger", vrs, "Integer", 0)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        return self._get("fmi2GetBoolean", vrs, "Boolean", False)

    def get_string(self, vrs: list[int]) -> list[str]:
        return self._get("fmi2GetString", vrs, "String", "")

    def _get(self, call: str, vrs: list[int], fmi_type: str, empty: Any) -> list[Any]:
        def values() -> list[Any]:
            out = []
            for vr in vrs:
                var = self.vars.get(vr)
                if var is None or not isinstance(var, _TYPES[fmi_type]):
                    self._refused(f"value reference {vr} is no {fmi_type} variable of the FMU")
                    out.append(empty)
                else:
                    out.append(var.getter())
            return out

        result: list[Any] = self._guarded(call, values, [empty] * len(vrs))
        return result

    # -- the model description -----------------------------------------------------

    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's description with what it leaves out: the unit
        definitions, each Real's unit, min and max, the outputs' (lack of)
        direct dependencies and the initial unknowns."""
        root: Element = super().to_xml(model_options or {})
        by_name = {v.name: v for v in VARIABLES}
        used = sorted({fmi_unit(v) for v in VARIABLES if fmi_unit(v)})
        units = Element("UnitDefinitions")
        for unit in used:
            u = SubElement(units, "Unit", name=unit)
            exponents = UNITS.get(unit)
            if exponents is not None:
                base = {k: (f"{x:g}" if k == "factor" else str(int(x))) for k, x in exponents.items()}
                SubElement(u, "BaseUnit", base)
        # UnitDefinitions comes right after CoSimulation in FMI 2.0's schema.
        position = [child.tag for child in root].index("CoSimulation") + 1
        root.insert(position, units)
        model_variables = root.find("ModelVariables")
        assert model_variables is not None
        outputs: list[int] = []
        for index, element in enumerate(model_variables, start=1):
            v = by_name[element.attrib["name"]]
            typed = element[0]
            if v.fmi_type == "Real" and fmi_unit(v):
                typed.set("unit", fmi_unit(v))
            if v.fmi_type in ("Real", "Integer"):
                for key, bound in (("min", v.low), ("max", v.high)):
                    if bound is not None:
                        typed.set(key, repr(float(bound)) if v.fmi_type == "Real" else str(int(bound)))
            if v.causality == "output":
                outputs.append(index)
        structure = root.find("ModelStructure")
        assert structure is not None
        for old in list(structure):
            structure.remove(old)
        declared = SubElement(structure, "Outputs")
        for index in outputs:
            # A step's outputs come from the inputs held over it: none
            # follows an input set at the same instant.
            SubElement(declared, "Unknown", index=str(index), dependencies="")
        initial = SubElement(structure, "InitialUnknowns")
        for index in outputs:
            SubElement(initial, "Unknown", index=str(index))
        return root
