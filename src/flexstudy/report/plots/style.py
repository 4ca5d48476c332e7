"""The shared figure style, the figure factory and the deterministic PNG writer.

Figures are built with the object-oriented :class:`~matplotlib.figure.Figure`
API (no pyplot state, no GUI backend, safe in Snakemake jobs and threads)
inside the style ``flexstudy.mplstyle`` shipped with the package, applied with
:func:`matplotlib.style.context`.  The flexible link is always drawn solid in
colour ``C0`` and the rigid link dashed in black (:data:`FLEXIBLE`,
:data:`RIGID`).  :func:`save` writes a PNG byte-identical from run to run.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.resources
import os
import sys
import tempfile
from pathlib import Path

import matplotlib
from matplotlib import style as mstyle
from matplotlib.figure import Figure

__all__ = ["STYLE_FILE", "DPI", "FLEXIBLE", "RIGID", "style_context", "new_figure", "save"]

#: Name of the style file inside the package.
STYLE_FILE = "flexstudy.mplstyle"

#: Resolution of the PNG files written by :func:`save`, dots per inch.
DPI = 150

#: Line style of the flexible link in every figure.
FLEXIBLE = {"color": "C0", "linestyle": "-", "label": "flexible link"}

#: Line style of the rigid link in every figure.
RIGID = {"color": "k", "linestyle": "--", "label": "rigid link"}

ROW_HEIGHT = 1.9  # in, per row of panels
TITLE_HEIGHT = 0.9  # in, suptitle + legend


@functools.lru_cache(maxsize=1)
def _style_params() -> dict:
    ref = importlib.resources.files("flexstudy").joinpath(STYLE_FILE)
    with importlib.resources.as_file(ref) as path:
        return dict(matplotlib.rc_params_from_file(str(path), use_default_template=False))


@contextlib.contextmanager
def style_context():
    """Context manager applying the shared style ``flexstudy.mplstyle``.

    The style file is read once from the installed package with
    :mod:`importlib.resources` and applied with :func:`matplotlib.style.context`
    (``plt.style.context``), so the global rcParams are restored on exit.

    Yields
    ------
    None
    """
    with mstyle.context(dict(_style_params())):
        yield


def new_figure(rows: int = 1, height: float | None = None) -> Figure:
    """A figure of the style's width; its height grows with the number of panel rows.

    Call inside :func:`style_context`.

    Parameters
    ----------
    rows : int
        Rows of panels (:data:`ROW_HEIGHT` inches each, plus the title and legend).
    height : float, optional
        Height in inches, overriding ``rows``.

    Returns
    -------
    Figure
    """
    width, base = matplotlib.rcParams["figure.figsize"]
    if height is None:
        height = max(0.75 * base, TITLE_HEIGHT + ROW_HEIGHT * rows)
    return Figure(figsize=(width, height))


#: former private name, kept for callers (flexstudy.response.fidelity)
_new_figure = new_figure


def save(fig: Figure, path, dpi: int = DPI) -> Path:
    """Write ``fig`` as a PNG, deterministically and atomically, and close it.

    The PNG carries no software or time stamp (``metadata={"Software": None}``),
    is rendered at a fixed ``dpi`` with the fixed figure size of the style
    (``bbox`` standard, not tight), under the shared style, and is written to a
    temporary name in the target folder and renamed; two calls on equal figures
    give byte-identical files.

    Parameters
    ----------
    fig : Figure
    path : str or Path
        Output file; parent folders are created.
    dpi : int
        Dots per inch (default :data:`DPI`).

    Returns
    -------
    Path
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh, style_context():
            fig.savefig(fh, format="png", dpi=dpi, metadata={"Software": None})
        os.chmod(tmp, 0o644)  # mkstemp creates 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    finally:
        pyplot = sys.modules.get("matplotlib.pyplot")
        if pyplot is not None:
            pyplot.close(fig)
    return path
