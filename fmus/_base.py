"""The pythonfmu base class of the four tfcosim FMUs: :class:`TableSlave`, driven by
the wrapper's variable table ``VARIABLES`` (declared with the helpers of
``fmus/_vars.py``, re-exported here): it registers the variables (table order =
value reference), answers the get/set calls (the accessors of ``fmus/_access.py``)
and steps the component. Its Real values are shared with the FMU's C launcher
(``fmus/_share.py``), which then answers ``fmi2GetReal``/``fmi2SetReal`` in Step
Mode without entering Python; the slave reads the inputs stored there and
stores every Real output it computes there too.

Status behaviour of the pythonfmu 0.7 runtime (``pythonfmu-export``, file
``src/pythonfmu/PySlaveInstance.cpp`` and ``fmi2.cpp`` of NTNU-IHB/PythonFMU):

* a Python exception escaping any callback becomes ``fmi2Fatal``; before it
  returns, the C++ side *releases its references* to the Python class, the
  instance and its log queue (``cleanPyObject``) but keeps the dangling
  pointers, and releases them again in ``fmi2FreeInstance``. Without care the
  next call or the free crashes the host (seen: SIGSEGV on the third failing
  instance). :meth:`TableSlave._fail` therefore parks one extra reference to
  each of the three objects in :data:`_KEEPALIVE` before every raise, which
  keeps the instance usable (terminate, free, reset) after the error;
* ``do_step`` returning ``False`` becomes ``fmi2Discard`` (the instance stays
  consistent);
* the return value of ``exit_initialization_mode`` is ignored; there is no
  way to return ``fmi2Error`` from Python with this runtime;
* log messages reach the host's logger callback only when the instance was
  created with ``loggingOn = fmi2True``.

Hence: invalid parameters (or inputs) at ``fmi2ExitInitializationMode`` give
``fmi2Fatal`` with an error-status log message naming the variable; a step
that cannot be taken (non-finite input, bad step size, component error)
gives ``fmi2Discard`` with an error-status log message naming the cause, and
the instance keeps its state from before the step. No physics here: the
wrappers map variables to a component of ``components/``.
"""
from __future__ import annotations

import abc
import copy
import inspect
import json
import math
import os
import sys
from typing import Any, Dict, List, Mapping, Optional, Tuple

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

if __package__:   # source tree: fmus._base
    from tfcosim_physics._params import ParameterError
    from ._vars import (BOOLEAN, INPUT, INTEGER, OUTPUT, PARAMETER, REAL, STRING, Var, _CONVERT,
                        _ZERO, dataclass_from, input_var, output_var, outputs_from, parameter_var,
                        parameters_from, variable_table)
    from ._share import GET, SET, STEP_DECLINED, STEP_DONE, STEP_DONE_LOGGED, offer, runs
    from ._access import (FmuError, INITIALIZATION as _INITIALIZATION, INSTANTIATED as _INSTANTIATED,
                          STEPPING as _STEPPING, TERMINATED as _TERMINATED, install_accessors)
else:             # inside the FMU as tfcosim_fmu_base, beside the bundled physics package
    from tfcosim_components._params import ParameterError
    from tfcosim_fmu_vars import (BOOLEAN, INPUT, INTEGER, OUTPUT, PARAMETER, REAL, STRING, Var, _CONVERT,
                                  _ZERO, dataclass_from, input_var, output_var, outputs_from,
                                  parameter_var, parameters_from, variable_table)
    from tfcosim_fmu_share import GET, SET, STEP_DECLINED, STEP_DONE, STEP_DONE_LOGGED, offer, runs
    from tfcosim_fmu_access import (FmuError, INITIALIZATION as _INITIALIZATION, INSTANTIATED as _INSTANTIATED,
                                    STEPPING as _STEPPING, TERMINATED as _TERMINATED, install_accessors)

#: name of the physics package inside the FMUs' resources/ (``components`` in the
#: source tree); a name of its own so that it never shadows, or is shadowed by, a
#: ``components`` package of the host or of another FMU in the same interpreter
BUNDLED_PACKAGE = "tfcosim_components"

