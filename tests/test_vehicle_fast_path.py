"""Motorcycle.step writes out its common case (one piece, no regime change, no stop) with
copies of _kinematics, the tyre half of regime() and _outputs() (vehicle/model.py says
why: 10 % of the step). Here the same steps go through step() and through the readable
composition of those single definitions, and every attribute agrees bit for bit after
every step: from a grid of start states that covers every regime key, and over runs
(bumps with contact loss and stops in both rear modes, a rough road with tangent slopes
(road jumps), steps longer than h_max).

Motorcycle4Dof's doStep has a fast path too: it accepts inputs by the same compiled test
as the checked path's check_inputs (fmi.slave.input_reader), checked here against each
input's declared range."""

import math

import pytest

from fmu_src.BatteryCircuit import BatteryCircuit
from fmu_src.Motorcycle4Dof import INPUTS, Motorcycle4Dof
from fmu_src.params_table import defaults
from fmu_src.vehicle.model import Motorcycle
from fmu_src.vehicle.params import TABLE

from test_state_declarations import CACHES, _image, _vehicle_runs


class Readable(Motorcycle):
    """step() composed of the model's own rules, no copy of any."""

    def step(self, zf, zr, dzf, dzr, F, h):
        e_f, v_f, e_r, v_r, e_s, v_s, e_x, v_x, zf0, zr0 = self.y
        dzf0, dzr0, _, _ = self.u
        msgs = []
        if zf != zf0 or zr != zr0:
            msgs = self._road_jump(zf - zf0, zr - zr0)
            e_f += zf - zf0
            e_r += zr - zr0
        v_f += dzf - dzf0
        v_r += dzr - dzr0
        self.y = (e_f, v_f, e_r, v_r, e_s, v_s, e_x, v_x, zf, zr)
        self.u = (dzf, dzr, F if self.mode == 0 else 0.0, 1.0)
        self._kin = self._kinematics(self.y)
        self.key = self.regime(self._kin, self.key)
        E0 = dict(self.E)
        n = 1 if h <= self.h_max else max(1, int(math.ceil(h / self.h_max - 1e-9)))
        for _ in range(n):
            self._advance(h / n if n > 1 else h, 0, None)
        self.t += h
        self.steps += 1
        self._E0, self._h = E0, h
        self._s = self._a_body = self._P = None
        self._outputs()
        return msgs


@pytest.mark.parametrize("run", range(len(_vehicle_runs())))
def test_the_written_out_step_is_the_composition_of_the_rules(run):
    _, p, steps = _vehicle_runs()[run]
    fast, readable = Motorcycle(p), Readable(p)
    skip = CACHES[Motorcycle]
    fused = 0
    for k, step in enumerate(steps):
        key, h_max = fast.key, fast.h_max
        step(fast)
        step(readable)
        a, b = _image(fast, skip), _image(readable, skip)
        assert a == b, (k, sorted(n for n in a if a[n] != b.get(n)))
        fused += not (key[3] or key[5])
    assert fused > len(steps) // 4, "the runs hardly take the written-out path"


