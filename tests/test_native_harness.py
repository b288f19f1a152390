"""The harness on the native FMUs (``--native``, ``harness.fmus`` variant "native"):
the switch, the run key, libcosim on the native SSP, and the scenarios against the
Python FMUs.

Tolerance: 1e-9 relative on every compared number. The native SpEhsa and
BatteryCircuit mirror the Python physics operation for operation
(tests/test_native_fmu.py finds them bit-identical), so the only admissible difference
is round-off from a libm call (exp, log, sqrt) rounding differently in C and in CPython;
measured here: 0 (bit-identical) in every case below. Runs are short (a Table I cell of
1 s, one Fig. 9 test of one period, Fig. 19's three battery states over two periods and a
1 s cut-off run, Fig. 5 --quick through the command line) to keep the file under two
minutes; the full comparison is ``reproduce --native`` against ``reproduce``.
"""

import csv
import math

import numpy as np
import pytest

from harness import cli, fmus, scenarios, sweep, system
from harness.experiments import battery, road
from harness.scenarios import fig9

import sweep_tasks

TOL = 1e-9


def rel_diff(a, b, where="result"):
    """Largest relative difference between two results of the same shape (dicts, tuples,
    arrays, numbers; strings must be equal); asserts the shapes match."""
    if isinstance(a, dict):
        assert set(a) == set(b), (where, set(a) ^ set(b))
        return max([rel_diff(a[k], b[k], f"{where}[{k!r}]") for k in a] or [0.0])
    if isinstance(a, (list, tuple)) and not all(isinstance(x, (int, float)) for x in a):
        assert len(a) == len(b), where
        return max([rel_diff(x, y, f"{where}[{i}]") for i, (x, y) in enumerate(zip(a, b))] or [0.0])
    if isinstance(a, str) or a is None:
        assert a == b, (where, a, b)
        return 0.0
    x = np.asarray(a, dtype=float)
    y = np.asarray(b, dtype=float)
    assert x.shape == y.shape, (where, x.shape, y.shape)
    assert np.array_equal(np.isnan(x), np.isnan(y)), f"{where}: NaN in one variant only"
    ok = ~np.isnan(x)
    x, y = x[ok], y[ok]
    if x.size == 0:
        return 0.0
    scale = np.maximum(np.maximum(np.abs(x), np.abs(y)), 1e-300)
    return float(np.max(np.where(x == y, 0.0, np.abs(x - y) / scale)))


def both(fn, *args):
    """``fn(*args)`` on the Python FMUs and on the native ones."""
    out = {}
    for v in fmus.VARIANTS:
        with fmus.using(v):
            out[v] = fn(*args)
    return out["python"], out["native"]


# --- the switch ---------------------------------------------------------------------------

def test_the_variant_switches_spehsa_and_battery_only():
    assert fmus.variant() == "python"
    python = {m: fmus.path(m) for m in fmus.MODELS}
    with fmus.using("native"):
        native = {m: fmus.path(m) for m in fmus.MODELS}
        assert system.default_ssp() == system.SSP_NATIVE
    assert fmus.variant() == "python" and system.default_ssp() == system.SSP
    for m in fmus.MODELS:
        if m in fmus.NATIVE_MODELS:
            assert native[m] == fmus.FMUS / "native" / "fmi2" / f"{m}.fmu" and native[m].is_file()
            assert fmus.native_path(m, 3).is_file()
        else:
            assert native[m] == python[m]
    # the native SSP holds the native SpEhsa and the Python road and motorcycle
    import zipfile
    with zipfile.ZipFile(system.SSP_NATIVE) as zf:
        assert zf.read("resources/SpEhsa.fmu") == fmus.native_path("SpEhsa").read_bytes()
        for m in ("Motorcycle4Dof", "RoadProfile"):
            assert zf.read(f"resources/{m}.fmu") == (fmus.FMUS / f"{m}.fmu").read_bytes()
    with pytest.raises(ValueError, match="unknown FMU variant 'c'"):
        fmus.set_variant("c")
    with pytest.raises(KeyError, match="no native FMU"):
        fmus.native_path("RoadProfile")


def test_native_is_an_option_of_every_scenario_and_of_reproduce():
    parser = cli.make_parser()
    for name in scenarios.ORDER + ["reproduce"]:
        assert parser.parse_args([name, "--native"]).native is True
        assert parser.parse_args([name]).native is False


# --- the run key --------------------------------------------------------------------------

def test_the_run_key_holds_the_variant_and_the_native_fmus():
    names = {p.relative_to(fmus.FMUS.parent).as_posix() for p in sweep.default_depends()}
    assert {"fmus/native/fmi2/SpEhsa.fmu", "fmus/native/fmi2/BatteryCircuit.fmu",
            "systems/MotorcycleEhsaNative.ssp", "fmus/SpEhsa.fmu"} <= names
    store = sweep.Store("unused", depends=[])
    task = {"id": 0}
    k_py = store.key(sweep_tasks.which_fmus, task)
    with fmus.using("native"):
        k_nat = store.key(sweep_tasks.which_fmus, task)
    assert k_py != k_nat


