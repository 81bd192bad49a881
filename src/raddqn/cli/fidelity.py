"""``raddqn fidelity``: the fidelity table (paper, release, ours, option;
:mod:`raddqn.study.fidelity`) as Markdown or CSV."""

from __future__ import annotations

from pathlib import Path

from ..files import atomic_write
from ..study.fidelity import load_fidelity, to_csv
from ..study.fidelity import to_markdown as fidelity_markdown
from .common import UsageError

__all__ = ["cmd_fidelity"]


def cmd_fidelity(args) -> int:
    try:
        rows = load_fidelity(args.table)
    except ValueError as e:
        raise UsageError(str(e)) from None
    text = fidelity_markdown(rows) if args.format == "md" else to_csv(rows)
    if args.out:
        atomic_write(Path(args.out), lambda p: Path(p).write_text(text, encoding="utf-8"))
    else:
        print(text, end="")
    return 0
