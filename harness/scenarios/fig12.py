"""Fig. 12: the backlash's effect on the voltage at a small sinusoidal stroke.

Paper IV: "the voltage generated in an experimental test and a simulation with a
sinusoidal displacement with a small amplitude. The substantial effect of the backlash
on power generation can be seen ... The backlash effect is not introduced in the
model." No amplitude, frequency or number is given.

Here: the bench model (calibrated generator, the paper's T_cu) with and without the
synthetic prototype's backlash (at the stroke, ``bench.BACKLASH``), sine of
1 mm at 2 Hz on 10 ohm (assumed), and a sweep of the amplitude showing where the
backlash stops mattering. The FMU's backlash is a dead zone of the belt path: inside
it the generator is disconnected from the stroke, coasts and is stopped by friction,
then is re-engaged with an impact through the belt stiffness.
"""


import math

import numpy as np

from fmu_src.sp_ehsa import drivetrain
from harness import bench, options, plots
from harness.errors import UserError
from harness.report import Section
from harness.tables import write_csv

NAME = "fig12"
TITLE = "Fig. 12: backlash effect on the generated voltage, small sinusoidal stroke"

AMPLITUDE = 0.001     # m (assumed: "a small amplitude")
FREQUENCY = 2.0       # Hz (assumed)
R_LOAD = 10.0         # ohm (assumed, as Fig. 10-11)
SWEEP = (0.0005, 0.001, 0.002, 0.003, 0.005, 0.0075, 0.010)


def add_arguments(parser):
    parser.add_argument("--amplitude", type=options.FINITE, default=AMPLITUDE, help="sine amplitude [m]")
    parser.add_argument("--frequency", type=options.FINITE, default=FREQUENCY, help="sine frequency [Hz]")
    parser.add_argument("--backlash", type=options.FINITE, default=bench.BACKLASH, help="backlash at the stroke [m]")
    parser.add_argument("--load", type=options.FINITE, default=R_LOAD, help="load resistance [ohm]")


def pair(amp, freq, backlash, R, cycles=3):
    """(run without backlash, run with backlash) on the FMU."""
    r0 = bench.run_test("sine", amp, freq, R, bench.bench_params(backlash=0.0), cycles=cycles)
    r1 = bench.run_test("sine", amp, freq, R, bench.bench_params(backlash=backlash), cycles=cycles)
    return r0, r1


def run(args, out):
    if not (0.0 < args.backlash <= 0.01):
        raise UserError(f"--backlash {args.backlash!r} m must be in (0, 0.01]")
    cycles = 2 if args.quick else 4
    r0, r1 = pair(args.amplitude, args.frequency, args.backlash, args.load, cycles)
    m0, m1 = r0.metrics(), r1.metrics()
    sec = Section(NAME, TITLE, f"python -m harness fig12 --amplitude {args.amplitude} --frequency {args.frequency}",
                  f"bench model (calibrated generator, T_cu {bench.T_CU_PAPER:g} N.m), "
                  f"sine {args.amplitude * 1e3:g} mm at "
                  f"{args.frequency:g} Hz, {args.load:g} ohm; backlash 0 vs {args.backlash * 1e3:g} mm")
    sec.add("voltage RMS, model without backlash", None, m0["u_rms"], "V", note="the paper's model")
    sec.add("voltage RMS, with backlash", None, m1["u_rms"], "V", note="stands in for the experiment")
    sec.add("RMS voltage ratio with / without", None, m1["u_rms"] / m0["u_rms"], "1",
            note="paper: 'substantial effect', no number")
    sec.add("mean electrical power without backlash", None, m0["P_elec_mean"], "W")
    sec.add("mean electrical power with backlash", None, m1["P_elec_mean"], "W",
            note=f"ratio {m1['P_elec_mean'] / m0['P_elec_mean']:.3f}")
    sec.add("peak force without / with backlash", None, m1["F_peak"], "N",
            note=f"without {m0['F_peak']:.1f} N: re-engagement impact through the belt")
    sec.add("equivalent damping (energy) with backlash", None, m1["c_energy"], "N.s/m",
            note=f"without {m0['c_energy']:.0f} N.s/m: the backlash also cuts the damping (paper IV)")
    sec.add("energy audit with backlash (relative)", None, m1["energy_error_rel"], "1",
            note="E_mech - E_elec - E_loss - dE_stored over the window / E_mech")

    sweep = []
    for a in (SWEEP[::2] if args.quick else SWEEP):
        s0, s1 = pair(a, args.frequency, args.backlash, args.load, 2)
        q0, q1 = s0.metrics(), s1.metrics()
        sweep.append((a, q0["u_rms"], q1["u_rms"], q0["P_elec_mean"], q1["P_elec_mean"]))
    for a, u0, u1, p0, p1 in sweep:
        sec.add(f"  sweep {a * 1e3:g} mm: RMS voltage ratio", None, u1 / u0, "1", note=f"power ratio {p1 / p0:.3f}")

    fig, ax = plots.figure(2, 1, size=(6.0, 3.8))
    t = r0.w("t")
    ax[0][0].plot(t, r1.w("u_gen"), label=f"with {args.backlash * 1e3:g} mm backlash (\"experiment\")")
    ax[0][0].plot(t, r0.w("u_gen"), "--", label="model without backlash")
    ax[0][0].set_xlabel("time [s]")
    ax[0][0].set_ylabel("voltage [V]")
    ax[0][0].set_title(f"a) {args.amplitude * 1e3:g} mm, {args.frequency:g} Hz, {args.load:g} ohm")
    ax[0][0].legend(fontsize=8)
    sw = np.array(sweep)
    ax[0][1].plot(sw[:, 0] * 1e3, sw[:, 2] / sw[:, 1], "o-", label="RMS voltage")
    ax[0][1].plot(sw[:, 0] * 1e3, sw[:, 4] / sw[:, 3], "s--", label="mean power")
    ax[0][1].axhline(1.0, color="0.6", lw=0.8)
    ax[0][1].set_xlabel("sine amplitude [mm]")
    ax[0][1].set_ylabel("with / without backlash")
    ax[0][1].set_title("b) backlash effect vs amplitude")
    ax[0][1].legend(fontsize=8)
    sec.figures.append(plots.save(fig, out / "fig12.png"))
    write_csv(out / "fig12_curves.csv",
              ["t_s", "x_m", "u_no_backlash_V", "u_backlash_V", "F_no_backlash_N", "F_backlash_N"],
              ([f"{q:.7g}" for q in row]
               for row in zip(t, r0.w("x"), r0.w("u_gen"), r1.w("u_gen"), r0.w("F_mean"), r1.w("F_mean"))))
    write_csv(out / "fig12_sweep.csv",
              ["amplitude_m", "u_rms_no_backlash_V", "u_rms_backlash_V", "P_mean_no_backlash_W", "P_mean_backlash_W"],
              ([f"{q:.7g}" for q in row] for row in sweep))
    b, pp = bench.BACKLASH, r0.params
    G = drivetrain.gear_ratio(pp["r_pp"], pp["k_ec"], pp["k_mul"])
    sec.note("The backlash is the FMU's own (parameter `backlash`, a dead zone of the belt path); its "
             f"value {b * 1e3:g} mm at the stroke ({G * b:.2f} rad at the generator, "
             f"{math.degrees(b / pp['r_pp']):.1f} deg at the pulley) is our "
             "assumption for the synthetic prototype: planetary and bevel play plus belt-tooth clearance. "
             "The paper gives no number.")
    return sec
