"""The catalogue of physics mutations: each is one realistic bug in fmu_src/, written as
an exact source snippet and its replacement, with the physics it breaks.

A mutation names its file and a snippet that must occur in it exactly once; anything
else (the source moved on, or the snippet is ambiguous) is a ``CatalogueError``, never
a silent skip, so the catalogue cannot quietly stop testing what it claims to.

The bugs are the kind a careful author still makes: a sign, a dropped factor, two
parameters swapped, a quantity booked one step late, an integral of the wrong
integrand, a copy-paste of the neighbouring line, a unit slip, a wrong threshold.
Each must be caught by a physics test (an analytic limit, a hand value, an energy
balance, an independent reference), not only by a regression pin of generated data
(``PINS``). Mutants that no input can tell apart from the original (an equivalent
mutant, e.g. K_i for K_gen while both default to 0.098 and every test sets them
equal) are left out: there is no physics to test.

``TESTS`` maps each physics package to the test files that exercise it (the runner
runs them in this order, cheapest first, stopping at the first failure); ``STALE`` are the tests that check fmus/ against fmu_src/ (a mutation makes
them fail by construction, and they rebuild everything twice).
"""

from dataclasses import dataclass
from pathlib import Path

from harness.build import slave_scripts


class CatalogueError(Exception):
    """A mutation that cannot be applied as written (its snippet is not in its file
    exactly once)."""


@dataclass(frozen=True)
class Mutation:
    """One physics bug: in ``path`` (relative to the project root) the snippet ``old``
    becomes ``new``; ``bug`` says what physics that breaks."""

    name: str
    path: str
    old: str
    new: str
    bug: str

    @property
    def package(self):
        """The physics package under fmu_src/ the mutation lives in (``sp_ehsa``,
        ``battery``, ``vehicle``, ``road``, ``numerics``), or the slave module's package
        for the top-level slave scripts."""
        parts = Path(self.path).parts
        if len(parts) > 2:
            return parts[1]
        return SLAVE_PACKAGE[Path(self.path).stem]

    def apply_to(self, text):
        """``text`` with the snippet replaced; CatalogueError unless it occurs exactly once."""
        n = text.count(self.old)
        if n != 1:
            where = "no longer occurs" if n == 0 else f"occurs {n} times"
            raise CatalogueError(f"mutation {self.name!r}: its snippet {where} in {self.path}: "
                                 f"{self.old.strip()[:80]!r} (update the catalogue)")
        return text.replace(self.old, self.new)

    def apply(self, root):
        """Apply to the project tree at ``root`` (in place); returns the mutated file."""
        path = Path(root) / self.path
        if not path.is_file():
            raise CatalogueError(f"mutation {self.name!r}: {self.path} does not exist")
        path.write_text(self.apply_to(path.read_text()))
        return path


#: model -> the fmu_src packages its FMU ships, as each slave script declares them
#: (``PACKAGES``, its own physics package first; what the build ships)
_SHIPS = slave_scripts()

#: slave script -> its physics package
SLAVE_PACKAGE = {model: packages[0] for model, packages in _SHIPS.items()}

#: physics package -> the FMUs that ship it (what a mutation of it must rebuild)
MODELS = {package: tuple(m for m, packages in _SHIPS.items() if package in packages)
          for package in sorted({p for packages in _SHIPS.values() for p in packages})}

#: each list cheapest file first (a killed mutation stops at its first failure)
_SPEHSA = ["test_spehsa_contract.py", "test_sp_ehsa_physics.py", "test_physics_kills.py",
           "test_energy_books.py", "test_reference_spehsa.py", "test_fmi.py", "test_harness.py",
           "test_bench.py", "test_coupling.py", "test_fig19.py", "test_system.py"]
_VEHICLE = ["test_motorcycle.py", "test_physics_kills.py", "test_coupling.py", "test_system.py"]

#: physics package -> the test files (under tests/) that exercise it
TESTS = {
    "sp_ehsa": _SPEHSA,
    "battery": ["test_battery.py", "test_physics_kills.py", "test_energy_books.py",
                "test_reference_battery.py", "test_native_battery.py", "test_fig19.py"],
    "vehicle": _VEHICLE,
    "road": ["test_road.py", "test_physics_kills.py", "test_system.py", "test_coupling.py"],
    "numerics": list(dict.fromkeys(["test_physics_kills.py", "test_motorcycle.py"] + _SPEHSA + _VEHICLE)),
}

