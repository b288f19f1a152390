"""The coupled system (systems/MotorcycleEhsa.ssp): structure and connections, FMPy
(harness) against libcosim, communication-step convergence of Table I and Table II,
the bump runs, the ISO 2631-1 Wk weighting and the Fig. 17 runs."""

import argparse
import math
import zipfile

import numpy as np
import pytest

from harness import iso2631, system
from harness.build import FMUS
from harness.scenarios import fig17, table1, table2


def _md(model):
    from fmpy import read_model_description
    return {v.name: v for v in read_model_description(str(FMUS / f"{model}.fmu")).modelVariables}


# --- the SSP file ---------------------------------------------------------------

def test_committed_ssp_and_ssd_are_current():
    """systems/ is what harness/system.py generates from today's FMUs (byte for byte)."""
    params = system.default_parameters()
    assert system.SSP.read_bytes() == system.ssp_bytes(params), \
        "systems/MotorcycleEhsa.ssp is stale: run `python -m harness.system`"
    assert system.SSD.read_text() == system.bare_ssd_text(params), \
        "systems/MotorcycleEhsa.ssd is stale: run `python -m harness.system`"
    from harness import fmus
    with fmus.using("native"):
        assert system.SSP_NATIVE.read_bytes() == system.ssp_bytes(params), \
            "systems/MotorcycleEhsaNative.ssp is stale: run `python -m harness.system`"


def test_ssp_structure_connections_and_parameters():
    from fmpy.ssp.ssd import read_ssd
    ssd = read_ssd(str(system.SSP))          # validates against the SSP 1.0 schema
    assert ssd.version == "1.0"
    names = [c.name for c in ssd.system.elements]
    assert names == ["absorber", "bike", "road"], "Gauss-Seidel order: absorber first"
    with zipfile.ZipFile(system.SSP) as zf:
        for c, (_, model) in zip(ssd.system.elements, system.COMPONENTS):
            assert c.source == f"resources/{model}.fmu"
            assert zf.read(c.source) == (FMUS / f"{model}.fmu").read_bytes()
    comps, conns, step = system.read()
    assert step == pytest.approx(1e-3)
    assert sorted(conns) == sorted((f"{a}.{av}", f"{b}.{bv}") for a, av, b, bv in system.CONNECTIONS)
    models = dict(system.COMPONENTS)
    md = {n: _md(m) for n, m in models.items()}
    ends = set()
    for a, b in conns:
        (ai, av), (bi, bv) = a.split("."), b.split(".")
        assert md[ai][av].causality == "output" and md[bi][bv].causality == "input", (a, b)
        assert (md[ai][av].unit if hasattr(md[ai][av], "unit") else None) == \
            (md[bi][bv].unit if hasattr(md[bi][bv], "unit") else None), (a, b)
        assert b not in ends, f"{b} driven twice"
        ends.add(b)
    # every input the system needs is driven: the motorcycle's five, the absorber's stroke
    bike_inputs = {n for n, v in md["bike"].items() if v.causality == "input"}
    assert bike_inputs <= {e.split(".")[1] for e in ends if e.startswith("bike.")}
    assert {"absorber.x", "absorber.v"} <= ends
    p = system.parameters()
    assert p["road"]["wheelbase"] == float(md["bike"]["wheelbase"].start) == 1.3
    assert p["road"]["ramp"] >= 10.0 and p["road"]["mode"] == 0
    assert p["absorber"]["output_mode"] == 2 and p["absorber"]["v"] == 0.0
    assert p["absorber"]["x"] == pytest.approx(float(md["bike"]["sag_rear"].start), abs=1e-12)


def test_load_checks_the_absorber_start_against_the_motorcycle():
    with pytest.raises(RuntimeError, match="absorber starts at x"):
        system.load({"absorber": {"x": 0.02}})
    with system.load({"road": {"mode": 3}}) as sysm:
        assert sysm.slaves["absorber"].get("output_mode") == 2
        assert sysm.slaves["road"].get("wheelbase") == 1.3
        with pytest.raises(ValueError, match="loaded for 'jacobi'"):
            sysm.run(0.01, 1e-3, scheme="gauss-seidel")
    with system.load(scheme="gauss-seidel") as sysm:
        assert sysm.slaves["absorber"].get("output_mode") == 1


