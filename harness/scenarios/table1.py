"""Table I: harvested power by ISO 8608 road class (A-E) and speed (20-100 km/h).

Each cell runs the coupled system of ``systems/MotorcycleEhsa.ssp`` (road, motorcycle,
SP-EHSA; see docs/system.md) on independent random roads (one road seed per run) and
reports, over a measurement window that starts once both wheels are on the full road
and the fade-in has settled:

- mean electrical power  P_mean = (E_elec(t1) - E_elec(t0)) / (t1 - t0), the energy
  delivered to the load resistors per unit time (what charges anything);
- RMS electrical power   P_rms = sqrt(mean over steps of P_elec^2), P_elec the power
  into the load averaged over each communication step. The paper calls its values
  "RMS power" without defining it; for a Gaussian stroke velocity P_rms is about
  sqrt(3) P_mean;
- the standard error of the mean over seeds of P_mean (relative, %), the largest
  compression and extension of the stroke (mm of the 40 mm), end-stop hits per minute
  and the time share the rear tyre is off the road.

The cell value is the mean over seeds; a cell gets more seeds (up to ``--max-seeds``)
until the relative SEM of both P_mean and P_rms is below ``--sem`` (2 %). Nothing is fitted to Table
I: the FMUs run with their documented parameters.

A run whose state leaves an FMU's physical envelope (on the roughest roads at speed
the motorcycle pitches past the 1 rad its linear pitch-plane geometry is written for)
is the model saying "beyond what I can ride": its cell is reported as "outside the
model", with the seed, the time and the FMU's message, and no number (the seeds that
stayed inside would bias the mean). Where the paper has a number, such a cell's verdict
is OUT; where it has a dash, the verdict is "-". A run that fails for any other reason
is FAILED (and the command exits 1).
"""

import math

import numpy as np

from harness import options, plots, sweep, system
from harness.errors import UserError
from harness.experiments.road import (CLASSES, PAPER, SETTLE, SPEEDS, cells, outside, run_cell,  # noqa: F401
                                      window_start)
from harness.report import FAILED, OUTSIDE, Section
from harness.tables import write_csv

NAME = "table1"
TITLE = "Table I: harvested power by road class and speed (ISO 8608 A-E, 20-100 km/h)"

DURATION = 60.0     # s of measurement per seed (full run)
SEEDS = 4           # seeds per cell to start with (full run)
MAX_SEEDS = 12
SEM_TARGET = 2.0    # %
QUICK = {"duration": 6.0, "seeds": 2, "max_seeds": 2}   # no SEM target: a fast check


def add_arguments(parser):
    parser.add_argument("--duration", type=options.real(0.0, 3600.0, lo_open=True), default=None,
                        help=f"measurement time per seed [s] (default {DURATION:g}; quick {QUICK['duration']:g})")
    parser.add_argument("--seeds", type=options.COUNT, default=None,
                        help=f"seeds per cell to start with (default {SEEDS}; quick {QUICK['seeds']})")
    parser.add_argument("--max-seeds", type=options.COUNT, default=None,
                        help=f"most seeds per cell while the SEM is above --sem (default {MAX_SEEDS})")
    parser.add_argument("--sem", type=options.real(0.01, 100.0), default=SEM_TARGET,
                        help="target relative standard error of the mean power [%%] (default 2)")
    parser.add_argument("--step", type=options.FINITE, default=system.STEP, help="communication step [s] (default 1e-3)")
    parser.add_argument("--scheduler", default=None,
                        help="Dask scheduler address (tcp://host:8786): run the cells on that cluster")


def _settings(args):
    q = bool(getattr(args, "quick", False))
    duration = args.duration if args.duration is not None else (QUICK["duration"] if q else DURATION)
    seeds = args.seeds if args.seeds is not None else (QUICK["seeds"] if q else SEEDS)
    max_seeds = args.max_seeds if args.max_seeds is not None else (QUICK["max_seeds"] if q else MAX_SEEDS)
    if not duration > 0.0:
        raise UserError(f"--duration {duration!r} must be > 0")
    if seeds < 1 or max_seeds < seeds:
        raise UserError(f"--seeds {seeds} must be >= 1 and <= --max-seeds {max_seeds}")
    if not (0.0 < args.step <= 2e-3):
        raise UserError(f"--step {args.step!r} must be in (0, 0.002] s")
    return duration, seeds, max_seeds


