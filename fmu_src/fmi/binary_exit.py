"""The pythonfmu 0.7.0 binary's use of freed memory at process exit (Linux), and the
release that avoids it.

The binary (``PySlaveInstance.cpp``) keeps a static ``std::shared_ptr<PyState> pyState``,
made at the first fmi2Instantiate, and resets it in ``finalizePythonInterpreter()``,
which its ``__attribute__((destructor))`` calls when the library is unloaded. The
library is not unloaded before the process exits: it defines STB_GNU_UNIQUE symbols
(libstdc++ inline statics), so glibc keeps it mapped whatever the host's dlclose. At
exit glibc runs the C++ static destructors first (``__cxa_atexit``: ``~shared_ptr``
releases and frees PyState's control block, 128 bytes), then the ELF destructors
(``_dl_fini``): ``pyState = nullptr`` releases the freed block once more, reading and
decrementing a count in freed heap memory (valgrind: "Invalid read of size 4 at
finalizePythonInterpreter ... 8 bytes inside a block of size 128 free'd ... in
__run_exit_handlers"). What that does depends on what the heap holds there: the count
is then half of a free-list link (a later malloc aborts, "corrupted double-linked
list") or a byte of whatever took the block over; reading one, it destroys and frees the
PyState twice. Every process that instantiated a Python FMU does this at exit, after a
refusal or not.

``release_at_exit`` has the host interpreter's ``atexit`` call the binary's own
``finalizePythonInterpreter()`` while the shared pointer is still alive: it is released
the one time it should be, and the late call at ``_dl_fini`` finds it empty and touches
nothing. Resetting it early is safe in a Python host: there PyState only holds a thread
that ended at instantiation (the host's interpreter was running already), and an
instantiation after it makes a new one. In a host that is not Python (a C host with
libpython preloaded) the binary owns the interpreter and finalises it from that very
destructor, so nothing is registered there (``sys.orig_argv`` is empty in an interpreter
started by ``Py_Initialize``).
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


def release_at_exit(resources):
    """Register, once per binary, the release of pythonfmu's PyState at interpreter
    exit; ``resources`` is the FMU's resources directory (its binary lies in
    ``../binaries/linux64``). Does nothing outside Linux, outside a Python host, or
    without a resources directory (a slave made in Python, as the tests do)."""
    if not resources or not sys.platform.startswith("linux") or not getattr(sys, "orig_argv", None):
        return
    for so in sorted((Path(resources).parent / "binaries" / "linux64").glob("*.so")):
        path = str(so.resolve())
        if path not in _REGISTERED:
            _REGISTERED.add(path)
            atexit.register(_release, path)