def test_flat_road_keeps_the_system_at_rest():
    """Static start: sag 13.33 mm, nothing moves, no energy on a flat road."""
    with system.load({"road": {"mode": 3}}) as sysm:
        res = sysm.run(1.0, 1e-3, record=["bike.x_shock", "absorber.E_elec", "absorber.F"])
    assert np.ptp(res["bike.x_shock"]) < 1e-9
    assert abs(res["absorber.E_elec"][-1]) < 1e-9 and np.max(np.abs(res["absorber.F"])) < 1e-6


# --- FMPy (harness) against libcosim ------------------------------------------

T0, T1 = 1.5, 4.0   # s: window of the mean power (class B, 60 km/h; fade-in over by 1 s)


def _mean_power_harness(scheme):
    with system.load(scheme=scheme) as sysm:
        sysm.run(T0, 1e-3)
        e0 = sysm.slaves["absorber"].get("E_elec")
        sysm.run(T1 - T0, 1e-3)
        return (sysm.slaves["absorber"].get("E_elec") - e0) / (T1 - T0)


def _mean_power_libcosim(path):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(path), step_size=1_000_000)
    obs = CosimObserver.create_last_value()
    assert ex.add_observer(obs)
    idx = {i.name.decode(): i.index for i in ex.slave_infos()}
    assert set(idx) == {"absorber", "bike", "road"}
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx["absorber"])}
    assert ex.step(int(round(T0 * 1000)))
    e0 = obs.last_real_values(idx["absorber"], [vr["E_elec"]])[0]
    assert ex.step(int(round((T1 - T0) * 1000)))
    e1 = obs.last_real_values(idx["absorber"], [vr["E_elec"]])[0]
    assert ex.status().current_time == int(round(T1 * 1e9))
    return (e1 - e0) / (T1 - T0)


def test_fmpy_and_libcosim_give_the_same_mean_power():
    """The same .ssp in libcosim (its own SSP loader, parameter sets, Jacobi master) and in
    the harness (FMPy's SSD reader, harness.cosim): same harvested power. The harness's
    default scheme is libcosim's (Jacobi), so they agree to rounding (libcosim's
    nanosecond clock); the Gauss-Seidel master with output_mode 1 is within 1 % too."""
    p_lib = _mean_power_libcosim(system.SSP)
    p_jac = _mean_power_harness("jacobi")
    p_gs = _mean_power_harness("gauss-seidel")
    assert p_lib > 1.0
    assert abs(p_jac / p_lib - 1.0) < 0.01
    assert abs(p_jac / p_lib - 1.0) < 1e-6, "same scheme, same file: only the time grid differs"
    assert abs(p_gs / p_lib - 1.0) < 0.01


# --- communication step -----------------------------------------------------------

def test_table1_cell_converges_with_the_step():
    """Class C at 60 km/h (end-stop contact, tyre lift-off): mean and RMS power at the
    default 1 ms step within 2 % of a quarter of it, same road."""
    base = {"road_class": 3, "speed": 60.0, "seed": 1, "duration": 3.0}
    coarse = table1.run_cell(dict(base, step=system.STEP))
    fine = table1.run_cell(dict(base, step=system.STEP / 4))
    for k in ("P_mean", "P_rms", "P_mech"):
        assert abs(coarse[k] / fine[k] - 1.0) < 0.02, (k, coarse[k], fine[k])
    assert coarse["P_mean"] > 10.0


def test_table2_converges_with_the_step():
    """The 75 mm bump at 20 km/h (bottoming, both tyres airborne): 1 s average power at 1 ms
    within 2 % of 0.25 ms."""
    coarse = table2.bump_run({"speed": 20.0, "step": system.STEP})
    fine = table2.bump_run({"speed": 20.0, "step": system.STEP / 4})
    assert abs(coarse["P_avg"] / fine["P_avg"] - 1.0) < 0.02
    assert coarse["stop_hits"] > 0 and fine["stop_hits"] > 0


# --- the bump --------------------------------------------------------------------

