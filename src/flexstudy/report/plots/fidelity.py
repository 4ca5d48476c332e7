"""Figures of the model-fidelity analyses: the convergence of the single-link arm in the number of
assumed modes, drawn from the mode-convergence table (``results/tables/mode_convergence.parquet``)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from . import _new_figure, style_context

__all__ = ["fig_mode_convergence"]


def fig_mode_convergence(table: pd.DataFrame, title: str | None = None):
    """Four panels against N: hub-held elastic frequencies, and the change from N = 1 of |rho|max,
    of the tip-deflection amplitude and of the elastic torque amplitude."""
    with style_context():
        fig = _new_figure(rows=2, height=6.4)
        axes = fig.subplots(2, 2)
        ax = axes[0, 0]
        first = table[table["case"] == table["case"].iloc[0]]
        kmax = int(table["n_modes"].max())
        for i in range(kmax):
            col = f"omega_e{i + 1}"
            sel = first[np.isfinite(first[col])]
            ax.plot(sel["n_modes"], sel[col] / (2 * np.pi), marker="o", label=f"mode {i + 1}")
        ax.set_yscale("log")
        ax.set_ylabel("elastic frequency, hub held (Hz)")
        ax.legend(fontsize="small")
        panels = [(axes[0, 1], "rho_max", r"$|\rho|_{\max}(N) - |\rho|_{\max}(1)$", 1.0),
                  (axes[1, 0], "w_E_amplitude", r"max $|w_E|$: change from N = 1 (%)", 100.0),
                  (axes[1, 1], "dtau1_amplitude", r"max $|\tau_1 - \tau_1^R|$: change from N = 1 (%)", 100.0)]
        many = "study" in table and table["study"].nunique() > 1
        keys = ["study", "case"] if "study" in table else ["case"]
        for ax, q, lab, scale in panels:
            for key, sub in table.groupby(keys, sort=False):
                om = float(sub["omega"].iloc[0])
                base = float(sub[q].iloc[0])
                val = sub[q] - base if q == "rho_max" else scale * (sub[q] / base - 1.0)
                label = (f"{key[0]}: " if many else "") + f"Ω = {om / np.pi:g}π"
                ax.plot(sub["n_modes"], val, marker="o", label=label)
            ax.set_ylabel(lab)
        axes[1, 0].legend(fontsize="small", ncols=2)
        for ax in axes.ravel():
            ax.set_xlabel("assumed modes N")
            ax.set_xticks(sorted(table["n_modes"].unique()))
        fig.suptitle(title or "Mode-count convergence of the single-link arm (designed N = 1 gains)")
    return fig
