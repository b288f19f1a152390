"""Generated documentation tables: every FMU's variables and parameters, from the same
tables the FMUs are built from, so the docs cannot drift from the code.

Each FMU's page (``PAGES``: SpEhsa's is the README, the others ``docs/<fmu>.md``) holds
blocks ``<!-- BEGIN name -->`` ... ``<!-- END name -->``, named ``<fmu>-variables`` and
``<fmu>-parameters`` (fmu in lower case); ``python -m harness docs`` rewrites them, and
a test fails when one is stale.
"""

import importlib
import math
import re
from pathlib import Path

from harness.build import MODELS
from harness.tables import cell, markdown_table

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
#: FMU -> the page that documents it
PAGES = {
    "SpEhsa": README,
    "Motorcycle4Dof": ROOT / "docs" / "motorcycle.md",
    "BatteryCircuit": ROOT / "docs" / "battery.md",
    "RoadProfile": ROOT / "docs" / "road.md",
}


def _range(p):
    """The valid range of a parameter; an integer's bounds in full (``%g`` would round
    2147483647 to 2.14748e+09)."""
    if p.kind == "integer" and math.isfinite(p.lo) and math.isfinite(p.hi):
        return f"[{int(p.lo)}, {int(p.hi)}]"
    return p.range_text()


def parameter_table(table):
    """Markdown table: name, value, unit, range, meaning, provenance."""
    return markdown_table(("name", "value", "unit", "range", "meaning", "source"),
                          ([f"`{p.name}`", p.value if p.kind == "integer" else f"{p.value:g}", p.unit,
                            _range(p), cell(p.description), cell(p.source)] for p in table))


def variable_table(variables):
    """Markdown table of inputs, outputs and calculated parameters."""
    return markdown_table(("name", "causality", "unit", "meaning"),
                          ([f"`{v.name}`", v.causality, v.unit, cell(v.description)] for v in variables))


def fmu_blocks(model):
    """name -> generated Markdown of ``model``'s two blocks, from its slave module's
    ``VARIABLES`` and ``TABLE``."""
    slave = importlib.import_module(f"fmu_src.{model}")
    key = model.lower()
    return {f"{key}-variables": variable_table(slave.VARIABLES),
            f"{key}-parameters": parameter_table(slave.TABLE)}


def blocks(path=README):
    """name -> generated Markdown of every block of the page ``path``."""
    out = {}
    for model in MODELS:
        if PAGES[model] == path:
            out.update(fmu_blocks(model))
    return out


def render(text, generated):
    """``text`` with every known block replaced by its generated content."""
    for name, body in generated.items():
        pattern = re.compile(rf"(<!-- BEGIN {re.escape(name)} -->\n).*?(<!-- END {re.escape(name)} -->)", re.S)
        if not pattern.search(text):
            raise KeyError(f"page has no block {name}")
        text = pattern.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text)
    return text


def stale():
    """The pages whose generated blocks differ from their text."""
    pages = sorted(set(PAGES.values()))
    return [p for p in pages if render(p.read_text(), blocks(p)) != p.read_text()]


def update_page(path):
    """Rewrite the generated blocks of one page in place; True if it changed."""
    old = path.read_text()
    new = render(old, blocks(path))
    if new != old:
        path.write_text(new)
    return new != old


def update_readme(path=README):
    """Rewrite the generated blocks of the README in place; True if it changed."""
    return update_page(path)


def update_all():
    """Rewrite every page's generated blocks; returns the pages that changed."""
    return [p for p in sorted(set(PAGES.values())) if update_page(p)]
