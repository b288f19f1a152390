#!/usr/bin/env python3
"""µs per doStep of SpEhsa at a 1 ms step, against a trivial pythonfmu slave.

The trivial slave (benchmarks/trivial/Trivial.py) has SpEhsa's interface shape (inputs
x, v, R_load, v_bus; output F; parameters load_mode, gain, h_max) on the same
PhysicsSlave glue, and no physics: its physics_step returns []. It is built with
harness.build.build_model into a temporary directory in this run, through the same
pipeline and the same pythonfmu wrapper as SpEhsa.

One *step* is what a co-simulation host does per communication step:

    set x, v (harness Port: raw fmi2SetReal)  +  doStep(1 ms)  +  get F (Port)

for a 1 Hz, 10 mm sine about mid-stroke (x = 20 mm + 10 mm sin 2 pi t, v the chord
slope), with load_mode 0 (R_comp/R_ext by direction) and load_mode 1 (R_load = 5 ohm).
Every case runs blocks of one whole period (1000 steps); the cases are interleaved
block by block (the order rotating every round) and each figure is the median over the
rounds. The ratio SpEhsa / trivial is printed as the ratio of the medians and as the
median of the per-round ratios (paired: a slow spell on the shared machine hits both).

Also timed in the same rounds, for the split of the cost:
  - the same loop through FMPy's high-level setReal/doStep/getReal;
  - each slave class called in-process (set_real, do_step, the log queue, get_real:
    what pythonfmu's C++ wrapper calls), without the FMI C layer, ctypes and FMPy;
  - the pure physics, Absorber.step called directly.
The in-process classes and the physics are imported from the FMUs' own resources, so
every figure describes the FMU being timed.

Options:
  --callgrind   instruction counts (valgrind --tool=callgrind) of the Port loop for each
                FMU and load mode: Ir per step from the difference of a 1- and a
                6-period run (setup cancels). These repeat to a few Ir per step.
  --cg-physics  instruction counts of Absorber.step alone (the FMU's own package), with
                the hot path's fused regime code and with the readable
                encode(regime(...)) in its place: whether the fused form pays.
  --profile     where SpEhsa's step goes (physics parts and glue parts), timed directly.
  --spehsa F    time another SpEhsa build (e.g. one with a proposed change).

Run with ``make bench`` or ``.venv/bin/python benchmarks/bench_step.py``.
"""

import argparse
import gc
import importlib
import importlib.util
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from harness.motion import OFFSET, Sine, chord_hold  # noqa: E402  (m, mid-stroke; the stroke hold)

TRIVIAL_SCRIPT = ROOT / "benchmarks" / "trivial" / "Trivial.py"
SPEHSA_FMU = ROOT / "fmus" / "SpEhsa.fmu"

H = 1e-3            # communication step [s]
AMPLITUDE = 0.010   # m
FREQUENCY = 1.0     # Hz
PERIOD = int(round(1.0 / (FREQUENCY * H)))   # steps per period (1000)
R_LOAD = 5.0        # ohm, load_mode 1
V_BUS = 12.0        # V (unused in load_mode 0 and 1)
GOAL = 1.5
LOAD_MODES = (0, 1)


# ---------------------------------------------------------------------- inputs
def stroke_samples(n=PERIOD):
    """One period of (x_k, v_k) as Python floats: x at the communication points, v the
    chord slope to the next point (the harness's stroke hold, ``harness.motion.chord_hold``:
    the first-order hold reproduces the sine there)."""
    _t, x, v = chord_hold(Sine(AMPLITUDE, FREQUENCY, OFFSET), n * H, H)
    return list(zip(x[:-1].tolist(), v.tolist()))


# ---------------------------------------------------------------------- builds
def build_trivial(dest_dir):
    from harness.build import build_model
    return build_model("Trivial", dest_dir, script=str(TRIVIAL_SCRIPT))


def build_spehsa(dest_dir):
    from harness.build import build_model
    return build_model("SpEhsa", dest_dir)


def spehsa_is_current(fmu):
    """Whether the FMU ships the physics package of the current fmu_src sources."""
    from harness.build import package_name
    want = "resources/" + package_name("SpEhsa") + "/"
    with zipfile.ZipFile(fmu) as zf:
        return any(n.startswith(want) for n in zf.namelist())


