"""Paper tables rebuilt from the pipeline's stage tables, with the papers' printed values beside ours.

Each builder takes the computed stage tables (and, optionally, the reference
values of :mod:`flexstudy.papers.reference`) and returns one tidy DataFrame; the
``paper_*`` columns are reference values only and ``rel_dev_*`` / ``diff_*``
columns give the deviation of ours from them.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import ConfigError

__all__ = ["TableKind", "TABLE_KINDS", "build_table", "fidelity_summary", "stack_rows", "to_markdown", "to_html",
           "column_units", "TABLE_CSS"]


def _rel(ours, paper):
    ours = np.asarray(ours, dtype=float)
    paper = np.asarray(paper, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.isfinite(paper) & (paper != 0), ours / paper - 1.0, np.nan)


def modal_constants(modal: pd.DataFrame, ref: dict | None) -> pd.DataFrame:
    """Mode-1 constants, ours vs the paper, with the number of agreeing significant digits."""
    rows = []
    first = modal.iloc[0]
    for q in ("X_tip", "C", "D", "m", "k_star"):
        ours = float(first[q])
        paper = (ref or {}).get("modal_constants", {}).get(q)
        row = {"quantity": q, "mode": 1, "beta_l": float(first["beta_l"]), "value": ours,
               "paper_value": paper, "rel_dev": None, "agreeing_digits": None}
        if paper is not None:
            d = abs(ours / paper - 1.0)
            row["rel_dev"] = ours / paper - 1.0
            row["agreeing_digits"] = float(min(16.0, -np.log10(max(d, 1e-16))))
        rows.append(row)
    return pd.DataFrame(rows)


def first_iteration(trials: pd.DataFrame, rho_d: float, ref: dict | None, alt_rho_d: float | None = None) -> pd.DataFrame:
    """The first L9 iteration (Table III / Table 4): trials, |rho|max and SNR, ours and printed."""
    from ..design.taguchi import snr

    df = trials[trials["iteration"] == 1].drop(columns=["iteration"]).reset_index(drop=True)
    df.insert(0, "rho_d", rho_d)
    fi = (ref or {}).get("first_iteration")
    if fi:
        df["paper_rho_max"] = fi["rho_max"]
        df["paper_snr"] = fi["snr"]
        df["rel_dev_rho_max"] = _rel(df["rho_max"], df["paper_rho_max"])
        df["diff_snr"] = df["snr"] - df["paper_snr"]
        df["paper_snr_recomputed"] = snr(np.asarray(fi["rho_max"]), rho_d)
    if alt_rho_d is not None:
        df[f"snr_at_rho_d_{alt_rho_d:g}".replace(".", "p")] = snr(df["rho_max"].to_numpy(), alt_rho_d)
        if fi:
            df[f"paper_snr_recomputed_at_rho_d_{alt_rho_d:g}".replace(".", "p")] = snr(np.asarray(fi["rho_max"]), alt_rho_d)
    return df


def levels_after_first(levels: pd.DataFrame, ref: dict | None) -> pd.DataFrame:
    """Levels used in iteration 2 (Table IV / Table 5), ours and printed."""
    df = levels[levels["iteration"] == 2][["factor", "level", "value"]].reset_index(drop=True)
    paper = (ref or {}).get("levels_after_first")
    if paper:
        df["paper_value"] = [paper.get(f, [None] * 3)[lv - 1] for f, lv in zip(df["factor"], df["level"])]
        df["rel_dev"] = _rel(df["value"], df["paper_value"].astype(float))
    return df


def snr_history(levels: pd.DataFrame, ref: dict | None) -> pd.DataFrame:
    """Best mean SNR per factor for every iteration, their mean and variance (eqs. 51-52 / 26-27)."""
    best = levels[levels["chosen"]].pivot(index="iteration", columns="factor", values="mean_snr")
    factors = [f for f in dict.fromkeys(levels["factor"])]
    best = best[factors]
    out = pd.DataFrame({"iteration": best.index.to_numpy()})
    for f in factors:
        out[f"snr_{f}"] = best[f].to_numpy()
    vals = best.to_numpy()
    out["mean"] = vals.mean(axis=1)
    out["variance"] = ((vals - vals.mean(axis=1, keepdims=True)) ** 2).mean(axis=1)
    hist = (ref or {}).get("snr_history")
    if hist:
        names = [f"snr_{f}" for f in factors] + ["mean", "variance"]
        for j, nm in enumerate(names):
            out[f"paper_{nm}"] = [hist["rows"].get(int(i), [None] * len(names))[j] for i in out["iteration"]]
            out[f"paper_{nm}"] = out[f"paper_{nm}"].astype(float)
    return out


def gains(gains_rows: list, floquet_tables: dict, ref: dict | None) -> pd.DataFrame:
    """Designed gains per case (Table VI / Table 7) with the paper's gains and their |rho|max in our engine."""
    df = pd.concat(gains_rows, ignore_index=True)
    names = [c for c in df.columns if c[:2] in ("kp", "kd") and c[2:].isdigit()]
    pg = (ref or {}).get("gains", {})
    for g in names:
        df[f"paper_{g}"] = [pg.get(c, {}).get(g) for c in df["case"]]
        df[f"paper_{g}"] = df[f"paper_{g}"].astype(float)
        df[f"rel_dev_{g}"] = _rel(df[g], df[f"paper_{g}"])
    prho = []
    for c in df["case"]:
        ft = floquet_tables.get(c)
        sel = None if ft is None else ft[ft["controller"] == "paper"]
        prho.append(float(sel["rho_max"].iloc[0]) if sel is not None and len(sel) else None)
    df["paper_rho_max"] = pd.array(prho, dtype="Float64").astype(float)
    df["paper_rho_max_minus_rho_d"] = df["paper_rho_max"] - df["rho_d"]
    return df


