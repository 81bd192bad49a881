"""The fidelity table: every point where the paper, the authors' release and this implementation
differ, what each says or does, our default and the option for the other reading.

The table is data, ``config/paper/fidelity.csv`` (columns :data:`COLUMNS`), edited by hand; this
module reads it, checks it and renders it: ``docs/fidelity.md`` (:func:`to_markdown`, committed
and tested to match the data) and the workflow report's fidelity table (``raddqn fidelity``).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from ..data import data_file

__all__ = ["COLUMNS", "HEADERS", "default_fidelity_path", "load_fidelity", "to_markdown",
           "to_csv"]

COLUMNS = ("aspect", "paper", "release", "ours", "option")
#: the rendered tables' column headers
HEADERS = {"aspect": "aspect", "paper": "paper", "release": "authors' release",
           "ours": "ours (default)", "option": "option for the other reading"}
_NONE = "—"  # an empty cell: the source says nothing, or there is no option

INTRO = """# Fidelity: the paper, the authors' release and this implementation

Every point where the paper, the authors' released code and this implementation differ, or
where one of them is silent. Our default follows the release (the paper's numbers were
produced by it) and the paper's reading, where it differs, is an option: a field of
[`raddqn.agent.hyper.Hyper`](../src/raddqn/agent/hyper.py) (`--set KEY=VALUE` on the command line, `hyper:`
in [`config/config.yaml`](../config/config.yaml)) or another setting named in the last column.
"{none}" marks a source that says nothing, or no option.

This page is generated from [`config/paper/fidelity.csv`](../config/paper/fidelity.csv) by
`raddqn fidelity --format md --out docs/fidelity.md` (a test checks that they agree); the
workflow report shows the same table. Edit the CSV, not this page.

"""


def default_fidelity_path() -> Path:
    """The shipped ``config/paper/fidelity.csv``."""
    return data_file("paper", "fidelity.csv")


def load_fidelity(path=None) -> list[dict[str, str]]:
    """The table's rows as dicts of :data:`COLUMNS`; a bad file raises ``ValueError`` with one
    line naming the file, the row and the reason."""
    p = Path(path) if path is not None else default_fidelity_path()
    try:
        with open(p, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{p}: cannot read the fidelity table ({e})") from None
    except csv.Error as e:
        raise ValueError(f"{p}: not a readable CSV table ({e})") from None
    if not rows or tuple(rows[0]) != COLUMNS:
        raise ValueError(f"{p}: the header must be {','.join(COLUMNS)}")
    out, seen = [], set()
    for i, r in enumerate(rows[1:], start=2):
        if len(r) != len(COLUMNS):
            raise ValueError(f"{p}: line {i}: expected {len(COLUMNS)} fields, got {len(r)}")
        row = dict(zip(COLUMNS, (c.strip() for c in r), strict=True))
        if not row["aspect"] or not row["ours"]:
            raise ValueError(f"{p}: line {i}: aspect and ours must not be empty")
        if row["aspect"] in seen:
            raise ValueError(f"{p}: line {i}: aspect {row['aspect']!r} is listed twice")
        seen.add(row["aspect"])
        out.append(row)
    if not out:
        raise ValueError(f"{p}: the fidelity table has no rows")
    return out


def _cell(text: str) -> str:
    return (text or _NONE).replace("|", "\\|").replace("\n", " ")


def to_markdown(rows: list[dict[str, str]]) -> str:
    """``docs/fidelity.md``: an introduction and the table."""
    lines = ["| " + " | ".join(HEADERS[c] for c in COLUMNS) + " |",
             "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(_cell(r[c]) for c in COLUMNS) + " |" for r in rows]
    return INTRO.format(none=_NONE) + "\n".join(lines) + "\n"


def to_csv(rows: list[dict[str, str]]) -> str:
    """The report's table: the rendered headers, "—" in empty cells."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([HEADERS[c] for c in COLUMNS])
    w.writerows([[r[c] or _NONE for c in COLUMNS] for r in rows])
    return buf.getvalue()
