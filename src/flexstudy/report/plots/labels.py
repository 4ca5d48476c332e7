"""Axis labels, units and case titles of the figures, and the paper item a table or figure reproduces.

Nothing here imports matplotlib or pandas, so the workflow can compute the
labels of a study's figures when it builds the DAG (they are passed to the
figure jobs as parameters).

:func:`arm_labels` turns what an :class:`~flexstudy.models.ArmModel` knows
(``coordinate_labels``, ``coordinate_units``, ``force_names``, ``force_units``,
``actuated_names``, ``joint_units``, ``gain_names``) into matplotlib mathtext
labels; a new arm kind therefore needs no edit of the plotting code.
:func:`case_label` formats a case (:math:`\\Omega`, gains) for titles.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from fractions import Fraction

from ...errors import ConfigError

__all__ = ["arm_labels", "mathtext", "unit_text", "factor_label", "format_omega", "case_label",
           "case_label_from_gains", "case_title", "paper_item", "GAIN_RE", "ITEM_RE"]

#: a PD gain name: ``kp1``, ``kd2``, ...
GAIN_RE = re.compile(r"^k([pd])(\d+)$")
#: the paper item at the start of a caption: ``"Table III: ..."``, ``"T-R Fig. 3: ..."``
ITEM_RE = re.compile(r"^(?:\S+ )?((?:Table|Fig\.) +[0-9IVXLC]+)\b")

# Greek letters (as the models write them) -> mathtext commands
_GREEK = {
    "α": r"\alpha", "β": r"\beta", "γ": r"\gamma", "δ": r"\delta", "ε": r"\epsilon", "ζ": r"\zeta",
    "η": r"\eta", "θ": r"\theta", "κ": r"\kappa", "λ": r"\lambda", "μ": r"\mu", "ν": r"\nu", "ξ": r"\xi",
    "π": r"\pi", "ρ": r"\rho", "σ": r"\sigma", "τ": r"\tau", "φ": r"\varphi", "χ": r"\chi", "ψ": r"\psi",
    "ω": r"\omega", "Δ": r"\Delta", "Θ": r"\Theta", "Φ": r"\Phi", "Ψ": r"\Psi", "Ω": r"\Omega",
}
_SUBSCRIPT = re.compile(r"_(\w+)")


def mathtext(name: str) -> str:
    """A model's symbol (``"Δq_a1"``, ``"τ"``, ``"q_e2"``) as mathtext, without the dollars.

    Greek letters become their TeX commands and ``_xyz`` a braced subscript.

    Examples
    --------
    >>> mathtext("Δq_a1")
    '\\\\Delta q_{a1}'
    >>> mathtext("τ")
    '\\\\tau'
    """
    name = str(name)
    out = []
    for k, ch in enumerate(name):
        cmd = _GREEK.get(ch)
        if cmd is None:
            out.append(ch)
        else:  # a space only where a letter follows ("\\Delta q", but "\\tau_{1}")
            nxt = name[k + 1:k + 2]
            out.append(cmd + (" " if nxt.isascii() and nxt.isalpha() else ""))
    text = "".join(out)
    return _SUBSCRIPT.sub(lambda m: "_{" + m.group(1) + "}", text)


def unit_text(unit: str | None) -> str:
    """A unit as printed on an axis: ``"N m"`` -> ``"N·m"``; empty or ``"-"`` -> ``"–"``."""
    if unit in (None, "", "-", "–", "1"):
        return "–"
    return "·".join(str(unit).split())


def _per(num: str, den: str) -> str:
    return num if den == "–" else f"{num}/{den}"


def arm_labels(arm) -> dict:
    """Axis labels and units of an arm's figures, from its model.

    Parameters
    ----------
    arm : ArmModel
        Any model (uses ``coordinate_labels``, ``coordinate_units``,
        ``force_names``, ``force_units``, ``joint_units``, ``n_actuated``).

    Returns
    -------
    dict
        Plain lists and dicts (JSON-serializable, so the workflow can pass
        them as parameters): ``coord_labels`` (``"$y_i = <symbol>$"``, one per
        coordinate ``y1..yn``), ``coord_units``, ``force_labels``,
        ``force_units`` (one per actuator ``tau1..``) and ``gain_units``
        (``kp_j``: force unit per joint unit, ``kd_j``: force unit · s per joint unit).

    Raises
    ------
    ConfigError
        If the model's lists do not match its numbers of coordinates and actuators.
    """
    coords, cunits = list(arm.coordinate_labels), list(arm.coordinate_units)
    forces, funits = list(arm.force_names), list(arm.force_units)
    joints = list(arm.joint_units)
    na = int(arm.n_actuated)
    if len(coords) != len(cunits) or len(forces) != na or len(funits) != na or len(joints) != na:
        raise ConfigError(
            f"arm '{getattr(arm, 'name', '?')}' ({getattr(arm, 'kind', '?')}): the model lists "
            f"{len(coords)} coordinate label(s), {len(cunits)} coordinate unit(s), {len(forces)} force name(s), "
            f"{len(funits)} force unit(s) and {len(joints)} joint unit(s) for {na} actuator(s)"
        )
    gain_units = {}
    for j in range(na):
        f, q = unit_text(funits[j]), unit_text(joints[j])
        gain_units[f"kp{j + 1}"] = _per(f, q)
        gain_units[f"kd{j + 1}"] = _per(f"{f}·s", q)
    return {
        "coord_labels": [f"$y_{{{i + 1}}} = {mathtext(c)}$" for i, c in enumerate(coords)],
        "coord_units": [unit_text(u) for u in cunits],
        "force_labels": [f"${mathtext(f)}$" for f in forces],
        "force_units": [unit_text(u) for u in funits],
        "gain_units": gain_units,
    }


def factor_label(name: str) -> str:
    """Mathtext label of a gain: ``"kp1"`` -> ``"$k_{p1}$"`` (other names unchanged)."""
    m = GAIN_RE.match(str(name))
    return rf"$k_{{{m.group(1)}{m.group(2)}}}$" if m else str(name)


def format_omega(omega: float) -> str:
    """:math:`\\Omega` as a multiple of π where it is one (``"2π"``, ``"π/2"``), else ``"%.4g"``."""
    ratio = float(omega) / math.pi
    frac = Fraction(ratio).limit_denominator(12)
    if frac != 0 and abs(float(frac) - ratio) <= 1e-9 * max(1.0, abs(ratio)):
        num = {1: "", -1: "-"}.get(frac.numerator, str(frac.numerator))
        return f"{num}π" + ("" if frac.denominator == 1 else f"/{frac.denominator}")
    return f"{omega:.4g}"


def case_label(omega: float, gains: Mapping | None = None, rho_d: float | None = None,
               multiline: bool = False, digits: int = 4) -> str:
    """Format a case for a figure or panel title.

    Parameters
    ----------
    omega : float
        :math:`\\Omega`, rad/s; written as a multiple of π when it is one.
    gains : mapping, optional
        ``{"kp1": float, ...}``, written in the given order as :math:`k_{p1}` etc.
    rho_d : float, optional
        Target multiplier :math:`\\rho_d`.
    multiline : bool
        Put the gains on a second line (for narrow panels).
    digits : int
        Significant digits of the gains.

    Returns
    -------
    str
        E.g. ``"Ω = 2π rad/s, $k_{p1}$ = 37.16, $k_{d1}$ = 29.24"``.

    Examples
    --------
    >>> case_label(2 * math.pi, {"kp1": 37.1617, "kd1": 29.241})
    'Ω = 2π rad/s, $k_{p1}$ = 37.16, $k_{d1}$ = 29.24'
    """
    head = f"Ω = {format_omega(omega)} rad/s"
    if rho_d is not None:
        head += rf", $\rho_d$ = {float(rho_d):g}"
    if not gains:
        return head
    parts = [f"{factor_label(k)} = {float(v):.{digits}g}" for k, v in gains.items()]
    if multiline and len(parts) > 2:  # two gains a line keeps narrow panel titles inside the panel
        body = "\n".join(", ".join(parts[i:i + 2]) for i in range(0, len(parts), 2))
    else:
        body = ", ".join(parts)
    return head + ("\n" if multiline else ", ") + body


def case_label_from_gains(gains, multiline: bool = False, rho_d: bool = False, digits: int = 4) -> str:
    """:func:`case_label` of a row of the gains table.

    Parameters
    ----------
    gains : DataFrame, Series or mapping
        The gains table (its first row is used) or one row of it: ``omega``,
        the gains ``kp1..``/``kd1..`` and optionally ``rho_d``.
    multiline : bool
        Put the gains on a second line.
    rho_d : bool
        Include :math:`\\rho_d` (if the row has it).
    digits : int
        Significant digits of the gains.

    Returns
    -------
    str
    """
    row = gains.iloc[0] if hasattr(gains, "columns") else gains
    row = dict(row)
    if "omega" not in row:
        raise ConfigError(f"gains row has no `omega`; columns are {sorted(row)}")
    g = {k: row[k] for k in row if GAIN_RE.match(str(k))}
    rd = row.get("rho_d") if rho_d else None
    return case_label(float(row["omega"]), g, rd, multiline=multiline, digits=digits)


_CASE_ID = re.compile(r"^(\d+)pi$")


def case_title(case_id, gains_tables: Mapping | None = None, multiline: bool = False, rho_d: float | None = None) -> str:
    """Title of a case in a pipeline figure.

    With the case's gains table (``gains_tables[case_id]``, columns ``omega``
    and the gains) the title is :func:`case_label_from_gains`; otherwise a case
    id ``<k>pi`` is written :math:`\\Omega = k\\pi` rad/s (with ``rho_d`` if
    given), and any other id as it is.
    """
    g = (gains_tables or {}).get(case_id)
    if g is not None and len(g) and "omega" in g.columns:
        return case_label_from_gains(g, multiline=multiline)
    m = _CASE_ID.match(str(case_id))
    return case_label(int(m.group(1)) * math.pi, rho_d=rho_d) if m else str(case_id)


def paper_item(name: str, spec: dict) -> str:
    """What a configured table or figure reproduces: ``"Table VI"``, ``"Fig. 3"``, else its kind.

    The item is read from the start of the ``caption`` (``"Table III: ..."``, ``"T-R Fig. 3: ..."``);
    without one it is the ``kind`` in words (``"modal constants"``), or ``name``.
    """
    m = ITEM_RE.match(str(spec.get("caption") or ""))
    if m:
        return re.sub(" +", " ", m.group(1))
    return str(spec.get("kind") or name).replace("_", " ")
