"""One FMU instance driven through FMPy's raw FMI 2.0 or FMI 3.0 functions, for the fuzz runner.

The fuzz runner (``fuzz_runner.run_case``) states its properties once, over the calls a
co-simulation host makes: instantiate, initialise at a start time, set inputs and
parameters, step, take and restore the FMU state, serialize it, terminate, reset, free.
This module maps each of those calls onto one FMI version, so that the same properties
drive both:

====================  ===========================================  ==========================================
call                  FMI 2.0 (``Fmi2Instance``, ``FMU2Slave``)     FMI 3.0 (``Fmi3Instance``, ``FMU3Slave``)
====================  ===========================================  ==========================================
instantiate           fmi2Instantiate, the logger by instance name  fmi3InstantiateCoSimulation (no event mode,
                                                                    no early return), a logger per instance
enter_initialization  fmi2SetupExperiment(t0) +                     fmi3EnterInitializationMode(startTime t0)
                      fmi2EnterInitializationMode
set / read_all        fmi2SetReal / GetReal, Set/GetInteger         fmi3SetFloat64 / GetFloat64, Set/GetInt32,
                      (Integer and Enumeration)                     Set/GetInt64 (Enumeration)
do_step               fmi2DoStep                                    fmi3DoStep with its four outputs
FMU state             fmi2Get/Set/FreeFMUstate, (De)Serialize       fmi3Get/Set/FreeFMUState, (De)Serialize
free                  fmi2FreeInstance                              fmi3FreeInstance
====================  ===========================================  ==========================================

Every call returns the FMI status as an int (no exception); after one returned Fatal the
instance takes only ``free`` (FMI allows nothing else), and ``call`` answers Fatal
without calling the FMU.
"""

import ctypes
import math
import tempfile
from pathlib import Path

from fmpy.fmi2 import FMU2Slave, fmi2Byte, fmi2Integer, fmi2Real
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Byte, fmi3Float64, fmi3Int32, fmi3Int64

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4

#: how each type of the model descriptions is written and read: FMPy's ``type`` of a
#: variable -> the kind of the runner's value (float or int, and the int range)
REAL_TYPES = ("Real", "Float64")
INT32_TYPES = ("Integer", "Int32")
INT32_RANGE = (-2**31, 2**31 - 1)
INT64_RANGE = (-2**63, 2**63 - 1)

_LOG2 = {}        # FMI 2.0: instance name -> [(status, message)]
_CALLBACKS2 = []  # FMI 2.0: the one callback structure of this process, alive to its end
_EXTRACTED = {}   # path of the .fmu -> (unzip directory, model description)


def is_integer(var):
    """Whether the runner sends this variable an int (Integer, Int32, Enumeration)."""
    return var.type not in REAL_TYPES


def _fmi2_callbacks():
    """FMPy's logger proxy keeps one logger per process: messages are filed by instance name."""
    if not _CALLBACKS2:
        from fmpy.fmi1 import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy

        def logger(env, inst, status, category, message):
            name = inst.decode(errors="replace") if isinstance(inst, bytes) else str(inst)
            _LOG2.setdefault(name, []).append((status, message.decode(errors="replace") if message else ""))

        cb = fmi2CallbackFunctions()
        fn = fmi2CallbackLoggerTYPE(logger)
        cb.logger = fn
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(cb))
        _CALLBACKS2.append((cb, fn))
    return _CALLBACKS2[0][0]


def model_description(path):
    """(unzip directory, model description) of the .fmu at ``path``, extracted once per process."""
    from fmpy import extract, read_model_description
    path = str(Path(path).resolve())
    if path not in _EXTRACTED:
        d = extract(path, unzipdir=tempfile.mkdtemp(prefix=f"fuzz_{Path(path).stem}_"))
        _EXTRACTED[path] = (d, read_model_description(d))
    return _EXTRACTED[path]


def open_instance(path, instance_name="fuzz"):
    """An instance (not yet instantiated) of the .fmu at ``path``, of its FMI version."""
    _, md = model_description(path)
    cls = Fmi3Instance if md.fmiVersion.startswith("3") else Fmi2Instance
    return cls(path, instance_name)