class FmuCode:
    """The Python code an FMU ships: its slave class and its versioned package,
    imported from the FMU's extracted resources (the modules the FMU instance uses)."""

    def __init__(self, fmu, model):
        from harness.fmi_host import unpacked
        res = Path(unpacked(fmu)) / "resources"
        if str(res) not in sys.path:
            sys.path.insert(0, str(res))
        # pythonfmu imports the script as top-level ``<model>``: load it under a private name
        spec = importlib.util.spec_from_file_location(f"_bench_{model}_{id(self)}", res / f"{model}.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        self.slave_class = getattr(mod, model)
        pkgs = [p.name for p in res.iterdir() if p.is_dir() and p.name.startswith(model.lower() + "_")]
        self.package = pkgs[0] if len(pkgs) == 1 else None

    def module(self, name):
        return importlib.import_module(f"{self.package}.{name}")


# ---------------------------------------------------------------------- cases
class Case:
    """One timed configuration. ``run(block)`` does len(block) steps."""

    def __init__(self, label, run, close=None):
        self.label = label
        self.run = run
        self.close = close
        self.us = []     # CPU time of this thread, µs per step, one entry per round
        self.wall = []   # wall-clock time, µs per step


def _start(samples, load_mode):
    x0, v0 = samples[0]
    start = {"x": x0, "v": v0}
    if load_mode == 1:
        start["R_load"] = R_LOAD
    return {"load_mode": load_mode}, start


def port_case(label, fmu, load_mode, samples):
    """The harness path: Port.set((x, v)), Slave.step(h), Port.get() for F."""
    from harness.fmi_host import Slave
    params, start = _start(samples, load_mode)
    s = Slave(fmu, label.replace(" ", "_"), params=params, start_values=start)
    inp = s.port(["x", "v"])
    out = s.port(["F"])
    step, set_, get = s.step, inp.set, out.get

    def run(block):
        for xv in block:
            set_(xv)
            step(H)
            get()

    return Case(label, run, s.free)


def fmpy_case(label, fmu, load_mode, samples):
    """FMPy's high-level API: setReal / doStep / getReal (new ctypes arrays each call)."""
    from harness.fmi_host import Slave
    params, start = _start(samples, load_mode)
    s = Slave(fmu, label.replace(" ", "_"), params=params, start_values=start)
    f = s.fmu
    vr_in = [s.vr["x"], s.vr["v"]]
    vr_out = [s.vr["F"]]
    state = {"t": 0.0}

    def run(block):
        t = state["t"]
        set_real, do_step, get_real = f.setReal, f.doStep, f.getReal
        for xv in block:
            set_real(vr_in, xv)
            do_step(t, H)
            get_real(vr_out)
            t += H
        state["t"] = t

    return Case(label, run, s.free)


def make_inprocess(cls, load_mode, samples, name="bench"):
    """An initialised instance of a slave class, as pythonfmu's wrapper would set it up."""
    params, start = _start(samples, load_mode)
    s = cls(instance_name=name)
    vr = {v.name: v.value_reference for v in s.vars.values()}
    s.set_integer([vr["load_mode"]], [load_mode])
    s.set_real([vr[k] for k in start], list(start.values()))
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    return s, vr


def inprocess_case(label, cls, load_mode, samples):
    """The slave class called as pythonfmu's C++ wrapper calls it, minus the FMI C
    layer, ctypes and FMPy: set_real, do_step (+ the log queue), get_real."""
    s, vr = make_inprocess(cls, load_mode, samples, label)
    vr_in = [vr["x"], vr["v"]]
    vr_out = [vr["F"]]
    state = {"t": 0.0}

    def run(block):
        t = state["t"]
        set_real, do_step, get_real, logq = s.set_real, s.do_step, s.get_real, s._get_log_queue
        for xv in block:
            set_real(vr_in, xv)
            do_step(t, H)
            logq()
            get_real(vr_out)
            t += H
        state["t"] = t

    return Case(label, run)


def make_absorber(code, load_mode, samples):
    absorber, params = code.module("sp_ehsa.absorber"), code.module("sp_ehsa.params")
    p = params.parameter_set("motorcycle")
    p["load_mode"] = load_mode
    a = absorber.Absorber(p)
    a.start(samples[0][0], samples[0][1], R_LOAD, V_BUS)
    return a


def physics_case(label, code, load_mode, samples):
    """Absorber.step called directly (no slave, no FMI)."""
    a = make_absorber(code, load_mode, samples)

    def run(block):
        step = a.step
        for x, v in block:
            step(x, v, R_LOAD, V_BUS, H)

    return Case(label, run)


def empty_case():
    """The bare host loop (iterate the block, unpack), for reference."""
    def run(block):
        for x, v in block:
            pass
    return Case("bare loop", run)


# ---------------------------------------------------------------------- timing
def measure(cases, samples, rounds, warmup=2):
    """Interleave the cases block by block (one period each); record µs/step of this
    thread's CPU time (the FMU runs in it: ctypes calls straight into the wrapper) and
    of wall-clock time. CPU time leaves out the time the thread waits while other
    processes hold the core, the main noise on a shared 2-core machine."""
    n = len(samples)
    for _ in range(warmup):
        for c in cases:
            c.run(samples)
    # setup objects out of the cyclic collector's way (as in a long co-simulation,
    # where they sit in the oldest generation): full collections stay cheap
    gc.collect()
    gc.freeze()
    cpu, wall = time.thread_time_ns, time.perf_counter_ns
    try:
        for r in range(rounds):
            order = cases[r % len(cases):] + cases[:r % len(cases)]
            for c in order:
                w0, c0 = wall(), cpu()
                c.run(samples)
                c1, w1 = cpu(), wall()
                c.us.append((c1 - c0) / 1e3 / n)
                c.wall.append((w1 - w0) / 1e3 / n)
    finally:
        gc.unfreeze()


def med(xs):
    return statistics.median(xs)


def quartiles(xs):
    q = statistics.quantiles(xs, n=4)
    return q[0], q[2]


def timing_report(args, spehsa, trivial, s_code, t_code):
    samples = stroke_samples()
    cases = {}
    for lm in LOAD_MODES:
        cases[("port", "S", lm)] = port_case(f"SpEhsa  lm{lm} Port", spehsa, lm, samples)
        cases[("port", "T", lm)] = port_case(f"Trivial lm{lm} Port", trivial, lm, samples)
    for lm in LOAD_MODES:
        cases[("fmpy", "S", lm)] = fmpy_case(f"SpEhsa  lm{lm} FMPy setReal/getReal", spehsa, lm, samples)
        cases[("fmpy", "T", lm)] = fmpy_case(f"Trivial lm{lm} FMPy setReal/getReal", trivial, lm, samples)
    for lm in LOAD_MODES:
        cases[("inproc", "S", lm)] = inprocess_case(f"SpEhsa  lm{lm} in-process", s_code.slave_class,
                                                    lm, samples)
        cases[("inproc", "T", lm)] = inprocess_case(f"Trivial lm{lm} in-process", t_code.slave_class,
                                                    lm, samples)
        cases[("physics", "S", lm)] = physics_case(f"Absorber.step lm{lm}", s_code, lm, samples)
    cases[("loop",)] = empty_case()

    t0 = time.perf_counter()
    measure(list(cases.values()), samples, args.rounds)
    wall = time.perf_counter() - t0
    for c in cases.values():
        if c.close:
            c.close()

    print(f"\nµs per step: median over {args.rounds} interleaved rounds of {len(samples)} steps "
          f"({wall:.1f} s); thread CPU time [quartiles], and wall-clock")
    for c in cases.values():
        lo, hi = quartiles(c.us)
        print(f"  {c.label:38s} {med(c.us):7.2f}   [{lo:6.2f}, {hi:6.2f}]   wall {med(c.wall):7.2f}")

    print("\nSpEhsa / Trivial, same access path: median of the per-round ratios of CPU time "
          "(ratio of the medians; the same in wall-clock time):")
    verdicts = []
    for path, name in (("port", "Port (harness)"), ("fmpy", "FMPy setReal/getReal"),
                       ("inproc", "in-process classes")):
        for lm in LOAD_MODES:
            S, T = cases[(path, "S", lm)], cases[(path, "T", lm)]
            r_pair = med([a / b for a, b in zip(S.us, T.us)])
            r_med = med(S.us) / med(T.us)
            w_pair = med([a / b for a, b in zip(S.wall, T.wall)])
            flag = ""
            if path == "port":
                ok = r_pair <= GOAL
                verdicts.append(ok)
                flag = f"   goal <= {GOAL}: {'met' if ok else 'NOT met'}"
            print(f"  {name:22s} load_mode {lm}: {r_pair:5.2f}  ({r_med:4.2f}; wall {w_pair:4.2f}){flag}")

    print("\nWhere a Port step goes (CPU medians, µs): FMI C layer + ctypes + FMPy + host loop "
          "(Port total - in-process), Python slave glue (in-process - physics), physics")
    loop = med(cases[("loop",)].us)
    for lm in LOAD_MODES:
        for who in ("T", "S"):
            total = med(cases[("port", who, lm)].us)
            inproc = med(cases[("inproc", who, lm)].us)
            phys = med(cases[("physics", "S", lm)].us) if who == "S" else 0.0
            name = "SpEhsa " if who == "S" else "Trivial"
            print(f"  {name} lm{lm}: {total - inproc:5.2f} FMI/ctypes/host + {inproc - phys - loop:5.2f} glue"
                  f" + {phys:5.2f} physics = {total:5.2f}")
        t_total = med(cases[("port", "T", lm)].us)
        s_total = med(cases[("port", "S", lm)].us)
        print(f"      SpEhsa costs {s_total - t_total:+.2f} µs over Trivial; the goal allows "
              f"{(GOAL - 1.0) * t_total:.2f} (headroom {GOAL * t_total - s_total:+.2f} µs)")
    return all(verdicts)


# ---------------------------------------------------------------------- callgrind
CHILD_LOOP = r"""
import gc, sys
sys.path.insert(0, {root!r})
sys.path.insert(0, {bench!r})
from pathlib import Path
from harness import fmi_host
fmu = Path({fmu!r}).resolve()
fmi_host._EXTRACTED[(str(fmu), fmu.stat().st_mtime_ns)] = {unzipped!r}
from bench_step import port_case, stroke_samples
samples = stroke_samples()
c = port_case("cg", str(fmu), {lm}, samples)
gc.collect()
gc.freeze()
for _ in range({periods}):
    c.run(samples)
c.close()
"""

#: Absorber.step alone, from the FMU's package; ``readable``: the regime code through
#: ``encode(regime(...))`` instead of the fused closure ``_code``
CHILD_PHYSICS = r"""
import gc, importlib, os, sys
sys.path.insert(0, {bench!r})
res = os.path.join({unzipped!r}, "resources")
sys.path.insert(0, res)
pkg = [p for p in os.listdir(res) if p.startswith("spehsa_")][0]
from bench_step import R_LOAD, V_BUS, H, stroke_samples
absorber = importlib.import_module(pkg + ".sp_ehsa.absorber")
p = importlib.import_module(pkg + ".sp_ehsa.params").parameter_set("motorcycle")
p["load_mode"] = {lm}
samples = stroke_samples()
a = absorber.Absorber(p)
a.start(samples[0][0], samples[0][1], R_LOAD, V_BUS)
if {readable}:
    regime, encode = a.regime, a.encode
    a._code = lambda d, u, i, v, v_bus: encode(regime(d, u, i, v, v_bus))
gc.collect()
gc.freeze()
step = a.step
for _ in range({periods}):
    for x, v in samples:
        step(x, v, R_LOAD, V_BUS, H)
"""

CG_DIR = Path(tempfile.gettempdir()) / "bench_step_callgrind"


def _prepare_callgrind_fmu(name, fmu):
    """Copy the FMU and extract it at fixed paths: every run of one FMU then sees the
    same file names, so its memory layout (and the Ir) does not vary between runs."""
    from fmpy import extract
    where = CG_DIR / name
    shutil.rmtree(where, ignore_errors=True)
    where.mkdir(parents=True)
    copy = where / f"{name}.fmu"
    shutil.copyfile(fmu, copy)
    unzipped = where / "unzipped"
    extract(str(copy), unzipdir=str(unzipped))
    return copy, unzipped


def _callgrind_ir(name, fmu, unzipped, load_mode, periods):
    """Total Ir of a child process that loads ``fmu`` and runs ``periods`` periods."""
    script = CHILD_LOOP.format(root=str(ROOT), bench=str(Path(__file__).resolve().parent),
                               fmu=str(fmu), unzipped=str(unzipped), lm=load_mode, periods=periods)
    return _callgrind_script(f"cg.{name}.lm{load_mode}.p{periods}.out", script)


def _callgrind_script(out_name, script):
    """Total Ir of ``python -c script`` under callgrind (output CG_DIR/out_name)."""
    out = CG_DIR / out_name
    # numpy (imported by FMPy) starts OpenBLAS threads whose spinning adds varying counts
    env = dict(os.environ, PYTHONHASHSEED="0", PYTHONDONTWRITEBYTECODE="1", OPENBLAS_NUM_THREADS="1",
               OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
           sys.executable, "-c", script]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=str(CG_DIR))
    if proc.returncode != 0:
        raise RuntimeError(f"valgrind failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    m = re.search(r"^(?:summary|totals):\s*(\d+)", out.read_text(), re.M)
    return int(m.group(1))


def callgrind_report(args, spehsa, trivial):
    if shutil.which("valgrind") is None:
        print("\n--callgrind: valgrind not found")
        return
    from concurrent.futures import ThreadPoolExecutor
    p1, p2 = args.cg_periods
    fmus = {"SpEhsa": _prepare_callgrind_fmu("SpEhsa", spehsa),
            "Trivial": _prepare_callgrind_fmu("Trivial", trivial)}
    jobs = [(name, lm, p) for name in fmus for lm in LOAD_MODES for p in (p1, p2)]
    print(f"\ncallgrind: {len(jobs)} valgrind runs ({p1} and {p2} periods of {PERIOD} steps), "
          f"{args.jobs} at a time ...", flush=True)
    t0 = time.perf_counter()
    with ThreadPoolExecutor(args.jobs) as ex:
        irs = list(ex.map(lambda j: _callgrind_ir(j[0], *fmus[j[0]], j[1], j[2]), jobs))
    res = dict(zip(jobs, irs))
    print(f"  ({time.perf_counter() - t0:.0f} s; output files in {CG_DIR})")
    steps = (p2 - p1) * PERIOD
    per = {(name, lm): (res[(name, lm, p2)] - res[(name, lm, p1)]) / steps
           for name in fmus for lm in LOAD_MODES}
    print("Ir per step (set x,v via Port + doStep + get F via Port), steady state:")
    for lm in LOAD_MODES:
        s, t = per[("SpEhsa", lm)], per[("Trivial", lm)]
        print(f"  load_mode {lm}: SpEhsa {s:8.0f}   Trivial {t:8.0f}   ratio {s / t:5.3f}"
              f"   goal <= {GOAL}: {'met' if s / t <= GOAL else 'NOT met'}")
    print(f"  inspect with: callgrind_annotate --inclusive=yes {CG_DIR}/cg.SpEhsa.lm0.p{p2}.out")


def callgrind_physics_report(args, spehsa):
    """Ir per step of Absorber.step alone: the fused regime code against the readable."""
    if shutil.which("valgrind") is None:
        print("\n--cg-physics: valgrind not found")
        return
    from concurrent.futures import ThreadPoolExecutor
    p1, p2 = args.cg_periods
    _fmu, unzipped = _prepare_callgrind_fmu("SpEhsa", spehsa)
    bench = str(Path(__file__).resolve().parent)
    jobs = [(form, lm, p) for form in ("fused", "readable") for lm in LOAD_MODES for p in (p1, p2)]
    print(f"\ncallgrind, Absorber.step alone: {len(jobs)} valgrind runs, {args.jobs} at a time ...", flush=True)

    def run(job):
        form, lm, periods = job
        script = CHILD_PHYSICS.format(bench=bench, unzipped=str(unzipped), lm=lm, periods=periods,
                                      readable=form == "readable")
        return _callgrind_script(f"cg.physics.{form}.lm{lm}.p{periods}.out", script)
    with ThreadPoolExecutor(args.jobs) as ex:
        res = dict(zip(jobs, ex.map(run, jobs)))
    steps = (p2 - p1) * PERIOD
    print("Ir per step of the physics (the regime code: fused closure _code, or encode(regime(...))):")
    for lm in LOAD_MODES:
        f, r = ((res[(form, lm, p2)] - res[(form, lm, p1)]) / steps for form in ("fused", "readable"))
        print(f"  load_mode {lm}: fused {f:8.0f}   readable {r:8.0f}   the fused form saves {r - f:6.0f}")


# ---------------------------------------------------------------------- profile
def _median_us(fn, n, reps):
    """Median µs per item of ``fn()`` which does n items."""
    fn()
    clock = time.thread_time_ns
    ts = []
    for _ in range(reps):
        t0 = clock()
        fn()
        ts.append((clock() - t0) / 1e3 / n)
    return med(ts)


def _line(label, value, note=""):
    v = "    n/a" if value is None else f"{value:7.2f}"
    print(f"    {label:40s}{v}  {note}")


def profile_report(args, s_code):
    """Direct timings of the parts of one SpEhsa step (physics and glue). Internals are
    looked up by name; a part the code no longer has prints n/a."""
    samples = stroke_samples()
    n = len(samples)
    reps = args.profile_rounds
    endstop = s_code.module("sp_ehsa.endstop")
    loop = _median_us(lambda: [None for _ in samples], n, reps)
    print(f"\nprofile of one SpEhsa step (µs of CPU; medians of {reps} x {n} calls, "
          f"bare loop {loop:.2f} not subtracted)")
    for lm in LOAD_MODES:
        a = make_absorber(s_code, lm, samples)
        cls = type(a)
        # calls per step over one period
        counts = {}

        def counting(name, f):
            def g(*args_, **kw):
                counts[name] = counts.get(name, 0) + 1
                return f(*args_, **kw)
            return g
        saved = {}
        for name in ("_advance", "_update", "regime", "_code"):
            if name in vars(a):           # an instance attribute (closure)
                saved[name] = ("inst", vars(a)[name])
                setattr(a, name, counting(name, vars(a)[name]))
            elif hasattr(cls, name):
                saved[name] = ("cls", getattr(cls, name))
                setattr(cls, name, counting(name, getattr(cls, name)))
        try:
            for x, v in samples:
                a.step(x, v, R_LOAD, V_BUS, H)
        finally:
            for name, (where, f) in saved.items():
                if where == "inst":
                    setattr(a, name, f)
                else:
                    setattr(cls, name, f)
        per = ", ".join(f"{k} {c / n:.3f}" for k, c in sorted(counts.items()))
        print(f"  load_mode {lm} (calls per step: {per})")

        def full():
            st = a.step
            for x, v in samples:
                st(x, v, R_LOAD, V_BUS, H)
        t_step = _median_us(full, n, reps)

        # replay _advance from recorded states: (d, u, i) before each step and the clamp
        # speed the step hands it (a.v after the step)
        traj = []
        for x, v in samples:
            d, u, i = a.d, a.u, a.i
            a.step(x, v, R_LOAD, V_BUS, H)
            traj.append((d, u, i, a.v))

        t_adv = t_code = t_end = t_se = None
        try:
            def advance_only():
                adv = a._advance
                for d, u, i, vc in traj:
                    a.d, a.u, a.i, a.v = d, u, i, vc
                    a._impulse = 0.0
                    adv(H, 0)
            t_adv = _median_us(advance_only, n, reps)
        except Exception:
            pass
        code_fn = getattr(a, "_code", None) or getattr(a, "regime", None)
        try:
            def code_only():
                f = code_fn
                for d, u, i, vc in traj:
                    f(d, u, i, vc, V_BUS)
            t_code = _median_us(code_only, n, reps)
        except Exception:
            pass
        st, ks, cs = a.p["stroke"], a.p["k_stop"], a.p["c_stop"]
        t_end = _median_us(lambda: [endstop.endstop_step(x, v, H, st, ks, cs) for x, v in samples], n, reps)
        try:
            se = a._stop_events
            outside = a.outside
            t_se = _median_us(lambda: [se(x, x + v * H) for x, v in samples], n, reps)
            a.outside = outside
        except Exception:
            pass
        cname = "_code" if getattr(a, "_code", None) else "regime"
        _line("Absorber.step", t_step)
        _line("  _advance (incl. the two below)", t_adv, "regime lookup, update, energy booking")
        _line(f"    {cname}() once", t_code, f"(x {counts.get(cname, 0) / n:.2f} per step)")
        _line("  endstop_step if it were called", t_end, "(skipped inside the stroke?)")
        _line("  _stop_events if it were called", t_se)
        if t_adv is not None:
            _line("  step body besides _advance", t_step - t_adv, "bookkeeping, F, P, stop test")

        # glue, in-process
        s, vr = make_inprocess(s_code.slave_class, lm, samples, "prof")
        vin, vout = [vr["x"], vr["v"]], [vr["F"]]
        fvar = s.vars[vr["F"]]
        t_set = _median_us(lambda: [s.set_real(vin, xv) for xv in samples], n, reps)
        t_get = _median_us(lambda: [s.get_real(vout) for _ in samples], n, reps)
        t_fget = _median_us(lambda: [fvar.getter() for _ in samples], n, reps)
        t_chk = _median_us(lambda: [s.check_inputs() for _ in samples], n, reps)
        t_logq = _median_us(lambda: [s._get_log_queue() for _ in samples], n, reps)

        def do_step_full():
            ds = s.do_step
            for xv in samples:
                s.x, s.v = xv
                ds(0.0, H)
        t_ds = _median_us(do_step_full, n, reps)

        class _NoPhysics:
            def __getattr__(self, name):
                return getattr(phys, name)

            def step(self, *args_):
                return ()
        phys = s.physics
        s.physics = _NoPhysics()
        try:
            t_ds0 = _median_us(lambda: [s.do_step(0.0, H) for _ in samples], n, reps)
        finally:
            s.physics = phys
        print("    glue (in-process, pythonfmu's Python side), per call:")
        _line("  set_real([x, v])", t_set)
        _line("  get_real([F])", t_get, f"(of which the F getter chain {t_fget:.2f})")
        _line("  do_step", t_ds, f"= physics + {t_ds0:.2f} glue (do_step with a no-op physics)")
        _line("  check_inputs()", t_chk, "(not called on SpEhsa's fast path, if it has one)")
        _line("  _get_log_queue()", t_logq)


# ---------------------------------------------------------------------- main
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=60,
                    help="interleaved rounds of one period (1000 steps) per case (default 60)")
    ap.add_argument("--spehsa", default=None,
                    help="SpEhsa FMU to time (default fmus/SpEhsa.fmu, or a build of the current "
                         "sources in a temp dir if that FMU does not match them)")
    ap.add_argument("--rebuild", action="store_true",
                    help="always build SpEhsa from the current sources into a temp dir")
    ap.add_argument("--no-timing", action="store_true", help="skip the wall-clock timing")
    ap.add_argument("--callgrind", action="store_true", help="also count instructions with callgrind")
    ap.add_argument("--cg-periods", type=int, nargs=2, default=(1, 6), metavar=("P1", "P2"),
                    help="callgrind run lengths in periods; Ir/step from their difference "
                         "(default 1 6)")
    ap.add_argument("--cg-physics", action="store_true",
                    help="also count the physics alone, fused and readable regime code (callgrind)")
    ap.add_argument("--jobs", type=int, default=2, help="callgrind runs in parallel (default 2)")
    ap.add_argument("--profile", action="store_true", help="also break SpEhsa's step down")
    ap.add_argument("--profile-rounds", type=int, default=15)
    args = ap.parse_args(argv)

    tmp = Path(tempfile.mkdtemp(prefix="bench_step_"))
    try:
        t0 = time.perf_counter()
        trivial = build_trivial(tmp)
        if args.spehsa:
            spehsa, note = Path(args.spehsa), "given"
        elif args.rebuild or not SPEHSA_FMU.exists() or not spehsa_is_current(SPEHSA_FMU):
            why = "--rebuild" if args.rebuild else "fmus/SpEhsa.fmu missing or not built from the current sources"
            spehsa = build_spehsa(tmp)
            note = f"built from the current sources ({why})"
        else:
            spehsa, note = SPEHSA_FMU, "matches the current sources"
        print(f"SpEhsa FMU:  {spehsa} ({note})")
        print(f"Trivial FMU: {trivial} (built in this run)  [{time.perf_counter() - t0:.1f} s]")
        print(f"stroke {OFFSET * 1e3:g} mm + {AMPLITUDE * 1e3:g} mm sin(2 pi {FREQUENCY:g} Hz t), "
              f"h = {H * 1e3:g} ms, output F; Python {sys.version.split()[0]}, {os.cpu_count()} CPUs, "
              f"load average {os.getloadavg()[0]:.2f}")
        ok = True
        if not args.no_timing or args.profile:
            s_code, t_code = FmuCode(spehsa, "SpEhsa"), FmuCode(trivial, "Trivial")
        if not args.no_timing:
            ok = timing_report(args, spehsa, trivial, s_code, t_code)
        if args.profile:
            profile_report(args, s_code)
        if args.callgrind:
            callgrind_report(args, spehsa, trivial)
        if args.cg_physics:
            callgrind_physics_report(args, spehsa)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if not ok:
        print(f"\nratio goal (<= {GOAL}) not met in this run")
    return 0


if __name__ == "__main__":
    sys.exit(main())
