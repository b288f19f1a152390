"""Sweeps: the standard error of the mean, the seed top-up of Table I, the progress bar,
and the same numbers from one process, a local process pool and a Dask cluster."""

import csv
import io
import json
import math
import os
import re
import subprocess
import sys
import statistics
import time
from pathlib import Path

import numpy as np
import pytest

from harness import sweep
from harness.errors import UserError
from harness.scenarios import table1

import sweep_tasks


def test_sem_is_the_sample_standard_deviation_over_root_n():
    assert sweep.sem([1.0, 2.0, 3.0, 4.0]) == pytest.approx(statistics.stdev([1, 2, 3, 4]) / 2.0, rel=1e-15)
    assert sweep.sem([5.0, 5.0, 5.0]) == 0.0
    assert math.isnan(sweep.sem([1.0])) and math.isnan(sweep.relative_sem([]))
    assert sweep.relative_sem([9.0, 11.0]) == pytest.approx(1.0 / 10.0, rel=1e-15)


def test_sem_predicts_the_scatter_of_means():
    """Over many repeated samples of 8, the SEM estimate agrees with the actual spread of
    the sample means (the property the seed count relies on)."""
    rng = np.random.default_rng(2)
    samples = rng.normal(10.0, 2.0, size=(4000, 8))
    means = samples.mean(axis=1)
    sems = np.array([sweep.sem(list(s)) for s in samples])
    assert np.sqrt(np.mean(sems ** 2)) == pytest.approx(np.std(means), rel=0.05)
    assert np.std(means) == pytest.approx(2.0 / math.sqrt(8), rel=0.05)


def _fake_cell(task):
    # deterministic per seed, alternating about 1: +-5 % in class A, +-0.5 % otherwise
    spread = 0.05 if task["road_class"] == 1 else 0.005
    x = 1.0 + spread * (-1) ** task["seed"]
    return {"P_mean": x, "P_rms": 2.0 * x, "seed": task["seed"]}


def test_cells_get_seeds_until_the_sem_target(monkeypatch):
    monkeypatch.setattr(table1, "run_cell", _fake_cell)
    grid = [("A", 20.0, None), ("B", 20.0, None)]
    runs = table1.sweep_cells(grid, duration=1.0, seeds=3, max_seeds=12, sem_target=2.0, step=1e-3,
                              jobs=1, progress=False)
    b, a = runs[("B", 20.0)], runs[("A", 20.0)]
    assert [r["seed"] for r in b] == [1, 2, 3], "SEM already under 2 %: no more seeds"
    assert 100 * sweep.relative_sem([r["P_mean"] for r in b]) < 2.0
    assert 3 < len(a) < 12 and [r["seed"] for r in a] == list(range(1, len(a) + 1)), "distinct seeds in order"
    assert 100 * sweep.relative_sem([r["P_mean"] for r in a]) < 2.0


def test_progress_bar_on_a_stream():
    buf = io.StringIO()
    bar = sweep.Progress(4, "runs", stream=buf)
    for _ in range(4):
        bar.update()
    bar.close()
    lines = buf.getvalue().splitlines()
    assert lines[0].startswith("[....") and "0/4 runs" in lines[0]
    assert "4/4 runs" in lines[-1] and "#" * 30 in lines[-1]


def test_bad_jobs_is_a_user_error():
    with pytest.raises(UserError, match="--jobs 0"):
        sweep.run(_fake_cell, [{"road_class": 1, "seed": 1}], jobs=0, progress=False)


TASKS = [{"road_class": c, "speed": v, "seed": s, "duration": 0.5}
         for c, v, s in ((2, 100.0, 1), (3, 80.0, 2), (2, 100.0, 3))]


@pytest.fixture(scope="module")
def clean_cells():
    """Three short real Table I cells from a local pool where nothing fails."""
    return sweep.run(table1.run_cell, TASKS, jobs=2, progress=False)


