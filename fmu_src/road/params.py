"""The RoadProfile parameter table: every value, its unit, its range and where it comes from.

Defaults: the paper's headline case (Section V: type B road at 60 km/h). Spatial
frequencies n are in cycles per metre ("1/m"). Sources start with "paper" (the
section; for ISO 8608 the paper names the standard, the values are the standard's)
or "assumed" (with the reason and a plausible range).
"""

from ..params_table import Param, defaults

INF = float("inf")
INT_MAX = 2 ** 31 - 1

TABLE = [
    # --- what road ---
    Param("mode", 0, "1", "0: random ISO 8608 road, 1: circular speed bump, 2: point obstacle (cleat), 3: flat",
          "paper V: ISO 8608 roads (Table I), speed reducer (Table II), point obstacle (Fig. 17)",
          0, 3, kind="integer",
          items=(("random", "random ISO 8608 road"), ("bump", "circular speed bump (FOM/3053/2008)"),
                 ("cleat", "raised-cosine point obstacle"), ("flat", "flat road"))),
    Param("road_class", 2, "1", "ISO 8608 road class, 1 = A .. 8 = H (mode 0)",
          "paper V: classes A-E in Table I; B is the headline case (19.68 W at 60 km/h)",
          1, 8, kind="integer",
          items=tuple((c, f"ISO 8608 class {c}: Gd(n0) = {16 * 4 ** k:g}e-6 m^3")
                      for k, c in enumerate("ABCDEFGH"))),
    Param("seed", 1, "1", "seed of the random phases (mode 0): same seed, same road",
          "assumed: any integer in [0, 2^31-1]; phases from Python's random.Random(seed)",
          0, INT_MAX, kind="integer"),
    Param("speed", 60.0, "km/h", "constant forward speed of the vehicle",
          "paper V: 20-100 km/h (Table I), 10-20 km/h over the bump (Table II); 60 km/h headline",
          0.0, 400.0, lo_open=True),
    Param("wheelbase", 1.30, "m", "distance from front to rear wheel contact point",
          "assumed: the paper gives no motorcycle data; Motorcycle4Dof's wheelbase (mid-size road"
          " motorcycle, range 1.3-1.6 m), so the two FMUs agree without an override",
          0.0, 10.0, lo_open=True),
    # --- random road (mode 0) ---
    Param("n_min", 0.011, "1/m", "lowest spatial frequency of the random road (mode 0)",
          "paper V: ISO 8608 classification (cited as ISO 8606); the standard's band 0.011-2.83 cycles/m", 0.0, 100.0, lo_open=True),
    Param("n_max", 2.83, "1/m", "highest spatial frequency of the random road (mode 0)",
          "paper V: ISO 8608 classification (cited as ISO 8606); the standard's band 0.011-2.83 cycles/m", 0.0, 100.0, lo_open=True),
    Param("waviness", 2.0, "1", "exponent w of Gd(n) = Gd(n0) (n/n0)^-w (mode 0)",
          "paper V: ISO 8608 classification, w = 2; measured roads 1.5-3 (Cebon 1999)", 1.0, 4.0),
    Param("length", 1000.0, "m", "distance the front wheel travels before the random road repeats (mode 0)",
          "assumed: 1000 m (36 s at 100 km/h, 180 s at 20 km/h); initialisation time grows with length/dx",
          0.0, 1.0e6, lo_open=True),
    Param("dx", 0.05, "m", "largest spacing of the interpolation grid (mode 0); rounded down to N = 2^k points",
          "assumed numerics: Hermite height error about (2 pi n_max dx)^4/384 of the amplitude at n_max (2e-3 at 0.05 m); dx_grid is up to 2x finer",
          0.0, 1.0, lo_open=True),
    Param("ramp", 0.0, "m", "distance over which the random road fades in from flat (mode 0); 0: none",
          "assumed: 0 is the plain ISO profile; 5-20 m lets a vehicle start at equilibrium on z = 0",
          0.0, 1.0e6),
    # --- discrete obstacles (modes 1, 2) ---
    Param("x_obstacle", 2.0, "m", "distance from the front wheel's start to the obstacle's leading edge (modes 1, 2)",
          "assumed: both wheels start on flat road; 0.72 s to reach it at 10 km/h", 0.0, 1.0e6),
    Param("bump_length", 0.300, "m", "chord (length along the road) of the circular speed bump (mode 1)",
          "paper V: FOM/3053/2008 speed reducer, circular profile 300 mm wide", 0.0, 10.0, lo_open=True),
    Param("bump_height", 0.075, "m", "height (sagitta) of the circular speed bump (mode 1)",
          "paper V: FOM/3053/2008 speed reducer, 75 mm high", 0.0, 1.0, lo_open=True),
    Param("cleat_length", 0.100, "m", "length of the raised-cosine point obstacle (mode 2)",
          "assumed: the paper gives no dimensions for Fig. 17; short against the tyre contact, range 0.02-0.5 m",
          0.0, 10.0, lo_open=True),
    Param("cleat_height", 0.020, "m", "height of the raised-cosine point obstacle (mode 2)",
          "assumed: the class of ride-test cleats, range 0.005-0.05 m", 0.0, 1.0, lo_open=True),
]

BY_NAME = {p.name: p for p in TABLE}
DEFAULTS = defaults(TABLE)


def table_markdown(table=TABLE):
    """The parameter table as Markdown rows (name, default, unit, range, meaning, source),
    for docs/road.md."""
    lines = ["| name | default | unit | range | meaning | source |",
             "|---|---|---|---|---|---|"]
    for p in table:
        value = f"{p.value:d}" if p.kind == "integer" else f"{p.value:g}"
        rng = f"{p.lo:d} .. {p.hi:d}" if p.kind == "integer" else p.range_text()
        lines.append(f"| `{p.name}` | {value} | {p.unit} | {rng} | {p.description} | {p.source} |")
    return "\n".join(lines)
