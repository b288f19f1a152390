"""The harness: README tables in step with the code, Fig. 5, the CLI's error
handling, the co-simulation master."""

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harness import docs
from harness.build import FMUS, ROOT
from harness.cosim import System
from harness.scenarios import fig5


def test_readme_tables_are_generated_from_the_code():
    text = docs.README.read_text()
    assert docs.render(text, docs.blocks()) == text, "README tables are stale: run `python -m harness docs`"


def test_every_fmu_has_its_tables_generated_on_its_page():
    """Each FMU of the build has a page with both blocks (render raises KeyError on a
    missing one), and no page is stale."""
    from harness.build import MODELS
    assert set(docs.PAGES) == set(MODELS)
    for model in MODELS:
        text = docs.PAGES[model].read_text()
        for name, body in docs.fmu_blocks(model).items():
            assert f"<!-- BEGIN {name} -->\n{body}\n<!-- END {name} -->" in text, (model, name)
    assert docs.stale() == [], "docs tables are stale: run `python -m harness docs`"


def test_readme_opens_with_the_two_commands():
    lines = [ln for ln in docs.README.read_text().splitlines() if ln.startswith("make ")]
    assert lines[0].startswith("make reproduce") and lines[1].startswith("make test")
    ci = (ROOT / ".ci" / "run").read_text()
    assert "make test" in ci


def test_fig5_damping_and_curves(tmp_path):
    args = argparse.Namespace(quick=True, amplitude=fig5.AMPLITUDE, frequency=fig5.FREQUENCY)
    sec = fig5.run(args, tmp_path)
    rows = {r.quantity: r for r in sec.rows}
    c = rows["c_eq fitted to FMU vs eq. (5)"]
    assert abs(c.deviation[1]) < 2.0 and c.verdict == "ok"
    assert rows["NRMSD FMU vs equation model"].ours < 1.0
    assert abs(rows["m fitted, near-rigid belt"].deviation[1]) < 1.0
    assert (tmp_path / "fig5.png").stat().st_size > 10_000
    curves = np.genfromtxt(tmp_path / "fig5_curves.csv", delimiter=",", names=True)
    assert len(curves) > 1000 and np.all(np.isfinite(curves["F_fmu_N"]))


