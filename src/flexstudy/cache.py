"""Where flexstudy keeps its on-disk caches (symbolic derivations, compiled kernels)."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["CACHE_ENV", "cache_dir"]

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