def sweep_cells(grid, duration, seeds, max_seeds, sem_target, step, jobs=None, scheduler=None,
                progress=True):
    """Run every (class, speed) of ``grid`` with ``seeds`` seeds, then add seeds to the
    cells whose relative SEM of P_mean or P_rms is above ``sem_target`` % (at most
    ``max_seeds``). A cell with a failed run (``sweep.Failure`` in its list) or a run
    that left the model's envelope (``road.outside``) gets no more seeds: it is
    reported as it stands, the failure or the envelope marked.
    Returns {(class, speed): [result or Failure per seed]}."""
    runs = {(c, v): [] for c, v, *_ in grid}
    next_seed = {k: 1 for k in runs}
    want = {k: seeds for k in runs}
    while True:
        tasks = []
        for k in runs:
            while next_seed[k] <= want[k]:
                tasks.append({"road_class": CLASSES.index(k[0]) + 1, "speed": k[1], "seed": next_seed[k],
                              "duration": duration, "step": step, "outside_ok": True})
                next_seed[k] += 1
        if not tasks:
            return runs
        for t, r in zip(tasks, sweep.run(run_cell, tasks, jobs=jobs, scheduler=scheduler,
                                         progress=progress, label="Table I runs")):
            runs[(CLASSES[t["road_class"] - 1], t["speed"])].append(r)
        for k, rs in runs.items():
            if any(sweep.failed(r) or outside(r) for r in rs):
                continue
            rel = 100.0 * max(sweep.relative_sem([r["P_mean"] for r in rs]),
                              sweep.relative_sem([r["P_rms"] for r in rs]))
            if len(rs) < max_seeds and not rel < sem_target:
                # seeds expected to reach the target, at least one more, at most max_seeds
                need = math.ceil(len(rs) * (rel / sem_target) ** 2) if math.isfinite(rel) else len(rs) + 1
                want[k] = min(max_seeds, max(len(rs) + 1, need))


def summarise(rs):
    """Cell statistics over its seeds (the failed ones left out; all NaN, n = 0, when
    every run failed or any run left the model's envelope)."""
    if any(outside(r) for r in rs):
        rs = []
    rs = [r for r in rs if not sweep.failed(r)]
    if not rs:
        return {"n": 0, **{k: math.nan for k in ("P_mean", "sem_pct", "P_rms", "sem_rms_pct", "P_mech", "x_max",
                                                  "x_min", "hits_per_min", "airborne", "duration")}}
    pm = [r["P_mean"] for r in rs]
    return {
        "n": len(rs),
        "P_mean": float(np.mean(pm)),
        "sem_pct": 100.0 * sweep.relative_sem(pm),
        "P_rms": float(np.mean([r["P_rms"] for r in rs])),
        "sem_rms_pct": 100.0 * sweep.relative_sem([r["P_rms"] for r in rs]),
        "P_mech": float(np.mean([r["P_mech"] for r in rs])),
        "x_max": max(r["x_max"] for r in rs),
        "x_min": min(r["x_min"] for r in rs),
        "hits_per_min": 60.0 * sum(r["stop_hits"] for r in rs) / sum(r["duration"] for r in rs),
        "airborne": float(np.mean([r["airborne"] for r in rs])),
        "duration": rs[0]["duration"],
    }


def run(args, out):
    duration, seeds, max_seeds = _settings(args)
    grid = cells()
    runs = sweep_cells(grid, duration, seeds, max_seeds, args.sem, args.step,
                       jobs=getattr(args, "jobs", None), scheduler=getattr(args, "scheduler", None))
    stats = {k: summarise(v) for k, v in runs.items()}
    q = " --quick" if getattr(args, "quick", False) else ""
    sec = Section(NAME, TITLE, f"python -m harness table1{q}",
                  f"systems/MotorcycleEhsa.ssp (road class A-E, seeds 1..n), step {args.step * 1e3:g} ms, "
                  f"{duration:g} s measured per seed after a {system.RAMP:g} m fade-in + {SETTLE:g} s, "
                  f"{seeds}..{max_seeds} seeds per cell (SEM target {args.sem:g} %), scheme {system.SCHEME}")
    for c, v, paper in grid:
        s = stats[(c, v)]
        tag = "" if paper is not None else "not in the paper (dash); "
        lost = [r for r in runs[(c, v)] if sweep.failed(r)]
        if lost:
            tag += (f"{len(lost)} of {len(runs[(c, v)])} runs FAILED (" + "; ".join(
                f"seed {f.task['seed']}: {f.reason}" for f in lost) + "), left out; ")
        left = [r for r in runs[(c, v)] if outside(r)]
        if left:
            tag += (f"{len(left)} of {len(runs[(c, v)])} seeds left the model's envelope (" + "; ".join(
                f"seed {r['seed']} at t = {r['t_outside']:.2f} s: {r['outside']}" for r in left)
                + "): outside what the model can ride, no number; ")
        if not s["n"]:
            for what in ("RMS power", "mean power"):
                sec.add(f"{c} {v:g} km/h: {what}", paper, OUTSIDE if left else FAILED, "W", note=tag.rstrip("; "))
            continue
        sec.add(f"{c} {v:g} km/h: RMS power", paper, s["P_rms"], "W",
                note=f"{tag}sqrt(mean P_elec^2); SEM {s['sem_rms_pct']:.1f} %")
        sec.add(f"{c} {v:g} km/h: mean power", paper, s["P_mean"], "W",
                note=f"{tag}E_elec/t; SEM {s['sem_pct']:.1f} % over {s['n']} seeds x {s['duration']:g} s; "
                     f"stroke {s['x_min'] * 1e3:.1f}..{s['x_max'] * 1e3:.1f} mm, "
                     f"{s['hits_per_min']:.3g} stop hits/min, rear tyre off {100 * s['airborne']:.2g} %")
    _notes(sec, stats, duration)
    _write(out, runs, stats)
    sec.figures.append(_plot(out, stats))
    return sec


