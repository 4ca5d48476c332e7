"""Where flexstudy keeps its on-disk caches (symbolic derivations, compiled kernels), and how it
writes files that concurrent processes read."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["CACHE_ENV", "cache_dir", "write_atomic"]

CACHE_ENV = "FLEXSTUDY_CACHE_DIR"


def cache_dir() -> Path | None:
    """The on-disk cache folder, or None when disabled.

    ``$FLEXSTUDY_CACHE_DIR`` if set (``off`` disables the disk cache), else
    ``$XDG_CACHE_HOME/flexstudy`` or ``~/.cache/flexstudy``.
    """
    env = os.environ.get(CACHE_ENV)
    if env is not None:
        return None if env.strip().lower() in ("", "off", "none", "0") else Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "flexstudy"


def write_atomic(path, text: str) -> None:
    """Write ``text`` to ``path`` (its folder created) under a temporary name in the same folder, then
    rename it: a reader sees the whole file or none.  Raises OSError; the temporary file is removed
    when the write fails."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
