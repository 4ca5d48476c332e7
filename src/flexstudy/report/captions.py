"""Captions and order of the Snakemake report's entries.

Every configured table and figure of a study gets a caption of its own: the paper item it
reproduces (from the configuration's ``caption``), what is compared, and the units
(:func:`table_caption`, :func:`figure_caption`).  The report lists entries in the order of their
first label; :func:`order_labels` gives each entry a zero-padded position from the natural order of
its names (``Fig. 2`` before ``Fig. 10``, ``Table III`` before ``Table IV``, ``2pi`` before
``10pi``), so a string sort gives the natural order.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping

__all__ = ["TABLE_TEXT", "FIGURE_TEXT", "natural_key", "order_labels", "table_caption", "figure_caption",
           "ORDER_LABEL"]

#: the report label holding an entry's position (the first label, so the report sorts by it)
ORDER_LABEL = "no."

#: table kind -> what it compares, with units
TABLE_TEXT = {
    "modal_constants": "the modal constants of the assumed mode(s): beta_i l (-), X_tip (-), C (m), D (m^2), "
                       "the modal mass m (m) and stiffness k* (1/m^3)",
    "first_iteration": "the nine trials of the first L9 iteration: the trial gains ({gains}), "
                       "\\|rho\\|max (-) of each closed loop and its signal-to-noise ratio SNR (dB) against the target rho_d",
    "levels_after_first": "the three levels of every gain after the first iteration ({gains})",
    "snr_history": "the best mean SNR per factor and iteration (dB)",
    "gains": "the designed PD gains per Omega ({gains}) and \\|rho\\|max (-) of the designed loop "
             "against the target rho_d",
    "uncontrolled": "the moduli of the Floquet multipliers of the uncontrolled arm per Omega (-), and their "
                    "product against Liouville's formula",
}

#: figure kind -> what it shows, with units
FIGURE_TEXT = {
    "mean_snr": "the mean SNR (dB) of each level of each gain in the first Taguchi iteration",
    "periodic": "the periodic perturbations y_i of the forced closed loop over one period T = 2 pi/Omega "
                "(time in s; {coords}), with the designed gains",
    "tip_path": "the motion of the operating point E (x_E, y_E in m) over one period, the flexible arm against "
                "the rigid one",
    "torque": "the actuator forces and torques ({forces}) over one period, the flexible arm against the rigid one",
    "convergence": "\\|rho\\|max (-) of the designs per Taguchi iteration against the target rho_d",
    "transient": "the transient response of the homogeneous closed loop from the configured initial state over "
                 "several periods (time in s; {coords})",
}

_ROMAN = {"I": 1, "V": 5, "X": 10, "L": 50, "C": 100}
_TOKEN = re.compile(r"(\d+(?:\.\d+)?|\b[IVXLC]+\b)")


def _roman(s: str) -> int | None:
    if not s or any(c not in _ROMAN for c in s):
        return None
    total = 0
    for i, c in enumerate(s):
        v = _ROMAN[c]
        total += -v if i + 1 < len(s) and _ROMAN[s[i + 1]] > v else v
    return total


def natural_key(text: str) -> tuple:
    """A sort key in which numbers (and Roman numerals standing alone) compare by value:
    ``"Fig. 2" < "Fig. 10"``, ``"Table III" < "Table IV"``, ``"2pi" < "10pi"``."""
    out = []
    for part in _TOKEN.split(str(text)):
        if not part:
            continue
        r = _roman(part)
        if r is not None:
            out.append((1, r, ""))
        elif part[0].isdigit():
            out.append((1, float(part), ""))
        else:
            out.append((0, 0.0, part.strip().lower()))
    return tuple(out)


def order_labels(keys: Iterable[str], texts: Mapping | None = None) -> dict:
    """``{key: position}``: the keys' positions in the natural order (:func:`natural_key`) of their
    ``texts[key]`` (default: the key itself; ties keep the given order), zero-padded to one width,
    so that a string sort gives the same order."""
    keys = list(dict.fromkeys(keys))
    texts = texts or {}
    ranked = sorted(range(len(keys)), key=lambda i: (natural_key(texts.get(keys[i], keys[i])), i))
    width = max(2, len(str(len(keys))))
    return {keys[i]: f"{n + 1:0{width}d}" for n, i in enumerate(ranked)}


def _rst(text: str) -> str:
    return str(text).replace("*", "\\*").replace("`", "\\`").replace("|", "\\|")


def _units(text: str, labels: Mapping | None) -> str:
    """``text`` with ``{gains}``, ``{coords}`` and ``{forces}`` replaced by the arm's units
    (:func:`flexstudy.report.plots.labels.arm_labels`), or by words where no arm is given."""
    if not labels:
        return text.format(gains="in the arm's gain units", coords="each coordinate in its unit",
                           forces="in the arm's force units")
    gains = ", ".join(f"{g} in {u}" for g, u in labels.get("gain_units", {}).items())
    coords = ", ".join(f"y{i + 1} in {u}" for i, u in enumerate(labels.get("coord_units", [])))
    forces = ", ".join(f"{i + 1}: {u}" for i, u in enumerate(labels.get("force_units", [])))
    return text.format(gains=gains, coords=coords, forces="actuator " + forces if forces else "")


def _what(spec: Mapping, name: str, item: str) -> str:
    caption = str(spec.get("caption") or "").strip()
    return _rst(caption) if caption else _rst(item or name)


def table_caption(name: str, spec: Mapping, study: str, item: str, paper: str | None, cases: str = "",
                  labels: Mapping | None = None) -> str:
    """The caption (reStructuredText) of a configured table of a study.

    Parameters
    ----------
    name, spec : the table's name and configuration (``kind``, ``caption``).
    study : str
    item : str
        The paper item it reproduces (:func:`flexstudy.report.plots.labels.paper_item`).
    paper : str or None
        The study's ``reference`` (the paper whose printed values are the ``paper_*`` columns).
    cases : str
        The case(s) it reads.
    labels : mapping, optional
        :func:`flexstudy.report.plots.labels.arm_labels` of the study's arm (the units named).
    """
    kind = spec.get("kind", "")
    parts = [f"**{_what(spec, name, item)}** (study ``{study}``{', case ' + _rst(cases) if cases else ''})."]
    parts.append(f"Compares {_units(TABLE_TEXT.get(kind, _rst(kind.replace('_', ' '))), labels)}.")
    if paper:
        parts.append(f"Ours beside the values paper ``{paper}`` prints (columns ``paper_*``, reference only) and the "
                     "deviation (``rel_dev_*``: ours / printed - 1; ``diff_*``: ours - printed, in the column's unit).")
    parts.append(f"Units are in the column headers; the table is ``results/tables/{name}.parquet`` "
                 f"(also ``.md``, ``.html``).")
    return "\n".join(parts) + "\n"


def figure_caption(name: str, spec: Mapping, study: str, item: str, cases: str = "",
                   labels: Mapping | None = None) -> str:
    """The caption (reStructuredText) of a configured figure of a study (see :func:`table_caption`)."""
    kind = spec.get("kind", "")
    parts = [f"**{_what(spec, name, item)}** (study ``{study}``{', case ' + _rst(cases) if cases else ''})."]
    parts.append(f"Shows {_units(FIGURE_TEXT.get(kind, _rst(kind.replace('_', ' '))), labels)}; the titles name the case(s) "
                 "(Omega in rad/s).")
    parts.append(f"Drawn from the stage tables only (``results/figures/{name}.png``).")
    return "\n".join(parts) + "\n"