class Instance:
    """The version-neutral half: the variables, the log, the status bookkeeping, the
    reading of every output and the serialized state. A subclass names the FMI functions."""

    version = None
    #: FMI function names of this version: (get, set) per kind of variable, and the rest
    F = {}

    def __init__(self, path, instance_name="fuzz"):
        self.path = Path(path)
        self.dir, self.md = model_description(path)
        self.name = self.md.modelName
        self.instance_name = instance_name
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.log = []
        self.fatal = None  # the FMI function that returned Fatal, if one did
        self.getter_failed = None  # the first output getter that failed
        #: pythonfmu's binary returns Fatal for every refusal but doStep's; every other
        #: FMU refuses with Error (or Discard) and stays usable
        self.may_return_fatal = "pythonfmu" in (self.md.generationTool or "").lower()
        self.readable = [v for v in self.md.modelVariables
                         if v.causality in ("output", "calculatedParameter")]
        self.fmu = self._slave()
        self.fmu.fmiCallLogger = None
        self.fn = self.fmu._functions

    # ------------------------------------------------------------------ raw calls
    def call(self, fname, *args):
        """Status of one FMI call; after a Fatal one the instance takes only free."""
        if self.fatal:
            return FATAL
        s = int(self.fn[fname](*args))
        if s >= FATAL:
            self.fatal = fname
        return s

    #: type of a variable -> another type of this FMI version (a subclass names them)
    WRONG_TYPE = {}

    def _accessor(self, type_name, getting):
        """(FMI function, ctypes type, (lo, hi) of an int) to get or set a variable of
        the model description's type ``type_name``."""
        raise NotImplementedError

    def _access(self, var, getting):
        return self._accessor(var.type, getting)

    def _wrong_access(self, var, getting):
        """The accessor of another type than ``var``'s: what a host with a wrong type
        table calls."""
        return self._accessor(self.WRONG_TYPE[var.type], getting)

    def set(self, name, value):
        """Status of writing one variable; an int variable gets the value rounded toward
        zero and clipped to its type's range (NaN as 0): what a typed host can send."""
        return self._write(self._access(self.vars[name], getting=False), self.vars[name], value)

    def wrong_type(self, name, value, getting):
        """Status of reading (``getting``) or writing one variable through the accessor
        of another type; the FMI function called."""
        v = self.vars[name]
        access = self._wrong_access(v, getting)
        if getting:
            buf = (access[1] * 1)()
            vr = (ctypes.c_uint * 1)(v.valueReference)
            return self.call(access[0], self.fmu.component, vr, 1, buf, *self._n_values(1)), access[0]
        return self._write(access, v, value), access[0]

    def _write(self, access, v, value):
        """Status of writing ``value`` to ``v`` through ``access`` (as ``_accessor`` gives it)."""
        fname, ctype, rng = access
        if rng is not None:
            iv = int(value) if isinstance(value, (int, float)) and math.isfinite(value) else 0
            value = max(rng[0], min(rng[1], iv))
        else:
            value = float(value)
        vr = (ctypes.c_uint * 1)(v.valueReference)
        return self.call(fname, self.fmu.component, vr, 1, (ctype * 1)(value), *self._n_values(1))

    def read_all(self):
        """(status, {name: value}) of every output and calculated parameter; the worst status."""
        worst, out = OK, {}
        for v in self.readable:
            fname, ctype, _ = self._access(v, getting=True)
            vr = (ctypes.c_uint * 1)(v.valueReference)
            buf = (ctype * 1)()
            s = self.call(fname, self.fmu.component, vr, 1, buf, *self._n_values(1))
            worst = max(worst, s)
            out[v.name] = buf[0]
            if s > WARNING:
                self.getter_failed = f"{fname}({v.name})"
                return worst, None  # after a failed getter the FMU may be unusable
        return worst, out

    def _n_values(self, n):
        """FMI 3.0 passes the number of values after the array; FMI 2.0 does not."""
        return ()

    # ------------------------------------------------------------------ FMU state
    def get_state(self):
        st = ctypes.c_void_p()
        s = self.call(self.F["getState"], self.fmu.component, ctypes.byref(st))
        return s, st

    def set_state(self, st):
        return self.call(self.F["setState"], self.fmu.component, st)

    def free_state(self, st):
        return self.call(self.F["freeState"], self.fmu.component, ctypes.byref(st))

    def serialize(self, st):
        size = ctypes.c_size_t()
        s = self.call(self.F["stateSize"], self.fmu.component, st, ctypes.byref(size))
        if s > WARNING:
            return s, None
        buf = ctypes.create_string_buffer(size.value)
        s = self.call(self.F["serialize"], self.fmu.component, st, ctypes.cast(buf, self.F["byte_p"]), size)
        return s, (buf.raw if s <= WARNING else None)

    def deserialize(self, blob):
        st = ctypes.c_void_p()
        buf = ctypes.create_string_buffer(blob, size=len(blob))
        s = self.call(self.F["deserialize"], self.fmu.component, ctypes.cast(buf, self.F["byte_p"]), len(blob),
                      ctypes.byref(st))
        return s, st

    def blob(self):
        """The serialized current state (None when the FMU will not give it)."""
        s, st = self.get_state()
        if s > WARNING:
            return None
        s2, b = self.serialize(st)
        self.free_state(st)
        return b

    # ------------------------------------------------------------------ lifecycle
    def exit_initialization(self):
        return self.call(self.F["exitInit"], self.fmu.component)

    def terminate(self):
        return self.call(self.F["terminate"], self.fmu.component)

    def reset(self):
        return self.call(self.F["reset"], self.fmu.component)

    def initialise_default(self):
        """Initialise at t = 0 with the default parameters (for a blob of another FMU)."""
        self.instantiate()
        self.enter_initialization(0.0)
        self.exit_initialization()


