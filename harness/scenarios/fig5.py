"""Fig. 5: the paper's equation model (eq. (4)-(6)) against the SpEhsa FMU.

The paper compares its Simscape model with F = m_eq x'' + c_eq x' + k_eq x for a
sinusoid on a 5 ohm load and finds "the same damping coefficient". Here the FMU plays
the computational model: load_mode 1 at 5 ohm, friction and backlash off, with the
paper's efficiency convention (efficiency_model 0) for a like-for-like comparison.
The damping coefficient is fitted by least squares to the FMU's force,
F = m a + c v + k (x - x0) + F0, and compared with eq. (5). The run is repeated with
efficiency by direction of power flow (efficiency_model 1, our default) and with a
near-rigid belt, to show what each changes.
"""


import numpy as np

from fmu_src.sp_ehsa import drivetrain, generator
from fmu_src.sp_ehsa.params import parameter_set
from harness import options, plots
from harness.drive import drive
from harness.motion import OFFSET, Sine
from harness.report import Section
from harness.tables import write_csv

NAME = "fig5"
TITLE = "Fig. 5: equation model vs computational model (FMU), 5 ohm, sinusoidal stroke"

R_LOAD = 5.0
AMPLITUDE = 0.010   # m; the paper gives none for Fig. 5 (assumed)
FREQUENCY = 1.0     # Hz (assumed)
H = 1e-3


def add_arguments(parser):
    parser.add_argument("--amplitude", type=options.FINITE, default=AMPLITUDE, help="sine amplitude [m]")
    parser.add_argument("--frequency", type=options.FINITE, default=FREQUENCY, help="sine frequency [Hz]")


def _fit(t, f, centred, x0):
    """Least squares F = m a + c v + k (x - x0) + F0 of the force f at times t, the
    stroke ``centred`` about x0 (a ``Sine`` with offset 0). Returns ((m, c, k, F0), x, v)."""
    x, v, a = centred(t), centred.velocity(t), centred.acceleration(t)
    A = np.c_[a, v, x, np.ones_like(t)]
    coef, *_ = np.linalg.lstsq(A, f, rcond=None)
    return coef, x + x0, v


def run_case(params, amp, freq, t_end):
    """Drive the FMU; return (t_mid, F_mean) over the last whole periods."""
    res = drive(Sine(amp, freq, OFFSET), t_end, H, params=params, outputs=("F_mean",),
                inputs={"R_load": R_LOAD}, name="fig5")
    keep = res["t_mid"] >= t_end - np.floor(t_end * freq - 1.0) / freq
    return res["t_mid"][keep], res["F_mean"][keep]


def _check_signal(amp, freq):
    from harness.errors import UserError
    if not (0.0 < amp <= OFFSET):
        raise UserError(f"--amplitude {amp!r} m must be in (0, {OFFSET}] to stay inside the stroke")
    if not (0.0 < freq <= 50.0):
        raise UserError(f"--frequency {freq!r} Hz must be in (0, 50]")


def run(args, out):
    amp, freq = args.amplitude, args.frequency
    _check_signal(amp, freq)
    centred = Sine(amp, freq, 0.0)
    w = centred.w
    t_end = 3.0 / freq if args.quick else 5.0 / freq
    base = parameter_set("motorcycle")
    base.update(load_mode=1, T_cu=0.0, backlash=0.0, efficiency_model=0)
    m_eq = drivetrain.m_eq(base)
    c_eq = generator.c_eq(base, R_LOAD, w)
    k_eq = generator.k_eq(base, R_LOAD, w)

    sec = Section(NAME, TITLE, f"python -m harness fig5 --amplitude {amp} --frequency {freq}",
                  f"motorcycle set, load_mode 1, R_load {R_LOAD} ohm, T_cu 0, backlash 0, "
                  f"sine {amp * 1e3:g} mm at {freq:g} Hz about x = {OFFSET * 1e3:g} mm, step {H * 1e3:g} ms")
    cases = {
        "paper efficiency (model 0)": dict(base),
        "efficiency by power flow (model 1)": dict(base, efficiency_model=1),
        "model 0, near-rigid belt (k_c 1e9)": dict(base, k_c=1e9),
    }
    curves = {}
    fits = {}
    for label, p in cases.items():
        t, f = run_case(p, amp, freq, t_end)
        coef, x, v = _fit(t, f, centred, OFFSET)
        curves[label] = (t, x, v, f)
        fits[label] = coef

    t, x, v, f = curves["paper efficiency (model 0)"]
    a = centred.acceleration(t)
    f_eq = m_eq * a + c_eq * v + k_eq * (x - OFFSET)
    nrmsd = 100.0 * np.sqrt(np.mean((f - f_eq) ** 2)) / (f_eq.max() - f_eq.min())

    m0, c0, k0, _ = fits["paper efficiency (model 0)"]
    sec.add("c_eq fitted to FMU vs eq. (5)", c_eq, c0, "N.s/m", tol=2.0,
            note="issue tolerance 2 %; paper: 'the same damping coefficient'")
    sec.add("m_eq fitted vs eq. (4)", m_eq, m0, "kg",
            note="belt compliance lowers the apparent mass by about c^2/k_c")
    sec.add("NRMSD FMU vs equation model", None, nrmsd, "%", note="RMS difference / range of eq. model force")
    sec.add("peak force, FMU", None, float(np.max(np.abs(f))), "N")
    m1, c1, _, _ = fits["efficiency by power flow (model 1)"]
    sec.add("c fitted, efficiency model 1", c_eq, c1, "N.s/m",
            note="rotor back-drive at the stroke ends returns eta, not 1/eta")
    mr, cr, _, _ = fits["model 0, near-rigid belt (k_c 1e9)"]
    sec.add("m fitted, near-rigid belt", m_eq, mr, "kg", tol=1.0, note="converges to eq. (4)")
    sec.add("k_eq eq. (6) at this frequency", None, k_eq, "N/m", note="L_i omega << R: negligible")
    sec.note("The equation model's force is F = m_eq x'' + c_eq x' + k_eq (x - x0) with eq. (4)-(6) "
             "evaluated from the same parameter table the FMU uses. The FMU's force is its mean over "
             "each 1 ms step, compared at the step midpoint.")

    fig, ax = plots.figure(2, 1)
    ax[0][0].plot((x - OFFSET) * 1e3, f, label="FMU (computational)")
    ax[0][0].plot((x - OFFSET) * 1e3, f_eq, "--", label="equation model eq. (4)-(6)")
    ax[0][0].set_xlabel("displacement [mm]")
    ax[0][0].set_ylabel("force [N]")
    ax[0][0].legend()
    ax[0][0].set_title("a) force-displacement")
    ax[0][1].plot(v, f, label="FMU (computational)")
    ax[0][1].plot(v, f_eq, "--", label="equation model")
    ax[0][1].set_xlabel("velocity [m/s]")
    ax[0][1].set_ylabel("force [N]")
    ax[0][1].set_title("b) force-velocity")
    sec.figures.append(plots.save(fig, out / "fig5.png"))

    write_csv(out / "fig5_curves.csv", ["t_s", "x_m", "v_mps", "F_fmu_N", "F_equation_N"],
              ([f"{q:.9g}" for q in row] for row in zip(t, x, v, f, f_eq)))
    return sec
