"""The one reader of sitl's line-oriented input files (a bathymetry grid, an ice canopy).

One statement a line, words separated by spaces or commas, ``#`` starts a comment; every
statement is handed over with ``where`` ("path:line"), so a format's parser names the bad line
in its own error type.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path


def statements(path: str | Path, error: type[ValueError], what: str) -> Iterator[tuple[str, list[str]]]:
    """(``where``, words) of every non-empty line of ``path``; ``error`` when it cannot be read."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise error(f"cannot read {what} file {path}: {exc.strerror}") from None
    for number, raw in enumerate(text.splitlines(), start=1):
        words = raw.split("#", 1)[0].replace(",", " ").split()
        if words:
            yield f"{path}:{number}", words


def numbers(words: list[str], where: str, error: type[ValueError]) -> list[float]:
    """The words as finite floats, or ``error`` naming the line."""
    try:
        values = [float(w) for w in words]
    except ValueError:
        raise error(f"{where}: not a number in {' '.join(words)!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise error(f"{where}: numbers must be finite")
    return values
