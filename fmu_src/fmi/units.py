"""SI units used by the FMUs, as BaseUnit exponents (the same in FMI 2.0 and 3.0), and
the display units defined on them.

The modelDescription gets one <Unit> per unit string used by a variable, with a
<DisplayUnit> for each display unit a variable of that unit names; the generator
(harness/model_description.py) refuses a unit or display unit that is not listed here.
"""

# exponents of kg, m, s, A, K, mol, cd, rad
UNITS = {
    "1": {},
    "s": {"s": 1},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "km/h": {"m": 1, "s": -1, "factor": 1.0 / 3.6},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m/A": {"kg": 1, "m": 2, "s": -2, "A": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
    "V.s/rad": {"kg": 1, "m": 2, "s": -2, "A": -1, "rad": -1},
    "A": {"A": 1},
    "A.h": {"A": 1, "s": 1, "factor": 3600.0},
    "C": {"A": 1, "s": 1},
    "F": {"kg": -1, "m": -2, "s": 4, "A": 2},
    "Ohm": {"kg": 1, "m": 2, "s": -3, "A": -2},
    "H": {"kg": 1, "m": 2, "s": -2, "A": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
    "J": {"kg": 1, "m": 2, "s": -2},
    "m3": {"m": 3},
    "1/m": {"m": -1},
    "K": {"K": 1},
}

#: display units: name -> (unit it is defined on, factor), display value = factor * value.
#: A variable's value stays in its unit (the contract); hosts show it in the display unit.
DISPLAY_UNITS = {
    "mm": ("m", 1000.0),     # strokes, sag, travel, backlash, belt stretch: written in mm everywhere
}
