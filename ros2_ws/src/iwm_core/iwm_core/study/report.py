"""A study's results on disk: the tidy table as Parquet and CSV (pyarrow); its summary plots are
``plots.plot_study``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["write_table"]

def write_table(rows: list[dict[str, Any]], out: Path) -> list[Path]:
    """results.parquet and results.csv, one row per run and segment."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist(rows)
    pq.write_table(table, out / "results.parquet")
    pacsv.write_csv(table, out / "results.csv")
    return [out / "results.parquet", out / "results.csv"]
