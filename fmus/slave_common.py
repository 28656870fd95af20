"""What the two FMU slave templates share: a component's life cycle behind FMI.

``fmus/slave_template.py`` (FMI 2.0, pythonfmu) and ``fmus/slave_template3.py``
(FMI 3.0, pythonfmu3) each define one slave class whose bases are
:class:`ComponentSlave` and pythonfmu's (or pythonfmu3's) slave class.
:class:`ComponentSlave` holds everything that does not depend on the FMI
version: building the component, the start time, Initialization Mode (outputs
computed on demand from the parameters and inputs set so far), the step, the
rule that nothing raises into the FMU's binary, parameter setting through the
component's validation, the FMU state (the component's whole state) and its
serialisation with ``fmus/statecodec.py``, and the ``<UnitDefinitions>`` of the
model description. The templates keep what differs with the FMI version: the
base class, variable registration and types, the value transfers and the rest
of the model description.

Like ``statecodec.py``, this file is packed into every FMU as a private module
``fmu_slave_common_<build id>`` (:func:`fmus.adapter.build_fmu`), so it imports
the standard library only: what differs per FMU and per FMI version reaches it
as class attributes of the template's class (see :class:`ComponentSlave`).

Why nothing raises: pythonfmu 0.7.0 turns a Python exception escaping into its
binary into a C++ exception whose clean-up corrupts the interpreter (a segfault
at a later garbage collection), and a raise where pythonfmu cannot return an
error status (restoring a state) makes the instance fatal. So a failure is
logged with status error (the host sees the message at once) and the next
``doStep`` fails.
"""

import importlib
import importlib.machinery
import importlib.util
import os
import sys
import traceback
from xml.etree.ElementTree import Element, SubElement

__all__ = ["ComponentSlave", "PYTYPE", "component_class"]

#: Python type of a value of each port type (what a scalar variable's value is converted to).
PYTYPE = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


def component_class(package, module, name, shared=None):
    """The component class ``name`` of module ``module`` of the FMU's private package ``package``.

    ``shared`` (``private package -> {module -> deep digest}``, see fmus/shared_code.py): the
    plain modules an earlier FMU of this process imported under the same digest are that
    FMU's module objects, not new copies (``COSIM_FMU_SHARED_CODE=0``: never).
    """
    table = None
    if shared and os.environ.get("COSIM_FMU_SHARED_CODE", "1").strip() != "0":
        table = _shared_table()
        for pkg, digests in shared.items():
            for mod, digest in digests.items():
                table.names.setdefault(pkg + "." + mod, digest)
    cls = getattr(importlib.import_module(package + "." + module), name)
    if table is not None:  # what this FMU imported itself, for the next FMUs
        for pkg, digests in shared.items():
            folder = getattr(sys.modules.get(pkg), "__path__", [None])[0]
            for mod, digest in digests.items():
                table.share(sys.modules.get(pkg + "." + mod), digest)
                if folder is not None:  # where a module not imported yet can be found
                    table.files.setdefault(digest, []).append(os.path.join(folder, *mod.split(".")) + ".py")
    return cls


#: The marker of the process-wide table of shared modules on ``sys.meta_path``: the digest
#: scheme of fmus/shared_code.py (``SCHEME``, equal by test), so tables of other rules never mix.
_SHARED_MARK = "hooptruss-cosim shared code 1"


class _SharedModules:
    """The process-wide table of shared modules, and the finder that serves them.

    ``names`` maps a private module name of any FMU to its deep digest, ``modules`` a
    digest to the module object the first FMU with it imported, ``files`` a digest to the
    files of that content in the FMUs' folders. Asked for a name whose digest has a module,
    the finder gives that object (nothing is executed again). A name whose module nobody
    imported yet (a late import inside a function of a shared module, which names the
    package of the FMU that imported it first) is imported from any of those files that
    still exists, and shared from then on. Every other name is left to the usual finders.
    """

    def __init__(self):
        self.mark = _SHARED_MARK
        self.names = {}
        self.modules = {}
        self.files = {}

    def share(self, module, digest):
        """Offer ``module`` (None: nothing) under ``digest`` if none is offered yet."""
        if module is not None:
            self.modules.setdefault(digest, module)

    def find_spec(self, fullname, path=None, target=None):
        digest = self.names.get(fullname)
        if digest is None:
            return None
        module = self.modules.get(digest)
        if module is not None:
            return importlib.util.spec_from_loader(fullname, _SharedLoader(module))
        for file in self.files.get(digest, ()):
            if os.path.isfile(file):
                return importlib.util.spec_from_file_location(
                    fullname, file, loader=_SharingLoader(fullname, file, self, digest))
        return None