def _ratio_text(row):
    return ", ".join("-" if not math.isfinite(b / a) else f"{b / a:.2f}" for a, b in zip(row, row[1:]))


def _notes(sec, stats, duration):
    worst = max((s["sem_pct"] for s in stats.values() if s["n"]), default=math.nan)
    worst_rms = max((s["sem_rms_pct"] for s in stats.values() if s["n"]), default=math.nan)
    sec.note(f"Largest relative SEM over the grid: {worst:.2f} % (mean power), {worst_rms:.2f} % (RMS power) "
             f"(each cell: seeds x {duration:g} s; a cell gets seeds until its SEM is below the target "
             "or the seed limit).")
    # linear-system scaling: power ~ Gd(n0) V, x4 per class, x(V2/V1) per speed
    lines = []
    for c in CLASSES:
        ours = [stats[(c, v)]["P_mean"] for v in SPEEDS]
        lines.append(f"{c}: ours {_ratio_text(ours)}")
    sec.note("Speed ratios between neighbouring columns (a linear system on an ISO road with w = 2 gives "
             "P proportional to V: 2.00, 1.50, 1.33, 1.25): " + "; ".join(lines)
             + "; paper A: " + _ratio_text(PAPER["A"]) + ", paper B: " + _ratio_text(PAPER["B"]) + ".")
    cls_lines = []
    for j, v in enumerate(SPEEDS):
        ours = [stats[(c, v)]["P_mean"] for c in CLASSES]
        pap = [PAPER[c][j] for c in CLASSES if PAPER[c][j] is not None]
        cls_lines.append(f"{v:g} km/h ours {_ratio_text(ours)} / paper {_ratio_text(pap) or '-'}")
    sec.note("Class ratios B/A, C/B, D/C, E/D (a linear system: 4.00 each): " + "; ".join(cls_lines) + ".")


def _write(out, runs, stats):
    keys = ["road_class", "speed", "seed", "duration", "step", "scheme", "P_mean", "P_rms", "P_mech",
            "x_max", "x_min", "stop_hits", "airborne"]
    write_csv(out / "table1_runs.csv", keys,
              ([r[k] for k in keys] for rs in runs.values() for r in rs if not (sweep.failed(r) or outside(r))))
    keys = ["n", "P_mean", "sem_pct", "P_rms", "sem_rms_pct", "P_mech", "x_max", "x_min", "hits_per_min", "airborne"]
    write_csv(out / "table1_cells.csv", ["class", "speed_kmh", "paper_W"] + keys + ["outside_runs"],
              ([c, v, paper] + [stats[(c, v)][k] for k in keys] + [sum(map(outside, runs[(c, v)]))]
               for c, v, paper in cells() if (c, v) in stats))


def _plot(out, stats):
    fig, ax = plots.figure(1, 1, size=(7.0, 4.5))
    a = ax[0][0]
    for j, c in enumerate(CLASSES):
        col = f"C{j}"
        a.semilogy(SPEEDS, [stats[(c, v)]["P_mean"] for v in SPEEDS], "o-", color=col, label=f"{c} mean")
        a.semilogy(SPEEDS, [stats[(c, v)]["P_rms"] for v in SPEEDS], "s--", color=col, mfc="none",
                   label=f"{c} RMS")
        pv = [(v, p) for v, p in zip(SPEEDS, PAPER[c]) if p is not None]
        a.semilogy([v for v, _ in pv], [p for _, p in pv], "x", color=col, ms=9, mew=2, label=f"{c} paper")
    a.set_xlabel("speed [km/h]")
    a.set_ylabel("electrical power [W]")
    a.legend(ncol=3, fontsize=7)
    a.grid(True, which="both", alpha=0.3)
    return plots.save(fig, out / "table1.png")
