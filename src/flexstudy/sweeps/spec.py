"""Design-space sweeps: points over an arm's own parameters, Omega and the target; blocks; point keys.

A sweep (config ``sweeps.<name>``) names an arm file, **axes** and **analyses**:

* an axis ranges over a numeric arm parameter (a key path into the arm file, e.g.
  ``parameters.length``, ``payload_mass`` for ``parameters.payload_mass``, or
  ``chain[1].body.payload.mass``), over ``omega_over_pi`` (or ``omega``, rad/s) or over
  the target (``rho_d`` or ``decay_rate``, 1/s); its values are ``values: [...]``, or
  ``range: [a, b]`` + ``points: n`` (``scale: linear`` or ``log``), or, for a sampled
  parameter, ``range`` or ``relative: r`` (nominal x [1 - r, 1 + r]);
* the points are the full grid of the axes (``points: grid``, the default) or a seeded
  sample of the range axes crossed with the grid of the ``values`` axes:
  ``points: {sample: sobol | lhs | saltelli, n: N, seed: s}`` (``scipy.stats.qmc``;
  ``saltelli`` is SALib's Sobol'-index design of N (D + 2) points).  A Sobol sample of
  more points starts with the points of the smaller one, so it can be extended; an LHS
  sample cannot.

Every point has an **id** from its axis values alone (``point_id``), so a point keeps its id
when axes are extended, the sample grows or the blocks change, and a **key**
(:func:`point_key`) that also covers the arm file, the analyses' settings and the code:
a stored result is reused only for an equal key.

**Blocks** (one job each) are tiles of the point set: per grid axis, its sorted values in
tiles of ``block.<axis>`` values (default: 1 for ``omega_over_pi`` and the target, the
whole axis otherwise); per sample, ``block.sample`` consecutive sample points (default
256).  Appending values beyond the last full tile of an axis (or points to a sample) adds
new blocks and leaves the others' points unchanged; a block whose tile grew recomputes only
its new points (:mod:`flexstudy.sweeps.compute` reuses stored points by key).
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..models.arms import arm_file_path, read_yaml
from ..models.arms import parameter_path as _param_nominal, set_path as _set  # the arm files' key paths
from ..errors import ConfigError
from ..design.targets import resolve_target
from ..validity import resolve_thresholds
from .gradients import check_gradient_spec

__all__ = ["Axis", "Sweep", "resolve_sweep", "sweep_points", "sweep_blocks", "point_key", "arm_data_at",
           "code_fingerprint", "POINT_LIMIT", "ANALYSES", "column_name"]

#: points a sweep may have without ``allow_large: true``
POINT_LIMIT = 100_000
#: the analyses a sweep can run, in the order of the dataset
ANALYSES = ("fastest", "design", "evaluate")
#: default tile sizes (values per block) of the special axes; other grid axes: the whole axis
_TILE_DEFAULT = {"omega_over_pi": 1, "omega": 1, "rho_d": 1, "decay_rate": 1}
_SAMPLE_BLOCK = 256
_SPECIAL = ("omega_over_pi", "omega", "rho_d", "decay_rate")


def column_name(path: str) -> str:
    """Dataset column of an axis: its path with every non-alphanumeric run as ``_`` (``chain_1_body_length``)."""
    if path.startswith("parameters."):
        path = path[len("parameters."):]
    return re.sub(r"_+", "_", re.sub(r"[^A-Za-z0-9]+", "_", path)).strip("_")


@dataclass
class Axis:
    """One axis of a sweep.

    Attributes
    ----------
    name : str
        The key under ``axes`` (a parameter path, ``omega_over_pi``, ``omega``, ``rho_d`` or ``decay_rate``).
    role : str
        ``"parameter"``, ``"omega"`` or ``"target"``.
    column : str
        Column name in the dataset.
    path : list
        Tokens of the key path into the arm file (parameters only).
    values : ndarray or None
        Grid values (``values``, or ``range`` + ``points``); None for a sampled axis.
    low, high : float
        Range of a sampled axis.
    scale : str
        ``linear`` or ``log``.
    """

    name: str
    role: str
    column: str
    path: list = field(default_factory=list)
    values: np.ndarray | None = None
    low: float = math.nan
    high: float = math.nan
    scale: str = "linear"
    nominal: float | None = None

    @property
    def sampled(self) -> bool:
        return self.values is None


@dataclass
class Sweep:
    """A resolved, validated sweep (:func:`resolve_sweep`)."""

    name: str
    arm_file: str
    arm_data: dict
    axes: list
    mode: str  # "grid" or the sample kind
    sample_n: int = 0
    seed: int = 0
    analyses: dict = field(default_factory=dict)
    target: dict | None = None
    efforts: dict = field(default_factory=dict)
    engine: dict = field(default_factory=dict)
    tiles: dict = field(default_factory=dict)
    sample_block: int = _SAMPLE_BLOCK
    allow_large: bool = False
    figures: dict = field(default_factory=dict)
    readings: dict = field(default_factory=dict)
    #: validity thresholds (``validity``: :func:`flexstudy.validity.resolve_thresholds`)
    validity: dict = field(default_factory=dict)
    sensitivity: dict | None = None
    source: str = "<config>"
    #: Omega (rad/s) of a sweep without an Omega axis
    fixed_omega: float | None = None
    #: the arm file as found (working directory first, then the workflow root)
    arm_path: str = ""

    @property
    def grid_axes(self) -> list:
        return [a for a in self.axes if not a.sampled]

    @property
    def sampled_axes(self) -> list:
        return [a for a in self.axes if a.sampled]

    @property
    def columns(self) -> list:
        return [a.column for a in self.axes]

    def settings(self) -> dict:
        """Everything besides the point that determines a point's results (part of its key)."""
        engine = {k: v for k, v in self.engine.items() if k != "specialise"}  # equal results either way
        return {"analyses": self.analyses, "target": self.target, "efforts": self.efforts, "engine": engine,
                "validity": self.validity}


