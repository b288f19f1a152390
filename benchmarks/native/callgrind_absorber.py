"""Instructions per absorber_step of the native SpEhsa physics, counted by callgrind.

    .venv/bin/python benchmarks/native/callgrind_absorber.py [--steps 2000 12000]

Builds benchmarks/native/absorber_steps.c with native/sp_ehsa and native/numerics
(gcc -O2 -ffp-contract=off), runs it under `valgrind --tool=callgrind
--toggle-collect=absorber_step` (instructions inside absorber_step and what it calls,
the driver's own sin() left out) for two step counts per load mode, and prints
(Ir(N2) - Ir(N1)) / (N2 - N1): the cost of one 1 ms step of the bench sine once the
update cache holds what the sine visits (the first fills cancel out). Not a timed test; needs gcc and valgrind.
"""

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SOURCES = [ROOT / "native" / "sp_ehsa" / f for f in ("absorber.c", "drivetrain.c", "generator.c", "friction.c",
                                                     "endstop.c")] + [ROOT / "native" / "numerics" / "linalg.c"]


def build(d):
    """the driver, with the default parameters written from params.TABLE"""
    sys.path.insert(0, str(ROOT))
    from fmu_src.sp_ehsa.params import TABLE
    init = ", ".join(repr(int(p.value)) if p.kind == "integer" else repr(float(p.value)) for p in TABLE)
    (Path(d) / "defaults.h").write_text(f"#define SPEHSA_DEFAULTS {{{init}}}\n")
    exe = Path(d) / "absorber_steps"
    subprocess.run(["gcc", "-std=c99", "-O2", "-ffp-contract=off", f"-I{d}", f"-I{ROOT / 'native' / 'sp_ehsa'}",
                    f"-I{ROOT / 'native' / 'numerics'}", "-o", str(exe),
                    str(ROOT / "benchmarks" / "native" / "absorber_steps.c")] + [str(s) for s in SOURCES] + ["-lm"],
                   check=True)
    return exe


def instructions(exe, n, mode, d):
    out = Path(d) / f"cg.{n}.{mode}"
    r = subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=absorber_step",
                        f"--callgrind-out-file={out}", str(exe), str(n), str(mode)],
                       capture_output=True, text=True, check=True)
    m = re.search(r"Collected : (\d+)", r.stderr)
    return int(m.group(1)), r.stdout.strip()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, nargs=2, default=(2000, 12000))
    args = ap.parse_args(argv)
    n1, n2 = args.steps
    with tempfile.TemporaryDirectory() as d:
        exe = build(d)
        for mode in (0, 1, 2):
            i1, _ = instructions(exe, n1, mode, d)
            i2, info = instructions(exe, n2, mode, d)
            print(f"load_mode {mode}: {(i2 - i1) / (n2 - n1):.0f} instructions per absorber_step"
                  f" (Ir {i1} at {n1} steps, {i2} at {n2}); {info}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
