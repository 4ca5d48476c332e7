"""Reading and writing the pipeline's tidy Parquet tables, reproducibly and atomically.

Every table is written with pyarrow, without the pandas index, with fixed
compression and a fixed row-group size, to a temporary name in the target
folder and then renamed, so a run that is killed never leaves a truncated
file under the final name and two runs write byte-identical files.

Every table also carries its provenance (:mod:`flexstudy.provenance`) under the schema metadata key
``flexstudy.provenance``: the package and library versions, and, in a workflow job, the git commit,
the digests of the configuration and of the arm files it depends on, the engine settings and the rule.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from .cache import write_atomic
from .errors import NumericalError
from .provenance import PROVENANCE_KEY, job_provenance, read_provenance

__all__ = ["write_parquet", "read_parquet", "read_metadata", "read_provenance", "write_text", "check_finite_table",
           "setup_logging"]


def check_finite_table(df: pd.DataFrame, name: str, allow_null: tuple = (), null_ok: pd.DataFrame | None = None) -> None:
    """Raise :class:`NumericalError` if a numeric column holds NaN or inf where it may not.

    Parameters
    ----------
    df : DataFrame
    name : str
        The table's name (file), for the message.
    allow_null : tuple of str
        Columns allowed to hold nulls anywhere (besides the papers' reference columns
        ``paper_*``, ``*_paper``, ``rel_dev*``, which are empty where a paper prints nothing).
    null_ok : DataFrame of bool, optional
        Cell by cell: where True a null is allowed (e.g. a coordinate the arm of that row does
        not have); its index and columns are aligned with ``df`` (missing means False).

    Raises
    ------
    NumericalError
        Naming the column and the number of offending values; an inf is never allowed.
    """
    ok = None if null_ok is None else null_ok.reindex(index=df.index, columns=df.columns, fill_value=False)
    for col in df.columns:
        s = df[col]
        if pd.api.types.is_numeric_dtype(s) and not pd.api.types.is_bool_dtype(s):
            vals = pd.to_numeric(s, errors="coerce").astype(float)
            bad = ~vals.map(lambda v: v == v and abs(v) != float("inf"))
            if col in allow_null or col.startswith("paper_") or col.endswith("_paper") or col.startswith("rel_dev"):
                bad &= s.notna()
            elif ok is not None:
                bad &= ~(s.isna() & ok[col].astype(bool))
            if bad.any():
                raise NumericalError(f"{name}: column `{col}` holds {int(bad.sum())} non-finite value(s)")


def write_parquet(df: pd.DataFrame, path, metadata: dict | None = None, allow_null: tuple = (),
                  null_ok: pd.DataFrame | None = None) -> None:
    """Write ``df`` to ``path`` deterministically and atomically.

    Parameters
    ----------
    df : DataFrame
        Tidy table; its index is dropped.
    path : str or Path
    metadata : dict, optional
        JSON-serializable key-value pairs stored in the Parquet schema metadata
        under ``flexstudy`` (units, diagnostics); the provenance
        (:func:`flexstudy.provenance.job_provenance`) goes under ``flexstudy.provenance``.
    allow_null : tuple of str
        Columns allowed to hold nulls (see :func:`check_finite_table`).
    null_ok : DataFrame of bool, optional
        Cells allowed to hold nulls (see :func:`check_finite_table`).
    """
    path = Path(path)
    check_finite_table(df, str(path), allow_null, null_ok)
    table = pa.Table.from_pandas(df.reset_index(drop=True), preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta.pop(b"pandas", None)
    if metadata:
        meta[b"flexstudy"] = json.dumps(metadata, sort_keys=True, default=float).encode()
    meta[PROVENANCE_KEY] = json.dumps(job_provenance(), sort_keys=True).encode()
    table = table.replace_schema_metadata(meta)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        pq.write_table(table, tmp, compression="zstd", compression_level=3, row_group_size=1 << 20,
                       use_dictionary=False, write_statistics=True)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_parquet(path) -> pd.DataFrame:
    """Read a table written by :func:`write_parquet`."""
    return pq.read_table(path).to_pandas()


def read_metadata(path) -> dict:
    """Return the ``flexstudy`` metadata of a Parquet file."""
    meta = pq.read_schema(path).metadata or {}
    raw = meta.get(b"flexstudy")
    return json.loads(raw) if raw else {}


def write_text(text: str, path) -> None:
    """Write a text file atomically (:func:`flexstudy.cache.write_atomic`)."""
    write_atomic(path, text)


def setup_logging(path):
    """Send log records of flexstudy (INFO and above) to ``path``; return the ``flexstudy`` logger."""
    import logging

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    handler = logging.FileHandler(path, mode="w")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    logger = logging.getLogger("flexstudy")
    logger.handlers[:] = [handler]
    logger.setLevel(logging.INFO)
    logger.propagate = False
    return logger
