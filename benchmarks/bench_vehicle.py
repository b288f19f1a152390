#!/usr/bin/env python3
"""Instruction count (callgrind Ir) of one Motorcycle.step, the 4-DOF model's physics alone
(``--do-step``: of one Motorcycle4Dof.do_step, the physics with the FMI glue's checks).

The step is what Motorcycle4Dof's doStep spends beyond the FMI glue; bench_step.py
times SpEhsa, this the vehicle. Cases (1 ms steps, road heights and chord slopes from
fmu_src.road.profile, computed before the timed loop):

  iso_oil   ISO 8608 class B at 60 km/h, internal oil damper (rear_damper 1): the
            common case (one piece, no stop) almost every step
  iso_F     the same road, F_shock = c v_shock from the last step (c = 1000 N.s/m) (rear_damper 0,
            as when coupled to SpEhsa)
  bump      a 75 mm speed bump at 30 km/h with the oil damper: contact loss, stops,
            halving

Ir per step = (Ir(N2 steps) - Ir(N1 steps)) / (N2 - N1), both runs computing the same
N2 road samples: interpreter start, imports, set-up and the road cancel. ``--root DIR`` counts another checkout's fmu_src (e.g. a
``git worktree`` of an older commit), for before/after figures of a change; counts
repeat to a few Ir per step on one machine.

Run: ``.venv/bin/python benchmarks/bench_vehicle.py [--root DIR] [--case NAME ...] [--do-step]``.
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CASES = {
    "iso_oil": ({"mode": 0, "road_class": 2, "speed": 60.0, "ramp": 10.0}, {"rear_damper": 1}),
    "iso_F": ({"mode": 0, "road_class": 2, "speed": 60.0, "ramp": 10.0}, {"rear_damper": 0}),
    "bump": ({"mode": 1, "speed": 30.0, "x_obstacle": 1.0}, {"rear_damper": 1}),
}
H = 1e-3

CHILD = r"""
import gc, sys
sys.path.insert(0, {root!r})
from fmu_src.params_table import defaults
from fmu_src.road.params import TABLE as ROAD
from fmu_src.road.profile import Road
from fmu_src.vehicle.params import TABLE as VEHICLE
from fmu_src.vehicle.model import Motorcycle
road = Road({{**defaults(ROAD), **{road!r}}})
pts = []
for k in range({n_max} + 1):
    road.at(k * {h!r})
    pts.append((road.z_front, road.z_rear))
samples = [(pts[k][0], pts[k][1], (pts[k + 1][0] - pts[k][0]) / {h!r},
            (pts[k + 1][1] - pts[k][1]) / {h!r}) for k in range({n_max})]
m = Motorcycle({{**defaults(VEHICLE), **{veh!r}}})
c = 1000.0
gc.collect()
gc.freeze()
step = m.step
F = 0.0
for zf, zr, dzf, dzr in samples[:{n}]:
    step(zf, zr, dzf, dzr, F, {h!r})
    F = c * m._kin[7]
"""
#: the same through the slave (as pythonfmu's binary calls it, less the C side): inputs
#: set, do_step, its log queue emptied
SLAVE = """
from fmu_src.Motorcycle4Dof import Motorcycle4Dof
s = Motorcycle4Dof(instance_name="bench")
for k, v in {veh!r}.items():
    setattr(s, k, v)
s.setup_experiment(0.0)
s.enter_initialization_mode()
s.exit_initialization_mode()
gc.collect()
gc.freeze()
do_step, t, F = s.do_step, 0.0, 0.0
for zf, zr, dzf, dzr in samples[:{n}]:
    s.z_road_front, s.z_road_rear, s.dz_road_front, s.dz_road_rear, s.F_shock = zf, zr, dzf, dzr, F
    if not do_step(t, {h!r}):
        raise SystemExit("doStep refused")
    t += {h!r}
    s.log_queue.clear()
    F = c * s.physics._kin[7]
"""


def ir(root, case, n, n_max, workdir, slave=False):
    """Total Ir of a child process that runs ``n`` steps of ``case`` with root's fmu_src
    (``slave``: through Motorcycle4Dof.do_step)."""
    road, veh = CASES[case]
    out = Path(workdir) / f"cg.{case}.{n}.out"
    env = dict(os.environ, PYTHONHASHSEED="0", PYTHONDONTWRITEBYTECODE="1")
    script = CHILD.format(root=str(root), road=road, veh=veh, n=n, n_max=n_max, h=H)
    if slave:
        script = script[:script.index("m = Motorcycle(")] + "c = 1000.0\n" + SLAVE.format(veh=veh, n=n, h=H)
    cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, "-c", script]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=workdir)
    if proc.returncode != 0:
        raise RuntimeError(f"valgrind failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return int(re.search(r"^(?:summary|totals):\s*(\d+)", out.read_text(), re.M).group(1))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", default=str(ROOT), help="checkout whose fmu_src is counted (default this one)")
    ap.add_argument("--case", nargs="*", default=list(CASES), choices=list(CASES))
    ap.add_argument("--steps", type=int, nargs=2, default=(1000, 4000), metavar=("N1", "N2"))
    ap.add_argument("--do-step", action="store_true", help="count Motorcycle4Dof.do_step, not Motorcycle.step")
    args = ap.parse_args(argv)
    if shutil.which("valgrind") is None:
        print("valgrind not found")
        return 1
    n1, n2 = args.steps
    with tempfile.TemporaryDirectory(prefix="bench_vehicle_") as tmp:
        what = "Motorcycle4Dof.do_step" if args.do_step else "Motorcycle.step"
        print(f"{what}, {H * 1e3:g} ms, Ir per step from {n1} and {n2} steps; fmu_src of {args.root}")
        for case in args.case:
            per = (ir(args.root, case, n2, n2, tmp, args.do_step)
                   - ir(args.root, case, n1, n2, tmp, args.do_step)) / (n2 - n1)
            print(f"  {case:8s} {per:9.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
