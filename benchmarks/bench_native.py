#!/usr/bin/env python3
"""Cost per step of the native FMUs against the Python FMUs, in a plain C host.

One *step* is what a co-simulation host does per communication step: fmi2SetReal of
the inputs, fmi2DoStep(k h, 1 ms), fmi2GetReal of the outputs
(benchmarks/c_bench/fmi2_bench.c, compiled here with gcc -O2). Timed:

- native SpEhsa and BatteryCircuit (fmus/native/fmi2) and native Trivial (native/trivial, the
  benchmark's baseline slave benchmarks/trivial/Trivial.py in C on the same glue,
  built here): the glue's share of a step is the Trivial figure;
- the Python SpEhsa and BatteryCircuit (fmus/) and the Python Trivial (built
  here by harness.build) in the same host: pythonfmu FMUs need libpython preloaded,
  and every FMI call from a thread that is not a Python thread pays the interpreter's
  thread-state switch;
- native and Python SpEhsa through FMPy in this process: the same step through
  fmpy.fmi2.FMU2Slave's setReal / doStep / getReal (what a Python co-simulation does;
  FMPy's ctypes conversions are part of every call, on both sides);
- with --callgrind: instructions per step of the native FMUs (valgrind
  --tool=callgrind, the difference of a long and a short run, so the setup cancels).

The goals, printed with their verdicts at the end: native SpEhsa at least 100x cheaper
than the Python SpEhsa in the C host, and at most 1.5x the native Trivial (in time and,
with --callgrind, in instructions).

Inputs: i_in = 20 A + 10 A sin(2 pi t) for BatteryCircuit (charging, no cut-off);
x = 20 mm + 10 mm sin(2 pi t), v = 0.0628 m/s sin(...) for SpEhsa (load_mode 0, the
default: R_comp / R_ext by direction) and Trivial. Figures are the
median of the rounds (the machine is shared: medians, not minima, and both sides
measured in the same run).

Run: ``.venv/bin/python benchmarks/bench_native.py [--callgrind]`` (about 1 min with
--callgrind). The exit status is 0 whatever the verdicts.
"""

import argparse
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from fmpy import read_model_description  # noqa: E402

from harness import native_build  # noqa: E402

HOST = ROOT / "benchmarks" / "c_bench" / "fmi2_bench.c"
TRIVIAL_SCRIPT = ROOT / "benchmarks" / "trivial" / "Trivial.py"
INPUTS = {"BatteryCircuit": {"i_in": (20.0, 10.0)},
          "SpEhsa": {"x": (0.02, 0.01), "v": (0.0, 0.0628)},
          "Trivial": {"x": (0.02, 0.01), "v": (0.0, 0.0628)}}
OUTPUTS = {"BatteryCircuit": ("v_bus", "soc", "E_in"), "SpEhsa": ("F",), "Trivial": ("F",)}


def _unzip(fmu, where):
    d = Path(where) / Path(fmu).stem / Path(fmu).parent.name
    zipfile.ZipFile(fmu).extractall(d)
    return d


def _args(fmu_dir, model, steps, rounds):
    md = read_model_description(str(fmu_dir))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    u = ",".join(f"{vr[n]}={m!r}:{a!r}" for n, (m, a) in INPUTS[model].items())
    y = ",".join(str(vr[n]) for n in OUTPUTS[model])
    return ["-d", str(fmu_dir), "-m", model, "-g", md.guid, "-n", str(steps), "-k", str(rounds), "-u", u, "-y", y]


def libpython():
    return Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")


def time_per_step(exe, fmu_dir, model, steps, rounds, python=False):
    """Median ns per step over the rounds."""
    env = dict(os.environ)
    if python:
        env["LD_PRELOAD"] = str(libpython())
    r = subprocess.run([str(exe)] + _args(fmu_dir, model, steps, rounds), capture_output=True, text=True,
                       env=env, check=True)
    return statistics.median(float(line.split()[0]) for line in r.stdout.split("\n") if line.strip())


def fmpy_time_per_step(fmu_dir, model, steps, rounds):
    """Median us per step over the rounds, the step through FMPy's FMU2Slave in this
    process: setReal of the inputs (the C host's sines, computed before the timing),
    doStep(k h, 1 ms), getReal of the outputs."""
    import time

    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(fmu_dir))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    u_vr = [vr[n] for n in INPUTS[model]]
    y_vr = [vr[n] for n in OUTPUTS[model]]
    h = 1e-3
    u = [[m + a * math.sin(2.0 * math.pi * k * h) for m, a in INPUTS[model].values()] for k in range(steps)]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(fmu_dir), modelIdentifier=model,
                    instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    times, k = [], 0
    for _ in range(rounds):
        t0 = time.perf_counter()
        for j in range(steps):
            fmu.setReal(u_vr, u[j])
            fmu.doStep(k * h, h)
            fmu.getReal(y_vr)
            k += 1
        times.append((time.perf_counter() - t0) / steps * 1e6)
    fmu.terminate()
    fmu.freeInstance()
    return statistics.median(times)


def verdict(ok):
    return "met" if ok else "MISSED"


