"""The figure kinds of a study configuration: a registry mapping a kind to its drawing function.

Each :class:`FigureKind` names the stage tables it reads (the workflow asks for
``results/{study}/{stage}/{case}.parquet`` of every stage and case of the
figure) and the function that draws it.  A drawing function has the signature
``draw(tables, labels, title=None) -> Figure`` with

- ``tables``: ``{stage: {case id: DataFrame}}``, the stages of :attr:`FigureKind.stages`;
- ``labels``: :func:`flexstudy.report.plots.labels.arm_labels` of the study's arm;
- ``title``: the figure title (the configuration's caption).

Functions are named ``"module:function"`` inside :mod:`flexstudy.report.plots` and
imported only when a figure is drawn, so reading the registry (as the workflow
does when it builds the DAG) costs no matplotlib import.  A new figure kind is
one function and one :func:`register` call (and its name in the ``kind`` enum
of the config schema's ``figure``).
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass

from ...errors import ConfigError

__all__ = ["FigureKind", "FIGURE_KINDS", "register", "figure_kind", "make_figure"]


@dataclass(frozen=True)
class FigureKind:
    """One figure kind of the configuration.

    Attributes
    ----------
    name : str
        The ``kind`` of a figure in the configuration.
    stages : tuple of str
        Stage tables the figure needs, e.g. ``("periodic",)``.
    function : str
        ``"module:function"`` in :mod:`flexstudy.report.plots` (or a fully qualified
        module outside it) drawing the figure.
    description : str
        What the figure shows (which paper figure it reproduces).
    optional : tuple of str
        Stage tables used where given (default ``("gains",)``: the gains of
        each case in its title).
    """

    name: str
    stages: tuple
    function: str
    description: str = ""
    optional: tuple = ("gains",)

    @property
    def inputs(self) -> tuple:
        """Every stage the workflow provides: :attr:`stages`, then :attr:`optional`."""
        return tuple(dict.fromkeys(self.stages + self.optional))

    def load(self):
        """Import and return the drawing function."""
        module, _, attr = self.function.partition(":")
        mod = importlib.import_module(module if "." in module else f"{__package__}.{module}")
        return getattr(mod, attr)


#: figure kind -> :class:`FigureKind`
FIGURE_KINDS: dict = {}


def register(kind: FigureKind) -> FigureKind:
    """Add a figure kind to :data:`FIGURE_KINDS` (a name may be registered once)."""
    if kind.name in FIGURE_KINDS and FIGURE_KINDS[kind.name] != kind:
        raise ConfigError(f"figure kind {kind.name!r} is already registered as {FIGURE_KINDS[kind.name]}")
    FIGURE_KINDS[kind.name] = kind
    return kind


for _k in (
    FigureKind("mean_snr", ("taguchi_levels",), "taguchi:draw_mean_snr",
               "mean SNR per level of the first Taguchi iteration (Fig. 2 of both papers)"),
    FigureKind("periodic", ("periodic",), "response:draw_periodic",
               "periodic perturbations y1..yn (single-link Fig. 3, T-R Figs. 7-9)"),
    FigureKind("tip_path", ("inverse",), "response:draw_tip_path",
               "path of the operating point E, flexible vs rigid (single-link Fig. 4, T-R Figs. 10-12)"),
    FigureKind("torque", ("inverse",), "response:draw_torque",
               "actuator forces, flexible vs rigid (single-link Fig. 5, T-R Figs. 13-15)"),
    FigureKind("convergence", ("taguchi", "taguchi_levels", "gains"), "taguchi:draw_convergence",
               "convergence of the iterated Taguchi design", optional=()),
    FigureKind("transient", ("transient",), "response:draw_transient",
               "transient response of the homogeneous closed loop (T-R Figs. 3-6)"),
):
    register(_k)


def figure_kind(name: str) -> FigureKind:
    """The registered :class:`FigureKind` called ``name``.

    Raises
    ------
    ConfigError
        Naming the unknown kind and the registered ones.
    """
    try:
        return FIGURE_KINDS[name]
    except KeyError:
        raise ConfigError(f"unknown figure kind {name!r}; expected one of {sorted(FIGURE_KINDS)}") from None


def make_figure(kind: str, tables: Mapping, labels: Mapping, title: str | None = None):
    """Draw one figure of the pipeline from its stage tables.

    Parameters
    ----------
    kind : str
        A key of :data:`FIGURE_KINDS`.
    tables : mapping
        ``{stage: {case id: DataFrame}}`` with (at least) the kind's stages.
    labels : mapping
        :func:`~flexstudy.report.plots.labels.arm_labels` of the study's arm.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ConfigError
        For an unknown kind or a missing stage.
    """
    spec = figure_kind(kind)
    for stage in spec.stages:
        if not tables.get(stage):
            raise ConfigError(f"figure kind {kind!r} needs the `{stage}` tables; got stages {sorted(tables)}")
    return spec.load()(tables, labels, title)
