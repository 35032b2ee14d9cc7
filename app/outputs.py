"""The files a run is written to: the CSV of its time histories and JSON summaries.

One writer for the command line (`transzone solve`, `export`), the headless export
and the dashboard's download, so that every path writes the same columns, number
format and strict JSON: `write_csv` (a run's time histories, `CSV_COLUMNS`),
`write_table` (any table of equal-length columns: figure data, spectra, fields)
and `write_json`. The CSV columns (`CSV_COLUMNS`, SI units) and the JSON
conventions (non-finite numbers as null) are an interface users script against.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping

# Columns of the CSV written by `solve`, in order (SI units).
CSV_COLUMNS = ("t", "x", "Q", "w", "u", "w_dot", "u_dot", "P", "P_const")
CSV_FORMAT = "%.9e"


def jsonable(obj):
    """Plain JSON types: numpy scalars/arrays converted, tuples as lists,
    non-finite floats as None (so the file is strict JSON)."""
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if hasattr(obj, "tolist") and not isinstance(obj, (str, bytes)):
        obj = obj.tolist()  # numpy arrays and scalars
        if isinstance(obj, list):
            return jsonable(obj)
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if obj is None or isinstance(obj, (bool, int, str)):
        return obj
    return str(obj)


def csv_columns(columns: Mapping) -> tuple:
    """The CSV's columns: CSV_COLUMNS, then a sprung vehicle's u_<dof>, a_<dof>
    (as `solver.result.Result.columns` gives them, from the wheel up)."""
    extra = tuple(k for k in columns if k not in CSV_COLUMNS)
    return CSV_COLUMNS + extra


def write_csv(path, columns: dict) -> None:
    """Write `csv_columns(columns)` of `columns` (NaN as 'nan')."""
    import numpy as np

    names = csv_columns(columns)
    data = np.column_stack([np.asarray(columns[k], dtype=float) for k in names])
    np.savetxt(
        path,
        data,
        fmt=CSV_FORMAT,
        delimiter=",",
        header=",".join(names),
        comments="",
    )


def write_json(path, document: dict) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(jsonable(document), fh, indent=2, allow_nan=False)
        fh.write("\n")


def write_table(path, columns: Mapping, float_format: str = "%.9e") -> None:
    """CSV with a header row from equal-length columns (NaN as 'nan')."""
    import pandas as pd

    pd.DataFrame(dict(columns)).to_csv(
        path, index=False, float_format=float_format, na_rep="nan"
    )