class Fmi2Instance(Instance):
    """FMI 2.0 co-simulation through FMPy's ``FMU2Slave`` functions."""

    version = 2
    F = {"getState": "fmi2GetFMUstate", "setState": "fmi2SetFMUstate", "freeState": "fmi2FreeFMUstate",
         "stateSize": "fmi2SerializedFMUstateSize", "serialize": "fmi2SerializeFMUstate",
         "deserialize": "fmi2DeSerializeFMUstate", "byte_p": ctypes.POINTER(fmi2Byte),
         "exitInit": "fmi2ExitInitializationMode", "terminate": "fmi2Terminate", "reset": "fmi2Reset"}

    def _slave(self):
        return FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                         modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.instance_name)

    def _accessor(self, type_name, getting):
        if type_name in REAL_TYPES:
            return ("fmi2GetReal" if getting else "fmi2SetReal"), fmi2Real, None
        return ("fmi2GetInteger" if getting else "fmi2SetInteger"), fmi2Integer, INT32_RANGE

    #: the type a host with a wrong type table takes each type for
    WRONG_TYPE = {"Real": "Integer", "Integer": "Real", "Enumeration": "Real"}

    def instantiate(self):
        self.log = _LOG2[self.instance_name] = []
        self.fmu.instantiate(loggingOn=True, callbacks=_fmi2_callbacks())

    def enter_initialization(self, t0):
        s = self.call("fmi2SetupExperiment", self.fmu.component, 0, 0.0, t0, 0, 0.0)
        return max(s, self.call("fmi2EnterInitializationMode", self.fmu.component))

    def do_step(self, t, h):
        """(status, {}): FMI 2.0's doStep has no outputs."""
        return self.call("fmi2DoStep", self.fmu.component, t, h, 1), {}

    def free(self):
        self.fmu.fmi2FreeInstance(self.fmu.component)


class Fmi3Instance(Instance):
    """FMI 3.0 co-simulation through FMPy's ``FMU3Slave`` functions."""

    version = 3
    F = {"getState": "fmi3GetFMUState", "setState": "fmi3SetFMUState", "freeState": "fmi3FreeFMUState",
         "stateSize": "fmi3SerializedFMUStateSize", "serialize": "fmi3SerializeFMUState",
         "deserialize": "fmi3DeserializeFMUState", "byte_p": ctypes.POINTER(fmi3Byte),
         "exitInit": "fmi3ExitInitializationMode", "terminate": "fmi3Terminate", "reset": "fmi3Reset"}

    def _slave(self):
        return FMU3Slave(guid=self.md.guid, unzipDirectory=self.dir,
                         modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.instance_name)

    #: an Enumeration through Int32 (FMI 3.0 wants Int64), an Int32 through Int64
    WRONG_TYPE = {"Float64": "Int32", "Int32": "Int64", "Enumeration": "Int32"}

    def _accessor(self, type_name, getting):
        prefix = "fmi3Get" if getting else "fmi3Set"
        if type_name in REAL_TYPES:
            return prefix + "Float64", fmi3Float64, None
        if type_name in ("Enumeration", "Int64"):  # FMI 3.0 reads and writes Enumerations as Int64
            return prefix + "Int64", fmi3Int64, INT64_RANGE
        return prefix + "Int32", fmi3Int32, INT32_RANGE

    def _n_values(self, n):
        return (n,)

    def instantiate(self):
        self.log = []
        log = self.log

        def logger(env, status, category, message):
            log.append((status, message.decode(errors="replace") if message else ""))
        # FMPy keeps the ctypes callback alive on the slave (self.fmu.logMessage)
        self.fmu.instantiate(loggingOn=True, logMessage=logger)

    def enter_initialization(self, t0):
        return self.call("fmi3EnterInitializationMode", self.fmu.component, False, 0.0, t0, False, 0.0)

    def do_step(self, t, h):
        """(status, outputs of fmi3DoStep): eventHandlingNeeded, terminateSimulation,
        earlyReturn, lastSuccessfulTime. Each starts as what the FMU must overwrite
        (True, True, True, NaN), so an output the FMU leaves unwritten shows."""
        event, terminate, early, last = fmi3Boolean(True), fmi3Boolean(True), fmi3Boolean(True), fmi3Float64(math.nan)
        s = self.call("fmi3DoStep", self.fmu.component, t, h, True, ctypes.byref(event), ctypes.byref(terminate),
                      ctypes.byref(early), ctypes.byref(last))
        return s, {"eventHandlingNeeded": bool(event.value), "terminateSimulation": bool(terminate.value),
                   "earlyReturn": bool(early.value), "lastSuccessfulTime": float(last.value)}

    def free(self):
        self.fmu.fmi3FreeInstance(self.fmu.component)