def uncontrolled(floquet_tables: dict, ref: dict | None) -> pd.DataFrame:
    """Moduli of the uncontrolled multipliers per case (Table 2), ours and printed.

    ``abs_det_phi`` is :math:`|\\det\\Phi(T)|` of our engine (step determinants),
    ``product_abs`` the product of our moduli (periodic Schur, every multiplier to relative
    accuracy), ``exp_trace_integral`` their Liouville value :math:`\\exp\\int_0^T\\mathrm{tr}P\\,dt`
    and ``moduli_residual`` :math:`|\\prod|\\rho_k| / \\exp\\int\\mathrm{tr}P - 1|`;
    ``paper_product_abs`` is the product of the printed moduli, which Liouville's formula says
    must equal :math:`|\\det\\Phi(T)|`.
    """
    rows = []
    pu = (ref or {}).get("uncontrolled", {})
    for case, ft in floquet_tables.items():
        sel = ft[ft["controller"] == "none"].reset_index(drop=True)
        paper = sorted(pu.get(case, []), reverse=True)
        for i, r in sel.iterrows():
            rows.append({"case": case, "index": int(r["index"]), "abs": float(r["abs"]), "re": float(r["re"]),
                         "im": float(r["im"]), "paper_abs_sorted": paper[i] if i < len(paper) else None,
                         "log_abs": float(r["log_abs"]),
                         # |det Phi| from the product of the step determinants, and from the moduli
                         "abs_det_phi": float(np.exp(r["log_det"])),
                         "product_abs": float(np.exp(sel["log_abs"].sum())),
                         "exp_trace_integral": float(np.exp(r["trace_integral"])),
                         "paper_product_abs": float(np.prod(paper)) if paper else None,
                         "liouville_residual": float(r["liouville_residual"]),
                         "moduli_residual": float(r["moduli_residual"])})
    df = pd.DataFrame(rows)
    for c in ("paper_abs_sorted", "paper_product_abs"):
        df[c] = df[c].astype(float)
    return df


@dataclass(frozen=True)
class TableKind:
    """One table kind of the configuration.

    Attributes
    ----------
    name : str
        The ``kind`` of a table in the configuration.
    inputs : tuple of str
        Stage inputs the builder reads: ``modal`` (modal constants), ``trials``
        and ``levels`` (Taguchi tables of the table's ``case``), ``gains`` and
        ``floquet`` (one table per case of the table's ``cases``, default all).
    build : callable
        ``build(inputs, ref, spec) -> DataFrame``.
    """

    name: str
    inputs: tuple
    build: Callable


#: table kind -> :class:`TableKind` (the ``kind`` enum of the config schema's ``table``)
TABLE_KINDS = {k.name: k for k in (
    TableKind("modal_constants", ("modal",), lambda i, ref, spec: modal_constants(i["modal"], ref)),
    TableKind("first_iteration", ("trials",),
              lambda i, ref, spec: first_iteration(i["trials"], i["rho_d"], ref, spec.get("alt_rho_d"))),
    TableKind("levels_after_first", ("levels",), lambda i, ref, spec: levels_after_first(i["levels"], ref)),
    TableKind("snr_history", ("levels",), lambda i, ref, spec: snr_history(i["levels"], ref)),
    TableKind("gains", ("gains", "floquet"), lambda i, ref, spec: gains(i["gains"], i["floquet"], ref)),
    TableKind("uncontrolled", ("floquet",), lambda i, ref, spec: uncontrolled(i["floquet"], ref)),
)}


