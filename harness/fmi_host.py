"""A thin, fast handle on one FMI 2.0 co-simulation instance over FMPy.

FMPy's ``setReal``/``getReal`` build new ctypes arrays on every call; the
co-simulation loops here call ``fmi2SetReal``/``fmi2GetReal`` on arrays made once per
signal group (``Port``), which costs about a quarter less per step.
"""

import ctypes
import re
import tempfile
import weakref
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real, fmi2ValueReference)
from fmpy.fmi1 import calloc, free

_EXTRACTED = {}
_BY_NAME = weakref.WeakValueDictionary()
_CALLBACKS = []


def _unique_name(name):
    if name not in _BY_NAME:
        return name
    k = 2
    while f"{name}#{k}" in _BY_NAME:
        k += 1
    return f"{name}#{k}"


def _dispatch(env, instance, status, category, message):
    name = instance.decode(errors="replace") if isinstance(instance, bytes) else str(instance)
    text = message.decode(errors="replace") if isinstance(message, bytes) else str(message)
    slave = _BY_NAME.get(name)
    if slave is not None:
        slave.messages.append((status, text))
        if slave._logger is not None:
            slave._logger(status, text)


def _shared_callbacks():
    """The one callback structure of this process (kept alive for its lifetime)."""
    if not _CALLBACKS:
        cb = fmi2CallbackFunctions()
        fn = fmi2CallbackLoggerTYPE(_dispatch)
        cb.logger = fn
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:  # FMPy's proxy formats the variadic message in C
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(ctypes.byref(cb))
        except Exception:
            pass
        _CALLBACKS.append((cb, fn))
    return _CALLBACKS[0][0]


def unpacked(fmu_path):
    """Directory of the extracted FMU, extracted once per process and file version."""
    fmu_path = Path(fmu_path).resolve()
    key = (str(fmu_path), fmu_path.stat().st_mtime_ns)
    if key not in _EXTRACTED:
        _EXTRACTED[key] = extract(str(fmu_path), unzipdir=tempfile.mkdtemp(prefix="fmu_"))
    return _EXTRACTED[key]


class FmiError(RuntimeError):
    """An FMU refused a call; the message carries what it logged."""


#: how every FMU of the project words a state outside its physical envelope
#: (fmu_src/fmi/envelope.py ``violation``; the native FMUs word it the same)
_ENVELOPE = re.compile(r"(?P<variable>\S+) = (?P<value>\S+) (?:\S+ )?left its envelope \[(?P<range>[^\]]*)\]")


class LeftEnvelope(FmiError):
    """A step refused because the FMU's state left its physical envelope: the model
    cannot ride what it was given (a result about the model's validity, not a fault of
    the software). ``fmu``: the FMU file name; ``variable``, ``value``: what left;
    ``t``: the communication point of the refused step [s]; ``reason``: the FMU's
    own message from the variable on."""

    def __init__(self, message, fmu, variable, value, t, reason):
        super().__init__(message)
        self.reason = reason
        self.fmu = fmu
        self.variable = variable
        self.value = value
        self.t = t


class Port:
    """A fixed group of variables read or written together (Real; Integer and Boolean
    outputs can be read too, as floats)."""

    def __init__(self, slave, names):
        self.slave = slave
        self.names = tuple(names)
        for n in self.names:
            if n not in slave.vr:
                raise KeyError(f"{slave.path.name} has no variable {n!r}")
        self._real = [k for k, n in enumerate(self.names) if slave.types[n] == "Real"]
        self._int = [k for k, n in enumerate(self.names) if slave.types[n] != "Real"]
        self.n = len(self._real)
        self._vr = (fmi2ValueReference * self.n)(*[slave.vr[self.names[k]] for k in self._real])
        self._val = (fmi2Real * self.n)()
        self._ivr = [slave.vr[self.names[k]] for k in self._int]

    def set(self, values):
        """Write values (a sequence of floats, in the order of ``names``; Real only)."""
        if self._int:
            raise TypeError(f"Port.set writes Real variables only, not {self.names[self._int[0]]!r}")
        buf = self._val
        for k, x in enumerate(values):
            buf[k] = x
        self.slave.fmu.fmi2SetReal(self.slave.fmu.component, self._vr, self.n, buf)

    def get(self):
        """Read the values as a list of floats, in the order of ``names``."""
        self.slave.fmu.fmi2GetReal(self.slave.fmu.component, self._vr, self.n, self._val)
        if not self._int:
            return self._val[:]
        out = [0.0] * len(self.names)
        for k, x in zip(self._real, self._val):
            out[k] = x
        fmu = self.slave.fmu
        for k, vr in zip(self._int, self._ivr):
            typ = self.slave.types[self.names[k]]
            out[k] = float(fmu.getBoolean([vr])[0] if typ == "Boolean" else fmu.getInteger([vr])[0])
        return out


class Slave:
    """One instance of an FMU: parameters by name, then fast stepping."""

    def __init__(self, fmu_path, instance_name="instance", params=None, start_values=None,
                 logger=None):
        self.path = Path(fmu_path)
        self.dir = unpacked(self.path)
        self.md = read_model_description(self.dir)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.messages = []
        # FMPy's logger proxy holds one callback per process: messages are routed back
        # to their instance by name, made unique here
        instance_name = _unique_name(instance_name)
        _BY_NAME[instance_name] = self
        self.instance_name = instance_name
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        self._logger = logger
        # pythonfmu forwards no message at all (not even errors) unless loggingOn
        self.fmu.instantiate(loggingOn=True, callbacks=self._callbacks())
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        values = dict(params or {})
        values.update(start_values or {})
        self.set(values)
        try:
            self.fmu.exitInitializationMode()
        except Exception as e:
            raise FmiError(self._failure("exitInitializationMode", e)) from None
        self.t = 0.0

    def _callbacks(self):
        return _shared_callbacks()

    def _failure(self, what, exc):
        # pythonfmu adds a generic line of its own after the FMU's message: leave it out
        logged = "; ".join(m for s, m in self.messages
                           if s >= 2 and not m.startswith("Fatal py exception encountered"))
        return f"{self.path.name}: {what} failed ({exc})" + (f": {logged}" if logged else "")

    def set(self, values):
        """Set variables by name (Real or Integer)."""
        for name, value in values.items():
            if name not in self.vr:
                raise KeyError(f"{self.path.name} has no variable {name!r}")
            if self.types[name] == "Integer":
                self.fmu.setInteger([self.vr[name]], [int(value)])
            elif self.types[name] == "Boolean":
                self.fmu.setBoolean([self.vr[name]], [bool(value)])
            else:
                self.fmu.setReal([self.vr[name]], [float(value)])

    def get(self, name):
        """One variable by name."""
        vr = [self.vr[name]]
        if self.types[name] == "Integer":
            return self.fmu.getInteger(vr)[0]
        return self.fmu.getReal(vr)[0]

    def port(self, names):
        """A ``Port`` for fast repeated access to ``names``."""
        return Port(self, names)

    def step(self, h):
        """doStep from the current time over h."""
        try:
            self.fmu.fmi2DoStep(self.fmu.component, self.t, h, 1)
        except Exception as e:  # FMPy raises on any status above warning
            message = self._failure(f"doStep at t = {self.t:g} s", e)
            m = _ENVELOPE.search(message)
            if m:
                raise LeftEnvelope(message, self.path.name, m["variable"], float(m["value"]), self.t,
                                  message[m.start():]) from None
            raise FmiError(message) from None
        self.t += h

    def free(self):
        """Terminate and free the instance."""
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()
            _BY_NAME.pop(self.instance_name, None)
