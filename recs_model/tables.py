"""Rows of results as CSV text: the one cell format of every table the package writes.

Numbers with 10 significant digits, None as an empty cell, booleans as true/false, a cell
holding a comma, quote or line break quoted. Pure text, importing nothing of the package,
so a result may offer its own CSV without reaching up into :mod:`recs_model.report`.
"""

from __future__ import annotations


def csv_value(value) -> str:
    """One value as CSV text, unquoted (None: empty; numbers: 10 significant digits)."""
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "true" if value else "false"
    return format(float(value), ".10g")


def csv_cell(value) -> str:
    """:func:`csv_value`, quoted where it holds a comma, a quote or a line break."""
    text = csv_value(value)
    if any(ch in text for ch in ',"\n'):  # a reason is prose and may hold a comma
        return '"' + text.replace('"', '""') + '"'
    return text


def table_csv_text(names, rows) -> str:
    """CSV of ``rows`` (dicts) with the columns ``names`` in order (numbers with 10
    significant digits, None as an empty cell, booleans as true/false)."""
    names = list(names)
    lines = [",".join(names)]
    for values in rows:
        lines.append(",".join(csv_cell(values.get(name)) for name in names))
    return "\n".join(lines) + "\n"
