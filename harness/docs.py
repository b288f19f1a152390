"""Generated README tables: each FMU's variables and parameters, from the same tables
the FMUs are built from, so the README cannot drift from the code.

The README holds blocks ``<!-- BEGIN name -->`` ... ``<!-- END name -->``;
``python -m harness docs`` rewrites them, and a test fails when one is stale.
"""

import importlib
import re
from pathlib import Path

from harness.tables import cell, markdown_table

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"


def parameter_table(table):
    """Markdown table: name, value, unit, range, meaning, provenance."""
    return markdown_table(("name", "value", "unit", "range", "meaning", "source"),
                          ([f"`{p.name}`", p.value if p.kind == "integer" else f"{p.value:g}", p.unit,
                            p.range_text(), cell(p.description), cell(p.source)] for p in table))


def variable_table(variables):
    """Markdown table of inputs, outputs and calculated parameters."""
    return markdown_table(("name", "causality", "unit", "meaning"),
                          ([f"`{v.name}`", v.causality, v.unit, cell(v.description)] for v in variables))


def blocks():
    """name -> generated Markdown of every README block."""
    out = {}
    slave = importlib.import_module("fmu_src.SpEhsa")
    out["spehsa-variables"] = variable_table(slave.VARIABLES)
    out["spehsa-parameters"] = parameter_table(slave.TABLE)
    return out


def render(text, generated):
    """``text`` with every known block replaced by its generated content."""
    for name, body in generated.items():
        pattern = re.compile(rf"(<!-- BEGIN {re.escape(name)} -->\n).*?(<!-- END {re.escape(name)} -->)", re.S)
        if not pattern.search(text):
            raise KeyError(f"README has no block {name}")
        text = pattern.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text)
    return text


def update_readme(path=README):
    """Rewrite the generated blocks of the README in place; True if it changed."""
    old = path.read_text()
    new = render(old, blocks())
    if new != old:
        path.write_text(new)
    return new != old
