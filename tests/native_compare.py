"""The side-by-side driver of the C-vs-Python physics tests.

tests/test_native_battery.py and tests/test_native_sp_ehsa.py drive the Python physics
and the C physics (one shared library per compiler, ``native_compilers``) with the same
calls and compare every state value after each: bit-identity is the claim, so any
difference counts. This module holds what the two share: the C instance with the
Python class's interface, the comparison, a named case run through it, and the check
that the C parameter struct is the Python table.
"""

import ctypes
import math


def rel_diff(a, b):
    """0 where equal (NaN equal to NaN), else |a - b| / max(|a|, |b|)."""
    if a == b or (math.isnan(a) and math.isnan(b)):
        return 0.0
    return abs(a - b) / max(abs(a), abs(b))


class Native:
    """One C physics instance in a ctypes buffer, with the Python class's interface
    (start, step -> (return value, texts)) and the probe's state, save and restore.
    A model sets ``PREFIX`` (its C functions are PREFIX_init, _start, _step and the
    probe's probe_sizeof_PREFIX), ``PARAMS`` (the ctypes parameter struct), ``TABLE``
    (the Python parameter table), ``NAMES`` (the probe's state values) and
    ``MSG_SIZE`` (the default text buffer)."""

    PREFIX = PARAMS = TABLE = None
    NAMES = ()
    MSG_SIZE = 4096

    def __init__(self, lib, p, msg_size=None):
        self.lib = lib
        self.mem = ctypes.create_string_buffer(getattr(lib, f"probe_sizeof_{self.PREFIX}")())
        self.params = self.PARAMS(**{q.name: p[q.name] for q in self.TABLE})
        getattr(lib, f"{self.PREFIX}_init")(self.mem, ctypes.byref(self.params))
        self.msg = ctypes.create_string_buffer(msg_size or self.MSG_SIZE)

    def start(self, *inputs):
        getattr(self.lib, f"{self.PREFIX}_start")(self.mem, *inputs)

    def step(self, *args):
        """``step(*inputs, h)``: (return value, list of texts)"""
        n = getattr(self.lib, f"{self.PREFIX}_step")(self.mem, *args, self.msg, len(self.msg))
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
    """Drive the Python physics ``py`` and the C instances ``cs`` (library id ->
    instance) side by side: ``start(*inputs)`` and ``step(*inputs, h, where)`` go to
    each, the event texts must be equal, and after each call every state value
    (``py_state(py)`` against each ``c.state()``, named ``names``) is compared. Keeps
    per library the worst relative difference (value, name, where) and the number of
    values not bit-identical; ``msgs`` collects the Python's texts."""

    def __init__(self, py, cs, py_state, names):
        self.py, self.cs, self.py_state, self.names = py, cs, py_state, names
        self.worst = dict.fromkeys(cs, (0.0, None, None))
        self.unequal = dict.fromkeys(cs, 0)
        self.compared = 0
        self.msgs = []
        self.check("init")

    def check(self, where):
        b = self.py_state(self.py)
        self.compared += len(b)
        for cid, c in self.cs.items():
            a = c.state()
            if a == b:
                continue
            for name, x, y in zip(self.names, a, b):
                d = rel_diff(x, y)
                if d > 0.0:
                    self.unequal[cid] += 1
                    if d > self.worst[cid][0]:
                        self.worst[cid] = (d, name, where)

    def start(self, *inputs):
        self.py.start(*inputs)
        for c in self.cs.values():
            c.start(*inputs)
        self.check("start")

    def step(self, *args):
        """``step(*inputs, h, where)``: one step of h with the inputs, on every side."""
        *inputs, h, where = args
        texts = list(self.py.step(*inputs, h))
        for cid, c in self.cs.items():
            n, ctexts = c.step(*inputs, h)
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

    def assert_bit_identical(self, name):
        """Every value of every library equal to the Python's, to the last bit."""
        d = self.summary(name)
        assert d == 0.0 and not any(self.unequal.values()), f"{name}: worst {self.worst}"


def run_case(compare, cases, libs, name):
    """Case ``name`` of ``cases`` (name -> (parameters, segments, covers)) through
    ``compare(libs, parameters)``: each segment is ("start", *inputs) or the arguments
    of its ``run``; ``covers(py, msgs)`` must then hold (the case reached the regime it
    is named for). Returns the comparison."""
    p, segments, covers = cases[name]
    cmp = compare(libs, p)
    for seg in segments:
        if seg[0] == "start":
            cmp.start(*seg[1:])
        else:
            cmp.run(*seg)
    assert covers(cmp.py, cmp.msgs), f"{name}: the run did not reach the regime it is named for"
    return cmp


def assert_params_struct_is_the_table(lib, params_struct, table):
    """The C parameter struct has one field per table entry, same names (the probe
    compiles), same order and types (offsets and sizes as ctypes lays out the table)."""
    assert lib.probe_sizeof_params() == ctypes.sizeof(params_struct)
    for i, q in enumerate(table):
        f = getattr(params_struct, q.name)
        assert (lib.probe_param_offset(i), lib.probe_param_size(i)) == (f.offset, f.size), q.name
