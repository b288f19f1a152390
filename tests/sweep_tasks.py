"""Task functions for the sweep tests (tests/test_sweep.py), in a module of their own so
that a spawned worker imports them in a fraction of a second.

Each attempt of a task leaves a marker file ``<dir>/<id>.<attempt>`` holding the pid of
the process that ran it: the tests count executions and attempts there, and see that a
retry ran in another process."""

import math
import os
import signal
from pathlib import Path

import numpy as np


def _attempt(task):
    d = Path(task["dir"])
    n = len(list(d.glob(f"{task['id']}.*"))) + 1
    (d / f"{task['id']}.{n}").write_text(str(os.getpid()))
    return n


def _misbehave(task, attempt):
    """Die (SIGKILL of this very process) or raise on the attempts ``task["fail"]`` names:
    "kill-once", "raise-once" (first attempt only), "kill-always", "raise-always";
    "user-always" raises the harness's UserError (a mistake in what was asked)."""
    mode = task.get("fail", "")
    if mode.endswith("always") or (mode.endswith("once") and attempt == 1):
        if mode.startswith("kill"):
            os.kill(os.getpid(), signal.SIGKILL)
        if mode.startswith("user"):
            from harness.errors import UserError
            raise UserError(f"--x {task['x']} is not allowed")
        raise ValueError(f"refused input x = {task['x']}")


def tiny(task):
    """A number and a small array from ``task["x"]`` (microseconds of work)."""
    _misbehave(task, _attempt(task))
    x = task["x"]
    return {"id": task["id"], "y": math.sin(x) * math.exp(-x / 7.0), "series": np.linspace(0.0, x, 5)}


def unpicklable(task):
    """A result that cannot travel back from a worker (it holds a generator)."""
    _attempt(task)
    return {"id": task["id"], "gen": (k for k in range(3))}


def real_cell(task):
    """``table1.run_cell`` on the task's cell, misbehaving first as ``tiny`` does."""
    _misbehave(task, _attempt(task))
    from harness.scenarios import table1
    return table1.run_cell({k: task[k] for k in ("road_class", "speed", "seed", "duration")})


def slow(task):
    """``tiny`` after ``task["sleep"]`` seconds (so that a sweep can be cut off midway)."""
    import time
    time.sleep(task.get("sleep", 0.0))
    return tiny(task)


def interrupted_sweep(cache, tasks_json):
    """Run ``slow`` over the tasks in a sweep session writing to ``cache`` (2 workers); the
    test kills this process partway (``python -c`` entry, see tests/test_sweep.py)."""
    import json
    from harness import sweep
    with sweep.session(cache):
        sweep.run(slow, json.loads(tasks_json), jobs=2, progress=False)


def which_fmus(task):
    """The FMU variant and SpEhsa file a worker runs a task with (tests/test_native_harness.py)."""
    from harness import fmus
    return {"id": task["id"], "variant": fmus.variant(), "spehsa": str(fmus.path(fmus.SPEHSA))}