#: tests of fmus/ and systems/ being built from the committed sources (not physics;
#: a mutation fails them by construction)
STALE = (
    "tests/test_fmi.py::test_build_is_reproducible_and_fmus_are_fresh",
    "tests/test_fmi.py::test_guid_changes_only_with_the_model",
    "tests/test_motorcycle.py::test_fmu_is_built_from_these_sources",
    "tests/test_system.py::test_committed_ssp_and_ssd_are_current",
    "tests/test_model_description.py::test_content_guid_follows_the_content",
)

#: regression pins: tests that compare with data the model itself generated earlier
#: (the shipped synthetic bench records, fits to them, a pinned random synthesis), with
#: tables generated from the code, or with a port of the same code (the C battery). A mutation they alone catch is reported as
#: "pin-only": a physics test is missing.
PINS = (
    "tests/test_bench.py::test_shipped_records_labelled_and_current",
    "tests/test_bench.py::test_regenerate_reproduces_shipped_record",
    "tests/test_bench.py::test_T_cu_recovered_within_3_percent",
    "tests/test_bench.py::test_T_cu_sqp_from_a_poor_start",
    "tests/test_bench.py::test_viscous_term_found_negligible",
    "tests/test_bench.py::test_fig11_nrmsd_beside_the_paper_and_backlash_explains_the_residual",
    "tests/test_road.py::test_seed_is_deterministic_and_pinned",
    "tests/test_harness.py::test_readme_tables_are_generated_from_the_code",
    "tests/test_road.py::test_docs_table_is_current",
    "tests/test_battery.py::test_docs_list_every_variable_and_parameter",
    "tests/test_motorcycle.py::test_docs_list_every_variable",
    "tests/test_native_battery.py::test_c_equals_python_every_step",
    "tests/test_native_battery.py::test_calculated_parameters",
)

