"""The campaign's result table and its summary per grid cell.

Rows are appended to a JSON-lines journal (``runs.jsonl``, flushed and fsynced
per row) as runs finish; the Parquet table (and the CSV) is written from the
journal, so an interrupted campaign keeps every finished row and ``--resume``
reads them back.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

JOURNAL = "runs.jsonl"
TABLE = "results.parquet"
CSV = "results.csv"


class Journal:
    def __init__(self, out_dir: Path):
        self.path = Path(out_dir) / JOURNAL

    def rows(self) -> list[dict]:
        """The rows written so far (a line cut short by a crash is left out)."""
        if not self.path.is_file():
            return []
        rows = []
        for line in self.path.read_text().splitlines():
            try:
                rows.append(json.loads(line))
            except ValueError:
                continue
        return rows

    def append(self, row: dict) -> None:
        with open(self.path, "a") as f:
            f.write(json.dumps(row, default=_json_default) + "\n")
            f.flush()
            os.fsync(f.fileno())


def _json_default(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    return str(v)


def write_table(rows: list[dict], out_dir: Path, csv: bool = False) -> Path:
    """results.parquet (and results.csv) with one row per run; columns are the union over rows."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    columns: dict[str, None] = {}
    for row in rows:
        columns.update(dict.fromkeys(row))
    data = {c: [_cell(row.get(c)) for row in rows] for c in columns}
    table = pa.table({c: pa.array(v, type=_arrow_type(v)) for c, v in data.items()})
    path = Path(out_dir) / TABLE
    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    if csv:
        pacsv.write_csv(table, Path(out_dir) / CSV)
    return path


def _cell(v):
    return None if isinstance(v, float) and math.isnan(v) else v


def _arrow_type(values: list):
    import pyarrow as pa

    kinds = {type(v) for v in values if v is not None}
    if kinds <= {bool}:
        return pa.bool_()
    if kinds <= {int}:
        return pa.int64()
    if kinds <= {int, float}:
        return pa.float64()
    return pa.string()


def read_table(out_dir: Path) -> list[dict]:
    import pyarrow.parquet as pq
    return pq.read_table(Path(out_dir) / TABLE).to_pylist()


def _stats(values: list[float], worst_is_min: bool) -> dict:
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if not len(v):
        return {"mean": math.nan, "p95": math.nan, "worst": math.nan}
    return {"mean": float(v.mean()), "p95": float(np.percentile(v, 5 if worst_is_min else 95)),
            "worst": float(v.min() if worst_is_min else v.max())}


def criteria_of(rows: list[dict]) -> dict:
    """Criterion name -> its limits ({"max": ..} and/or {"min": ..}), over the rows."""
    out: dict = {}
    for row in rows:
        out.update(json.loads(row.get("criteria") or "{}"))
    return out


def summarize(rows: list[dict]) -> list[dict]:
    """Per grid cell: runs, passed, pass_rate, and <criterion>_mean/_p95/_worst (worst and p95 on the
    failing side: the highest for a maximum, the lowest for a minimum)."""
    cells: dict[str, list] = {}
    for row in rows:
        cells.setdefault(row["cell"], []).append(row)
    crits = criteria_of(rows)
    out = []
    for label, group in cells.items():
        s = {"cell": label, "runs": len(group), "passed": sum(1 for r in group if r["ok"]),
             "failed": sum(1 for r in group if not r["ok"])}
        s["pass_rate"] = s["passed"] / s["runs"]
        for name, limits in crits.items():
            stats = _stats([r.get(name) for r in group], worst_is_min="max" not in limits)
            s.update({f"{name}_{k}": v for k, v in stats.items()})
        out.append(s)
    return out


def overall(rows: list[dict]) -> dict:
    """One cell's figures over every row (the `auv run --seeds` line)."""
    s = summarize([{**r, "cell": "all"} for r in rows])
    return s[0] if s else {"runs": 0, "passed": 0, "failed": 0, "pass_rate": math.nan}