def _num_list(v, where):
    if not isinstance(v, list) or not v or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        raise ConfigError(f"{where}: expected a non-empty list of numbers; got {v!r}")
    return [float(x) for x in v]


def _axis_values(spec, where, log_ok=True):
    """Grid values of an axis spec with ``values`` or ``range`` + ``points``; None if it is to be sampled."""
    if "values" in spec:
        vals = _num_list(spec["values"], f"{where}.values")
        if len(set(vals)) != len(vals):
            raise ConfigError(f"{where}.values: expected distinct values; got {spec['values']}")
        return np.array(vals)
    if "points" in spec:
        lo, hi = _num_list(spec["range"], f"{where}.range")
        n = int(spec["points"])
        if spec.get("scale", "linear") == "log":
            if not lo > 0:
                raise ConfigError(f"{where}.range: a log axis needs values > 0; got {spec['range']}")
            return np.geomspace(lo, hi, n)
        return np.linspace(lo, hi, n)
    return None


def resolve_sweep(name: str, spec: dict, source: str = "<config>", root=".", check: bool = True) -> Sweep:
    """Resolve and check one ``sweeps.<name>`` block (after the schema); raise ConfigError naming the key path.

    Parameters
    ----------
    name : str
    spec : dict
        The block, schema-validated.
    source : str
        The config file(s), for messages.
    root : path
        Where relative arm files are looked up after the working directory.
    check : bool
        Also build the arm at the extremes of every parameter axis (the domain check of the
        arm schema); a job re-resolving a checked sweep skips it.
    """
    where = f"sweeps.{name}"
    arm_path = arm_file_path(spec["arm"], root)
    if not arm_path.is_file():
        raise ConfigError(f"{source}: {where}.arm: expected an existing arm file; got {spec['arm']!r}")
    data = read_yaml(arm_path)
    if not isinstance(data, dict):
        raise ConfigError(f"{arm_path}: (top level): expected a mapping; got {type(data).__name__}")
    sample = spec.get("points", "grid")
    mode = "grid" if sample == "grid" else sample["sample"]
    axes, seen = [], {}
    for key, a in spec["axes"].items():
        w = f"{source}: {where}.axes.{key}"
        if not a:
            raise ConfigError(f"{w}: expected `values`, or `range` with `points` (grid) or alone (sampled); got an empty axis")
        if "values" in a and ("range" in a or "points" in a or "relative" in a):
            raise ConfigError(f"{w}: expected either `values` or `range`/`points`/`relative`; got {sorted(a)}")
        if "values" in a and not a["values"]:
            raise ConfigError(f"{w}.values: expected at least one value; got an empty list")
        role = "omega" if key in ("omega_over_pi", "omega") else "target" if key in ("rho_d", "decay_rate") else "parameter"
        ax = Axis(name=key, role=role, column=column_name(key), scale=a.get("scale", "linear"))
        if role == "parameter":
            ax.path, ax.nominal = _param_nominal(data, key, f"{where}.axes.{key}", source)
        if "relative" in a:
            if role != "parameter":
                raise ConfigError(f"{w}.relative: only a parameter axis has a nominal value; use `range`")
            r = float(a["relative"])
            if ax.nominal == 0:
                raise ConfigError(f"{w}.relative: the nominal value is 0, a relative spread is empty; use `range`")
            a = {**a, "range": sorted([ax.nominal * (1 - r), ax.nominal * (1 + r)])}
        if "range" in a:
            lo, hi = _num_list(a["range"], f"{w}.range")
            if len(a["range"]) != 2 or not lo < hi:
                raise ConfigError(f"{w}.range: expected [low, high] with low < high; got {a['range']}")
            ax.low, ax.high = lo, hi
        elif "values" not in a:
            raise ConfigError(f"{w}: expected `values`, `range` or `relative`; got {sorted(a)}")
        ax.values = _axis_values(a, w)
        if ax.values is None and mode == "grid":
            raise ConfigError(f"{w}.points: a grid sweep needs `points` with `range` (or `values`); got {sorted(a)}")
        if ax.values is not None and "points" in a and mode != "grid" and "values" not in a:
            pass  # a range+points axis in a sampled sweep is a grid axis crossed with the sample
        if ax.column in seen:
            raise ConfigError(f"{w}: names the same dataset column {ax.column!r} as axis {seen[ax.column]!r}")
        seen[ax.column] = key
        axes.append(ax)
    roles = [a.role for a in axes]
    if roles.count("omega") > 1 or roles.count("target") > 1:
        raise ConfigError(f"{source}: {where}.axes: expected at most one Omega axis and one target axis; got "
                          f"{[a.name for a in axes if a.role != 'parameter']}")
    sampled = [a for a in axes if a.sampled]
    if mode != "grid" and not sampled:
        raise ConfigError(f"{source}: {where}.points: a sampled sweep needs at least one axis with `range` and no "
                          "`points`; every axis is a grid axis")
    for a in axes:
        if a.role == "omega":
            lo = a.low if a.sampled else float(np.min(a.values))
            if not lo > 0:
                raise ConfigError(f"{source}: {where}.axes.{a.name}: expected values > 0; got a minimum of {lo}")
    analyses = {}
    for an in ANALYSES:
        if an in spec.get("analyses", {}):
            analyses[an] = copy.deepcopy(spec["analyses"][an])
    ev = analyses.get("evaluate")
    if ev is not None and "paper" in ev:
        from ..papers.reference import PAPERS

        w = f"{source}: {where}.analyses.evaluate"
        if ev["paper"] not in PAPERS:
            raise ConfigError(f"{w}.paper: expected one of {sorted(PAPERS)}; got {ev['paper']!r}")
        designs = PAPERS[ev["paper"]].get("gains", {})
        if ev.get("case") not in designs:
            raise ConfigError(f"{w}.case: expected a case with gains in paper {ev['paper']!r} {sorted(designs)}; "
                              f"got {ev.get('case')!r}")
        ev["gains"] = {k: float(v) for k, v in designs[ev["case"]].items()}
    if not analyses:
        raise ConfigError(f"{source}: {where}.analyses: expected at least one of {list(ANALYSES)}; got none")
    target = spec.get("target")
    has_target_axis = "target" in roles
    if target is not None and has_target_axis:
        raise ConfigError(f"{source}: {where}.target: the target is also an axis "
                          f"({[a.name for a in axes if a.role == 'target'][0]}); give one of them")
    if "design" in analyses and target is None and not has_target_axis:
        raise ConfigError(f"{source}: {where}.target: the design analysis needs a target (`target: {{rho_d: ...}}` "
                          "or `{decay_rate: ...}`, or a `rho_d` / `decay_rate` axis); got none")
    if "omega" not in roles and "omega" not in spec and "omega_over_pi" not in spec:
        raise ConfigError(f"{source}: {where}: expected an `omega_over_pi` (or `omega`) axis, or a fixed "
                          "`omega_over_pi:` value; got neither")
    sw = Sweep(name=name, arm_file=str(spec["arm"]), arm_data=data, axes=axes, mode=mode,
               sample_n=int(sample["n"]) if mode != "grid" else 0,
               seed=int(sample.get("seed", 0)) if mode != "grid" else 0,
               analyses=analyses, target=copy.deepcopy(target),
               efforts=dict(spec.get("efforts", {})), engine=dict(spec.get("engine", {})),
               tiles=dict(spec.get("block", {})), allow_large=bool(spec.get("allow_large", False)),
               figures=copy.deepcopy(spec.get("figures", {})), readings=copy.deepcopy(spec.get("readings", {})),
               sensitivity=copy.deepcopy(spec.get("sensitivity")), source=source, arm_path=str(arm_path),
               validity=resolve_thresholds(spec.get("validity"), f"{source}: {where}.validity"))
    if "omega" not in roles:
        sw.fixed_omega = math.pi * float(spec["omega_over_pi"]) if "omega_over_pi" in spec else float(spec["omega"])
    for key in sw.tiles:
        if key != "sample" and key not in spec["axes"]:
            raise ConfigError(f"{source}: {where}.block.{key}: expected an axis of the sweep {list(spec['axes'])} "
                              "or `sample`; got an unknown name")
    if mode == "saltelli" and [a for a in axes if not a.sampled]:
        raise ConfigError(f"{source}: {where}.points: a Saltelli sample takes only sampled axes (`range` or "
                          f"`relative`); grid axes {[a.name for a in axes if not a.sampled]}: fix them in the arm "
                          "file or a `omega_over_pi:` value")
    if sw.sensitivity is not None and mode != "saltelli":
        raise ConfigError(f"{source}: {where}.sensitivity: Sobol' indices need `points: {{sample: saltelli, ...}}`; "
                          f"got points {sample!r}")
    n = count_points(sw)
    if n > POINT_LIMIT and not sw.allow_large:
        raise ConfigError(f"{source}: {where}: {n} points exceed the limit of {POINT_LIMIT} points; set "
                          f"`{where}.allow_large: true` to run it")
    _check_gain_specs(sw, data, where, source)
    check_gradient_spec(sw, where, source)
    if check:
        _check_domains(sw, data, where, source, arm_path)
    return sw


