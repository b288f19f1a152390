"""Command-line value types: argparse ``type=`` callables that refuse what no scenario
can use (not a number, nan, inf, out of range) before anything runs.

argparse turns their ``ArgumentTypeError`` into ``argument --name: <message>``, printed
as one line by the CLI's parser (``harness.cli``).
"""

import argparse
import math


def real(lo=None, hi=None, lo_open=False, hi_open=False):
    """A finite float in [lo, hi] (open ends where asked; None: unbounded)."""
    lo_s = "(" if lo_open or lo is None else "["
    hi_s = ")" if hi_open or hi is None else "]"
    span = f"{lo_s}{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}{hi_s}"

    def parse(text):
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(x):
            raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
        if lo is not None and (x < lo or (lo_open and x == lo)) or \
                hi is not None and (x > hi or (hi_open and x == hi)):
            raise argparse.ArgumentTypeError(f"{text} is outside {span}")
        return x

    parse.__name__ = "real"
    return parse


def integer(lo=None, hi=None):
    """An integer in [lo, hi] (None: unbounded)."""
    def parse(text):
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if (lo is not None and n < lo) or (hi is not None and n > hi):
            raise argparse.ArgumentTypeError(
                f"{text} is outside {'(-inf' if lo is None else f'[{lo}'}, {'inf)' if hi is None else f'{hi}]'}")
        return n

    parse.__name__ = "integer"
    return parse


FINITE = real()
POSITIVE = real(0.0, lo_open=True)
NON_NEGATIVE = real(0.0)
COUNT = integer(1)
SEED = integer(0, 2 ** 31 - 1)
