"""Paper-vs-ours results: one ``Section`` per figure or table, written as Markdown
(``results/report.md``) and CSV, and printed as a table on the terminal."""

import math
import os
from pathlib import Path

from harness.tables import markdown_table, write_csv


#: ``ours`` of a row whose run failed (``harness.sweep.Failure``); its verdict is FAILED
FAILED = "FAILED"
#: ``ours`` of a row whose runs left the model's physical envelope (an FMU refused the
#: state as beyond what it is written for): no number; the verdict is OUT where the
#: paper has one, "-" where it has none
OUTSIDE = "outside the model"


class Row:
    """One compared quantity. ``paper`` may be None (no number in the paper);
    ``tol`` is the stated tolerance on |ours - paper| in ``tol_kind`` ("%" or "abs");
    ``ours`` is ``FAILED`` when the run behind it failed."""

    def __init__(self, quantity, paper, ours, unit="", tol=None, tol_kind="%", note=""):
        self.quantity = quantity
        self.paper = paper
        self.ours = ours
        self.unit = unit
        self.tol = tol
        self.tol_kind = tol_kind
        self.note = note

    @property
    def deviation(self):
        """(ours - paper, percent of paper) or (None, None)."""
        if self.paper is None or self.ours is None or isinstance(self.ours, str):
            return None, None
        d = self.ours - self.paper
        return d, (100.0 * d / self.paper if self.paper else math.nan)

    @property
    def verdict(self):
        """"ok", "OUT", "FAILED" (no result: its run failed) or "-" (no tolerance stated,
        or no paper number for a row outside the model)."""
        if self.ours == FAILED:
            return FAILED
        if self.ours == OUTSIDE:
            return "-" if self.paper is None else "OUT"
        d, pct = self.deviation
        if self.tol is None or d is None:
            return "-"
        return "ok" if (abs(pct) if self.tol_kind == "%" else abs(d)) <= self.tol else "OUT"


class Section:
    """The result of one scenario."""

    def __init__(self, name, title, command, parameters=""):
        self.name = name
        self.title = title
        self.command = command
        self.parameters = parameters
        self.rows = []
        self.figures = []
        self.notes = []
        self.wall_time = None

    def add(self, *args, **kwargs):
        """Add a ``Row``; returns it."""
        row = Row(*args, **kwargs)
        self.rows.append(row)
        return row

    def note(self, text):
        """Add a paragraph of explanation."""
        self.notes.append(text)


def _num(x):
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    if x == 0 or 1e-3 <= abs(x) < 1e5:
        return f"{x:.4g}"
    return f"{x:.3e}"


def _tol(row):
    if row.tol is None:
        return "-"
    return f"{row.tol:g} %" if row.tol_kind == "%" else f"{row.tol:g} {row.unit}"


#: the columns of a section's table in report.md
REPORT_COLUMNS = ("quantity", "paper (or reference)", "ours", "unit", "deviation", "tolerance", "verdict", "note")


def _report_row(r):
    d, pct = r.deviation
    dev = "-" if d is None else f"{_num(d)} ({pct:+.1f} %)"
    return [r.quantity, _num(r.paper), _num(r.ours), r.unit, dev, _tol(r), r.verdict, r.note]


def section_markdown(sec, base=Path(".")):
    """Markdown text of one section."""
    lines = [f"## {sec.title}", "", f"Command: `{sec.command}`" + (
        f" ({sec.wall_time:.1f} s)" if sec.wall_time is not None else ""), ""]
    if sec.parameters:
        lines += [f"Parameters: {sec.parameters}", ""]
    if sec.rows:
        lines += [markdown_table(REPORT_COLUMNS, (_report_row(r) for r in sec.rows)), ""]
    for fig in sec.figures:
        # links relative to the directory the Markdown file is written to (``base``)
        rel = Path(os.path.relpath(Path(fig).resolve(), Path(base).resolve()))
        lines += [f"![{sec.name}]({rel.as_posix()})", ""]
    for n in sec.notes:
        lines += [n, ""]
    return "\n".join(lines)


def print_section(sec):
    """Terminal table: paper number, ours, difference."""
    print(f"\n{sec.title}")
    w = max([len(r.quantity) for r in sec.rows] + [8])
    print(f"  {'quantity':<{w}}  {'paper':>11}  {'ours':>11}  {'diff':>10}  verdict")
    for r in sec.rows:
        d, pct = r.deviation
        diff = "" if d is None else f"{pct:+.1f} %"
        print(f"  {r.quantity:<{w}}  {_num(r.paper):>11}  {_num(r.ours):>11}  {diff:>10}  {r.verdict}"
              + (f"  {r.unit}" if r.unit else ""))


def write_rows_csv(sec, path):
    """The rows of a section as CSV."""
    write_csv(path, ["quantity", "paper", "ours", "unit", "deviation_pct", "tolerance", "verdict", "note"],
              ([r.quantity, r.paper, r.ours, r.unit, r.deviation[1], _tol(r), r.verdict, r.note] for r in sec.rows))


def _fmus_used():
    """Which FMUs the runs used (``harness.fmus.variant()``), in words."""
    from harness import fmus
    if fmus.variant() == "native":
        return ("native SpEhsa and BatteryCircuit (fmus/native/fmi2/, systems/MotorcycleEhsaNative.ssp), "
                "Python RoadProfile and Motorcycle4Dof (--native)")
    return "Python (fmus/, systems/MotorcycleEhsa.ssp)"


def write_report(sections, out_dir, total_time, quick, without_results=()):
    """results/report.md with every section, in order; ``without_results`` lists
    (figure, what it shows, where the project has it) for the paper's figures that have
    nothing to compute."""
    out_dir = Path(out_dir)
    parts = ["# SP-EHSA: the paper's validations, reproduced", "",
             f"Mode: {'quick (reduced lengths)' if quick else 'full'}; FMUs: {_fmus_used()}; "
             f"total wall time {total_time:.1f} s.",
             "", "Each section: the command that produced it, the parameter set, our numbers beside "
             "the paper's, the deviation and whether it is inside the stated tolerance. Where the "
             "paper gives no number, the 'paper' column holds the reference the row is checked "
             "against (the paper's equation with our parameters, a finer step, ...), and the note "
             "says which.", ""]
    parts += ["Sections: " + "; ".join(sec.title.split(":")[0] for sec in sections) + ".", ""]
    if without_results:
        parts += ["Figures of the paper with no result to compute (diagrams and photographs):", ""]
        parts += [f"- {fig}: {what}. Here: {where}." for fig, what, where in without_results]
        parts.append("")
    for sec in sections:
        parts.append(section_markdown(sec, out_dir))
    path = out_dir / "report.md"
    path.write_text("\n".join(parts))
    return path