def test_dask_cluster_gives_the_same_numbers_as_local_processes(clean_cells, tmp_path):
    distributed = pytest.importorskip("distributed")
    local = clean_cells
    serial = sweep.run(table1.run_cell, TASKS[:1], jobs=1, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        remote = sweep.run(table1.run_cell, TASKS, scheduler=client, progress=False)
        # failures on the cluster: an exception is retried (retries=1), a dead worker's task
        # rescheduled, and what fails for good comes back by name, the others kept
        tiny = _tiny_tasks(tmp_path, {1: "raise-once", 2: "raise-always", 3: "kill-once"}, n=5)
        with sweep.session() as ses:
            flaky = sweep.run(sweep_tasks.tiny, tiny, scheduler=client, progress=False, label="tiny runs")
    assert remote == local
    assert serial[0] == local[0]
    assert len({r["P_mean"] for r in local}) == 3, "different cells and seeds differ"
    (tmp_path / "clean").mkdir()
    clean = sweep.run(sweep_tasks.tiny, _tiny_tasks(tmp_path / "clean", n=5), jobs=1, progress=False)
    assert all(_same(flaky[k], clean[k]) for k in (0, 1, 3, 4))
    assert [len(_attempts(tmp_path, t)) for t in tiny] == [1, 2, 2, 2, 1]
    bad = flaky[2]
    assert sweep.failed(bad) and "id=t2" in bad.line() and "ValueError: refused input x = 2.5" in bad.line()
    assert [f for _, f in ses.failures] == [bad]


# --- failures: a worker killed mid-sweep, a task that raises, what is kept ------------------
# (the task functions live in tests/sweep_tasks.py, which a spawned worker imports quickly)

def _tiny_tasks(d, fails=None, n=6):
    fails = fails or {}
    return [{"id": f"t{k}", "x": 0.5 + k, "dir": str(d), "fail": fails.get(k, "")} for k in range(n)]


def _attempts(d, task):
    return sorted(Path(d).glob(f"{task['id']}.*"))


def _same(a, b):
    """Two tiny results are bit-identical."""
    return a["id"] == b["id"] and a["y"] == b["y"] and np.array_equal(a["series"], b["series"])


@pytest.fixture
def clean(tmp_path):
    """The tiny tasks' results from a run where nothing fails, in this process."""
    d = tmp_path / "clean"
    d.mkdir()
    return sweep.run(sweep_tasks.tiny, _tiny_tasks(d), jobs=1, progress=False)


def test_a_killed_worker_is_replaced_and_only_its_task_runs_again(tmp_path, clean):
    tasks = _tiny_tasks(tmp_path, {2: "kill-once"})
    res = sweep.run(sweep_tasks.tiny, tasks, jobs=2, progress=False)
    assert all(_same(r, c) for r, c in zip(res, clean)), "the retried result equals a clean run's"
    assert [len(_attempts(tmp_path, t)) for t in tasks] == [1, 1, 2, 1, 1, 1], "only the killed task ran twice"
    pids = [p.read_text() for p in _attempts(tmp_path, tasks[2])]
    assert pids[0] != pids[1], "the retry ran in another (fresh) process"


def test_a_task_that_raises_is_retried_in_a_fresh_worker(tmp_path, clean):
    tasks = _tiny_tasks(tmp_path, {1: "raise-once"})
    res = sweep.run(sweep_tasks.tiny, tasks, jobs=2, progress=False)
    assert all(_same(r, c) for r, c in zip(res, clean))
    first, second = (p.read_text() for p in _attempts(tmp_path, tasks[1]))
    assert first != second and os.getpid() not in (int(first), int(second))


def test_a_task_that_always_fails_is_reported_by_name_and_the_others_kept(tmp_path, clean):
    tasks = _tiny_tasks(tmp_path, {1: "kill-always", 4: "raise-always"})
    with sweep.session() as ses:
        res = sweep.run(sweep_tasks.tiny, tasks, jobs=2, progress=False, label="tiny runs")
    for k in (0, 2, 3, 5):
        assert _same(res[k], clean[k])
    killed, raised = res[1], res[4]
    assert sweep.failed(killed) and sweep.failed(raised)
    assert killed.attempts == raised.attempts == 2 and len(_attempts(tmp_path, tasks[1])) == 2
    assert "id=t1" in killed.line() and "x=1.5" in killed.line() and "worker process died (SIGKILL)" in killed.line()
    assert "id=t4" in raised.line() and "ValueError: refused input x = 4.5" in raised.line()
    assert [f for _, f in ses.failures] == [killed, raised] or [f for _, f in ses.failures] == [raised, killed]
    assert {lab for lab, _ in ses.failures} == {"tiny runs"}


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_user_error_in_a_task_ends_the_sweep_without_retry(tmp_path, jobs):
    tasks = _tiny_tasks(tmp_path, {0: "user-always"}, n=2)
    with pytest.raises(UserError, match="--x 0.5 is not allowed"):
        sweep.run(sweep_tasks.tiny, tasks, jobs=jobs, progress=False)
    assert len(_attempts(tmp_path, tasks[0])) == 1, "the same for every run: not retried"


def test_a_result_that_cannot_be_sent_back_is_a_failure(tmp_path):
    res = sweep.run(sweep_tasks.unpicklable, _tiny_tasks(tmp_path, n=2), jobs=2, progress=False)
    assert all(sweep.failed(r) and "the result cannot be sent back: TypeError" in r.reason for r in res)


def test_in_process_an_exception_is_retried_once_then_reported(tmp_path, clean):
    tasks = _tiny_tasks(tmp_path, {0: "raise-once", 3: "raise-always"})
    res = sweep.run(sweep_tasks.tiny, tasks, jobs=1, progress=False)
    assert _same(res[0], clean[0]) and len(_attempts(tmp_path, tasks[0])) == 2
    assert sweep.failed(res[3]) and res[3].attempts == 2 and "refused input" in res[3].reason
    assert all(_same(res[k], clean[k]) for k in (1, 2, 4, 5))


def test_real_cell_killed_mid_sweep_gives_the_clean_numbers(tmp_path, clean_cells):
    tasks = [dict(t, id=f"c{k}", dir=str(tmp_path), fail="kill-once" if k == 1 else "")
             for k, t in enumerate(TASKS)]
    res = sweep.run(sweep_tasks.real_cell, tasks, jobs=2, progress=False)
    assert res == clean_cells, "bit-identical to the clean pool run, the killed cell included"
    assert [len(_attempts(tmp_path, t)) for t in tasks] == [1, 2, 1]


# --- resuming: finished runs on disk, keyed by the task and the FMUs -------------------------

def test_resume_skips_the_finished_runs_and_gives_the_same_numbers(tmp_path, clean):
    d = tmp_path / "m"
    d.mkdir()
    tasks, cache = _tiny_tasks(d), tmp_path / "cache"
    with sweep.session(cache) as ses:
        sweep.run(sweep_tasks.tiny, tasks[:4], jobs=2, progress=False)   # as if cut off after 4
    assert ses.executed == 4 and len(list(cache.glob("*.pkl"))) == 4
    with sweep.session(cache, resume=True) as ses:
        res = sweep.run(sweep_tasks.tiny, tasks, jobs=2, progress=False)
    assert (ses.executed, ses.reused) == (2, 4)
    assert [len(_attempts(d, t)) for t in tasks] == [1] * 6, "no finished run ran again"
    assert all(_same(r, c) for r, c in zip(res, clean))
    with sweep.session(cache) as ses:                                      # without --resume: all again
        sweep.run(sweep_tasks.tiny, tasks, jobs=1, progress=False)
    assert ses.executed == 6 and len(list(cache.glob("*.pkl"))) == 6


def test_a_sweep_killed_midway_resumes_where_it_stopped(tmp_path, clean):
    """The sweep's own process is SIGKILLed while its workers run: the runs finished until
    then are on disk (whole files), the rest run on --resume, and the numbers are the
    clean run's."""
    d, cache = tmp_path / "m", tmp_path / "cache"
    d.mkdir()
    tasks = [dict(t, sleep=0.4) for t in _tiny_tasks(d)]
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import sweep_tasks; "
            "sweep_tasks.interrupted_sweep(sys.argv[2], sys.argv[3])")
    proc = subprocess.Popen([sys.executable, "-c", code, str(Path(__file__).parent), str(cache), json.dumps(tasks)],
                            cwd=Path(__file__).resolve().parent.parent)
    deadline = time.monotonic() + 120.0
    while len(list(cache.glob("*.pkl"))) < 2 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.kill()
    proc.wait()
    stored = len(list(cache.glob("*.pkl")))
    assert 2 <= stored < len(tasks), "killed midway"
    with sweep.session(cache, resume=True) as ses:
        res = sweep.run(sweep_tasks.slow, tasks, jobs=2, progress=False)
    assert ses.reused == stored and ses.executed == len(tasks) - stored
    assert all(_same(r, c) for r, c in zip(res, clean))


