"""The module dictionary that pythonfmu 0.7.0's ``findClass`` releases without owning it.

At every fmi2Instantiate the binary's ``findClass`` (src/pythonfmu/PySlaveInstance.cpp)
imports the slave's module, takes its dictionary with ``PyModule_GetDict`` (a borrowed
reference), runs the module's source once more with that dictionary as globals and a
fresh dictionary as locals (to list the classes it defines), and at the end releases
the dictionary (``Py_DECREF(pGlobals)``): one reference it never took, per instance.
Nothing breaks yet only because the same function leaks references that hold the
dictionary: the list of each class's MRO is never released, so the classes of every
re-run live forever, and their methods hold the dictionary as their globals. After N
instances its count is N below the references that exist (measured:
tests/test_find_class.py), and still above zero; a binary that stopped leaking, or a
slave module that defined no function, would free the dictionary while the module and
its functions still use it.

``hold_for_find_class`` takes that reference back, once per re-run: called when a slave
class is created, it finds the frame running the module's code; in findClass's re-run
its locals are another dictionary than its globals (an import runs a module with one
dictionary for both), and it takes one reference on the globals, the one findClass
releases right after. A compile error of the module (the one other path that releases
it) runs no code of ours and cannot be compensated; the FMU's module compiles.
"""

import sys

from .refusal import _INCREF        # Py_IncRef through ctypes (None without the C API)

#: the name under which a re-run's locals record that its reference was taken
_HELD = "__find_class_reference_held__"


def _module_frame(module_name):
    """The innermost frame running the top level of module ``module_name``, or None."""
    frame = sys._getframe(1)
    while frame is not None:
        if frame.f_code.co_name == "<module>" and frame.f_globals.get("__name__") == module_name:
            return frame
        frame = frame.f_back
    return None


def hold_for_find_class(cls):
    """Take one reference on the dictionary of ``cls``'s module if ``cls`` is being
    created by findClass's re-run of that module (once per re-run, however many
    classes it defines); at an import, or anywhere else, do nothing."""
    frame = _module_frame(cls.__module__)
    if _INCREF is None or frame is None:
        return
    scope, module_dict = frame.f_locals, frame.f_globals
    if scope is module_dict or scope.get(_HELD):
        return
    scope[_HELD] = True
    _INCREF(module_dict)
