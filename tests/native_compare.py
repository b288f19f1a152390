"""What the C-vs-Python physics tests share beyond the compilers (native_compilers.py):
one C physics object in a ctypes buffer, the side-by-side comparison of a Python
physics object with one C object per compiler, and the check that the C parameter
struct is the Python table.

tests/test_native_battery.py and tests/test_native_sp_ehsa.py each subclass
``NativePhysics`` (the names of their C functions, their start/step arguments) and
``Compare`` (their Python object, its state list ``py_state``); the comparison, the
bookkeeping of the worst difference and the summary are the same for both.
"""

import ctypes
import math


def rel_diff(a, b):
    """0 where equal (NaN equal to NaN), else |a - b| / max(|a|, |b|)."""
    if a == b or (math.isnan(a) and math.isnan(b)):
        return 0.0
    return abs(a - b) / max(abs(a), abs(b))


class NativePhysics:
    """One C physics object in a ctypes buffer. A subclass names its C functions
    (``SIZEOF``, ``INIT``, ``STEP``, ``START``), its parameter struct and table
    (``PARAMS``, ``TABLE``) and its state list (``NAMES``); the library has the
    probe's ``probe_state``, ``probe_sizeof_state``, ``probe_save``, ``probe_restore``."""

    SIZEOF = INIT = START = STEP = None
    PARAMS = TABLE = NAMES = None
    MSG_SIZE = 4096

    def __init__(self, lib, p, msg_size=None):
        msg_size = msg_size or self.MSG_SIZE
        self.lib = lib
        self.mem = ctypes.create_string_buffer(getattr(lib, self.SIZEOF)())
        self.params = self.PARAMS(**{q.name: p[q.name] for q in self.TABLE})
        getattr(lib, self.INIT)(self.mem, ctypes.byref(self.params))
        self.msg = ctypes.create_string_buffer(msg_size)

    def start(self, *args):
        getattr(self.lib, self.START)(self.mem, *args)

    def step(self, *args):
        """step(inputs..., h): (return value, list of texts)"""
        n = getattr(self.lib, self.STEP)(self.mem, *args, self.msg, len(self.msg))
        text = self.msg.value.decode()
        return n, (text.split("\n") if text else [])

    def state(self):
        out = (ctypes.c_double * len(self.NAMES))()
        self.lib.probe_state(self.mem, out)
        return list(out)

    def save(self):
        s = ctypes.create_string_buffer(self.lib.probe_sizeof_state())
        self.lib.probe_save(self.mem, s)
        return s

    def restore(self, s):
        self.lib.probe_restore(self.mem, s)


class Compare:
    """Drive a Python physics object and one C object per library side by side; keep
    per library the worst difference and the number of values not bit-identical. A
    subclass gives ``NATIVE`` (its NativePhysics), ``NAMES`` and ``py_state(obj)``."""

    NATIVE = NAMES = None

    def __init__(self, libs, py, p):
        self.py = py
        self.cs = {cid: self.NATIVE(L, p) for cid, L in libs.items()}
        self.worst = dict.fromkeys(libs, (0.0, None, None))
        self.unequal = dict.fromkeys(libs, 0)
        self.compared = 0
        self.msgs = []
        self.check("init")

    @staticmethod
    def py_state(obj):
        raise NotImplementedError

    def check(self, where):
        b = self.py_state(self.py)
        self.compared += len(b)
        for cid, c in self.cs.items():
            a = c.state()
            if a == b:
                continue
            for name, x, y in zip(self.NAMES, a, b):
                d = rel_diff(x, y)
                if d > 0.0:
                    self.unequal[cid] += 1
                    if d > self.worst[cid][0]:
                        self.worst[cid] = (d, name, where)

    def start(self, *args):
        self.py.start(*args)
        for c in self.cs.values():
            c.start(*args)
        self.check("start")

    def step(self, *args):
        """step(inputs..., h, where): the same step on every side; the texts and the
        returned count equal, then every state value compared"""
        *args, where = args
        texts = list(self.py.step(*args))
        for cid, c in self.cs.items():
            n, ctexts = c.step(*args)
            assert n == len(texts) and ctexts == texts, (cid, where, texts, ctexts)
        self.msgs += texts
        self.check(where)

    def summary(self, name):
        """one line per library; the worst relative difference over all"""
        for cid in self.cs:
            d, field, where = self.worst[cid]
            print(f"\n[{cid}] {name}: {self.py.steps} steps, {self.compared} values,"
                  f" {self.unequal[cid]} not bit-identical, max rel diff {d:.3g}"
                  + (f" ({field} at {where})" if field else ""), end="")
        return max(w[0] for w in self.worst.values())


def check_params_struct(lib, params, table):
    """The C parameter struct (probe_sizeof_params, probe_param_offset/size of entry i)
    is the ctypes ``params`` laid out from ``table``: one field per entry, same names,
    order and types."""
    assert lib.probe_sizeof_params() == ctypes.sizeof(params)
    for i, q in enumerate(table):
        f = getattr(params, q.name)
        assert (lib.probe_param_offset(i), lib.probe_param_size(i)) == (f.offset, f.size), q.name


def run_case(compare, libs, case, name):
    """A named case (parameters, segments, covers) through ``compare`` (a Compare
    subclass) over ``libs``: segments ("start", inputs...) start the physics, the rest
    are ``Compare.run`` arguments; asserts the run reached the regime it is named for
    (covers(python object, texts)). The Compare, for its summary."""
    p, segments, covers = case
    cmp = compare(libs, p)
    for seg in segments:
        if seg[0] == "start":
            cmp.start(*seg[1:])
        else:
            cmp.run(*seg)
    assert covers(cmp.py, cmp.msgs), f"{name}: the run did not reach the regime it is named for"
    return cmp


def assert_bit_identical(cmp, name):
    """Every value compared was equal to the last bit, for every library."""
    d = cmp.summary(name)
    assert d == 0.0 and not any(cmp.unequal.values()), f"{name}: worst {cmp.worst}"
