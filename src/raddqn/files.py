"""Writing a file whole or not at all (:func:`atomic_write`), for every layer: a run's files,
tables (:func:`write_table`), figures, floor files and manifests.

A module of the base layer with nothing but the standard library, so that the commands that
write a small file (``raddqn floors generate --out``) load no more than they use.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["atomic_write", "write_table"]


def atomic_write(path: Path, write) -> None:
    """Call ``write(tmp_path)`` then rename the temporary file onto ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_table(df, path) -> None:
    """Write a table (a pandas DataFrame) as CSV, gzip-compressed when the name ends in .gz,
    atomically."""
    comp = "gzip" if str(path).endswith(".gz") else None
    atomic_write(Path(path), lambda t: df.to_csv(t, index=False, compression=comp,
                                                 float_format="%.10g"))