def test_a_changed_fmu_or_task_is_run_again(tmp_path):
    d, cache, fmu = tmp_path / "m", tmp_path / "cache", tmp_path / "Fake.fmu"
    d.mkdir()
    fmu.write_bytes(b"build 1")
    tasks = _tiny_tasks(d, n=3)

    def executed(tasks):
        with sweep.session(cache, resume=True, depends=[fmu]) as ses:
            sweep.run(sweep_tasks.tiny, tasks, jobs=1, progress=False)
        return ses.executed

    assert executed(tasks) == 3 and executed(tasks) == 0
    tasks[1]["x"] = math.nextafter(tasks[1]["x"], 10.0)                   # one ulp
    assert executed(tasks) == 1
    fmu.write_bytes(b"build 2")                                           # a rebuilt FMU
    assert executed(tasks) == 3 and executed(tasks) == 0


def test_the_key_covers_the_fmus_and_tells_values_apart():
    names = {p.name for p in sweep.default_depends()}
    assert {"SpEhsa.fmu", "RoadProfile.fmu", "Motorcycle4Dof.fmu", "BatteryCircuit.fmu",
            "MotorcycleEhsa.ssp", "table1.py", "sweep.py"} <= names
    store = sweep.Store("unused", depends=[])
    k = lambda t: store.key(sweep_tasks.tiny, t)   # noqa: E731
    assert k({"a": 1, "b": 2.0}) == k({"b": 2.0, "a": 1}), "key order does not matter"
    assert len({k({"a": 1}), k({"a": 1.0}), k({"a": True}), k({"a": "1"}), k({"a": np.float64(1.0)})}) == 4
    assert k({"a": 0.1}) != k({"a": math.nextafter(0.1, 1.0)})
    assert store.key(sweep_tasks.tiny, {"a": 1}) != store.key(sweep_tasks.slow, {"a": 1})
    with pytest.raises(TypeError, match="cannot key"):
        k({"a": object()})