@pytest.mark.parametrize("jobs", [1, 2])
def test_workers_run_in_the_variant_and_a_cached_run_is_not_taken_for_the_other(tmp_path, jobs):
    tasks = [{"id": i} for i in range(2)]

    def go(variant):
        with fmus.using(variant), sweep.session(tmp_path / "cache", resume=True) as ses:
            res = sweep.run(sweep_tasks.which_fmus, tasks, jobs=jobs, progress=False)
        return res, ses.executed

    py, n = go("python")
    assert n == 2 and all(r["variant"] == "python" and r["spehsa"].endswith("fmus/SpEhsa.fmu") for r in py)
    nat, n = go("native")
    assert n == 2, "a run on the Python FMUs was reused for the native ones"
    assert all(r["variant"] == "native" and r["spehsa"].endswith("fmus/native/fmi2/SpEhsa.fmu") for r in nat)
    assert go("python") == (py, 0) and go("native") == (nat, 0)


# --- libcosim on the native SSP -----------------------------------------------------------

def _libcosim_absorber(ssp, n_steps, every=20, names=("F", "E_elec", "E_mech", "P_elec", "x", "v")):
    """libcosim (its own SSP loader, Jacobi, 1 ms) on ``ssp``: the absorber's outputs after
    every ``every`` steps, shape (n_steps // every, len(names))."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(ssp), step_size=1_000_000)
    obs = CosimObserver.create_last_value()
    assert ex.add_observer(obs)
    idx = {i.name.decode(): i.index for i in ex.slave_infos()}["absorber"]
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    refs = [vr[n] for n in names]
    rows = []
    for _ in range(n_steps // every):
        assert ex.step(every), "libcosim step failed"
        rows.append(obs.last_real_values(idx, refs))
    return np.array(rows)


def test_libcosim_runs_the_native_spehsa_in_the_ssp_with_the_same_results():
    """1.2 s of the headline road (class B, 60 km/h) in libcosim, both SSPs: every absorber
    output every 20 ms within 1e-9 relative, and the run is not trivial (the
    absorber harvests and the stroke moves)."""
    n = 1200
    py = _libcosim_absorber(system.SSP, n)
    nat = _libcosim_absorber(system.SSP_NATIVE, n)
    assert rel_diff(py, nat) <= TOL
    assert nat[-1, 1] > 0.1 and np.ptp(nat[:, 4]) > 1e-3     # E_elec > 0.1 J, x moves > 1 mm


# --- the scenarios: native against Python ---------------------------------------------------

def test_table1_cell_native_equals_python():
    task = {"road_class": 3, "speed": 60.0, "seed": 1, "duration": 1.0, "step": system.STEP}
    py, nat = both(road.run_cell, task)
    assert rel_diff(py, nat) <= TOL
    assert py["P_mean"] > 1.0


def test_fig9_test_native_equals_python():
    """One bench test of the Fig. 9 matrix (10 mm, 2 Hz, 2 ohm, one period, with curves)."""
    task = ("matrix", 0.01, 2.0, 2.0, fig9.bench.bench_params(), 1, True)
    py, nat = both(fig9.run_case, task)
    assert rel_diff(py, nat) <= TOL
    assert py["P_elec"] > 0.0 if "P_elec" in py else True


def test_fig19_native_equals_python():
    """The three battery states over two periods and a 1 s cut-off run (SpEhsa and
    BatteryCircuit both native)."""
    def runs():
        return battery.run_states(battery.H, 2), battery.run_cutoff(battery.H, 1.0)
    py, nat = both(runs)
    assert rel_diff(py, nat) <= TOL


def test_fig5_quick_through_the_command_line_native_equals_python(tmp_path):
    for v in ("python", "native"):
        assert cli.main(["fig5", "--quick", "--jobs", "1", "--out", str(tmp_path / v)]
                        + (["--native"] if v == "native" else [])) == 0
    assert fmus.variant() == "native", "the CLI sets the variant for the process"
    fmus.set_variant("python")
    for name in ("fig5_summary.csv", "fig5_curves.csv"):
        rows = [list(csv.reader(open(tmp_path / v / name))) for v in ("python", "native")]
        assert len(rows[0]) == len(rows[1]) > 2
        for a, b in zip(*rows):
            for x, y in zip(a, b):
                try:
                    fx, fy = float(x), float(y)
                except ValueError:
                    assert x == y
                    continue
                assert math.isnan(fx) == math.isnan(fy)
                assert fx == fy or abs(fx - fy) <= TOL * max(abs(fx), abs(fy)), (name, a, b)
