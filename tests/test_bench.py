"""Bench pipeline (issue 5): records, identification, calibration, bench limits.

Everything runs the SpEhsa FMU (fmus/SpEhsa.fmu) through the bench rig (harness.rig, harness.bench); the expected
values are the paper's equations written out (by hand, or eq. (5) in
tests/reference_spehsa.py), not the model's own functions.
"""

import argparse
import math

import numpy as np
import pytest

from harness import bench, calibration, rig, synthetic
from harness.bench_record import BenchRecord, read_record, write_record
from harness.errors import UserError
from harness.experiments import identification
from harness.scenarios import fig9, fig10, fig11, fig12, fig13
from reference_spehsa import eq5_damping

DATA = identification.DATA


# ------------------------------------------------------------------- records
GOOD_HEADER = "time_s,displacement_m,force_N,voltage_V,load_ohm"


def _rows(n=12):
    return [f"{0.01 * k:.2f},{0.02 + 1e-4 * k:.5f},{1.0 + k:.2f},{0.1 * k:.2f},10" for k in range(n)]


def _write(tmp_path, lines, name="rec.csv"):
    p = tmp_path / name
    p.write_text("\n".join(lines) + "\n")
    return p


def test_record_roundtrip(tmp_path):
    t = np.arange(20) * 0.01
    rec = BenchRecord(t, 0.02 + 1e-3 * np.sin(t), 5 * np.cos(t), 0.1 * t, np.full(20, 6.0),
                      {"test": "sine", "frequency_Hz": "1"})
    p = write_record(tmp_path / "r.csv", rec, ["a comment"])
    back = read_record(p)
    assert np.allclose(back.t, rec.t) and np.allclose(back.x, rec.x, atol=1e-7)
    assert np.allclose(back.F, rec.F, atol=1e-3) and np.allclose(back.R, 6.0)
    assert back.meta["test"] == "sine" and back.number("frequency_Hz") == 1.0
    assert not back.synthetic


def test_record_columns_any_order_and_extra(tmp_path):
    lines = ["# note: x", "load_ohm,extra,voltage_V,force_N,displacement_m,time_s"]
    lines += [f"10,7,{0.1 * k},{k},{0.02 + 1e-4 * k},{0.01 * k}" for k in range(12)]
    rec = read_record(_write(tmp_path, lines))
    assert len(rec) == 12 and rec.F[3] == 3.0 and rec.t[-1] == pytest.approx(0.11)