@pytest.mark.parametrize("argv,needle", [
    (["fig5", "--amplitude", "0.5"], "--amplitude 0.5"),
    (["fig5", "--amplitude", "abc"], "--amplitude: 'abc' is not a number"),
    (["fig5", "--bogus"], "unrecognized arguments: --bogus"),
    (["build", "--model", "NoSuchModel"], "unknown model 'NoSuchModel'"),
    (["fig10", "--cutoff", "nan"], "--cutoff: 'nan' is not a finite number"),
    (["fig10", "--cutoff", "-1"], "--cutoff: -1 is outside (0, inf)"),
    (["fig11", "--T-cu", "-1"], "--T-cu: -1 is outside [0, inf)"),
    (["fig11", "--T-cu", "500"], "T_cu = 500.0 N.m is out of range"),     # refused by the FMU
    (["fig14", "--seed", "-1"], "--seed: -1 is outside"),
    (["fig16", "--duration", "-1"], "--duration: -1 is outside (0, 3600]"),
    (["table1", "--duration", "inf"], "--duration: 'inf' is not a finite number"),
    (["table1", "--sem", "0"], "--sem: 0 is outside [0.01, 100]"),
    (["table1", "--quick", "--seeds", "3", "--max-seeds", "2"], "--seeds 3 must be >= 1 and <= --max-seeds 2"),
    (["fig9", "--cycles", "0"], "--cycles: 0 is outside [1, inf)"),
    (["fig12", "--load", "-3"], "R_load -3.0 ohm must be in (0, 1e+09]"),
    (["fig13", "--load", "0"], "--load: 0 is outside (0, inf)"),
    (["reproduce", "--jobs", "0"], "--jobs: 0 is outside [1, inf)"),
])
def test_user_mistakes_get_one_line_and_exit_2(argv, needle, tmp_path):
    r = subprocess.run([sys.executable, "-m", "harness"] + argv + (["--out", str(tmp_path)]
                       if argv[0] != "build" else []), capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2
    assert needle in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("kind", ["file", "unwritable"])
def test_bad_results_directory_is_one_line(kind, tmp_path):
    out = tmp_path / "a_file" if kind == "file" else Path("/proc/no_such_dir/out")
    if kind == "file":
        out.write_text("")
    r = subprocess.run([sys.executable, "-m", "harness", "fig5", "--out", str(out)],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2
    assert "cannot create the results directory" in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_gauss_seidel_master_runs_three_different_fmus_in_one_process():
    """Road, motorcycle and absorber (each shipping its own versioned package) in one
    process, absorber first; the harvested power is positive and finite."""
    with System() as sysm:
        sysm.add("absorber", FMUS / "SpEhsa.fmu", start_values={"x": 0.0133, "v": 0.0})
        sysm.add("bike", FMUS / "Motorcycle4Dof.fmu")
        sysm.add("road", FMUS / "RoadProfile.fmu",
                 params={"road_class": 3, "speed": 40.0, "wheelbase": 1.30, "ramp": 10.0})
        for a, b in [("bike.x_shock", "absorber.x"), ("bike.v_shock", "absorber.v"),
                     ("absorber.F", "bike.F_shock"), ("road.z_front", "bike.z_road_front"),
                     ("road.z_rear", "bike.z_road_rear"), ("road.dz_front", "bike.dz_road_front"),
                     ("road.dz_rear", "bike.dz_road_rear")]:
            sysm.connect(a, b)
        x0 = sysm.slaves["bike"].get("x_shock")
        assert x0 == pytest.approx(0.0133, abs=1e-3)
        res = sysm.run(2.0, 1e-3, record=["absorber.E_elec", "bike.x_shock", "absorber.F"])
    assert np.all(np.isfinite(res["absorber.F"]))
    assert res["absorber.E_elec"][-1] > 0.0
    assert np.ptp(res["bike.x_shock"]) > 1e-3


def test_messages_reach_their_own_instance():
    from harness.fmi_host import Slave
    a = Slave(FMUS / "SpEhsa.fmu", "same")
    b = Slave(FMUS / "SpEhsa.fmu", "same")
    try:
        assert a.instance_name != b.instance_name
        a.step(5e-3)  # longer than h_warn: a warning for a only
        assert any("h_warn" in m for _, m in a.messages)
        assert not any("h_warn" in m for _, m in b.messages)
        assert a.port(["F", "stop_hits"]).get()[1] == 0.0
    finally:
        a.free()
        b.free()


def test_every_subcommand_has_help():
    from harness import scenarios
    for name in ["build", "docs", "reproduce"] + scenarios.ORDER:
        r = subprocess.run([sys.executable, "-m", "harness", name, "--help"], capture_output=True,
                           text=True, cwd=ROOT)
        assert r.returncode == 0 and "usage:" in r.stdout, (name, r.stderr[-300:])


def test_prescribed_inputs_match_the_bench_driver_and_every_decimates():
    """A System of one SpEhsa with the stroke prescribed is the bench driver, step for
    step (same chord velocities, same FMU calls): identical forces; every=4 keeps
    every fourth step of the same run."""
    from harness import drive
    from harness.motion import Sine, chord_hold
    motion = Sine(0.01, 2.0, 0.02)
    h, t_end = 1e-3, 0.4
    ref = drive.drive(motion, t_end, h, params={"R_load": 6.0}, outputs=("F", "E_elec"))
    _t, x, v = chord_hold(motion, t_end, h)
    runs = {}
    for every in (1, 4):
        with System() as s:
            s.add("a", FMUS / "SpEhsa.fmu", params={"R_load": 6.0}, start_values={"x": x[0], "v": v[0]})
            runs[every] = s.run(t_end, h, record=["a.F", "a.E_elec"], inputs={"a.x": x[:-1], "a.v": v},
                                every=every)
    assert np.array_equal(runs[1]["a.F"], ref["F"])
    # the FMU sees the same accumulated t either way; the recorded t is summed, not n*h
    assert runs[1]["t"] == pytest.approx(ref["t"], rel=1e-12)
    assert ref["E_elec"][-1] > 0.0
    assert np.array_equal(runs[4]["a.E_elec"], runs[1]["a.E_elec"][3::4])
    assert np.array_equal(runs[4]["t"], runs[1]["t"][3::4])


def test_system_refuses_inconsistent_inputs():
    with System() as s:
        s.add("a", FMUS / "SpEhsa.fmu")
        s.add("b", FMUS / "SpEhsa.fmu")
        s.connect("a.F", "b.R_load")
        with pytest.raises(ValueError, match="b.R_load is connected"):
            s.run(0.01, 1e-3, inputs={"b.R_load": [5.0] * 10})
        with pytest.raises(ValueError, match="3 values for 10 steps"):
            s.run(0.01, 1e-3, inputs={"a.x": [0.02] * 3})
        with pytest.raises(KeyError, match="a.nothing"):
            s.run(0.01, 1e-3, inputs={"a.nothing": [0.0] * 10})
        with pytest.raises(ValueError, match="not a permutation"):
            s.set_order(["a"])


def test_report_images_resolve_from_the_report_with_a_relative_out(tmp_path):
    """`--out results` (relative, the default): the Markdown's image links must point at
    the plots relative to the Markdown file itself."""
    import re
    r = subprocess.run([sys.executable, "-m", "harness", "fig5", "--quick", "--out", "res"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-500:]
    md = tmp_path / "res" / "fig5.md"
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md.read_text())
    assert links, "no image in the section"
    for link in links:
        assert (md.parent / link).is_file(), link


def test_every_figure_of_the_paper_is_accounted_for(tmp_path):
    """Figs. 1-19 and Tables I-II: each is either a scenario that reproduce runs or listed
    as having nothing to compute, and the report names the latter."""
    import re
    from harness import report, scenarios
    covered = {int(n[3:]) for n in scenarios.ORDER if n.startswith("fig")}
    for fig, _, _ in scenarios.WITHOUT_RESULTS:
        a, _, b = fig.removeprefix("Fig. ").partition("-")
        covered |= set(range(int(a), int(b or a) + 1))
    assert covered == set(range(1, 20))
    assert {"table1", "table2"} <= set(scenarios.ORDER)
    sec = report.Section("fig5", "Fig. 5: x", "cmd", "params")
    text = report.write_report([sec], tmp_path, 1.0, True, scenarios.WITHOUT_RESULTS).read_text()
    assert "Sections: Fig. 5." in text
    assert re.search(r"- Fig\. 18: energy-management circuit", text)


def test_a_step_refused_for_leaving_the_envelope_is_told_apart_from_other_refusals():
    """fmi_host raises LeftEnvelope (an FmiError) carrying the FMU, the variable, its
    value and the time when an FMU refuses a step with its envelope message: 100 m/s
    into the absorber a metre past its end stop at a 20 ms step (the longest SpEhsa
    takes, 10 h_warn) asks for an end-stop force of MN."""
    from harness.fmi_host import FmiError, LeftEnvelope, Slave
    s = Slave(ROOT / "fmus" / "SpEhsa.fmu", "envelope")
    try:
        s.set({"x": 1.04, "v": 100.0})
        with pytest.raises(LeftEnvelope) as info:
            s.step(0.02)
        e = info.value
        assert isinstance(e, FmiError)
        assert (e.fmu, e.variable, e.t) == ("SpEhsa.fmu", "F", 0.0)
        assert e.value > 1e6 and e.reason.startswith(f"F = {e.value!r} N left its envelope [-1e+06, 1e+06] N")
    finally:
        s.free()