def settings_hash(sw: Sweep) -> str:
    """16 hex digits over the arm file's content and the sweep's settings (a block's rerun trigger)."""
    s = json.dumps({"arm": sw.arm_data, "settings": sw.settings(), "axes": [a.name for a in sw.axes]},
                   sort_keys=True, default=repr)
    return hashlib.sha256(s.encode()).hexdigest()[:16]


def figure_specs(sw: Sweep) -> dict:
    """The sweep's heatmaps: ``figures`` of the config, or one default per analysis over the first two grid
    axes (faceted by the third; axes beyond it must hold one value)."""
    if sw.figures:
        return {k: dict(v) for k, v in sw.figures.items()}
    grid = [a.column for a in sw.grid_axes if len(a.values) > 1]
    if sw.mode != "grid" or len(grid) < 2 or len(grid) > 3:
        return {}
    color = {"design": "kp1", "fastest": "decay_rate_min", "evaluate": "rho_max"}
    out = {}
    for an in sw.analyses:
        spec = {"analysis": an, "x": grid[0], "y": grid[1], "color": color[an]}
        if len(grid) == 3:
            spec["facet"] = grid[2]
        out[an] = spec
    return out


def count_points(sw: Sweep) -> int:
    grid = int(np.prod([len(a.values) for a in sw.grid_axes])) if sw.grid_axes else 1
    if sw.mode == "grid":
        return grid
    n = sw.sample_n * (len(sw.sampled_axes) + 2) if sw.mode == "saltelli" else sw.sample_n
    return grid * n