def _grid_cases(m):
    """(y, u, old) start states on a grid that puts the model in every regime: each tyre
    off the road (deflection < 0), deflected but pulling (its force < 0) or pushing;
    the fork and the shock below 0, inside or past their travel, each moving in,
    out or inside the dead band v_eps (where ``old`` decides the direction)."""
    st, p = m.st, m.p

    def tyre(d0, k, c):
        return ((-d0 - 0.005, 0.1), (0.001 - d0, -2.0 * k * 0.001 / c), (0.0, 0.1))

    def stroke(sag, lim):
        rates = (0.3, -0.3, 0.5 * m.eps)
        return [(s - sag, v) for s in (-0.004, sag, lim + 0.004) for v in rates]

    fronts = tyre(st.d_tyre_front0, m.kf, m.cf)
    rears = tyre(st.d_tyre_rear0, m.kr, m.cr)
    forks = stroke(p["sag_front"], m.T)
    shocks = stroke(p["sag_rear"], m.S)
    k = 0
    for ef, vf in fronts:
        for er, vr in rears:
            for es, vs in forks:
                for ex, vx in shocks:
                    k += 1
                    zf, zr = 0.01 * (k % 3), -0.004 * (k % 2)
                    dzf, dzr = 0.2 * (k % 5 - 2), 0.1 * (k % 3 - 1)
                    y = (ef, vf, er, vr, es, vs, ex, vx, zf, zr)
                    old = (1, 1, (-1) ** k, 0, (-1) ** (k // 2), 0)
                    yield y, (dzf, dzr, 150.0 * (k % 7 - 3), 1.0), old


@pytest.mark.parametrize("veh", [{"rear_damper": 1, "rear_stops": 1}, {"rear_damper": 0, "rear_stops": 1}],
                         ids=["oil", "F_shock"])
def test_the_written_out_step_agrees_on_a_grid_of_every_regime(veh):
    """Start states set on a grid (tyres off / pulling / pushing, strokes past either stop
    or inside, rates either way or in the dead band), then one step of each kind --
    no road jump or a jump of the road heights and rates, one piece or several --
    through step() and through the composition: bit for bit, and every regime key the
    model can take is a start state of the grid."""
    p = {**defaults(TABLE), **veh}
    fast, readable = Motorcycle(p), Readable(p)
    skip = CACHES[Motorcycle]
    keys = set()
    for k, (y, u, old) in enumerate(_grid_cases(fast)):
        for m in (fast, readable):
            m.y, m.u = y, u
            m._kin = m._kinematics(y)
            m.key = m.regime(m._kin, old)
        keys.add(fast.key)
        h = (5e-4, 1e-3, 5e-3)[k % 3]          # (5e-3 > h_max: several pieces)
        jump = k % 4 == 0
        a = (y[8] + (1e-3 if jump else 0.0), y[9], u[0] + (0.05 if jump else 0.0), u[1], u[2], h)
        assert fast.step(*a) == readable.step(*a)
        ia, ib = _image(fast, skip), _image(readable, skip)
        assert ia == ib, (k, sorted(n for n in ia if ia[n] != ib.get(n)))
    fdirs = (1, -1) if fast.f_asym else (1,)
    rdirs = (1, -1) if fast.r_asym else (1,)
    every = {(tf, tr, fd, fs, rd, rs) for tf in (0, 1) for tr in (0, 1) for fd in fdirs for fs in (-1, 0, 1)
             for rd in rdirs for rs in (-1, 0, 1)}
    assert keys == every, sorted(every - keys)


def _initialised_slave():
    s = Motorcycle4Dof(instance_name="fast_path")
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    return s


def _probes(var):
    """Values of one input: its bounds and either side of them, zero, non-finite, not a number."""
    lo, hi = var.lo, var.hi
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return (0.0, 1, 1e300, -1e300, math.nan, math.inf, -math.inf, None, "0.0")
    return (lo, hi, math.nextafter(lo, 0.0), math.nextafter(hi, 0.0), math.nextafter(lo, -math.inf),
            math.nextafter(hi, math.inf), 0.0, 1, math.nan, math.inf, -math.inf, None, "0.0")


@pytest.mark.parametrize("slave", [Motorcycle4Dof, BatteryCircuit], ids=["Motorcycle4Dof", "BatteryCircuit"])
def test_the_one_input_test_agrees_with_each_declared_range(slave):
    """PhysicsSlave's compiled input test accepts a value of each input exactly when its
    declaration's Var.check does (at, inside and outside the range, NaN, infinities, no
    number), and check_inputs refuses by it with Var.check's words."""
    inputs = [v for v in slave.VARIABLES if v.causality == "input"]
    assert inputs
    for var in inputs:
        for value in _probes(var):
            s = slave(instance_name="inputs")
            setattr(s, var.name, value)
            ok = var.check(value) is None
            values = s._read_inputs(s)
            assert (values is not None) == ok, (var.name, value)
            assert values is None or values == tuple(getattr(s, v.name) for v in inputs)
            assert s.check_inputs() == var.check(value), (var.name, value)


def test_the_fast_and_the_checked_path_accept_the_same_inputs():
    """Motorcycle4Dof's doStep takes its fast path on the inputs PhysicsSlave._read_inputs
    accepts, the test check_inputs uses: each input at, inside and outside its declared
    range (and NaN, infinities, no number) against Var.check. A refused input gets the
    checked path's message naming it and the state stays; an accepted one steps."""
    inputs = [v for v in Motorcycle4Dof.VARIABLES if v.causality == "input"]
    assert [v.name for v in inputs] == list(INPUTS)
    for var in inputs:
        assert math.isfinite(var.lo) and math.isfinite(var.hi), var.name    # a declared range each
        for value in _probes(var):
            s = _initialised_slave()
            setattr(s, var.name, value)
            ok = var.check(value) is None
            assert (s._read_inputs(s) is not None) == ok, (var.name, value)
            assert (s.check_inputs() is None) == ok, (var.name, value)
            y0 = s.physics.y
            s.log_queue.clear()
            checked = []
            s.check_call = lambda *a, s=s: checked.append(a) or type(s).check_call(s, *a)
            stepped = s.do_step(0.0, 1e-3)
            named = any(f"input {var.name} = {value!r}" in m.msg for m in s.log_queue)
            if ok:      # (a 10 m road step may still leave the state's envelope: refused so)
                assert not checked and not named, (var.name, value)
                assert s.physics.t == (1e-3 if stepped else 0.0)
            else:
                assert checked and named and not stepped, (var.name, value)
                assert s.physics.y == y0 and s.physics.t == 0.0
