"""Regenerate the SYNTHETIC bench records of this directory (see docs/bench.md).

    python data/bench/regenerate.py            # all of them
    python data/bench/regenerate.py NAME.csv   # only these

The records are made by the SpEhsa FMU (fmus/SpEhsa.fmu) with known parameters and
seeded noise, so the same FMU and sources give the same files.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from harness.synthetic import make_synthetic_records  # noqa: E402

if __name__ == "__main__":
    for p in make_synthetic_records(Path(__file__).resolve().parent, sys.argv[1:] or None):
        print(p)
