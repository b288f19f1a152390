"""Experiments: the runs and analyses the scenarios tabulate and plot.

Each module is one procedure, importable by scenarios, tests and users alike:
``replay`` (a bench record driving the FMU), ``identification`` (the Fig. 10 friction
fit), ``road`` (one Table I random-road run), ``bump`` (one Table II speed-bump
crossing), ``battery`` (Fig. 19's analysis of the SpEhsa-battery pair). The scenarios
in ``harness.scenarios`` import these and never each other.
"""
