"""What the reference-table generators share: a cell's text and the table file with its provenance header.

Imported by ``make_euroncap_reference.py`` and ``make_crashmetrics_reference.py`` (run as scripts, each in a
venv of its own, so this file sits beside them and needs only the standard library).
"""

from __future__ import annotations

import csv
import numbers


def cell(v) -> str:
    """A value as the tables write it: None empty, a boolean ``True``/``False``, a number as ``repr(float)``."""
    if v is None:
        return ""
    if isinstance(v, bool) or type(v).__name__ == "bool_":
        return str(bool(v))
    if isinstance(v, numbers.Real):
        return repr(float(v))
    return str(v)


def write_table(path, header: list[str], columns, rows) -> None:
    """Write ``header`` (comment lines, each starting with ``#``), the ``columns`` and one line per row dict."""
    with open(path, "w", newline="") as f:
        for line in header:
            f.write(line + "\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(columns)
        for r in rows:
            w.writerow([cell(r.get(c)) for c in columns])
    print(f"wrote {len(rows)} rows to {path}")
