"""The compilers the C-vs-Python physics tests build with, and their fixtures.

tests/test_native_battery.py and tests/test_native_sp_ehsa.py each compile one
physics directory with a generated probe into a shared library, once per compiler and
module; this module holds what the two share: the compiler table (gcc, and zig for
the target the native FMUs ship on x86_64 Linux) and the three fixtures over it.
"""

import importlib.util
import platform
import shutil
import sys

import pytest

from conftest import require_tool


def _compilers():
    """id -> compiler command: gcc, and zig for the target the native FMU ships on
    x86_64 Linux (glibc 2.17, baseline x86_64)."""
    out = {"gcc": ["gcc"]}
    if platform.system() == "Linux" and platform.machine() == "x86_64":
        out["zig"] = [sys.executable, "-m", "ziglang", "cc", "-target", "x86_64-linux-gnu.2.17"]
    return out


COMPILERS = _compilers()


def available(cid):
    """Whether compiler ``cid`` of COMPILERS is installed."""
    if cid == "gcc":
        return shutil.which("gcc") is not None
    return importlib.util.find_spec("ziglang") is not None


def compiler_fixtures(build, prefix):
    """The fixtures ``builds``, ``lib`` and ``libs`` of a module whose ``build(cc, d)``
    compiles its library with compiler command ``cc`` into directory ``d`` (temporary
    directories named ``prefix_<id>``). Assign them at module level:
    ``builds, lib, libs = compiler_fixtures(build, "native_x")``."""

    @pytest.fixture(scope="module")
    def builds(tmp_path_factory):
        """The libraries, built once per module on first use: id -> CDLL."""
        cache = {}

        def get(cid):
            if cid not in cache:
                cache[cid] = build(COMPILERS[cid], tmp_path_factory.mktemp(f"{prefix}_{cid}"))
            return cache[cid]
        return get

    @pytest.fixture(params=list(COMPILERS))
    def lib(request, builds):
        """The library of each compiler in turn (gcc must be there)."""
        if request.param == "gcc":
            require_tool("gcc")
        elif not available(request.param):
            pytest.skip(f"{request.param} is not installed")
        return builds(request.param)

    @pytest.fixture
    def libs(builds):
        """Every available compiler's library (the comparisons drive them all beside one
        Python run); gcc must be there."""
        require_tool("gcc")
        return {cid: builds(cid) for cid in COMPILERS if available(cid)}

    return builds, lib, libs
