"""The harness's co-simulation master: fixed step, Gauss-Seidel in a given order
(the absorber first), or Jacobi, over FMPy.

A ``System`` holds named FMU instances and connections ``"src.var" -> "dst.var"``.
Each step, in order, an instance reads its inputs (Gauss-Seidel: the newest output
of every source, so an instance placed after its source sees this step's value;
Jacobi: every input is the value from the start of the step), steps, and publishes
its outputs. Inputs that no instance drives can be prescribed as one value per step
(a bench stroke, say). The loop works on ``fmi_host.Port`` arrays made once, so it
costs little beyond the FMUs themselves.
"""

from operator import itemgetter

import numpy as np

from harness.fmi_host import Slave


def _getter(slots):
    """``f(buf)`` -> the tuple of ``buf`` at ``slots`` (C speed; any length)."""
    if len(slots) > 1:
        return itemgetter(*slots)
    if len(slots) == 1:
        i = slots[0]
        return lambda buf: (buf[i],)
    return lambda buf: ()


def _set_inputs(inp, buf, k):
    """Write an instance's inputs for step k: connected outputs from the flat output
    list ``buf``, then the prescribed values of step k."""
    port, get, given = inp
    if given:
        port.set(get(buf) + tuple(g[k] for g in given))
    else:
        port.set(get(buf))


class System:
    """A set of connected FMU instances stepped together."""

    def __init__(self):
        self.slaves = {}
        self.order = []
        self.connections = []   # (src, var, dst, var)
        self._ready = False

    def add(self, name, fmu, params=None, start_values=None, instance_name=None):
        """Instantiate ``fmu`` as ``name`` (initialised with ``params``/``start_values``;
        the FMI instance name is ``instance_name``, by default ``name``)."""
        if "." in name:
            raise ValueError(f"instance {name!r}: a name in a System cannot contain '.'")
        self.slaves[name] = Slave(fmu, instance_name or name, params=params, start_values=start_values)
        self.order.append(name)
        return self.slaves[name]

    def set_order(self, names):
        """Step the instances in the order ``names`` (a permutation of the added ones);
        it matters for Gauss-Seidel only."""
        if sorted(names) != sorted(self.order):
            raise ValueError(f"order {list(names)} is not a permutation of {self.order}")
        self.order = list(names)

    def connect(self, src, dst):
        """Connect output ``"inst.var"`` to input ``"inst.var"``."""
        s, sv = self._split(src)
        d, dv = self._split(dst)
        self.connections.append((s, sv, d, dv))

    def _split(self, name):
        inst, var = name.split(".", 1)
        if inst not in self.slaves or var not in self.slaves[inst].vr:
            raise KeyError(f"no variable {inst}.{var} in the system")
        return inst, var

    def _prepare(self, record, prescribed):
        """The stepping plan. Every output any connection or record needs lives in one
        flat list (``self._size`` values, instance by instance in stepping order); an
        input port reads its values from it with an ``itemgetter`` made once."""
        outs = {n: [] for n in self.order}
        for s, sv, _, _ in self.connections:
            if sv not in outs[s]:
                outs[s].append(sv)
        for name in record:
            inst, var = self._split(name)
            if var not in outs[inst]:
                outs[inst].append(var)
        offset, size = {}, 0
        for n in self.order:
            offset[n] = size
            size += len(outs[n])
        self._size = size

        def slot(inst, var):
            return offset[inst] + outs[inst].index(var)

        driven = {(d, dv) for _, _, d, dv in self.connections}
        given = {}
        for name, values in prescribed.items():
            inst, var = self._split(name)
            if (inst, var) in driven:
                raise ValueError(f"{name} is connected; it cannot also be prescribed")
            given.setdefault(inst, []).append((var, values))
        self._plan = []
        for n in self.order:
            conns = [(s, sv, dv) for s, sv, d, dv in self.connections if d == n]
            mine = given.get(n, [])
            inp = None
            if conns or mine:
                port = self.slaves[n].port([dv for _, _, dv in conns] + [v for v, _ in mine])
                inp = (port, _getter([slot(s, sv) for s, sv, _ in conns]), [vals for _, vals in mine])
            out = self.slaves[n].port(outs[n]) if outs[n] else None
            self._plan.append((inp, self.slaves[n], out, offset[n], offset[n] + len(outs[n])))
        self._rec = _getter([slot(*self._split(name)) for name in record])
        self._ready = True

    def run(self, t_end, h, record=(), scheme="gauss-seidel", progress=None, inputs=None,
            every=1):
        """Step every instance from its current time over ``t_end`` [s] with step ``h``;
        return a dict of recorded arrays ("t" plus each ``"inst.var"`` in ``record``)
        after every ``every``-th step.

        ``inputs``: {"inst.var": values}, one value per step (held over step k) for
        inputs no connection drives."""
        if scheme not in ("gauss-seidel", "jacobi"):
            raise ValueError(f"unknown scheme {scheme!r}")
        n_steps = int(round(t_end / h))
        prescribed = {}
        for name, values in (inputs or {}).items():
            values = [float(x) for x in values]
            if len(values) < n_steps:
                raise ValueError(f"input {name}: {len(values)} values for {n_steps} steps")
            prescribed[name] = values
        every = int(every)
        if every < 1:
            raise ValueError(f"every = {every}: record every >= 1 steps")
        self._prepare(list(record), prescribed)
        buf = [0.0] * self._size
        for _, _, out, a, b in self._plan:
            if out is not None:
                buf[a:b] = out.get()
        plan, rec_get = self._plan, self._rec
        first = self.slaves[self.order[0]]
        rows, t = [], []
        jacobi = scheme == "jacobi"
        for k in range(n_steps):
            if jacobi:
                # every input from the start-of-step outputs: set them all, then step all
                for inp, _, _, _, _ in plan:
                    if inp is not None:
                        _set_inputs(inp, buf, k)
                for _, slave, _, _, _ in plan:
                    slave.step(h)
                for _, _, out, a, b in plan:
                    if out is not None:
                        buf[a:b] = out.get()
            else:
                for inp, slave, out, a, b in plan:
                    if inp is not None:
                        _set_inputs(inp, buf, k)
                    slave.step(h)
                    if out is not None:
                        buf[a:b] = out.get()
            if (k + 1) % every == 0:
                rows.append(rec_get(buf))
                t.append(first.t)
            if progress is not None:
                progress(k + 1, n_steps)
        n_rec = len(record)
        rec = np.array(rows, dtype=float).reshape(len(rows), n_rec)
        t = np.array(t, dtype=float)
        res = {"t": t}
        for j, name in enumerate(record):
            res[name] = rec[:, j]
        return res

    def free(self):
        """Free every instance."""
        for s in self.slaves.values():
            s.free()
        self.slaves.clear()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.free()