BAD = {
    "missing column": ([GOOD_HEADER.replace(",force_N", "")] + [",".join(r.split(",")[:2] + r.split(",")[3:])
                                                                for r in _rows()], ["line 1", "'force_N'"]),
    "not a number": ([GOOD_HEADER] + _rows()[:5] + ["0.05,0.0205,abc,0.5,10"] + _rows()[6:],
                     ["line 7", "'force_N'", "'abc'"]),
    "nan": ([GOOD_HEADER] + _rows()[:3] + ["0.03,0.0203,4.0,nan,10"] + _rows()[4:], ["line 5", "'voltage_V'"]),
    "time not increasing": ([GOOD_HEADER] + _rows()[:4] + ["0.02,0.0204,5.0,0.4,10"] + _rows()[5:],
                            ["line 6", "'time_s'"]),
    "field count": ([GOOD_HEADER] + _rows()[:2] + ["0.02,0.0202,3.0,10"] + _rows()[3:], ["line 4", "4 fields"]),
    "outside stroke": ([GOOD_HEADER] + _rows()[:8] + ["0.08,-0.0010,9.0,0.8,10"] + _rows()[9:],
                       ["line 10", "'displacement_m'"]),
    "load not positive": ([GOOD_HEADER] + _rows()[:9] + ["0.09,0.0209,10.0,0.9,0"] + _rows()[10:],
                          ["line 11", "'load_ohm'"]),
    "duplicate column": ([GOOD_HEADER + ",force_N"] + [r + ",1" for r in _rows()], ["line 1", "'force_N'"]),
    "no header": (["# only comments"], ["no header"]),
    "too short": ([GOOD_HEADER] + _rows(3), ["3 data rows"]),
    "sample gap": ([GOOD_HEADER] + _rows()[:6] + [f"{1000 + 0.01 * k:.2f},0.0205,3.0,0.1,10" for k in range(6)],
                   ["line 8", "'time_s'", "0.1 s"]),
    "constant force": ([GOOD_HEADER] + [f"{0.01 * k:.2f},{0.02 + 1e-4 * k:.5f},7.5,{0.1 * k:.2f},10"
                                        for k in range(12)], ["'force_N'", "constant"]),
    "constant displacement": ([GOOD_HEADER] + [f"{0.01 * k:.2f},0.02,{1.0 + k},{0.1 * k:.2f},10"
                                               for k in range(12)], ["'displacement_m'", "constant"]),
    "unknown test": (["# test: square", GOOD_HEADER] + _rows(), ["test = 'square'", "sine"]),
    "frequency nan": (["# frequency_Hz: nan", GOOD_HEADER] + _rows(), ["frequency_Hz = 'nan'"]),
    "frequency zero": (["# frequency_Hz: 0", GOOD_HEADER] + _rows(), ["frequency_Hz = '0'", "> 0"]),
    "frequency negative": (["# frequency_Hz: -3", GOOD_HEADER] + _rows(), ["frequency_Hz = '-3'"]),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_record_reader_refuses_malformed(tmp_path, case):
    lines, expected = BAD[case]
    p = _write(tmp_path, lines, "bad.csv")
    with pytest.raises(UserError) as ei:
        read_record(p)
    msg = str(ei.value)
    assert "\n" not in msg and "bad.csv" in msg
    for piece in expected:
        assert piece in msg, (case, msg)


def test_record_sampled_at_the_slowest_rate_is_accepted(tmp_path):
    """10 Hz is the slowest sampling accepted; times written as k * 0.1 differ by a hair
    more than 0.1 s in binary and must still pass, 0.15 s must not."""
    rows = [f"{0.1 * k:.1f},{0.02 + 1e-4 * k:.5f},{1.0 + k},{0.1 * k:.2f},10" for k in range(40)]
    assert len(read_record(_write(tmp_path, [GOOD_HEADER] + rows))) == 40
    slow = [f"{0.15 * k:.2f},{0.02 + 1e-4 * k:.5f},{1.0 + k},{0.1 * k:.2f},10" for k in range(40)]
    with pytest.raises(UserError, match="0.15 s after the previous sample"):
        read_record(_write(tmp_path, [GOOD_HEADER] + slow, "slow.csv"))


def test_record_missing_file(tmp_path):
    with pytest.raises(UserError, match="no such file"):
        read_record(tmp_path / "nope.csv")


def test_scenario_turns_bad_record_into_user_error(tmp_path):
    p = _write(tmp_path, [GOOD_HEADER] + _rows()[:5] + ["0.05,0.0205,abc,0.5,10"] + _rows()[6:], "bad.csv")
    args = argparse.Namespace(record=[p], dynamic_record=None, no_viscous=True, cutoff=None, no_mask=False,
                              quick=True, jobs=1)
    with pytest.raises(UserError, match="line 7"):
        fig10.run(args, tmp_path)


def test_shipped_records_labelled_and_current():
    K = calibration.calibrated_generator()["K_gen"]
    for name in synthetic.SYNTHETIC_RECORDS:
        path = DATA / name
        assert name.startswith("SYNTHETIC_")
        assert "SYNTHETIC DATA -- NOT MEASURED" in path.read_text()[:400]
        rec = read_record(path)
        assert rec.synthetic
        # records made with another generator constant are stale: run data/bench/regenerate.py
        assert rec.number("truth_K_gen") == pytest.approx(K, rel=1e-5), name


def test_regenerate_reproduces_shipped_record(tmp_path):
    name = "SYNTHETIC_fig11_triangle_10mm_4Hz_10ohm.csv"
    (path,) = synthetic.make_synthetic_records(tmp_path, [name])
    assert path.read_text() == (DATA / name).read_text()


# ---------------------------------------------------------- identification
@pytest.mark.parametrize("name", identification.QUASI_STATIC)
def test_T_cu_recovered_within_3_percent(name):
    rec = read_record(DATA / name)
    truth = rec.number("truth_T_cu")
    assert truth in (0.02, 0.0327, 0.05)
    fit, _ = identification.identify_coulomb(rec)
    assert abs(fit.value / truth - 1.0) < 0.03, (name, fit.value)
    assert fit.success and fit.evals <= 6


def test_T_cu_sqp_from_a_poor_start():
    rec = read_record(DATA / "SYNTHETIC_fig10_triangle_10mm_0.03Hz_10ohm_Tcu0.0500.csv")
    fit, _ = identification.identify_coulomb(rec, guess=False)      # SLSQP starts at 0.03
    assert fit.init == identification.T_REF
    assert abs(fit.value / 0.05 - 1.0) < 0.03


def test_viscous_term_found_negligible():
    recs = [read_record(DATA / n) for n in identification.DYNAMIC]
    fit, prob = identification.identify_viscous(recs, 0.0327)
    # synthetic truth f_vi = 0; its torque at the 4 Hz speed must stay < 2 % of T_cu
    omega = 4 * 0.010 * 4.0 * 675.0
    assert fit.value * omega < 0.02 * 0.0327


# ------------------------------------------------------------- bench limits
def test_backlash_reduces_voltage_at_small_amplitude():
    r0, r1 = fig12.pair(0.001, 2.0, bench.BACKLASH, 10.0, cycles=2)
    m0, m1 = r0.metrics(), r1.metrics()
    assert m1["u_rms"] < 0.93 * m0["u_rms"]
    assert m1["P_elec_mean"] < 0.85 * m0["P_elec_mean"]
    assert abs(m1["energy_error_rel"]) < 1e-3
    big0, big1 = fig12.pair(0.010, 2.0, bench.BACKLASH, 10.0, cycles=2)
    assert big1.metrics()["u_rms"] > 0.99 * big0.metrics()["u_rms"]   # the effect fades with amplitude


def test_open_circuit_is_friction_and_inertia_only():
    """Open terminals: no electrical damping, and while the stroke drives the train
    (|v| > 0.6 v_peak, friction far above the inertia force) the force is, by hand for
    the prototype set (J_gen 3.35e-6, J_mul 1e-6, the rest the motorcycle table's):
        F_c = T_cu G/eta = 0.0327 * 675/0.80997 = 27.25 N
        M = [13.5^2 (3.35e-6 + 1e-6)/0.80997 + 3e-6/(0.98 * 0.95) + (8e-6 + 6e-6)/0.98] / 0.02^2
          = 2.4907 kg (eq. (4) plus the idler, forward)."""
    p = bench.bench_params(backlash=0.0)
    r = bench.run_test("sine", 0.010, 2.0, bench.OPEN_CIRCUIT, p, cycles=2)
    m = r.metrics()
    F_fric = 0.0327 * 675.0 / 0.80997
    M = (13.5 ** 2 * (3.35e-6 + 1e-6) / 0.80997 + 3e-6 / (0.98 * 0.95) + (8e-6 + 6e-6) / 0.98) / 0.02 ** 2
    assert (F_fric, M) == (pytest.approx(27.25, abs=0.005), pytest.approx(2.4907, abs=5e-5))
    assert abs(m["c_fit"]) < 0.5                              # no electrical damping
    assert m["F_fric_fit"] == pytest.approx(F_fric, rel=0.01)
    assert m["m_fit"] == pytest.approx(M, rel=0.05)
    assert m["P_elec_mean"] < 1e-6
    # and pointwise, away from the reversals: F = M a + F_c sign(v)
    t, v, F = r.w("t_mid"), r.w("v"), r.w("F_mean")
    keep = np.abs(v) > rig.FIT_MIN_SPEED * r.motion.v_peak   # belt ringing after a reversal has decayed
    pred = M * r.motion.acceleration(t) + F_fric * np.sign(v)
    assert np.max(np.abs(F - pred)[keep]) < 0.5


def test_short_circuit_damping_is_eq5_with_zero_load():
    p = bench.bench_params(backlash=0.0)
    r = bench.run_test("sine", 0.010, 0.5, bench.SHORT_CIRCUIT, p, cycles=1)
    m = r.metrics()
    c0 = eq5_damping(p, 0.0)
    assert m["c_fit"] == pytest.approx(c0, rel=0.01)
    assert m["u_peak"] < 1e-3                                 # no voltage across a short


@pytest.mark.parametrize("backlash", [0.0, bench.BACKLASH])
def test_fig9_damping_matches_eq5_at_every_load(backlash):
    p = bench.bench_params(backlash=backlash)
    A, f = fig9.LOOP
    for R in fig9.LOADS:
        r = fig9.run_case(("matrix", A, f, R, p, 1, False))
        assert abs(r["c_fit"] / r["c_eq5"] - 1.0) * 100.0 < fig9.TOL_PCT, (R, r["c_fit"], r["c_eq5"])


def test_fig9_parallel_equals_serial():
    p = bench.bench_params(backlash=bench.BACKLASH)
    tasks = [("matrix", 0.005, 2.0, R, p, 1, False) for R in (2.0, 94.0)]
    ser = fig9.run_all(tasks, 1, "serial")
    par = fig9.run_all(tasks, 2, "parallel")
    key = {r["R"]: r for r in par}
    for r in ser:
        assert key[r["R"]]["c_fit"] == r["c_fit"] and key[r["R"]]["F_peak"] == r["F_peak"]


# ------------------------------------------------------------- calibration
def test_calibration_reproduces_its_targets_as_far_as_they_are_consistent():
    cal = calibration.calibration_result()
    # the compromise is the log least-squares optimum: the ratios' product is 1
    assert cal.ratios[0] * cal.ratios[1] == pytest.approx(1.0, abs=1e-4)
    # the residual is the paper's inconsistency, nothing else: model ratio 16, paper 6.25
    assert cal.model_ratio == pytest.approx(16.0, rel=0.005)
    irreducible = math.sqrt(cal.model_ratio / cal.paper_ratio)
    assert cal.ratios[1] == pytest.approx(irreducible, rel=1e-3)
    assert cal.ratios[0] == pytest.approx(1.0 / irreducible, rel=1e-3)
    # an independent bench run of the calibrated model gives the calibration's powers
    p = bench.bench_params(backlash=0.0)
    assert p["K_gen"] == p["K_i"] == cal.K
    for (lab, A, f, P), pred in zip(calibration.TARGETS, cal.model):
        m = bench.run_test("sine", A, f, calibration.R_LOAD, p, cycles=3).metrics()
        assert m["P_elec_peak"] == pytest.approx(pred, rel=1e-3)


def test_calibration_hits_consistent_targets():
    """Targets made by the FMU with a known K are met exactly and K recovered."""
    gen = dict(calibration.start_generator(), K_gen=0.05, K_i=0.05)
    ms = calibration.powers(gen)
    targets = tuple((lab, A, f, m["P_elec_peak"]) for (lab, A, f, _), m in zip(calibration.TARGETS, ms))
    cal = calibration.calibrate(targets=targets)
    assert cal.K == pytest.approx(0.05, rel=1e-4)
    for r in cal.ratios:
        assert r == pytest.approx(1.0, rel=1e-4)


def test_power_ratio_is_independent_of_generator_and_friction():
    gen = calibration.start_generator()
    for g, T in ((gen, 0.0327), (dict(gen, R_i=5.0), 0.0327), (gen, 0.0)):
        ms = calibration.powers(g, T_cu=T, cycles=1)
        assert ms[1]["P_elec_peak"] / ms[0]["P_elec_peak"] == pytest.approx(16.0, rel=0.01)


# ----------------------------------------------------------------- waveforms
def test_triangle_waveform():
    tri = bench.Triangle(0.010, 2.0, corner=0.05)
    t = np.linspace(0.0, 1.0, 200001)
    x = tri(t)
    assert x.max() == pytest.approx(0.030, abs=1e-9) and x.min() == pytest.approx(0.010, abs=1e-9)
    assert x[0] == pytest.approx(0.020)
    dxdt = np.gradient(x, t)
    assert np.max(np.abs(dxdt - tri.velocity(t))[5:-5]) < 1e-3 * tri.V
    assert tri.V == pytest.approx(4 * 0.010 / (0.5 - 0.025))
    with pytest.raises(UserError):
        bench.waveform("sine", 0.025, 1.0)       # leaves the stroke


def test_cli_prints_one_line_for_a_bad_record(tmp_path, capsys):
    """Through the CLI: exit 2, one line, no traceback."""
    from harness import cli
    p = _write(tmp_path, [GOOD_HEADER.replace("voltage_V", "volts")] + _rows(), "bad.csv")
    code = cli.main(["fig10", "--record", str(p), "--no-viscous", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "'voltage_V'" in err[0] and "Traceback" not in err[0]


def test_triangle_gives_no_regression_damping():
    """On a triangle |v| is constant away from the corners: c v and the Coulomb force
    F_c sign(v) are collinear, so no c_fit is reported. The energy damping still is, and
    it exceeds eq. (5), the electrical part alone, because friction adds to it."""
    r = bench.run_test("triangle", 0.01, 1.0, 10.0, cycles=1)
    m = r.metrics()
    assert m["c_fit"] is None and m["F_fric_fit"] is None and m["m_fit"] is None
    assert m["c_energy"] > eq5_damping(r.params, 10.0) > 0.0


def test_fig11_nrmsd_beside_the_paper_and_backlash_explains_the_residual(tmp_path):
    """Fig. 11 on the shipped synthetic records: force and voltage NRMSD at 0.5 / 2 / 4 Hz
    sit beside the paper's numbers; the model without backlash misses the records by
    a few per cent, and giving it the records' true backlash brings the force error
    down to the noise floor, below the no-backlash error at every frequency."""
    args = argparse.Namespace(record=None, T_cu=None, cutoff=None, quick=True, jobs=1)
    rows = {r.quantity: r for r in fig11.run(args, tmp_path).rows}
    paper = {"0.5": (4.52, 5.12), "2": (8.27, 6.12), "4": (14.5, 6.24)}
    for f, (pf, pu) in paper.items():
        force, volt = rows[f"force NRMSD, {f} Hz"], rows[f"voltage NRMSD, {f} Hz"]
        assert (force.paper, volt.paper) == (pf, pu)
        assert 1.0 < force.ours < 10.0 and 1.0 < volt.ours < 10.0
        floor = rows[f"  noise floor (model with the record's 0.5 mm backlash), {f} Hz"]
        assert floor.ours < 0.6 * force.ours
    assert (tmp_path / "fig11.png").stat().st_size > 10_000


def test_fig13_power_ratio_is_the_linear_16(tmp_path):
    """Fig. 13: one calibrated constant, two power traces; the ratio of the two tests is
    (A f)^2 = 16 for a linear generator on a fixed resistor, not the paper's 6.25."""
    args = argparse.Namespace(reading=calibration.READING, load=calibration.R_LOAD, quick=True, jobs=1)
    rows = {r.quantity: r for r in fig13.run(args, tmp_path).rows}
    ratio = rows["power ratio (b)/(a)"]
    assert ratio.paper == 6.25 and ratio.ours == pytest.approx(16.0, rel=0.01)
    assert rows["K_gen = K_i fitted to Fig. 13"].ours > 0.0
    assert (tmp_path / "fig13.png").stat().st_size > 10_000