def _gain_names(data) -> list:
    if data.get("model") == "chain":
        a = len(data.get("chain", []))
    elif data.get("model") == "tr_manipulator":
        a = 2
    else:
        a = 1
    return [f"kp{i + 1}" for i in range(a)] + [f"kd{i + 1}" for i in range(a)]


def _check_gain_specs(sw, data, where, source):
    names = _gain_names(data)
    for an, spec in sw.analyses.items():
        for key in ("reference", "gains", "box"):
            if key in spec:
                got = sorted(spec[key])
                if got != sorted(names):
                    raise ConfigError(f"{source}: {where}.analyses.{an}.{key}: expected one entry per gain of the arm "
                                      f"{names}; got {list(spec[key])}")
                for g, v in spec[key].items():
                    if key == "box":
                        lo, hi = _num_list(v, f"{source}: {where}.analyses.{an}.box.{g}")
                        if len(v) != 2 or not 0 < lo < hi:
                            raise ConfigError(f"{source}: {where}.analyses.{an}.box.{g}: expected [low, high] with "
                                              f"0 < low < high; got {v}")
                    elif not (isinstance(v, (int, float)) and v > 0):
                        raise ConfigError(f"{source}: {where}.analyses.{an}.{key}.{g}: expected a number > 0; got {v!r}")
        if an in ("design", "fastest") and "box" not in spec:
            raise ConfigError(f"{source}: {where}.analyses.{an}.box: missing (the gain box, [low, high] per gain)")
        if an == "design" and "reference" not in spec:
            raise ConfigError(f"{source}: {where}.analyses.design.reference: missing (the reference gain set the "
                              "design is nearest to, in ln k)")
        if an == "evaluate" and "gains" not in spec:
            raise ConfigError(f"{source}: {where}.analyses.evaluate.gains: missing (the fixed gain set)")
        if an == "design":
            for g, v in spec["reference"].items():
                lo, hi = spec["box"][g]
                if not lo <= v <= hi:
                    raise ConfigError(f"{source}: {where}.analyses.design.reference.{g}: expected a value inside "
                                      f"the box [{lo}, {hi}]; got {v}")


