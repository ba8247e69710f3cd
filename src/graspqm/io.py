"""Atomic writes and small readers shared by every stage.

Every output is written to a temporary file beside its target and renamed into
place, so an interrupted run never leaves a half-written table that looks finished.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Iterator

import yaml

from .errors import InputError


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    # mkstemp makes the file owner-only; give outputs the usual umask-derived mode.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


@contextlib.contextmanager
def atomic_dir(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; it replaces ``path`` on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    try:
        yield tmp
        if path.exists():
            shutil.rmtree(path)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)


@contextlib.contextmanager
def scratch_dir() -> Iterator[Path]:
    """Yield a temporary folder, removed afterwards (for files nobody asked to keep)."""
    with tempfile.TemporaryDirectory() as d:
        yield Path(d)


def write_parquet(df, path: str | os.PathLike) -> None:
    """Write a DataFrame to Parquet atomically (no index)."""
    with atomic_path(path) as tmp:
        df.to_parquet(tmp, index=False)


def write_json(obj: Any, path: str | os.PathLike) -> None:
    """Write JSON atomically, sorted keys, numpy scalars/arrays converted."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=True, default=_json_default) + "\n")


def write_text(text: str, path: str | os.PathLike) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


#: Said of every unreadable file a workflow rule may have written.
REMAKE_HINT = "if the workflow wrote it, delete it and rerun snakemake, which makes it again"


def read_parquet(path: str | os.PathLike, columns: list[str] | None = None):
    """Read a Parquet table; a missing, truncated or corrupt file is an :class:`InputError` naming it.

    Parameters
    ----------
    path : path-like
    columns : list of str, optional
        Read only these; a file lacking one of them is an error naming the columns.
    """
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    if not path.is_file():
        raise InputError(path, "file not found")
    try:
        schema = pq.read_schema(path)
    except (pa.ArrowException, OSError) as e:
        raise InputError(path, f"unreadable Parquet file, truncated or corrupt ({type(e).__name__}: {e}); "
                         f"{REMAKE_HINT}") from None
    if columns is not None:
        missing = [c for c in columns if c not in schema.names]
        if missing:
            raise InputError(path, f"table lacks column(s) {missing}; {REMAKE_HINT}", key="columns")
    try:
        return pd.read_parquet(path, columns=columns)
    except (pa.ArrowException, OSError) as e:
        raise InputError(path, f"unreadable Parquet file, truncated or corrupt ({type(e).__name__}: {e}); "
                         f"{REMAKE_HINT}") from None


def read_csv(path: str | os.PathLike, **kwargs):
    """``pandas.read_csv``; a missing, empty or malformed file is an :class:`InputError` naming it."""
    import pandas as pd

    try:
        return pd.read_csv(path, **kwargs)
    except FileNotFoundError:
        raise InputError(path, "file not found") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
        raise InputError(path, f"unreadable CSV file ({type(e).__name__}: {e}); {REMAKE_HINT}") from None


def read_json(path: str | os.PathLike) -> Any:
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise InputError(path, "file not found") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InputError(path, f"not valid JSON ({e}); {REMAKE_HINT}") from None


def read_yaml(path: str | os.PathLike) -> Any:
    try:
        return yaml.safe_load(Path(path).read_text())
    except FileNotFoundError:
        raise InputError(path, "file not found") from None
    except yaml.YAMLError as e:
        raise InputError(path, f"not valid YAML: {e}") from None


def _json_default(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