def build_table(kind: str, inputs: dict, ref: dict | None, spec: dict) -> pd.DataFrame:
    """Build a table of a registered kind (:data:`TABLE_KINDS`).

    Parameters
    ----------
    kind : str
        Table kind.
    inputs : dict
        The kind's inputs (:attr:`TableKind.inputs`) and ``rho_d``.
    ref : dict or None
        Reference values of the paper (:mod:`flexstudy.papers.reference`), for the ``paper_*`` columns.
    spec : dict
        The table's configuration.

    Returns
    -------
    DataFrame

    Raises
    ------
    ConfigError
        For an unknown kind.
    """
    try:
        entry = TABLE_KINDS[kind]
    except KeyError:
        raise ConfigError(f"unknown table kind {kind!r}; expected one of {sorted(TABLE_KINDS)}") from None
    return entry.build(inputs, ref, spec)


def fidelity_summary(cases: list, frames: list, omegas: list, hifi: list | None = None,
                     hifi_meta: list | None = None) -> tuple:
    r"""The model-fidelity table of every (study, case): each model level against the reference.

    Parameters
    ----------
    cases : list of (str, str)
        ``(study, case)`` pairs, in table order.
    frames : list of DataFrame
        The fidelity frame of each pair (:func:`flexstudy.response.fidelity.fidelity_frame`).
    omegas : list of float
        :math:`\Omega` of each pair, rad/s.
    hifi : list of DataFrame, optional
        The high-fidelity response of each pair (:func:`flexstudy.models.hifi.hifi_response`);
        when given it is the reference, otherwise the ``best`` model level is.
    hifi_meta : list of dict, optional
        The metadata of each high-fidelity file (kept: ``exudyn``, ``elements``,
        ``steps_per_period``, ``periods``).

    Returns
    -------
    table : DataFrame
        ``study`` followed by the columns of :func:`flexstudy.response.fidelity.fidelity_table`.
    meta : dict
        ``reference``, ``note`` (what the reference is) and ``hifi`` (per ``study/case``).
    """
    from ..response.fidelity import fidelity_table

    if not (len(cases) == len(frames) == len(omegas)) or (hifi is not None and len(hifi) != len(cases)):
        raise ConfigError(f"fidelity summary: {len(cases)} case(s), {len(frames)} frame(s), {len(omegas)} "
                          f"Omega(s) and {'no' if hifi is None else len(hifi)} high-fidelity frame(s)")
    parts = []
    for k, ((study, case), frame, omega) in enumerate(zip(cases, frames, omegas)):
        ref = None if hifi is None else {case: hifi[k]}
        t = fidelity_table({case: frame}, {case: float(omega)}, ref)
        t.insert(0, "study", study)
        parts.append(t)
    table = pd.concat(parts, ignore_index=True)
    reference = "hifi" if hifi is not None else "best"
    note = ("reference: the Exudyn ANCF model (target hifi)" if hifi is not None else
            "reference: the 'best' model level (N = 4 + geometric stiffness + foreshortening); run `snakemake hifi` "
            "for the high-fidelity reference (results/tables/fidelity_hifi.*)")
    keep = ("exudyn", "elements", "steps_per_period", "periods")
    meta = {"reference": reference, "note": note,
            "hifi": {f"{s}/{c}": {k: m.get(k) for k in keep} for (s, c), m in zip(cases, hifi_meta or [])}}
    return table, meta


def stack_rows(rows: list, named: str | None = "undefined_ratios") -> tuple:
    """Stack one-row tables of different arms into one table, and say which of its nulls are by design.

    Parameters
    ----------
    rows : list of DataFrame
        One-row tables (e.g. :func:`flexstudy.response.nonlinear.verification_rows`); arms with fewer
        coordinates or actuators lack some columns.
    named : str or None
        A column of comma-separated names of the columns a row leaves null on purpose
        (e.g. a ratio to a zero amplitude), or None.

    Returns
    -------
    table : DataFrame
        The rows in order, columns in order of first appearance.
    null_ok : DataFrame of bool
        True exactly where a row lacks the column (absent by design for that row's arm) or names it
        in ``named``; any other null is an error for :func:`flexstudy.io.write_parquet`.
    """
    table = pd.concat(rows, ignore_index=True)
    ok = pd.DataFrame(False, index=table.index, columns=table.columns)
    for i, row in enumerate(rows):
        absent = [c for c in table.columns if c not in row.columns]
        ok.loc[i, absent] = True
        if named and named in row.columns:
            listed = [c for c in str(row[named].iloc[0] or "").split(",") if c in table.columns]
            ok.loc[i, listed] = True
    return table, ok