def _check_domains(sw, data, where, source, arm_path):
    """Every parameter axis at its extremes builds a valid arm (the arm schema's domain), before any job."""
    from ..models.arms import arm_from_dict

    omegas = [sw.fixed_omega] if sw.fixed_omega else []
    for a in sw.axes:
        if a.role == "omega":
            vals = [a.low, a.high] if a.sampled else [float(np.min(a.values)), float(np.max(a.values))]
            omegas = [v * math.pi if a.name == "omega_over_pi" else v for v in vals]
    for a in sw.axes:
        if a.role == "omega" or a.role == "target":
            vals = [a.low, a.high] if a.sampled else [float(np.min(a.values)), float(np.max(a.values))]
            if a.role == "target":
                for v in vals:
                    for w in omegas:
                        resolve_target({a.name: v}, w, f"{source}: {where}.axes.{a.name}")
            continue
        vals = [a.low, a.high] if a.sampled else [float(np.min(a.values)), float(np.max(a.values))]
        for v in vals:
            d = copy.deepcopy(data)
            _set(d, a.path, v)
            try:
                arm_from_dict(d, f"{arm_path} with {a.name} = {v!r}")
            except ConfigError as exc:
                raise ConfigError(f"{source}: {where}.axes.{a.name}: the value {v!r} is outside the parameter's "
                                  f"domain: {exc}") from None
    if sw.target is not None:
        for w in omegas:
            resolve_target(sw.target, w, f"{source}: {where}.target")


def _fmt(v: float) -> str:
    return repr(float(v))


def point_id(values: dict) -> str:
    """12 hex digits of SHA-256 over the sorted ``column=repr(value)`` pairs: the point's identity."""
    s = ";".join(f"{k}={_fmt(v)}" for k, v in sorted(values.items()))
    return hashlib.sha256(s.encode()).hexdigest()[:12]


def _sample(sw: Sweep) -> np.ndarray:
    """Unit-cube sample (n, D) of the sampled axes, in the sample's order."""
    d = len(sw.sampled_axes)
    if sw.mode == "sobol":
        from scipy.stats import qmc

        return qmc.Sobol(d=d, scramble=True, seed=sw.seed).random(sw.sample_n)
    if sw.mode == "lhs":
        from scipy.stats import qmc

        return qmc.LatinHypercube(d=d, seed=sw.seed).random(sw.sample_n)
    if sw.mode == "saltelli":
        from SALib.sample import sobol as salib_sobol

        prob = {"num_vars": d, "names": [a.column for a in sw.sampled_axes], "bounds": [[0.0, 1.0]] * d}
        return salib_sobol.sample(prob, sw.sample_n, calc_second_order=False, scramble=True, seed=sw.seed)
    raise ConfigError(f"{sw.source}: sweeps.{sw.name}.points.sample: expected sobol, lhs or saltelli; got {sw.mode!r}")


def salib_problem(sw: Sweep) -> dict:
    """SALib's problem dict of a sampled sweep (names are the dataset columns; bounds in SI units)."""
    return {"num_vars": len(sw.sampled_axes), "names": [a.column for a in sw.sampled_axes],
            "bounds": [[a.low, a.high] for a in sw.sampled_axes]}


