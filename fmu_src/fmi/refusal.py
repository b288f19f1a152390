"""How a slave refuses a call that has no status to return, without breaking the host.

pythonfmu 0.7.0's binary (src/pythonfmu/PySlaveInstance.cpp) turns every Python
exception into fmi2Fatal, and on the way ``handle_py_exception`` calls
``cleanPyObject()``, which releases its three references -- ``pClass_`` (the slave
class), ``pInstance_`` (the slave instance) and ``pMessages_`` (the list returned by
``_get_log_queue``) -- without clearing the pointers. ``fmi2FreeInstance`` runs the
destructor, which calls ``cleanPyObject()`` again: each object is released twice, and
the heap is corrupted (SIGSEGV, "corrupted double-linked list"). A host that reads a
variable after the failure uses the freed instance.

Where a return value can carry the refusal (doStep: False is fmi2Discard) the slaves
never raise. Where it cannot (fmi2ExitInitializationMode ignores the return value, as
do the setters and fmi2SetFMUstate), ``refuse`` takes one extra reference on exactly
those three objects before the exception leaves Python: the first release then only
drops the extra reference, the instance stays valid for whatever the host calls next,
and the destructor's release is the last one.
"""

import ctypes

try:
    _INCREF = ctypes.pythonapi.Py_IncRef
    _INCREF.argtypes = [ctypes.py_object]
    _INCREF.restype = None
except (AttributeError, OSError):   # an interpreter without the C API exported
    _INCREF = None


class Refused(ValueError):
    """A call refused by the slave; the reason has been logged at fmi2Error (a ValueError,
    as the slaves raised before)."""


def hold_for_release(slave):
    """One extra reference on the objects pythonfmu releases on an exception: the
    slave's class, the slave and its log queue (``Fmi2Slave.log_queue``, the object
    ``_get_log_queue`` returned to the binary at instantiation)."""
    if _INCREF is not None:
        for obj in (type(slave), slave, slave.log_queue):
            _INCREF(obj)


def refuse(slave, text):
    """Raise ``Refused(text)`` from a slave method that cannot return a status (the
    host sees fmi2Fatal), after taking the references the binary will release. The
    caller logs ``text`` first: pythonfmu forwards the log queue before the failure."""
    hold_for_release(slave)
    raise Refused(text)
