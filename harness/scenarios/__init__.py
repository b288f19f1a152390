"""One module per figure or table of the paper.

Each module defines ``NAME``, ``TITLE``, ``add_arguments(parser)`` and
``run(args, out_dir) -> report.Section``; ``args.quick`` asks for reduced lengths.
``ORDER`` is the order ``reproduce`` runs them in.
"""

import importlib

ORDER = ["fig5", "fig9", "fig10", "fig11", "fig12", "fig13", "table1", "table2", "fig14", "fig15",
         "fig16", "fig17", "fig19"]

#: the paper's figures that carry no result to compute: what each shows, and where the
#: project has it instead
WITHOUT_RESULTS = [
    ("Fig. 1", "dynamic equivalence of an EHSA (m_e, c_e, k_e)", "eq. (4)-(6) in fmu_src/sp_ehsa/generator.py "
     "and drivetrain.py; checked against the FMU in Fig. 5"),
    ("Fig. 2", "electric circuit of the generator and load", "fmu_src/sp_ehsa/generator.py (R_i, L_i, R_c)"),
    ("Fig. 3", "equivalent mechanical system", "fmu_src/sp_ehsa/absorber.py (belt, rim, gear train, end stops)"),
    ("Fig. 4", "the Simscape model", "the SpEhsa FMU itself (fmus/SpEhsa.fmu)"),
    ("Fig. 6-8", "CAD design, prototype photograph, test bench", "the prototype parameter set "
     "(harness/bench.py) and the bench driver"),
    ("Fig. 18", "energy-management circuit (bridge, capacitor, battery)", "fmus/BatteryCircuit.fmu with "
     "SpEhsa load_mode 2; its dynamics are Fig. 19"),
]


def load(name):
    """The scenario module called ``name``."""
    return importlib.import_module(f"harness.scenarios.{name}")