def sweep_points(sw: Sweep) -> pd.DataFrame:
    """Every point of a sweep: ``point_id``, ``sample_index`` (sampled sweeps; -1 on grids), one column per axis.

    Grid values come in the order of each axis' sorted values; a sample's points in the sample's order.
    The ``tile_<column>`` columns (grid axes) and ``tile_sample`` give each point's block tile.
    """
    grid = sw.grid_axes
    grids = [np.sort(a.values) for a in grid]
    mesh = np.meshgrid(*grids, indexing="ij") if grid else []
    gcols = {a.column: m.ravel() for a, m in zip(grid, mesh)} if grid else {}
    ng = len(next(iter(gcols.values()))) if gcols else 1
    out = {}
    if sw.mode == "grid":
        out.update(gcols)
        out["sample_index"] = np.full(ng, -1, dtype=np.int64)
    else:
        u = _sample(sw)
        ns = u.shape[0]
        for j, a in enumerate(sw.sampled_axes):
            x = u[:, j]
            v = a.low * (a.high / a.low) ** x if a.scale == "log" else a.low + x * (a.high - a.low)
            out[a.column] = np.tile(v, ng)
        for c, v in gcols.items():
            out[c] = np.repeat(v, ns)
        out["sample_index"] = np.tile(np.arange(ns, dtype=np.int64), ng)
    df = pd.DataFrame(out)
    df = df[["sample_index"] + [a.column for a in sw.axes]]
    df.insert(0, "point_id", [point_id(dict(zip(sw.columns, row))) for row in df[sw.columns].to_numpy()])
    for a, g in zip(grid, grids):
        tile = int(sw.tiles.get(a.name, _TILE_DEFAULT.get(a.name, len(g))))
        pos = np.searchsorted(g, df[a.column].to_numpy())
        df[f"tile_{a.column}"] = pos // max(tile, 1)
    if sw.mode != "grid":
        df["tile_sample"] = df["sample_index"] // int(sw.tiles.get("sample", _SAMPLE_BLOCK))
    if df["point_id"].duplicated().any():
        dup = df.loc[df["point_id"].duplicated(), sw.columns].iloc[0].to_dict()
        raise ConfigError(f"{sw.source}: sweeps.{sw.name}: the point {dup} occurs twice")
    return df


def sweep_blocks(sw: Sweep, points: pd.DataFrame | None = None) -> dict:
    """``{block name: list of point ids}``: the tiles of the point set, in a stable order."""
    pts = sweep_points(sw) if points is None else points
    tcols = [c for c in pts.columns if c.startswith("tile_")]
    if not tcols:
        return {"b": pts["point_id"].tolist()}
    out = {}
    for key, grp in pts.groupby(tcols, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        name = "-".join(f"{c[5:]}{int(k)}" for c, k in zip(tcols, key))
        out[name] = grp["point_id"].tolist()
    return out


def code_fingerprint() -> str:
    """SHA-256 of the package's source and schema files (16 hex digits): part of every point key."""
    base = Path(__file__).resolve().parent.parent  # the package root
    h = hashlib.sha256()
    for p in sorted(base.rglob("*")):
        if p.suffix in (".py", ".json") and "__pycache__" not in p.parts:
            h.update(str(p.relative_to(base)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def arm_data_at(sw: Sweep, row: dict) -> dict:
    """The arm-file content at a point (the parameter axes' values written into a copy)."""
    d = copy.deepcopy(sw.arm_data)
    for a in sw.axes:
        if a.role == "parameter":
            _set(d, a.path, float(row[a.column]))
    return d


def point_omega(sw: Sweep, row: dict) -> float:
    """:math:`\\Omega` of a point, rad/s."""
    for a in sw.axes:
        if a.role == "omega":
            return math.pi * float(row[a.column]) if a.name == "omega_over_pi" else float(row[a.column])
    return float(sw.fixed_omega)


def point_target(sw: Sweep, row: dict) -> dict | None:
    """The target spec (``{rho_d: ..}`` or ``{decay_rate: ..}``) at a point, or None."""
    for a in sw.axes:
        if a.role == "target":
            return {a.name: float(row[a.column])}
    return sw.target


def point_key(sw: Sweep, row: dict, fingerprint: str) -> str:
    """SHA-256 (24 hex digits) of everything that determines a point's results."""
    payload = {"code": fingerprint, "arm": arm_data_at(sw, row), "omega": _fmt(point_omega(sw, row)),
               "target": point_target(sw, row), "settings": sw.settings()}
    s = json.dumps(payload, sort_keys=True, default=repr)
    return hashlib.sha256(s.encode()).hexdigest()[:24]