# --- what the user sees: table1 through the command line ------------------------------------

def _fake_row(task):
    """_fake_cell with every field table1 writes."""
    return dict(_fake_cell(task), road_class=task["road_class"], speed=task["speed"], duration=1.0,
                step=task["step"], scheme="jacobi", P_mech=3.0, x_max=0.03, x_min=0.01, stop_hits=0, airborne=0.0)


def _cli_fake_cell(task):
    """_fake_row, refusing the cell B 100 km/h seed 2 and every seed of E 100 km/h."""
    if (task["road_class"], task["speed"]) == (5, 100.0) or \
            (task["road_class"], task["speed"], task["seed"]) == (2, 100.0, 2):
        raise RuntimeError(f"FMU refused seed {task['seed']}")
    return _fake_row(task)


def test_table1_reports_failed_runs_by_name_keeps_the_rest_and_exits_1(tmp_path, monkeypatch, capsys):
    from harness import cli
    monkeypatch.setattr(table1, "run_cell", _cli_fake_cell)
    monkeypatch.setattr(table1, "_plot", lambda out, stats: out / "table1.png")
    code = cli.main(["table1", "--jobs", "1", "--out", str(tmp_path), "--duration", "1", "--seeds", "3",
                     "--max-seeds", "3"])
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("harness:")]
    assert code == 1
    assert len(err) == 4 and all(line.startswith("harness: error: table1: run road_class=") for line in err)
    assert any("road_class=2 speed=100 seed=2" in line and "RuntimeError: FMU refused seed 2" in line
               for line in err)
    rows = list(csv.DictReader(open(tmp_path / "table1_runs.csv")))
    assert len(rows) == 25 * 3 - 4, "every other run is written"
    md = (tmp_path / "table1.md").read_text()
    assert "| E 100 km/h: mean power | - | FAILED | W | - | - | FAILED |" in md
    assert "B 100 km/h: mean power" in md and "1 of 3 runs FAILED (seed 2: RuntimeError: FMU refused seed 2)" in md
    assert "4 run(s) failed" in md


def _outside_fake_cell(task):
    """_fake_row, with E 100 km/h (a dash in the paper) leaving the model's envelope on
    seed 2 and B 100 km/h (a paper cell) on seed 1."""
    key = (task["road_class"], task["speed"], task["seed"])
    if key in ((5, 100.0, 2), (2, 100.0, 1)):
        assert task["outside_ok"], "table1 asks for envelope departures as results"
        return {"road_class": key[0], "speed": key[1], "seed": key[2], "duration": 1.0, "step": task["step"],
                "scheme": "jacobi", "t_outside": 39.8, "outside_variable": "pitch",
                "outside": "Motorcycle4Dof.fmu: pitch = -1.0004 rad left its envelope [-1, 1] rad (a loop)"}
    return _fake_row(task)