__all__ = ["Var", "REAL", "INTEGER", "BOOLEAN", "STRING", "INPUT", "OUTPUT", "PARAMETER",
           "input_var", "output_var", "parameter_var", "parameters_from", "outputs_from",
           "variable_table", "dataclass_from", "TableSlave", "FmuError", "prefer_bundled_components"]

_INF = math.inf
_PYFMU_VAR = {REAL: Real, INTEGER: Integer, BOOLEAN: Boolean, STRING: String}
_PYFMU_CAUSALITY = {INPUT: Fmi2Causality.input, OUTPUT: Fmi2Causality.output,
                    PARAMETER: Fmi2Causality.parameter}
_PYFMU_VARIABILITY = {"continuous": Fmi2Variability.continuous, "discrete": Fmi2Variability.discrete,
                      "fixed": Fmi2Variability.fixed, "tunable": Fmi2Variability.tunable}

#: References parked here before every exception that crosses into the C++
#: runtime; see the module docstring. One tuple per raise, never released.
_KEEPALIVE: List[tuple] = []


def prefer_bundled_components(resources_dir: str) -> None:
    """Put ``<resources_dir>/tfcosim_components`` first on the search path of
    the already imported bundled physics package (:data:`BUNDLED_PACKAGE`).

    All FMUs of a host process share one interpreter, so the package is
    imported once, from the first FMU's ``resources/``. Hosts such as
    ``fmpy.simulate_fmu`` delete that folder after the run; the next FMU
    would then fail to import a submodule it needs. Modules already imported
    stay in memory; anything imported later comes from this FMU's copy —
    also below an already imported subpackage (``extractor``), whose own
    search path is the first FMU's folder too.
    """
    bundled = os.path.join(resources_dir, BUNDLED_PACKAGE)
    for name, mod in list(sys.modules.items()):
        if name == BUNDLED_PACKAGE or name.startswith(BUNDLED_PACKAGE + "."):
            folder = os.path.join(bundled, *name.split(".")[1:])
            paths = getattr(mod, "__path__", None)     # a module has none; a namespace package's is no list
            if isinstance(paths, list) and os.path.isdir(folder) and paths[:1] != [folder]:
                paths[:] = [folder] + [p for p in paths if p != folder]


