"""Figures of the studies, drawn from the pipeline's tidy tables.

Every figure function reads pandas DataFrames only (the Parquet tables the
pipeline writes; nothing is integrated here) and returns a
:class:`matplotlib.figure.Figure`.  The package is split by figure family:

================================  ==================================================
module / function                 figures
================================  ==================================================
:mod:`.taguchi`                   the iterated Taguchi design
  :func:`fig_mean_snr`            single-link Fig. 2, T-R Fig. 2
  :func:`fig_taguchi_convergence` convergence of the design
:mod:`.response`                  responses of the closed loop
  :func:`fig_periodic`            single-link Fig. 3, T-R Figs. 7-9
  :func:`fig_tip_path`            single-link Fig. 4, T-R Figs. 10-12
  :func:`fig_torque`              single-link Fig. 5, T-R Figs. 13-15
  :func:`fig_transient`           T-R Figs. 3-6
  :func:`fig_closed_loop_modes`   mode-count convergence with the closed loop's hub
:mod:`.maps`                      stability studies
  :func:`fig_stability_map`       :math:`|\\rho|_{\\max}` over a gain grid
  :func:`fig_case_stability`      the same with one case's marks (Taguchi path, gains)
  :func:`fig_omega_sweep`         :math:`|\\rho|_{\\max}` versus :math:`\\Omega`
:mod:`.fidelity`                  model fidelity
  :func:`fig_mode_convergence`    convergence in the number of assumed modes
:mod:`.design`                    deployable designs (gain schedule, robustness, fastest decay)
  :func:`fig_schedule`            gains scheduled over :math:`\\Omega`
  :func:`fig_robustness`          :math:`|\\rho|_{\\max}` on arms with uncertain parameters
  :func:`fig_fastest_decay`       the smallest :math:`|\\rho|_{\\max}` each :math:`\\Omega` allows
================================  ==================================================

:mod:`.registry` maps the figure kinds of a study configuration to their
drawing functions (:data:`FIGURE_KINDS`, :func:`make_figure`); :mod:`.labels`
takes axis labels and units from the arm model (:func:`arm_labels`), so a new
arm kind needs no plotting edit; :mod:`.style` holds the shared style, the
figure factory and the deterministic PNG writer :func:`save`.

Only :mod:`.labels` and :mod:`.registry` are imported with the package (no
matplotlib); the figure functions are imported on first use.

>>> from flexstudy import load_arm, plots                              # doctest: +SKIP
>>> lab = plots.arm_labels(load_arm("config/arms/single_link.yaml"))   # doctest: +SKIP
>>> fig = plots.fig_periodic({plots.case_label(2 * np.pi, gains): periodic_df},
...                          lab["coord_labels"], lab["coord_units"])  # doctest: +SKIP
>>> plots.save(fig, "results/single_link/fig3.png")                    # doctest: +SKIP
"""

from __future__ import annotations

import importlib

from .labels import arm_labels, case_label, case_label_from_gains, case_title, factor_label, format_omega
from .registry import FIGURE_KINDS, FigureKind, figure_kind, make_figure, register

#: public name -> submodule that defines it (imported on first access)
_LAZY = {
    "FLEXIBLE": "style", "RIGID": "style", "STYLE_FILE": "style", "DPI": "style", "style_context": "style",
    "new_figure": "style", "_new_figure": "style", "save": "style",
    "fig_mean_snr": "taguchi", "fig_taguchi_convergence": "taguchi",
    "fig_periodic": "response", "fig_transient": "response", "fig_tip_path": "response", "fig_torque": "response",
    "fig_closed_loop_modes": "response",
    "fig_stability_map": "maps", "fig_case_stability": "maps", "fig_omega_sweep": "maps",
    "unstable_intervals": "maps",
    "fig_schedule": "design", "fig_robustness": "design", "fig_fastest_decay": "design",
}

__all__ = [
    "arm_labels", "case_label", "case_label_from_gains", "case_title", "factor_label", "format_omega",
    "FIGURE_KINDS", "FigureKind", "figure_kind", "make_figure", "register", "taguchi_path",
    *[name for name in _LAZY if not name.startswith("_")],
]


def __getattr__(name):
    if name == "taguchi_path":
        from ...design.gain_plane import taguchi_path

        return taguchi_path
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