M = Mutation
CATALOGUE = (
    # ------------------------------------------------------------------ sp_ehsa
    M("spehsa-forward-drops-eta_mul", "fmu_src/sp_ehsa/drivetrain.py",
      'return 1.0 / p["eta_pp"], 1.0 / p["eta_ec"], 1.0 / p["eta_mul"]',
      'return 1.0 / p["eta_pp"], 1.0 / p["eta_ec"], 1.0',
      "the planetary's 1/eta_mul left out of the forward (belt drives generator) path: "
      "13 % too little force and inertia, eq. (4)/(5) wrong"),
    M("spehsa-efficiency-switch-inverted", "fmu_src/sp_ehsa/drivetrain.py",
      "if efficiency_model == 0 or forward:",
      "if efficiency_model == 1 or forward:",
      "efficiency_model read the wrong way round: the default (by power flow) takes 1/eta "
      "also when the rotor back-drives the belt, creating energy"),
    M("spehsa-inertia-drops-J_mul", "fmu_src/sp_ehsa/drivetrain.py",
      'fast = f_mul * p["k_mul"] ** 2 * (p["J_gen"] + p["J_mul"])',
      'fast = f_mul * p["k_mul"] ** 2 * p["J_gen"]',
      "the planetary's own inertia left out of eq. (4): m_eq 7 % low"),
    M("spehsa-torque-gain-drops-pulley-stage", "fmu_src/sp_ehsa/drivetrain.py",
      'return f_pp * f_ec * f_mul * gear_ratio(p["r_pp"], p["k_ec"], p["k_mul"])',
      'return f_ec * f_mul * gear_ratio(p["r_pp"], p["k_ec"], p["k_mul"])',
      "the belt/pulley efficiency factor missing from the torque path (but kept in the inertia)"),
    M("spehsa-friction-ignores-direction", "fmu_src/sp_ehsa/friction.py",
      "return f_vi, band * T_cu",
      "return f_vi, T_cu",
      "Coulomb friction that does not reverse with the shaft: it drives the extension stroke"),
    M("spehsa-friction-band-drops-viscous", "fmu_src/sp_ehsa/friction.py",
      "return T_cu / omega_eps + f_vi, 0.0",
      "return T_cu / omega_eps, 0.0",
      "the viscous term f_vi forgotten inside the regularisation band: friction jumps at omega_eps"),
    M("spehsa-eq2-drops-R_i", "fmu_src/sp_ehsa/generator.py",
      "    R = R_i + R_c\n    return K_i * K_gen * R / (R * R + (L_i * omega) ** 2)",
      "    R = R_c\n    return K_i * K_gen * R / (R * R + (L_i * omega) ** 2)",
      "eq. (2) on the external resistor only (R_i dropped): c_eq_comp/c_eq_ext too high"),
    M("spehsa-eq5-multiplies-by-eta", "fmu_src/sp_ehsa/generator.py",
      'return g * g / (p["eta_pp"] * p["eta_ec"] * p["eta_mul"])',
      'return g * g * (p["eta_pp"] * p["eta_ec"] * p["eta_mul"])',
      "eq. (5) with the efficiencies multiplied instead of divided"),
    M("spehsa-R_comp-R_ext-swapped", "fmu_src/sp_ehsa/absorber.py",
      '(p["R_comp"] if key[0] > 0 else p["R_ext"])',
      '(p["R_ext"] if key[0] > 0 else p["R_comp"])',
      "compression and extension resistors swapped (Section V: 6.80 ohm compressing, 3.01 extending)"),
    M("spehsa-one-diode-drop", "fmu_src/sp_ehsa/absorber.py",
      'self.Vd = 2.0 * p["V_f"]',
      'self.Vd = p["V_f"]',
      "the full bridge conducting through one diode drop instead of two"),
    M("spehsa-band-friction-drops-G", "fmu_src/sp_ehsa/absorber.py",
      "[k / M, -(c + B * cf * G) / M, -B * p[\"K_i\"] / M]",
      "[k / M, -(c + B * cf) / M, -B * p[\"K_i\"] / M]",
      "linear friction band at the rim without the gear ratio G (torque per shaft speed "
      "taken per rim speed)"),
    M("spehsa-backlash-side-sign", "fmu_src/sp_ehsa/absorber.py",
      "[c / M, (-k * delta - B * t0) / M, 0.0]",
      "[c / M, (k * delta - B * t0) / M, 0.0]",
      "the belt spring's backlash offset with the wrong sign in the rim equation"),
    M("spehsa-fric-booked-one-piece-late", "fmu_src/sp_ehsa/absorber.py",
      "self.E_fric += e_fric",
      "self.E_fric, self._late = self.E_fric + getattr(self, '_late', 0.0), e_fric",
      "friction loss booked one piece late (the last piece's loss never reaches E_fric)"),
    M("spehsa-gear-loss-without-friction-torque", "fmu_src/sp_ehsa/absorber.py",
      "upd.df_hh * ((Ki * i + tf0) * w0 + (Ki * i1 + tf1) * w1)",
      "upd.df_hh * (Ki * i * w0 + Ki * i1 * w1)",
      "gear loss integrated over the electrical torque only (the friction torque also passes the gears)"),
    M("spehsa-E_elec-includes-R_i", "fmu_src/sp_ehsa/absorber.py",
      "e_elec = R_ext * ii",
      "e_elec = upd.R * ii",
      "delivered energy integrated over the whole loop resistance: the copper loss counted twice"),
    M("spehsa-bridge-E_elec-includes-diodes", "fmu_src/sp_ehsa/absorber.py",
      "e_elec = self.v_bus * ai",
      "e_elec = (self.v_bus + self.Vd) * ai",
      "the diode drop booked as energy delivered to the bus"),
    M("spehsa-copper-loss-wrong-integrand", "fmu_src/sp_ehsa/absorber.py",
      "e_copper = self.Ri * ii",
      "e_copper = self.Ri * hh * (abs(i) + abs(i1))",
      "copper loss integrated over |i| instead of i^2"),
    M("spehsa-plain-hold", "fmu_src/sp_ehsa/absorber.py",
      "vc = v + (x - x0) / h",
      "vc = v",
      "input reconstruction lost: the clamp follows v only (lags h/2 for instantaneous velocities, "
      "a host connecting only x no longer drives the belt)"),
    M("spehsa-jacobi-extrapolation-half-step", "fmu_src/sp_ehsa/absorber.py",
      "return 2.0 * F_mean - F_mean_prev",
      "return 1.5 * F_mean - 0.5 * F_mean_prev",
      "output_mode 2 extrapolating half a step (Adams-Bashforth weights) instead of one"),
    M("spehsa-end-stops-same-sign", "fmu_src/sp_ehsa/endstop.py",
      "return i_c - i_e, d_c + r_c + d_e + r_e, f_c - f_e",
      "return i_c + i_e, d_c + r_c + d_e + r_e, f_c + f_e",
      "the top-out stop pushing the mounts apart like the bump stop"),
    M("spehsa-stop-damper-loss-wrong-integrand", "fmu_src/sp_ehsa/endstop.py",
      "damper = c * pdot * pdot * push",
      "damper = c * pdot * push",
      "end-stop damper loss integrated over c v instead of c v^2"),
    M("spehsa-terminal-voltage-is-emf", "fmu_src/sp_ehsa/absorber.py",
      'return (self._resistance(key, self.R_load) - p["R_i"]) * self.i',
      "return self._resistance(key, self.R_load) * self.i",
      "u_gen reported as the emf behind R_i instead of the terminal voltage"),
    M("spehsa-i_dc-signed", "fmu_src/SpEhsa.py",
      "getter=of_physics(lambda a: abs(a.i) if a.mode == 2 else 0.0)",
      "getter=of_physics(lambda a: a.i if a.mode == 2 else 0.0)",
      "the rectified bus current reported with the generator's sign (negative while extending)"),
    M("spehsa-c_eq_ext-copy-paste", "fmu_src/SpEhsa.py",
      'getter=of_parameters(lambda p: generator.c_eq(p, p["R_ext"]))),',
      'getter=of_parameters(lambda p: generator.c_eq(p, p["R_comp"]))),',
      "calculated parameter c_eq_ext copied from c_eq_comp"),
    M("spehsa-coarse-regime-location", "fmu_src/sp_ehsa/absorber.py",
      "MAX_DEPTH = 7 ",
      "MAX_DEPTH = 3 ",
      "regime changes located to h_max/8 instead of h_max/128"),
    # ------------------------------------------------------------------ battery
    M("battery-soc-integrates-charge-path-current", "fmu_src/battery/circuit.py",
      'ib = r["i_b"]\n',
      'ib = r["i_c"]\n',
      "SOC integrating the charge-path current instead of the battery current (aux load ignored)"),
    M("battery-capacity-in-ampere-minutes", "fmu_src/battery/circuit.py",
      'self.Q = 3600.0 * p["Q_nom"]',
      'self.Q = 60.0 * p["Q_nom"]',
      "Q_nom [A.h] converted with 60 instead of 3600 s"),
    M("battery-divider-ignores-aux-load", "fmu_src/battery/cell.py",
      "D = 1.0 + R_0 * g_s + R_0 * G_aux",
      "D = 1.0 + R_0 * g_s",
      "the auxiliary load's current left out of the drop over R_0"),
    M("battery-polarisation-on-bus-capacitor", "fmu_src/battery/circuit.py",
      "[ib[0] / C1, (ib[1] - 1.0 / R1) / C1]]",
      "[ib[0] / C1, (ib[1] - 1.0 / R1) / C]]",
      "the polarisation pair's leak divided by C_bus instead of C_1 (swapped parameter)"),
    M("battery-E_batt-at-terminal-voltage", "fmu_src/battery/circuit.py",
      'E["batt"] += h * U * ib',
      'E["batt"] += h * vt * ib',
      "energy into the chemical store booked at the terminal voltage instead of U_oc"),
    M("battery-R_1-loss-wrong-integrand", "fmu_src/battery/circuit.py",
      'E["R_1"] += h * wm * wm / p["R_1"]',
      'E["R_1"] += h * wm * wm * p["R_1"]',
      "polarisation loss integrated as v_1^2 R_1 instead of v_1^2 / R_1"),
    M("battery-dump-slope-uses-R_dump", "fmu_src/battery/controller.py",
      "return 1.0 / R_slope, -1.0 / R_slope",
      "return 1.0 / R_dump, -1.0 / R_slope",
      "regulating chopper conductance 1/R_dump instead of 1/R_slope: the damping steps at cut-off"),
    M("battery-charge-path-no-hysteresis", "fmu_src/battery/controller.py",
      "return v_t <= V_rec and v_t_closed < V_max",
      "return v_t < V_max and v_t_closed < V_max",
      "charge path recloses as soon as v_t dips below V_max (V_rec hysteresis lost)"),
    M("battery-lvd-thresholds-swapped", "fmu_src/battery/controller.py",
      "return v_t > V_lvd\n",
      "return v_t > V_lvd_on\n",
      "aux load disconnect at the reconnect threshold V_lvd_on (thresholds swapped)"),
    M("battery-ocv-interpolates-from-wrong-end", "fmu_src/battery/ocv.py",
      "return u0 + (u1 - u0) * (soc - s0) / (s1 - s0)",
      "return u0 + (u1 - u0) * (soc - s1) / (s1 - s0)",
      "OCV interpolation anchored at the wrong node (a sawtooth U_oc(soc))"),
    # ------------------------------------------------------------------ vehicle
    M("vehicle-axle-loads-swapped", "fmu_src/vehicle/statics.py",
      "self.P_front = W * self.b / L",
      "self.P_front = W * self.a / L",
      "front axle load from the front lever arm (lever rule inverted)"),
    M("vehicle-fork-force-not-axial", "fmu_src/vehicle/statics.py",
      "self.F_fork0 = self.P_front * self.cos_fork",
      "self.F_fork0 = self.P_front / self.cos_fork",
      "the fork's static force divided instead of multiplied by cos(fork_angle)"),
    M("vehicle-fork-pitch-sign", "fmu_src/vehicle/elements.py",
      "fork_g = (-ic, a * ic, ic, 0.0)",
      "fork_g = (-ic, -a * ic, ic, 0.0)",
      "pitch moves the front body point the wrong way (nose down lifts it)"),
    M("vehicle-leverage-inverted", "fmu_src/vehicle/elements.py",
      'iR = 1.0 / p["leverage_ratio"]\n    fork_g',
      'iR = p["leverage_ratio"]\n    fork_g',
      "shock stroke as wheel travel times the leverage ratio instead of divided by it"),
    M("vehicle-wheel-masses-swapped", "fmu_src/vehicle/elements.py",
      'return (p["m_body"], p["J_body"], p["m_wheel_front"], p["m_wheel_rear"])',
      'return (p["m_body"], p["J_body"], p["m_wheel_rear"], p["m_wheel_front"])',
      "front and rear unsprung masses swapped"),
    M("vehicle-shock-force-sign", "fmu_src/vehicle/elements.py",
      "A[i][COL_F] -= g[i]",
      "A[i][COL_F] += g[i]",
      "F_shock acting on the vehicle with the wrong sign (pulls the mounts together)"),
    M("vehicle-shock-work-sign", "fmu_src/vehicle/model.py",
      'E["shock"] -= F * (x1 - x0)',
      'E["shock"] += F * (x1 - x0)',
      "work of F_shock on the vehicle booked with the wrong sign"),
    M("vehicle-fork-damper-simpson-weight", "fmu_src/vehicle/model.py",
      'E["front"] += c * h6 * (vs0 * vs0 + 4.0 * vms * vms + vs1 * vs1)',
      'E["front"] += c * h6 * (vs0 * vs0 + 2.0 * vms * vms + vs1 * vs1)',
      "fork damper loss by a Simpson rule with the wrong mid weight"),
    M("vehicle-road-work-drops-tyre-damping", "fmu_src/vehicle/model.py",
      "road += dzf * h6 * (kf * (df0 + 4.0 * dm + df1) + cf * (vf0 + 4.0 * vmf + vf1))",
      "road += dzf * h6 * kf * (df0 + 4.0 * dm + df1)",
      "road work on the front tyre without the tyre damper's force"),
    M("vehicle-gravity-drops-rear-wheel", "fmu_src/vehicle/model.py",
      "e += g * (m[0] * s[0] + m[2] * s[2] + m[3] * s[3])",
      "e += g * (m[0] * s[0] + m[2] * s[2])",
      "the rear wheel's potential energy left out of the stored energy"),
    # ------------------------------------------------------------------ road
    M("road-class-step-is-2", "fmu_src/road/iso8608.py",
      "return 16e-6 * 4.0 ** (road_class - 1)",
      "return 16e-6 * 2.0 ** (road_class - 1)",
      "Gd(n0) doubling per class (the amplitude's factor) instead of quadrupling"),
    M("road-amplitude-one-sided-psd", "fmu_src/road/iso8608.py",
      "math.sqrt(2.0 * gd(n, road_class, waviness) * dn)",
      "math.sqrt(gd(n, road_class, waviness) * dn)",
      "harmonic amplitude from Gd dn without the 2 of a one-sided PSD: variance halved"),
    M("road-rate-is-slope", "fmu_src/road/profile.py",
      "self.dz_front = mf * V",
      "self.dz_front = mf",
      "front road rate reported as the slope dz/dx (speed factor dropped)"),
    M("road-rear-wheel-ahead", "fmu_src/road/profile.py",
      "zr, mr = self.surface.height_slope(s - self.wheelbase)",
      "zr, mr = self.surface.height_slope(s + self.wheelbase)",
      "the rear wheel placed a wheelbase ahead of the front instead of behind"),
    M("road-bump-radius-factor", "fmu_src/road/obstacles.py",
      "self.radius = (0.25 * length * length + height * height) / (2.0 * height)",
      "self.radius = (0.25 * length * length + height * height) / height",
      "the speed bump's arc radius twice too large (2 dropped in R = (c^2/4 + s^2)/(2 s))"),
    M("road-ramp-product-rule", "fmu_src/road/profile.py",
      "return w * z, dw * z + w * m",
      "return w * z, w * m",
      "slope of the faded-in road without the fade's own derivative"),
    M("road-fft-forward-twiddles", "fmu_src/road/fft.py",
      "tw = [complex(math.cos(2.0 * math.pi * k / n), math.sin(2.0 * math.pi * k / n))",
      "tw = [complex(math.cos(2.0 * math.pi * k / n), -math.sin(2.0 * math.pi * k / n))",
      "the synthesis FFT with forward twiddles (a mirrored road, slopes of the wrong sign)"),
    # ------------------------------------------------------------------ numerics
    M("numerics-expm-pade13-threshold", "fmu_src/numerics/linalg.py",
      "math.log2(norm / 0.5)",
      "math.log2(norm / 5.4)",
      "scaling and squaring to Higham's theta_13 = 5.4 with a (6,6) Pade approximant"),
    M("numerics-expm-squaring-off-by-one", "fmu_src/numerics/linalg.py",
      "    for _ in range(s):\n        e = _lin(1.0, matmul(e, e), 2.0, e)",
      "    for _ in range(s - 1):\n        e = _lin(1.0, matmul(e, e), 2.0, e)",
      "one squaring too few: exp(A/2) for every scaled matrix"),
)
del M


def by_name(names=None):
    """The mutations whose name contains any of ``names`` (all when None), in catalogue
    order; a name matching nothing is a CatalogueError."""
    if not names:
        return list(CATALOGUE)
    out = []
    for n in names:
        hits = [m for m in CATALOGUE if n in m.name]
        if not hits:
            raise CatalogueError(f"no mutation matches {n!r} (see --list)")
        out += [m for m in hits if m not in out]
    return [m for m in CATALOGUE if m in out]


def check(root):
    """Apply every mutation to the text of its file at ``root`` (nothing is written);
    returns the list of CatalogueError messages (empty when all match exactly once)."""
    problems = []
    for m in CATALOGUE:
        path = Path(root) / m.path
        try:
            if not path.is_file():
                raise CatalogueError(f"mutation {m.name!r}: {m.path} does not exist")
            m.apply_to(path.read_text())
        except CatalogueError as e:
            problems.append(str(e))
    return problems