def test_enveloped_chord_geometry():
    assert table2.enveloped_chord(wheel_radius=1e-9) == pytest.approx(0.300, abs=1e-6)
    c = table2.enveloped_chord(wheel_radius=0.30)
    assert c == pytest.approx(0.5196, abs=1e-4)
    # the circle through the chord ends and the apex has radius R_b + R_w = 0.4875 m
    assert ((c / 2) ** 2 + 0.075 ** 2) / (2 * 0.075) == pytest.approx(0.1875 + 0.30, rel=1e-12)


def test_bump_runs_are_physical():
    res = table2.crossings(jobs=1, progress=False, record=True)
    for v in table2.SPEEDS:
        pc, rw = res[("point contact", v)], res[("rigid-wheel path", v)]
        for r in (pc, rw):
            s = r["series"]
            before = s["t"] <= r["t_front"] - 0.05
            assert np.max(np.abs(s["absorber.E_elec"][before])) < 1e-9, "energy before the bump"
            assert 0.0 < r["E_window"] <= r["E_total"] + 1e-9
            # at most what the train and the generator pass on: eta_pp eta_ec eta_mul R/(R + R_i),
            # 0.80997 * 6.80/6.908 = 0.797 compressing (0.782 extending); friction, the
            # belt, inertia and the end stops (the bump bottoms) take more: measured 0.53..0.61
            assert 0.45 < r["E_window"] / r["E_mech_window"] < 0.80997 * 6.80 / 6.908, "efficiency"
        assert pc["x_max"] > 0.040 and pc["stop_hits"] > 0, "the 75 mm bump bottoms the 56 mm wheel travel"
        assert rw["E_window"] < pc["E_window"], "a smoother bump gives less energy"
    e = [res[("point contact", v)]["E_window"] for v in table2.SPEEDS]
    assert e[0] < e[1] < e[2]


# --- ISO 2631-1 Wk -----------------------------------------------------------------

def test_wk_weighting_matches_the_standard():
    f = np.array(sorted(iso2631.TABLE3_WK))
    table = np.array([iso2631.TABLE3_WK[x] for x in f])
    # the standard's table rounds to 3 digits at nominal one-third-octave frequencies
    assert np.all(np.abs(iso2631.wk_gain(f) / table - 1.0) < 0.006)
    low = f <= 31.5
    assert np.all(np.abs(iso2631.wk_digital_gain(f[low], 1000.0) / table[low] - 1.0) < 0.01)
    # the weighted RMS of a 6.3 Hz sine of 1 m/s2 amplitude is 1.054 / sqrt 2
    fs = 1000.0
    t = np.arange(int(20 * fs)) / fs
    aw = iso2631.weight(np.sin(2 * math.pi * 6.3 * t), fs)
    assert np.sqrt(np.mean(aw[int(5 * fs):] ** 2)) == pytest.approx(1.054 / math.sqrt(2), rel=0.01)
    assert iso2631.weighted_rms(np.zeros(100), fs) == 0.0


# --- Fig. 17 -------------------------------------------------------------------------

def test_fig17_obstacle_runs(tmp_path):
    args = argparse.Namespace(speed=fig17.SPEED, step=fig17.STEP, quick=True, jobs=2)
    sec = fig17.run(args, tmp_path)
    rows = {r.quantity: r.ours for r in sec.rows}
    for d in ("EHSA", "oil damper"):
        assert rows[f"peak |a|, {d}"] > rows[f"RMS a, {d}"] > 0.0
        assert rows[f"Wk-weighted RMS a (ISO 2631-1), {d}"] > 0.0
    # the oil damper has the EHSA's own eq. (5) coefficients: the Wk-weighted response (the
    # 0.5..80 Hz the body feels) agrees to a few percent, the EHSA's higher by what its
    # inerter (12.1 kg), friction (27 N) and belt add (measured +7.2 %); the inerter makes
    # the rear-impact spike sharper (peak 2.3x)
    ratio = rows["Wk-weighted RMS a (ISO 2631-1), EHSA"] / rows["Wk-weighted RMS a (ISO 2631-1), oil damper"]
    assert 1.0 < ratio < 1.15
    assert rows["peak |a|, EHSA"] > rows["peak |a|, oil damper"]
    assert (tmp_path / "fig17.png").stat().st_size > 10_000