def test_table1_reports_cells_outside_the_model_without_a_number_and_exits_0(tmp_path, monkeypatch, capsys):
    """A run that leaves an FMU's envelope is the model's answer, not a failure: its cell
    has no number ("outside the model"), verdict "-" under a paper dash and OUT under a
    paper number, its other seeds are not averaged, and the command succeeds."""
    from harness import cli
    monkeypatch.setattr(table1, "run_cell", _outside_fake_cell)
    monkeypatch.setattr(table1, "_plot", lambda out, stats: out / "table1.png")
    code = cli.main(["table1", "--jobs", "1", "--out", str(tmp_path), "--duration", "1", "--seeds", "3",
                     "--max-seeds", "3"])
    assert code == 0
    assert not [line for line in capsys.readouterr().err.splitlines() if line.startswith("harness:")]
    md = (tmp_path / "table1.md").read_text()
    assert "| E 100 km/h: mean power | - | outside the model | W | - | - | - |" in md
    assert "| B 100 km/h: mean power | 78.58 | outside the model | W | - | - | OUT |" in md
    assert "1 of 3 seeds left the model's envelope (seed 2 at t = 39.80 s: Motorcycle4Dof.fmu: pitch" in md
    cells = {(r["class"], r["speed_kmh"]): r for r in csv.DictReader(open(tmp_path / "table1_cells.csv"))}
    assert cells[("E", "100.0")]["outside_runs"] == "1" and cells[("E", "100.0")]["n"] == "0"
    assert cells[("A", "20.0")]["outside_runs"] == "0" and cells[("A", "20.0")]["n"] == "3"
    rows = list(csv.DictReader(open(tmp_path / "table1_runs.csv")))
    assert len(rows) == 25 * 3 - 2, "runs outside the model are not among the measured runs"


def test_table1_interrupted_then_resumed_is_bit_identical(tmp_path, monkeypatch):
    from harness import cli
    monkeypatch.setattr(table1, "_plot", lambda out, stats: out / "table1.png")
    calls = []

    def cell(task):
        calls.append(task)
        if cut_after is not None and len(calls) > cut_after:
            raise KeyboardInterrupt
        return _fake_row(task)

    monkeypatch.setattr(table1, "run_cell", cell)
    argv = ["table1", "--jobs", "1", "--duration", "1", "--seeds", "3", "--max-seeds", "12"]
    cut_after = None
    assert cli.main(argv + ["--out", str(tmp_path / "whole")]) == 0
    n_whole = len(calls)
    assert n_whole > 80, "the SEM top-up adds seeds (a second batch)"
    calls.clear()
    cut_after = n_whole - 5                                                # Ctrl-C inside the top-up
    assert cli.main(argv + ["--out", str(tmp_path / "cut")]) == 130
    calls.clear()
    cut_after = None
    assert cli.main(argv + ["--out", str(tmp_path / "cut"), "--resume"]) == 0
    assert len(calls) == 5, "only the runs not on disk ran"
    for name in ("table1_runs.csv", "table1_cells.csv", "table1_summary.csv"):
        assert (tmp_path / "cut" / name).read_bytes() == (tmp_path / "whole" / name).read_bytes(), name
    strip = lambda p: re.sub(r"\(\d+\.\d s\)", "", p.read_text())     # noqa: E731  (the wall time)
    assert strip(tmp_path / "cut" / "table1.md") == strip(tmp_path / "whole" / "table1.md")


@pytest.mark.parametrize("scenario", ["table1", "table2", "fig9", "fig14", "fig15", "fig16", "fig17"])
def test_every_sweep_scenario_survives_its_runs_failing(scenario, tmp_path, monkeypatch, capsys):
    """Every run of the scenario fails (the sweep is replaced by one that reports each task
    as a dead worker): the scenario still writes its section, marks FAILED rows, and the
    command names every run and exits 1."""
    from harness import cli
    seen = []

    def all_fail(fn, tasks, jobs=None, scheduler=None, progress=True, label="runs", name=None):
        out = [sweep.Failure(t, "worker process died (SIGSEGV)", 2, name=(name or sweep.describe)(t))
               for t in tasks]
        sweep._SESSION.failures += [(label, f) for f in out]
        seen.extend(out)
        return out

    monkeypatch.setattr(sweep, "run", all_fail)
    monkeypatch.setattr(table1, "_plot", lambda out, stats: out / "table1.png")
    code = cli.main([scenario, "--quick", "--jobs", "1", "--out", str(tmp_path)])
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("harness: error:")]
    assert code == 1 and seen
    assert len(err) == len(seen) and all(f"{scenario}: run " in line and "SIGSEGV" in line for line in err)
    md = (tmp_path / f"{scenario}.md").read_text()
    assert "| FAILED |" in md and f"{len(seen)} run(s) failed" in md