class _SharedLoader:
    """Loads one shared module: the object itself, its attributes untouched, run no more."""

    def __init__(self, module):
        self.module = module
        self.spec = getattr(module, "__spec__", None)

    def create_module(self, spec):
        return self.module

    def exec_module(self, module):
        # the import system gave the module the new name's spec: its own goes back, so that its
        # relative imports keep resolving in the package it was imported from (__package__)
        module.__spec__ = self.spec


class _SharingLoader(importlib.machinery.SourceFileLoader):
    """Loads a module of shared content from a file, then offers it to the next FMUs."""

    def __init__(self, fullname, path, table, digest):
        super().__init__(fullname, path)
        self.table, self.digest = table, digest

    def exec_module(self, module):
        super().exec_module(module)
        self.table.share(module, self.digest)


def _shared_table():
    """The process's table of shared modules, put first on ``sys.meta_path`` by the first FMU."""
    for finder in sys.meta_path:
        if getattr(finder, "mark", None) == _SHARED_MARK:
            return finder
    table = _SharedModules()
    sys.meta_path.insert(0, table)
    return table


class ComponentSlave:
    """The FMI-version-independent part of an FMU slave wrapping one component.

    A template's class lists it before pythonfmu's slave class (so these
    methods are the ones the binary calls), sets the class attributes below
    (what differs per FMU and per FMI version), and calls :meth:`_start` in its
    ``__init__`` right after the base class's.
    """

    #: the FMI version's error status (``Fmi2Status.error``, ``Fmi3Status.error``)
    _ERROR = None
    #: the FMI function named when a serialised state is refused
    _DESERIALIZE = "fmiDeserializeFMUState"
    #: whether the FMU state holds the time reached (FMI 3.0: the independent variable ``time``)
    _STATE_HAS_TIME = False
    #: the FMU's private copy of fmus/statecodec.py
    _CODEC = None
    #: written into every serialised state and checked on reading one: model, code and structure
    _STATE_KEY = ""
    #: private package name -> the package it copies (dataclass names in states use the latter)
    _PRIVATE = {}
    #: <BaseUnit> attributes per unit string, computed at build time (fmus.adapter)
    _BASE_UNITS = {}

    def _start(self, cls, structural, default_experiment):
        """Build the component with the FMU's structural parameters; the life cycle starts before initialisation.

        ``default_experiment`` is pythonfmu's (or pythonfmu3's) ``DefaultExperiment`` class.
        """
        self.description = cls.model_description or cls.model_name
        self.default_experiment = default_experiment(*cls.default_experiment)
        self._c = cls(instance_name=self.instance_name, **structural)
        self._t0 = float(cls.default_experiment[0])
        self._time = self._t0  # the time reached (FMI 3.0: the variable time)
        self._failed = None
        # FMI mode: outputs are InitialUnknowns, readable in Initialization Mode
        self._init_mode = False
        self._dirty = True  # a parameter or input changed since the last initialize
        self._units = {}  # variable name -> unit, for the Real variables with a unit
        self._buffer_moves = ({}, {})  # (kind, VR bytes) -> move, for gets and for sets

    # -- value buffers: what hooptruss-cosim's own FMU binary calls (fmus/native) -------------
    #: the slave's getter and setter for each kind of buffer of fmus/native/bridge.h
    #: (0 Float64, 1 Int32, 2 Boolean as int32 (FMI 2), 3 Boolean as a byte (FMI 3))
    _BUFFER_METHODS = {0: ("get_real", "set_real"), 1: ("get_integer", "set_integer"),
                       2: ("get_boolean", "set_boolean"), 3: ("get_boolean", "set_boolean")}
    _BUFFER_DTYPES = {0: "float64", 1: "int32", 2: "int32", 3: "uint8"}
    _BUFFER_CACHE = 256  # distinct VR lists remembered per instance and direction

    def _buffer_view(self, kind, buf):
        """The numpy array (dtype of ``kind``, see ``_BUFFER_DTYPES``) over buffer ``buf``, a
        memoryview of the host's values: what the moves of :meth:`_buffer_plan` take. The binary
        keeps it for the next call that passes the same host buffer."""
        import numpy as np

        return np.frombuffer(buf, dtype=self._BUFFER_DTYPES[kind])

    def _buffer_plan(self, kind, vrs, setting):
        """The function moving the values of value references ``vrs`` (a buffer of uint32) between
        an array over the host's values (:meth:`_buffer_view`) and the variables: ``move(values)``
        writes them into it (``setting`` False) or sets them from it. The binary asks once per VR
        list and keeps the function; it is cached here too (by kind and list)."""
        key = (kind, bytes(vrs))
        moves = self._buffer_moves[1 if setting else 0]
        move = moves.get(key)
        if move is None:
            move = self._make_buffer_plan(kind, vrs, setting)
            if len(moves) < self._BUFFER_CACHE:
                moves[key] = move
        return move

    def _make_buffer_plan(self, kind, vrs, setting):
        """:meth:`_buffer_plan`'s function, through the template's getter or setter of the type
        (values converted with numpy); a template may plan some kinds faster."""
        import numpy as np

        refs = np.frombuffer(vrs, dtype=np.uint32).tolist()
        method = getattr(self, self._BUFFER_METHODS[kind][1 if setting else 0])
        boolean = kind in (2, 3)
        if setting:
            def move(values):
                values = values.tolist()
                method(refs, [bool(v) for v in values] if boolean else values)
        else:
            def move(values):
                values[:] = method(refs)
        return move

    # -- failures, parameters, outputs in Initialization Mode ---------------------------
    def _fail(self, message):
        """Log ``message`` with status error and fail the next doStep (never raises)."""
        self._failed = message
        self.log(message, self._ERROR)

    def _set_parameter(self, label, pname, value, idx=None, convert=None):
        """Set parameter ``pname`` through the component, which validates it; a failure goes to :meth:`_fail`.

        ``idx``: the element of a vector parameter that ``value`` is; ``convert``: applied
        to ``value`` first (inside the guard); ``label`` names the variable in the message.
        """
        self._dirty = True
        try:
            if convert is not None:
                value = convert(value)
            if idx is not None:
                arr = self._c.get(pname)
                arr[idx] = value
                value = arr
            self._c.set(pname, value)
        except Exception as exc:
            self._fail(str(exc) or f"setting {label} failed")

    def _variable_kind(self, port):
        """Causality, variability and initial of a port's variables, in the template's FMI enums
        (class attributes ``_ENUMS`` = (causality, variability, initial), ``_TYPE_VARIABILITY``)."""
        causality, variability, initial = self._ENUMS
        if port.causality == "parameter":
            return dict(causality=causality.parameter, variability=variability.fixed, initial=initial.exact)
        if port.causality == "input":
            return dict(causality=causality.input, variability=self._TYPE_VARIABILITY[port.type])
        # a held output (a sampled-data command, a mean over the step) is piecewise constant
        held = port.name in self._c.held_outputs
        return dict(causality=causality.output,
                    variability=variability.discrete if held else self._TYPE_VARIABILITY[port.type],
                    initial=initial.calculated)

    def _scalar_variable(self, name, port, idx):
        """The keywords of scalar variable ``name``: element ``idx`` of ``port`` (None: a scalar port).

        Its getter and setter (closures reading ``self._c.values`` at call time: set_state
        replaces the mapping), start value, description and :meth:`_variable_kind`. An
        element's getter converts to the port's Python type when the template's
        ``_TYPED_ELEMENTS`` says so.
        """
        pname = port.name
        pytype = PYTYPE[port.type]
        if idx is None:
            def getter():
                return self._c.values[pname]
        elif self._TYPED_ELEMENTS:
            def getter():
                return pytype(self._c.values[pname][idx])
        else:
            def getter():
                return self._c.values[pname][idx]
        if port.causality == "output":  # computed on demand in Initialization Mode
            getter = self._output_getter(getter)
        setter = None
        if port.causality == "parameter":
            def setter(v):
                self._set_parameter(name, pname, v, idx)  # validated, never raising into the binary
        elif port.causality == "input":
            def setter(v):
                self._dirty = True
                if idx is None:
                    self._c.put(pname, pytype(v))
                else:
                    self._c.values[pname][idx] = v
        desc = port.description or None
        if idx is not None and desc:
            desc = f"{desc} (element {idx + 1} of {port.size})"
        start = None
        if port.causality != "output":
            sv = port.start_value()
            start = pytype(sv if idx is None else sv[idx])
        return dict(start=start, description=desc, getter=getter, setter=setter, **self._variable_kind(port))

    def _output_getter(self, read):
        """The getter of an output variable: ``read()``, the component initialised first in Initialization Mode.

        There an output is computed from the parameters and inputs set so far
        (initialise on demand), as a master reading the InitialUnknowns (libcosim) expects.
        """
        def getter():
            if self._init_mode:
                self._initialize_now()
            return read()
        return getter

    # -- life cycle --------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        """The start time (fmi2SetupExperiment; FMI 3.0: that of fmi3EnterInitializationMode)."""
        self._t0 = float(start_time)
        self._time = self._t0

    def enter_initialization_mode(self):
        """Enter Initialization Mode: outputs read there are computed on demand."""
        self._init_mode = True
        self._dirty = True

    def _initialize_now(self):
        """Initialise the component from the current parameters and inputs, unless done already."""
        if self._failed or not self._dirty:
            return
        self._dirty = False
        try:
            self._c.initialize(self._t0)
        except Exception as exc:
            self._fail(f"{self.instance_name}: initialisation failed: {exc}")

    def exit_initialization_mode(self):
        """Leave Initialization Mode with the component initialised (or the failure logged again)."""
        self._init_mode = False
        if self._failed:
            self.log(self._failed, self._ERROR)  # again: it may have happened in a getter
            return
        self._initialize_now()

    def do_step(self, current_time, step_size):
        """Step the component from ``current_time`` by ``step_size``; False (status error) on a failure."""
        if self._failed:
            self.log(f"{self.instance_name}: cannot step after an earlier error: {self._failed}", self._ERROR)
            return False
        try:
            self._c.step(current_time, step_size)
        except Exception as exc:
            msg = str(exc) or type(exc).__name__
            self.log(f"{self.instance_name}: step at t={current_time:.9g} failed: {msg}", self._ERROR)
            self.log(traceback.format_exc(), self._ERROR, "logAll")
            return False
        self._time = current_time + step_size
        return True

    # -- FMU state: the component's whole internal state -----------------------------------
    def _get_fmu_state(self):
        state = {"component": self._c.get_state()}
        if self._STATE_HAS_TIME:
            state["time"] = self._time
        return state

    def _set_fmu_state(self, state):
        why = self._state_problem(state)
        if why:
            # refused: keep the current state, log the reason with status error, and fail the
            # next doStep (pythonfmu 0.7.0 and pythonfmu3 cannot return an error status here,
            # only a fatal one by raising, which destroys the instance), so no host steps on
            # believing it restored
            self._fail(f"{self.instance_name}: FMU state rejected: {why}")
            return
        try:
            self._c.set_state(state["component"])
            if self._STATE_HAS_TIME:
                self._time = state["time"]
        except Exception as exc:
            self._fail(f"{self.instance_name}: cannot restore the FMU state: {exc}")

    def _state_problem(self, state):
        """Why ``state`` (from :meth:`_fmu_state_from_bytes`) is not one of this model's, or None."""
        why = self._CODEC.port_values_problem(state, self._c.values)
        if why is None and self._STATE_HAS_TIME and not isinstance(state.get("time"), float):
            return "it holds no time"
        return why

    # Serialised states are untrusted bytes from the host: statecodec builds only plain
    # values and this FMU's own dataclasses, never runs code from them. pythonfmu and
    # pythonfmu3 call these two on the class; nothing may raise into them.
    @classmethod
    def _fmu_state_to_bytes(cls, state):
        try:
            return cls._CODEC.encode(state, cls._STATE_KEY, cls._type_name)
        except Exception as exc:  # a component state outside the format: refused on restore
            return cls._CODEC.encode({"unsaved": f"the state could not be serialised: {exc}"}, cls._STATE_KEY)

    @classmethod
    def _fmu_state_from_bytes(cls, state):
        try:
            return cls._CODEC.decode(state, cls._STATE_KEY, cls._resolve_type)
        except Exception as exc:
            return {"rejected": f"{cls._DESERIALIZE}: {exc}"}

    @classmethod
    def _type_name(cls, t):
        """``package.module:Qualname`` of a dataclass of this FMU (fmus/statecodec.py)."""
        return cls._CODEC.private_type_name(t, cls._PRIVATE)

    @classmethod
    def _resolve_type(cls, name):
        """The dataclass ``name`` written by :meth:`_type_name`, if this FMU has loaded it (no import)."""
        return cls._CODEC.private_type(name, cls._PRIVATE)

    # -- model description -----------------------------------------------------------------
    def _add_unit_definitions(self, root):
        """``<UnitDefinitions>`` of the units of the Real variables, right after ``<CoSimulation>``.

        One ``<Unit>`` per unit string with its ``<BaseUnit>``; the element order
        of FMI 2.0 and FMI 3.0 alike.
        """
        if not self._units:
            return
        ud = Element("UnitDefinitions")
        for u in sorted(set(self._units.values())):
            el = SubElement(ud, "Unit", name=u)
            SubElement(el, "BaseUnit", self._BASE_UNITS[u])
        children = list(root)
        root.insert(children.index(root.find("CoSimulation")) + 1, ud)
