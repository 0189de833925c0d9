"""CSV with a commented header: each column's unit and description, then provenance.

Every header line starts with ``#``; read with ``comment="#"`` (astropy:
``Table.read(path, format="ascii.csv", comment="#")``; pandas: ``pandas.read_csv(path,
comment="#")``).  A text value holding ``#`` is quoted, so that neither reader takes it,
or the rest of its line, for a comment.
"""

from __future__ import annotations

import csv
import io
import json

from .files import write_text

__all__ = ["csv_comments", "write_csv"]


def csv_comments(table, provenance):
    """The header lines (without ``#``) of a table's CSV.

    Parameters
    ----------
    table : astropy.table.Table
        Columns with their ``unit`` and ``description`` (either may be None).
    provenance : dict
        ``{key: value}`` lines after the columns' (dicts and lists as JSON, one line).

    Returns
    -------
    list of str
        ``columns (name: unit: description)``, a line per column, ``provenance``, a line
        per key.
    """
    lines = ["columns (name: unit: description; no unit: empty)"]
    for name in table.colnames:
        col = table[name]
        unit = "" if col.unit is None else col.unit.to_string()
        lines.append(f"{name}: {unit}: {_one_line(col.description or '')}")
    lines.append("provenance")
    for k, v in provenance.items():
        v = json.dumps(v, default=str) if isinstance(v, dict | list) else v
        lines.append(f"{k}: {_one_line(str(v))}")
    return lines


def _one_line(text):
    return " ".join(str(text).split())


def write_csv(table, path, comments=()):
    """Write ``table`` as CSV (astropy's ``ascii.csv`` values) under ``# `` comment lines,
    atomically.

    Parameters
    ----------
    table : astropy.table.Table
    path : str or path-like
    comments : sequence of str
        Header lines (:func:`csv_comments`); line breaks in them are replaced by spaces.
    """
    body = io.StringIO()
    table.write(body, format="ascii.csv")
    rows = csv.reader(io.StringIO(body.getvalue()))
    lines = [f"# {_one_line(c)}".rstrip() for c in comments]
    lines += [",".join(_field(v) for v in row) for row in rows]
    write_text("\n".join(lines) + "\n", path)


def _field(value):
    """A CSV field, quoted where it must be: a separator, quote or line break in it (as
    the csv module), or a ``#`` (a comment to astropy and pandas)."""
    if any(c in value for c in ',"\r\n#'):
        return '"' + value.replace('"', '""') + '"'
    return value
