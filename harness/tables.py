"""The two table formats the harness writes: CSV files of results and Markdown tables
(the report, the generated docs). One writer each, so every file has the same dialect."""

import csv


def write_csv(path, header, rows):
    """Write a CSV file: the ``header`` row, then ``rows`` (iterables of cells, written
    as ``str`` does, floats the caller wants rounded already formatted). Excel dialect,
    CRLF line ends, as Python's ``csv`` writes them. Returns the path."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return path


def cell(text):
    """``text`` safe inside a Markdown table cell (a '|' would end the cell)."""
    return str(text).replace("|", "\\|")


def markdown_table(header, rows):
    """A GitHub-flavoured Markdown table of ``header`` and ``rows`` (cells as given:
    escape free text with ``cell``). Returns the lines joined by newlines."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)