class TableSlave(Fmi2Slave, abc.ABC):
    """Generic pythonfmu slave driven by the class attribute ``VARIABLES``.

    Subclasses set ``MODEL_IDENTIFIER``, ``DESCRIPTION``, ``VARIABLES``,
    ``OUTPUT_TYPE`` (the component's result NamedTuple), ``DEFAULT_STEP`` and
    implement :meth:`_build`, :meth:`_initial_outputs` and :meth:`_step`.

    FMU state (``CAN_GET_AND_SET_FMU_STATE``): a snapshot holds every
    variable value, the phase, the time and the component's internal state.
    pythonfmu's own hook would save the registered variables only, which
    loses the integrator state. By default the component is deep-copied
    (sharing the immutable objects named by :meth:`_shared_state`); a
    subclass with a JSON-compatible state overrides
    :meth:`_component_state` / :meth:`_restore_component_state` and sets
    ``CAN_SERIALIZE_FMU_STATE``.

    Variable values live in one list, ``self._v``, indexed by value reference
    (inputs, then outputs, then parameters). ``get_real``/``set_real``/... handle
    all the value references of one call through a table prepared the first
    time that list of references is seen (a slice for consecutive ones);
    ``_step`` and ``_initial_outputs`` receive the inputs as arguments named
    like them. Outputs are copied from the component after initialisation and
    after every step. Before ``exitInitializationMode`` an output read
    returns the value computed from the current parameters and inputs on a
    throw-away component (so an importer that exchanges values during
    initialisation sees meaningful, side-effect-free values).
    """

    MODEL_IDENTIFIER: str = ""
    DESCRIPTION: str = ""
    VARIABLES: Tuple[Var, ...] = ()
    OUTPUT_TYPE: Optional[type] = None
    DEFAULT_STEP: float = 0.02
    CAN_GET_AND_SET_FMU_STATE: bool = False
    CAN_SERIALIZE_FMU_STATE: bool = False

    # ------------------------------------------------------------------ class setup
    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if not cls.VARIABLES:
            return
        if not cls.MODEL_IDENTIFIER.isidentifier():
            raise TypeError(f"{cls.__name__}: MODEL_IDENTIFIER must be an identifier")
        reserved = sorted(v.name for v in cls.VARIABLES
                          if hasattr(TableSlave, v.name) or v.name in _INSTANCE_ATTRIBUTES)
        if reserved:
            raise TypeError(f"{cls.__name__}: variable names {reserved} clash with slave attributes")
        outputs = tuple(v.name for v in cls.VARIABLES if v.causality == OUTPUT)
        if cls.OUTPUT_TYPE is None or tuple(cls.OUTPUT_TYPE._fields) != outputs:
            raise TypeError(f"{cls.__name__}: outputs {outputs} must equal the fields of OUTPUT_TYPE")
        if cls.CAN_SERIALIZE_FMU_STATE and not cls.CAN_GET_AND_SET_FMU_STATE:
            raise TypeError(f"{cls.__name__}: serialising FMU states needs canGetAndSetFMUstate")
        order = [v.causality for v in cls.VARIABLES]
        n_in, n_out = order.count(INPUT), order.count(OUTPUT)
        if order != [INPUT] * n_in + [OUTPUT] * n_out + [PARAMETER] * (len(order) - n_in - n_out):
            raise TypeError(f"{cls.__name__}: VARIABLES must list inputs, then outputs, then parameters "
                            "(variable_table)")
        inputs = tuple(v.name for v in cls.VARIABLES[:n_in])
        for hook in ("_step", "_initial_outputs"):
            params = tuple(inspect.signature(getattr(cls, hook)).parameters)
            expected = ("self", "component", "t", "h") if hook == "_step" else ("self", "component")
            if params != expected + inputs and params[len(expected):] != ("inputs",):
                raise TypeError(f"{cls.__name__}.{hook} must take {expected[1:]} and then the inputs "
                                f"{inputs} in table order, got {params[1:]}")
        #: value slots (= value references): inputs [0, n_in), outputs [n_in, n_in + n_out),
        #: parameters after them
        cls._N_IN = n_in
        cls._N_OUT_END = n_in + n_out
        cls._OUTPUT_NAMES = tuple(v.name for v in cls.VARIABLES if v.causality == OUTPUT)
        #: outputs converted to their declared type after a step (Integer, Boolean,
        #: String); Real outputs are stored as the component returns them (floats)
        cls._CONVERTED_OUTPUTS = tuple((vr, _CONVERT[v.type]) for vr, v in enumerate(cls.VARIABLES)
                                       if v.causality == OUTPUT and v.type != REAL)
        cls._PARAMETERS = tuple(v.name for v in cls.VARIABLES if v.causality == PARAMETER)
        cls._REAL_PARAMETERS = tuple((vr, v.name) for vr, v in enumerate(cls.VARIABLES)
                                     if v.causality == PARAMETER and v.type == REAL)
        cls._REAL_INPUTS = tuple((vr, v.name) for vr, v in enumerate(cls.VARIABLES)
                                 if v.causality == INPUT and v.type == REAL)
        #: the finiteness test sums all inputs when all are numbers (Booleans add 0 or 1)
        cls._SUM_ALL_INPUTS = all(v.type != STRING for v in cls.VARIABLES[:n_in])
        cls._NAMES = tuple(v.name for v in cls.VARIABLES)
        #: shared with the C launcher (fmus/_share.py): every Real value may be read in C,
        #: a Real input also written (in Step Mode its setter only stores the value)
        cls._SHARE_FLAGS = tuple((GET | (SET if v.causality == INPUT else 0)) if v.type == REAL else 0
                                 for v in cls.VARIABLES)
        cls._REAL_SLOTS = tuple(vr for vr, v in enumerate(cls.VARIABLES) if v.type == REAL)
        cls._REAL_INPUT_SLOTS = tuple(vr for vr, _ in cls._REAL_INPUTS)
        cls._REAL_OUTPUT_RUNS = runs([vr for vr, v in enumerate(cls.VARIABLES)
                                       if v.causality == OUTPUT and v.type == REAL])
        install_accessors(cls)

    # ------------------------------------------------------------------ instance
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        if self.resources:
            prefer_bundled_components(self.resources)
        cls = type(self)
        self.modelName = cls.MODEL_IDENTIFIER
        self.description = cls.DESCRIPTION
        #: every variable value, indexed by value reference (table order)
        self._v = []
        for v in cls.VARIABLES:
            self.register_variable(_PYFMU_VAR[v.type](
                v.name, start=v.start, causality=_PYFMU_CAUSALITY[v.causality],
                variability=_PYFMU_VARIABILITY[v.variability], description=v.description,
                initial=None if v.initial is None else Fmi2Initial[v.initial]), nested=False)
        #: the values shared with the FMU's C launcher (None: all get/set in Python), and
        #: whether the launcher may answer now (Step Mode; mirrors ``_sh.header.active``)
        self._active = False
        self._instantiated_state()
        self._sh = offer(self.resources, cls.MODEL_IDENTIFIER, cls._SHARE_FLAGS, cls._REAL_SLOTS,
                         cls._REAL_INPUT_SLOTS)
        if self._sh is not None:
            self._sh.share_step(self._shared_step)
            self._sh.share_reset(self._shared_reset)
            self._out_packers = self._sh.packers(cls._REAL_OUTPUT_RUNS)

    def _instantiated_state(self) -> None:
        """The state right after instantiation: start values, no component
        (set by ``__init__`` and by the launcher's fmi2Reset, :meth:`_shared_reset`)."""
        self._v[:] = [_ZERO[v.type] if v.start is None else v.start for v in type(self).VARIABLES]
        self._component = None
        self._phase = _INSTANTIATED
        self._time = 0.0
        self._init_dirty = True
        self._warned: set = set()
        #: why the launcher's last step call was declined (do_step then refuses with it)
        self._declined: Optional[str] = None

    def _shared_reset(self) -> int:
        """fmi2Reset as the launcher calls it (``fmus/_share.py``): this slave back
        in the state pythonfmu's fmi2Reset gives by creating a new one (what
        ``__init__`` leaves), without registering the variables again; the values
        stay shared (inactive until Step Mode). Returns 1."""
        self._deactivate()
        self._instantiated_state()
        return 1

    # -- to implement ---------------------------------------------------------------
    @abc.abstractmethod
    def _build(self, p: Mapping[str, Any]):
        """Return a new component built from the parameter values ``p``
        (name -> value). Raise ParameterError/ValueError for invalid values."""

    @abc.abstractmethod
    def _initial_outputs(self, component, *inputs):
        """Outputs (an ``OUTPUT_TYPE``) right after initialisation, from the
        parameters (already in ``component``) and the current inputs, passed
        as arguments named like the inputs, in table order (checked when the
        class is made)."""

    @abc.abstractmethod
    def _step(self, component, t: float, h: float, *inputs):
        """Advance ``component`` over [t, t + h] with the current inputs (as
        for :meth:`_initial_outputs`) and return its outputs (an ``OUTPUT_TYPE``)."""

    def _shared_state(self, component) -> tuple:
        """Objects of ``component`` that never change after construction and
        are shared, not copied, by the default FMU-state snapshot."""
        return ()

    def _component_state(self, component):
        """Snapshot of the component's internal state (default: a deep copy)."""
        return copy.deepcopy(component, {id(o): o for o in self._shared_state(component)})

    def _restore_component_state(self, component, state):
        """Return the component to continue with, in the snapshot's state
        (default: a fresh deep copy, so one snapshot can be restored twice)."""
        return copy.deepcopy(state, {id(o): o for o in self._shared_state(state)})

    # -- helpers -----------------------------------------------------------------------
    def _label(self) -> str:
        return f"{self.MODEL_IDENTIFIER} instance {self.instance_name!r}"

    def _fail(self, exc: BaseException) -> None:
        """Log ``exc`` with status error and raise it into the C++ runtime
        (-> fmi2Fatal) without letting the runtime free the live objects."""
        msg = f"{self._label()}: {exc}"
        self.log(msg, Fmi2Status.error)
        _KEEPALIVE.append((self, self.log_queue, type(self)))
        raise FmuError(msg) from None

    def _refuse_step(self, msg: str) -> bool:
        self.log(f"{self._label()}: {msg}", Fmi2Status.error)
        return False

    def _parameter_values(self) -> Dict[str, Any]:
        v = self._v
        for vr, name in self._REAL_PARAMETERS:
            if not math.isfinite(v[vr]):
                raise ParameterError(name, v[vr], "must be a finite number")
        return dict(zip(self._PARAMETERS, v[self._N_OUT_END:]))

    def _check_inputs(self) -> Optional[str]:
        v = self._v
        for vr, name in self._REAL_INPUTS:
            x = v[vr]
            if not (x - x == 0.0):          # NaN or +-inf
                return f"input {name}={x!r} is not finite"
        return None

    def _store_outputs(self, out) -> None:
        v = self._v
        v[self._N_IN:self._N_OUT_END] = out          # one C-level copy (same length: OUTPUT_TYPE)
        for vr, conv in self._CONVERTED_OUTPUTS:
            v[vr] = conv(v[vr])
        if self._sh is not None:
            self._sh.push_packed(v, self._out_packers)

    # -- the values shared with the launcher: valid for C only in Step Mode ------------
    def _activate(self) -> None:
        if self._sh is not None and not self._active:
            self._sh.push(self._v)
            self._sh.header.active = 1
            self._active = True

    def _deactivate(self) -> None:
        """Take back the inputs the launcher may have set, and answer in Python."""
        if self._active:
            self._sh.header.active = 0
            self._active = False
            self._sh.pull(self._v)

    def _set_phase(self, phase: int) -> None:
        self._deactivate()
        self._phase = phase
        if phase == _STEPPING:
            self._activate()

    def _refresh_initial_outputs(self) -> None:
        """Outputs during instantiated/initialisation mode, computed on a
        throw-away component; failures are reported at exitInitializationMode."""
        self._init_dirty = False
        try:
            if self._check_inputs() is None:
                self._store_outputs(self._initial_outputs(self._build(self._parameter_values()),
                                                          *self._v[:self._N_IN]))
        except Exception as exc:  # noqa: BLE001 - reported properly at exitInitializationMode
            msg = f"{self._label()}: outputs not computable yet: {exc}"
            if msg not in self._warned:
                self._warned.add(msg)
                self.log(msg, Fmi2Status.warning)

    # ------------------------------------------------------------------ FMI callbacks
    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        self._time = float(start_time)

    def enter_initialization_mode(self):
        self._set_phase(_INITIALIZATION)
        self._init_dirty = True

    def exit_initialization_mode(self):
        try:
            problem = self._check_inputs()
            if problem:
                raise FmuError(problem)
            component = self._build(self._parameter_values())
            out = self._initial_outputs(component, *self._v[:self._N_IN])
        except Exception as exc:  # ParameterError, SeabedError, ValueError, ...
            self._fail(exc)
        self._component = component
        self._store_outputs(out)
        self._init_dirty = False
        self._set_phase(_STEPPING)

    def _advance(self, current_time: float, step_size: float) -> Optional[str]:
        """The step of fmi2DoStep in Step Mode (for :meth:`do_step` and the
        launcher's :meth:`_shared_step`): None when it was taken, else why not
        (the instance keeps its state from before the step)."""
        if not 0.0 < step_size < _INF:          # also NaN
            return f"communication step size {step_size!r} must be finite and > 0"
        if self._active:
            self._sh.pull(self._v)              # the inputs the launcher set
        # one C-level sum instead of a test per input: the sum is finite when every
        # input is (a NaN or an infinity makes it NaN or infinite); only a sum that is
        # not (or a finite sum that overflowed) is looked at input by input
        inputs = self._v[:self._N_IN]
        total = sum(inputs) if self._SUM_ALL_INPUTS else 1.0
        if total - total != 0.0 or not self._SUM_ALL_INPUTS:
            problem = self._check_inputs()
            if problem:
                return problem
        try:
            self._store_outputs(self._step(self._component, current_time, step_size, *inputs))
        except Exception as exc:  # noqa: BLE001 - any component error refuses the step
            return f"step at t={current_time!r} failed: {exc}"
        self._time = current_time + step_size
        return None

    def _shared_step(self, current_time: float, step_size: float) -> int:
        """fmi2DoStep as the launcher calls it in Step Mode (``fmus/_share.py``):
        :meth:`_advance` without logging. ``STEP_DONE`` (or ``STEP_DONE_LOGGED``
        when messages are queued), else ``STEP_DECLINED`` with nothing changed:
        the launcher then calls :meth:`do_step` through pythonfmu, which refuses
        the step with the reason kept in ``_declined`` (the step is not tried twice)."""
        problem = self._advance(current_time, step_size)
        if problem is not None:
            self._declined = problem
            return STEP_DECLINED
        return STEP_DONE_LOGGED if self.log_queue else STEP_DONE

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._declined is not None:          # the launcher's step call was declined just now
            msg, self._declined = self._declined, None
            return self._refuse_step(msg)
        if self._phase != _STEPPING:
            return self._refuse_step("fmi2DoStep called outside step mode "
                                     "(before fmi2ExitInitializationMode or after fmi2Terminate)")
        problem = self._advance(current_time, step_size)
        return True if problem is None else self._refuse_step(problem)

    def terminate(self):
        self._set_phase(_TERMINATED)

    # -- getters/setters --------------------------------------------------------------
    # get_real/set_real/... are made per class by fmus/_access.py (install_accessors):
    # one call handles all its value references through a table built once.

    # -- FMU state: every variable value plus the component's internal state ------------
    def _get_fmu_state(self):
        try:
            if not self.CAN_GET_AND_SET_FMU_STATE:
                raise FmuError("fmi2GetFMUstate is not supported (canGetAndSetFMUstate=false)")
            if self._active:
                self._sh.pull(self._v)
            c = self._component
            return {"model": self.MODEL_IDENTIFIER, "values": list(self._v),
                    "phase": self._phase, "time": self._time, "built": c is not None,
                    "component": None if c is None else self._component_state(c),
                    "owner": self}
        except Exception as exc:  # noqa: BLE001
            self._fail(exc)

    def _set_fmu_state(self, state):
        try:
            if not self.CAN_GET_AND_SET_FMU_STATE:
                raise FmuError("fmi2SetFMUstate is not supported (canGetAndSetFMUstate=false)")
            if not isinstance(state, dict) or "invalid" in state:
                raise FmuError(f"not an FMU state: {state.get('invalid') if isinstance(state, dict) else state!r}")
            values = state["values"]
            if state.get("model") != self.MODEL_IDENTIFIER or len(values) != len(self._NAMES):
                raise FmuError(f"the FMU state belongs to {state.get('model')!r}, not to this FMU")
            self._deactivate()
            self._v = [_CONVERT[v.type](value) for v, value in zip(self.VARIABLES, values)]
            self._phase = int(state["phase"])
            self._time = float(state["time"])
            if state["built"]:
                current = self._component
                if current is None:
                    current = self._build(self._parameter_values())
                self._component = self._restore_component_state(current, state["component"])
            else:
                self._component = None
            self._init_dirty = self._phase < _STEPPING
            if self._phase == _STEPPING:
                self._activate()
        except Exception as exc:  # noqa: BLE001
            self._fail(exc)

    # The runtime calls these two on the class. pythonfmu's versions json-encode
    # the state; an exception here would free the live instance (module
    # docstring), so failures go through the owner's _fail or become a marker
    # that _set_fmu_state rejects.
    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        owner = state.get("owner") if isinstance(state, dict) else None
        try:
            if owner is None or not owner.CAN_SERIALIZE_FMU_STATE:
                raise FmuError("fmi2SerializeFMUstate is not supported (canSerializeFMUstate=false)")
            return json.dumps({k: v for k, v in state.items() if k != "owner"}).encode("utf-8")
        except Exception as exc:  # noqa: BLE001
            if isinstance(owner, TableSlave):
                owner._fail(exc)
            return b"{}"

    @staticmethod
    def _fmu_state_from_bytes(data: bytes):
        try:
            state = json.loads(bytes(data).decode("utf-8"))
            if not isinstance(state, dict) or "values" not in state:
                raise ValueError("missing values")
            return state
        except Exception as exc:  # noqa: BLE001
            return {"invalid": f"cannot deserialise FMU state ({exc})"}


#: Attributes set by pythonfmu's Fmi2Slave.__init__ or by TableSlave: no variable may use them.
_INSTANCE_ATTRIBUTES = frozenset({
    "vars", "instance_name", "resources", "visible", "log_queue", "guid", "author", "license",
    "version", "copyright", "modelName", "description", "default_experiment", "log_categories"})