def callgrind_ir(exe, fmu_dir, model, n1=1000, n2=6000):
    """Instructions per step: (Ir(n2 steps) - Ir(n1 steps)) / (n2 - n1)."""
    irs = []
    for n in (n1, n2):
        out = Path(tempfile.gettempdir()) / f"cg.native.{model}.{n}.out"
        r = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(exe)]
                           + _args(fmu_dir, model, n, 1), capture_output=True, text=True, check=True)
        m = re.search(r"Collected : (\d+)", r.stderr)
        irs.append(int(m.group(1)))
    return (irs[1] - irs[0]) / (n2 - n1)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--callgrind", action="store_true", help="also count instructions per step")
    ap.add_argument("--steps", type=int, default=2000, help="steps per round (native: 20x)")
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_native_") as tmp:
        tmp = Path(tmp)
        exe = tmp / "fmi2_bench"
        subprocess.run(["gcc", "-std=c99", "-O2", f"-I{native_build.fmi_headers()}", str(HOST), "-o", str(exe),
                        "-ldl", "-lm"], check=True)
        trivial_native = native_build.build_model("Trivial", 2, dest=tmp / "native",
                                                  targets=["x86_64-linux-gnu.2.17"])
        from harness.build import build_model
        trivial_py = build_model("Trivial", tmp / "python", script=str(TRIVIAL_SCRIPT))
        fmus = {("native", "BatteryCircuit"): ROOT / "fmus" / "native" / "fmi2" / "BatteryCircuit.fmu",
                ("native", "SpEhsa"): ROOT / "fmus" / "native" / "fmi2" / "SpEhsa.fmu",
                ("native", "Trivial"): trivial_native,
                ("Python", "BatteryCircuit"): ROOT / "fmus" / "BatteryCircuit.fmu",
                ("Python", "SpEhsa"): ROOT / "fmus" / "SpEhsa.fmu",
                ("Python", "Trivial"): trivial_py}
        dirs = {k: _unzip(f, tmp / k[0]) for k, f in fmus.items()}
        print(f"us per step (set inputs + doStep 1 ms + get outputs), plain C host, median of {args.rounds}"
              " rounds")
        res = {}
        for (kind, model), d in dirs.items():
            n = args.steps * (20 if kind == "native" else 1)
            try:
                res[kind, model] = time_per_step(exe, d, model, n, args.rounds, python=kind == "Python") / 1e3
            except subprocess.CalledProcessError as e:
                print(f"  {kind:7s} {model:15s} failed (exit {e.returncode}; run tests/c_host/fmi2_host for its log)")
                continue
            print(f"  {kind:7s} {model:15s} {res[kind, model]:9.3f} us")
        for model in ("BatteryCircuit", "SpEhsa", "Trivial"):
            if ("Python", model) in res:
                print(f"  Python / native, {model}: {res['Python', model] / res['native', model]:.0f}x")
        for model in ("BatteryCircuit", "SpEhsa"):
            print(f"  native {model} / native Trivial: {res['native', model] / res['native', 'Trivial']:.2f}x")
        print(f"us per step (setReal + doStep 1 ms + getReal), FMPy FMU2Slave in this process, median of"
              f" {args.rounds} rounds of {args.steps} steps")
        fm = {kind: fmpy_time_per_step(dirs[kind, "SpEhsa"], "SpEhsa", args.steps, args.rounds)
              for kind in ("native", "Python")}
        for kind, us in fm.items():
            print(f"  {kind:7s} {'SpEhsa':15s} {us:9.3f} us   (C host: {res.get((kind, 'SpEhsa'), math.nan):.3f} us)")
        print(f"  Python / native, SpEhsa through FMPy: {fm['Python'] / fm['native']:.0f}x")
        irs = {}
        if args.callgrind:
            if shutil.which("valgrind") is None:
                print("--callgrind: valgrind not found")
                return 1
            print("callgrind, instructions per step (Ir; difference of 6000- and 1000-step runs)")
            irs = {m: callgrind_ir(exe, dirs["native", m], m) for m in ("BatteryCircuit", "SpEhsa", "Trivial")}
            for m, ir in irs.items():
                print(f"  native {m:15s} {ir:9.0f} Ir")
            for m in ("BatteryCircuit", "SpEhsa"):
                print(f"  {m} / Trivial: {irs[m] / irs['Trivial']:.2f}x")
        print("goals (SpEhsa, C host)")
        if ("Python", "SpEhsa") in res:
            r = res["Python", "SpEhsa"] / res["native", "SpEhsa"]
            print(f"  native at least 100x cheaper than the Python FMU: {r:.0f}x: {verdict(r >= 100.0)}")
        r = res["native", "SpEhsa"] / res["native", "Trivial"]
        print(f"  native at most 1.5x the native Trivial, wall time: {r:.2f}x: {verdict(r <= 1.5)}")
        if irs:
            r = irs["SpEhsa"] / irs["Trivial"]
            print(f"  native at most 1.5x the native Trivial, instructions: {r:.2f}x: {verdict(r <= 1.5)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
