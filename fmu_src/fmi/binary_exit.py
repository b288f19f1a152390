"""The pythonfmu 0.7.0 binary's use of freed memory at process exit (Linux), and the
release that avoids it, in a Python host and in a host that is not Python.

The binary (``PySlaveInstance.cpp``) keeps a static ``std::shared_ptr<PyState> pyState``,
made at the first fmi2Instantiate, and resets it in ``finalizePythonInterpreter()``,
which its ``__attribute__((destructor))`` calls when the library is unloaded. The
library is not unloaded before the process exits: it defines STB_GNU_UNIQUE symbols
(libstdc++ inline statics), so glibc keeps it mapped whatever the host's dlclose. At
exit glibc runs the exit handlers last registered first: the C++ static destructors,
registered with ``__cxa_atexit`` when the library was loaded (``~shared_ptr`` releases
and frees PyState's control block, 128 bytes), then the ELF destructors (``_dl_fini``,
registered at process start): ``pyState = nullptr`` releases the freed block once more,
reading and decrementing a count in freed heap memory (valgrind: "Invalid read of size
4 at finalizePythonInterpreter ... 8 bytes inside a block of size 128 free'd ... in
__run_exit_handlers"). What that does depends on what the heap holds there: the count
is then half of a free-list link (a later malloc aborts, "corrupted double-linked
list") or a byte of whatever took the block over; reading one, it destroys and frees the
PyState twice. Every process that instantiated a Python FMU does this at exit, after a
refusal or not, in FMPy as in a C host.

The cure in both kinds of host is the binary's own ``finalizePythonInterpreter()``,
called once while the shared pointer is still alive: it is released the one time it
should be, and the two late releases (``~shared_ptr``, the ELF destructor's call) find
it empty and touch nothing. Who calls it, and when, depends on who owns the interpreter:

- A Python host (FMPy, libcosimpy: ``sys.orig_argv`` holds its command line): the
  host's interpreter was running before the FMU, PyState only holds a thread that ended
  at instantiation, so resetting it early is safe. ``release_at_exit`` registers the call
  with the interpreter's ``atexit``, which runs at Py_Finalize, before the C exit handlers.
  An instantiation after it would make a new PyState; none comes after atexit.
- A host that is not Python (a C host with libpython preloaded: ``sys.orig_argv`` is
  empty in an interpreter started by ``Py_Initialize``): the binary started the
  interpreter on PyState's thread, and releasing PyState is what finalises it (its
  destructor wakes that thread, which runs ``Py_Finalize``, and joins it). Python's
  ``atexit`` cannot do it (it runs inside that very ``Py_Finalize``), and no Python code
  may run in the call (the thread that finalises needs the GIL the caller would hold).
  So the C function itself is registered with glibc's ``__cxa_atexit`` (what ``atexit``
  does; glibc exports no ``atexit`` symbol, it is a static stub), with no argument and
  no owning library. Registered at the first instantiation, after the library's load
  registered the static's destructor, it runs before it: Python is finalised there, as
  before, once, and then the destructor and the ELF destructor find an empty pointer.
  The library is pinned (``RTLD_NODELETE``) so that the registered address stays mapped
  to the end whatever the host unloads. If the interpreter was started by the host
  program itself (an embedding C program), PyState holds an ended thread as in a Python
  host, and the early release is as harmless as there.

Each binary is registered once, with one of the two, whatever the number of instances.
"""

import atexit
import ctypes
import os
import sys
from pathlib import Path

_REGISTERED = set()


def _release(path):
    """Call ``finalizePythonInterpreter()`` of the binary at ``path`` if it is loaded."""
    try:
        lib = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_NOW)
        lib.finalizePythonInterpreter()
    except (OSError, AttributeError):   # not loaded here, or not pythonfmu's binary
        pass


def _release_at_c_exit(path):
    """Register the binary's ``finalizePythonInterpreter`` itself (a C function, no
    Python in the call) with glibc's exit handlers; False if the binary at ``path`` is
    not loaded here, is no pythonfmu binary, or the C library offers no ``__cxa_atexit``."""
    try:
        lib = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_NOW | os.RTLD_NODELETE)
        finalize = ctypes.cast(lib.finalizePythonInterpreter, ctypes.c_void_p).value
        register = ctypes.CDLL(None).__cxa_atexit
    except (OSError, AttributeError):
        return False
    register.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    register.restype = ctypes.c_int
    return register(finalize, None, None) == 0


def python_host():
    """True if the interpreter is a Python program's (it has a command line), False if a
    program that is not Python started it with ``Py_Initialize`` (a C host: there
    pythonfmu's binary starts it, or the host embeds it)."""
    return bool(getattr(sys, "orig_argv", None))


def release_at_exit(resources):
    """Register, once per binary, the release of pythonfmu's PyState at exit: with the
    interpreter's ``atexit`` in a Python host, with the C library's exit handlers in any
    other; ``resources`` is the FMU's resources directory (its binary lies in
    ``../binaries/linux64``). Does nothing outside Linux or without a resources directory
    (a slave made in Python, as the tests do)."""
    if not resources or not sys.platform.startswith("linux"):
        return
    in_python = python_host()
    for so in sorted((Path(resources).parent / "binaries" / "linux64").glob("*.so")):
        path = str(so.resolve())
        if path in _REGISTERED:
            continue
        if in_python:
            atexit.register(_release, path)
        elif not _release_at_c_exit(path):
            continue
        _REGISTERED.add(path)