def to_markdown(df: pd.DataFrame, title: str = "") -> str:
    """A Markdown rendering of a table (numbers with 6 significant digits, empty cells for nulls)."""
    def fmt(v):
        if v is None or (isinstance(v, float) and not np.isfinite(v)):
            return ""
        if isinstance(v, (bool, np.bool_)):
            return str(bool(v)).lower()
        if isinstance(v, (float, np.floating)):
            return f"{v:.6g}"
        return str(v)

    cols = list(df.columns)
    lines = [f"# {title}", ""] if title else []
    lines.append("| " + " | ".join(cols) + " |")
    lines.append("| " + " | ".join("---" for _ in cols) + " |")
    for row in df.itertuples(index=False):
        lines.append("| " + " | ".join(fmt(v) for v in row) + " |")
    return "\n".join(lines) + "\n"


#: units of the columns every table may have (SI; "-" for a dimensionless number)
_UNITS = {
    "omega": "rad/s", "omega_over_pi": "-", "rho_d": "-", "rho_max": "-", "rho_max_error_estimate": "-",
    "rho_max_coarse": "-", "rho_max_minus_rho_d": "-", "rho_min": "-", "decay_rate": "1/s", "decay_rate_d": "1/s",
    "snr": "dB", "snr_recomputed": "dB", "mean_snr": "dB", "liouville_residual": "-", "settle_residual": "-",
    "periodicity_residual": "-", "steps": "-", "periods": "-", "iterations": "-", "iteration": "-", "trial": "-",
    "level": "-", "n_modes": "-", "mode": "-", "beta_l": "-", "agreeing_digits": "-",
    "modulus": "-", "t": "s", "x_E": "m", "y_E": "m", "w_E": "m", "d_e": "m", "d_e_m": "m", "tip_diff_m": "m",
    "tip_distance": "m", "value": "(per quantity)",
    "mu_max": "-", "mu_abs": "-", "rho_max_linear": "-", "rho_diff": "-", "sigma": "1/s", "residual": "-",
    "multiplier_error": "-", "peak_deflection_m": "m", "peak_deflection_ratio": "-", "k_ee_min": "N/m",
    "k_ee_negative_fraction": "-", "peak_root_stress": "Pa", "stress_ratio": "-",
}
_PREFIXES = ("paper_", "taguchi_", "ref_max_abs_", "max_abs_diff_", "max_abs_", "max_", "diff_", "min_")
_FORCE_COLUMNS = re.compile(r"^(?:max_torque_diff_|max_abs_tau_flex_)(\d+)$")
_INDEXED = re.compile(r"^(dy|y|tau|k[pd]|level_k[pd]|omega_e|dtau)(\d+)(_law)?$")


def _joined(values, names) -> str | None:
    """One unit, or where the arms disagree ``"rad (single_link); m (tr_manipulator)"``."""
    pairs = [(v, n) for v, n in zip(values, names) if v]
    if not pairs:
        return None
    if len({v for v, _ in pairs}) == 1:
        return pairs[0][0]
    return "; ".join(f"{v} ({n})" for v, n in pairs)


def column_units(columns, labels: Mapping | None = None) -> dict:
    """``{column: unit}`` of a table's columns, where the column's name says it.

    Parameters
    ----------
    columns : iterable of str
    labels : mapping
        ``{study: labels}``, :func:`flexstudy.report.plots.labels.arm_labels` of the arm of each
        study whose rows the table holds (gain, coordinate and force units); where the arms of a
        table disagree, the unit is given per study: ``"rad (single_link); m (tr_manipulator)"``.

    Returns
    -------
    dict
        Columns whose unit is known; ``rel_*`` (relative deviations) are dimensionless.
    """
    names, labels = list((labels or {}).keys()), list((labels or {}).values())
    out = {}
    for col in columns:
        if col.startswith(("rel_", "rel_dev")):
            out[col] = "-"
            continue
        base = _FORCE_COLUMNS.sub(r"tau\1", col)
        for pre in _PREFIXES:
            if base.startswith(pre) and base != pre.rstrip("_"):
                base = base[len(pre):]
                break
        base = base.removesuffix("_amplitude").removesuffix("_best")
        if base not in _UNITS and base.endswith(("_min", "_max")) and base[:-4] in _UNITS:
            base = base[:-4]  # the range of a column: its unit
        if base in _UNITS:
            out[col] = _UNITS[base]
            continue
        m = _INDEXED.match(base)
        if not m or not labels:
            if m and m.group(1) == "omega_e":
                out[col] = "rad/s"
            continue
        kind, j = m.group(1), int(m.group(2)) - 1
        if kind == "omega_e":
            out[col] = "rad/s"
        elif kind in ("y", "dy"):
            per = "/s" if kind == "dy" else ""
            unit = _joined((lb["coord_units"][j] + per if j < len(lb["coord_units"]) else "" for lb in labels), names)
            if unit:
                out[col] = unit
        elif kind in ("tau", "dtau"):
            unit = _joined((lb["force_units"][j] if j < len(lb["force_units"]) else "" for lb in labels), names)
            if unit:
                out[col] = unit
        else:  # a gain, or its level's value
            unit = _joined((lb["gain_units"].get(f"{kind[-2:]}{j + 1}", "") for lb in labels), names)
            if unit and not kind.startswith("level"):
                out[col] = unit
            elif kind.startswith("level"):
                out[col] = "-"
    return out


