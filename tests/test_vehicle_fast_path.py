"""Motorcycle.step writes out its common case (one piece, no regime change, no stop) with
copies of _kinematics, the tyre half of regime() and _outputs() (vehicle/model.py says
why: 8 % of the step). Here the same runs go through step() and through the readable
composition of those single definitions, and every attribute agrees bit for bit after
every step: bumps with contact loss and stops in both rear modes, a rough road with
tangent slopes (road jumps), steps longer than h_max."""

import math

import pytest

from fmu_src.vehicle.model import Motorcycle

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