#: the style of every HTML table of the workflow (the report shows each in a frame of its own)
TABLE_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue", Arial, sans-serif;
       font-size: 14px; color: #1f2933; margin: 12px; }
h3 { font-size: 16px; margin: 0 0 6px 0; }
p.note { color: #52606d; max-width: 70em; margin: 8px 0; }
table.flexstudy { border-collapse: collapse; font-variant-numeric: tabular-nums; }
table.flexstudy th, table.flexstudy td { padding: 4px 10px; border-bottom: 1px solid #d9e2ec; white-space: nowrap; }
table.flexstudy thead th { position: sticky; top: 0; background: #f0f4f8; text-align: left; vertical-align: bottom;
                           border-bottom: 2px solid #9fb3c8; font-weight: 600; }
table.flexstudy th .unit { display: block; font-weight: 400; color: #52606d; font-size: 12px; }
table.flexstudy td.num { text-align: right; }
table.flexstudy tbody tr:nth-child(even) { background: #f8fafc; }
table.flexstudy tbody tr:hover { background: #e6f0fa; }
table.flexstudy td.ref, table.flexstudy th.ref { color: #7b8794; font-style: italic; }
"""


def _cell(v) -> tuple[str, bool]:
    """The text of one cell and whether it is a number."""
    if v is None or (isinstance(v, float) and not np.isfinite(v)) or (not isinstance(v, (list, tuple, np.ndarray))
                                                                       and pd.isna(v)):
        return "", False
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v)).lower(), False
    if isinstance(v, (int, np.integer)):
        return str(int(v)), True
    if isinstance(v, (float, np.floating)):
        return f"{v:.6g}", True
    return str(v), False


def to_html(df: pd.DataFrame, title: str = "", units: Mapping | None = None, note: str = "") -> str:
    """A self-contained HTML rendering of a table (for the Snakemake report): one header per column
    with its unit under it (``units``: ``{column: unit}``, e.g. from :func:`column_units`), numbers
    with 6 significant digits, right-aligned, the papers' reference columns (``paper_*``) set apart,
    and the style :data:`TABLE_CSS`; ``note`` is a paragraph under the table."""
    from html import escape

    units = dict(units or {})

    def ref(col):
        return col.startswith("paper_") or col.endswith("_paper")

    head = []
    for col in df.columns:
        unit = units.get(col)
        unit_html = f'<span class="unit">[{escape(unit)}]</span>' if unit else ""
        attr = ' class="ref"' if ref(col) else ""
        head.append(f"<th{attr}>{escape(str(col))}{unit_html}</th>")
    rows = []
    for row in df.itertuples(index=False):
        cells = []
        for col, v in zip(df.columns, row):
            text, num = _cell(v)
            cls = " ".join(c for c in ("num" if num else "", "ref" if ref(col) else "") if c)
            attr = f' class="{cls}"' if cls else ""
            cells.append(f"<td{attr}>{escape(text)}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    title_html = f"<h3>{escape(title)}</h3>\n" if title else ""
    note_html = f'<p class="note">{escape(note)}</p>\n' if note else ""
    return (f'<!DOCTYPE html>\n<html><head><meta charset="utf-8"><title>{escape(title)}</title>\n'
            f"<style>{TABLE_CSS}</style></head>\n<body>\n{title_html}"
            f'<table class="flexstudy">\n<thead><tr>{"".join(head)}</tr></thead>\n<tbody>\n'
            + "\n".join(rows) + f"\n</tbody></table>\n{note_html}</body></html>\n")
