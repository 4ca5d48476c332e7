"""Study configuration: validation beyond the JSON Schema and resolution of per-case settings.

``config/config.yaml`` lists studies; each names an arm file, Taguchi defaults,
cases (Omega, rho_d, optional overrides), and the tables and figures to make.
The workflow validates it with ``snakemake.utils.validate`` against
``workflow/schemas/config.schema.json``; :func:`check_config` repeats that
validation with messages naming the file and key, adds the checks a schema
cannot express (increasing levels, references between keys, unique output
names) and loads every arm file, so that bad input fails before any job runs.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from .models.arms import arm_file_path, load_arm
from .errors import ConfigError
from .report.plots.registry import FIGURE_KINDS
from .report.tables import TABLE_KINDS
from .design.targets import resolve_target
from .validation import validate

__all__ = ["check_config", "check_sweeps", "resolve_study", "resolve_schedule", "resolve_robustness", "schedule_omegas",
           "case_omega", "TABLE_KINDS", "FIGURE_KINDS", "DESIGN_TABLES"]

#: table names the workflow writes itself (results/tables/<name>.parquet)
#: tables of the design analyses (robustness, its limits, the fastest decay), aggregated over every study
DESIGN_TABLES = ("robustness", "robustness_limits", "fastest_decay")
RESERVED_TABLES = frozenset({"verification", "fidelity", "fidelity_hifi", "mode_convergence", "closed_loop_modes", "orbits",
                             *DESIGN_TABLES})
#: figure names the workflow writes itself (results/figures/<name>.png)
RESERVED_FIGURES = frozenset({"mode_convergence"})


def _gain_key(item):
    name = item[0]
    return (0 if name.startswith("kp") else 1, int(name[2:]) if name[2:].isdigit() else 0, name)


def case_omega(case: dict) -> float:
    """Omega of a case, rad/s (``omega`` or ``omega_over_pi`` times pi)."""
    return float(case["omega"]) if "omega" in case else math.pi * float(case["omega_over_pi"])


def resolve_study(study: dict, case_id: str) -> dict:
    """Settings of one case with the study defaults filled in.

    The target is ``rho_d`` or ``decay_rate`` (:func:`flexstudy.design.targets.resolve_target`); both are
    returned, ``rho_d`` being the one the Taguchi design uses (:math:`\\rho_d = e^{\\sigma_d T}`).
    """
    case = study["cases"][case_id]
    tag = study.get("taguchi", {})
    omega = case_omega(case)
    rho_d, sigma_d = resolve_target(case, omega, f"cases.{case_id}")
    return {
        "case": case_id,
        "omega": omega,
        "rho_d": rho_d,
        "decay_rate_d": sigma_d,
        "target": "decay_rate" if "decay_rate" in case else "rho_d",
        # factors in the canonical order kp1, kp2, ..., kd1, kd2, ... (the L9 column of each gain
        # must not depend on the order of keys in the YAML file)
        "levels": {k: [float(v) for v in vals]
                   for k, vals in sorted(case.get("levels", tag.get("levels", {})).items(), key=_gain_key)},
        "iterations": int(case.get("iterations", tag.get("iterations", 60))),
        "tolerance": float(case.get("tolerance", tag.get("tolerance", 1e-6))),
        "refine": case.get("refine"),
        "transient": case.get("transient", study.get("transient")),
        "robustness": resolve_robustness(study, case_id),
    }


def _robustness_spec(study: dict, case_id: str) -> dict | None:
    """The study's ``robustness`` block updated by the case's (keys of the case win)."""
    base, own = study.get("robustness"), study["cases"][case_id].get("robustness")
    if base is not None and own is None and "cases" in base and case_id not in base["cases"]:
        base = None  # the study block names its cases and this is not one of them
    if base is None and own is None:
        return None
    spec = {**(base or {}), **(own or {})}
    spec.pop("cases", None)
    return spec


def resolve_robustness(study: dict, case_id: str) -> dict | None:
    """Robustness settings of a case: the study's ``robustness`` block updated by the case's, defaults filled in.

    ``None`` when neither is configured.
    """
    spec = _robustness_spec(study, case_id)
    if spec is None:
        return None
    params = {name: {"distribution": "uniform", **dict(u)} for name, u in spec.get("parameters", {}).items()}
    return {
        "samples": int(spec.get("samples", 1000)),
        "seed": int(spec.get("seed", 0)),
        "parameters": params,
        "robust": bool(spec.get("robust", False)),
        "design_samples": int(spec.get("design_samples", 32)),
        "worst_case_starts": int(spec.get("worst_case_starts", 0)),
        "sweep": dict(spec["sweep"]) if "sweep" in spec else None,
    }


def schedule_omegas(spec: dict):
    """The n frequencies (rad/s) of a gain schedule, :math:`\\pi` times an even grid of ``omega_over_pi``."""
    import numpy as np

    lo, hi = (float(v) for v in spec["omega_over_pi"])
    return math.pi * np.linspace(lo, hi, int(spec["points"]))


def resolve_schedule(study: dict) -> dict | None:
    """Gain-schedule settings of a study with defaults filled in (``None`` if not configured).

    The target per Omega is in ``rho_d`` (list) and ``decay_rate_d`` (list).
    """
    spec = study.get("schedule")
    if spec is None:
        return None
    tag = study.get("taguchi", {})
    omegas = schedule_omegas(spec)
    targets = [resolve_target(spec, float(w), "schedule") for w in omegas]
    return {
        "omega": [float(w) for w in omegas],
        "rho_d": [t[0] for t in targets],
        "decay_rate_d": [t[1] for t in targets],
        "target": "decay_rate" if "decay_rate" in spec else "rho_d",
        "target_value": float(spec.get("decay_rate", spec.get("rho_d"))),
        "tolerance": float(spec.get("tolerance", tag.get("tolerance", 1e-6))),
        "max_newton": int(spec.get("max_newton", 12)),
        "levels": {k: [float(v) for v in vals] for k, vals in sorted(tag.get("levels", {}).items(), key=_gain_key)},
        "iterations": int(tag.get("iterations", 60)),
        "refine": spec.get("refine"),
        "rule": spec.get("rule"),
    }


def _check_uncertainty(arm, spec: dict, source: str, key: str) -> None:
    """Parameter names and ranges of a robustness block (names must be numeric parameters of the arm)."""
    from .engine.armbatch import parameter_bounds

    numeric = {k for k, v in arm.params.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    for name, u in spec["parameters"].items():
        k = f"{key}.parameters.{name}"
        if name not in numeric:
            raise ConfigError(f"{source}: {k}: expected a numeric parameter of arm '{arm.name}' {sorted(numeric)}; got {name!r}")
        nominal = float(arm.params[name])
        dist = u.get("distribution", "uniform")
        if ("relative" in u) == ("range" in u):
            raise ConfigError(f"{source}: {k}: expected exactly one of `relative` and `range`; got {sorted(u)}")
        if dist == "normal" and "range" in u:
            raise ConfigError(f"{source}: {k}.range: a normal distribution takes `relative` (standard deviation / nominal); got range {u['range']}")
        lo_b, strict = parameter_bounds(arm, name)
        rel = "> " if strict else ">= "
        if "range" in u:
            lo, hi = (float(v) for v in u["range"])
            if not lo < hi:
                raise ConfigError(f"{source}: {k}.range: expected [low, high] with low < high; got {u['range']}")
            if lo < lo_b or (strict and lo <= lo_b):
                raise ConfigError(f"{source}: {k}.range: expected values {rel}{lo_b:g} ({name}); got {u['range']}")
        elif nominal == 0:
            raise ConfigError(f"{source}: {k}.relative: the nominal {name} is 0, a relative spread is empty; use `range`")
        elif dist == "uniform" and (nominal * (1 - float(u["relative"])) < lo_b
                                    or (strict and nominal * (1 - float(u["relative"])) <= lo_b)):
            raise ConfigError(f"{source}: {k}.relative: expected nominal * (1 - relative) {rel}{lo_b:g} "
                              f"(nominal {name} = {nominal:g}); got {u['relative']}")
    sweep = spec.get("sweep")
    if sweep is not None:
        name = sweep["parameter"]
        if name not in numeric:
            raise ConfigError(f"{source}: {key}.sweep.parameter: expected a numeric parameter of arm '{arm.name}' "
                              f"{sorted(numeric)}; got {name!r}")
        lo, hi = (float(v) for v in sweep["range"])
        lo_b, strict = parameter_bounds(arm, name)
        if not lo < hi or lo < lo_b or (strict and lo <= lo_b):
            raise ConfigError(f"{source}: {key}.sweep.range: expected [low, high] with low < high and values "
                              f"{'>' if strict else '>='} {lo_b:g} ({name}); got {sweep['range']}")


def _check_continuations(arm, study: dict, source: str, where: str) -> None:
    """The library's checks of a study's ``continuations`` (start, parameter path, range, steps)."""
    from .response.continuation import check_continuation, check_path, start_value

    for name, spec in (study.get("continuations") or {}).items():
        key = f"{source}: {where}.continuations.{name}"
        check_path(arm, spec["parameter"], key)
        case = spec.get("case")
        if case is not None and case not in study["cases"]:
            raise ConfigError(f"{key}.case: expected a case of the study {sorted(study['cases'])}; got {case!r}")
        gains = spec.get("gains")
        if case is None and (gains is None or "omega_over_pi" not in spec):
            raise ConfigError(f"{key}: expected `case`, or both `omega_over_pi` and `gains`; got keys {sorted(spec)}")
        if gains is not None and sorted(gains) != sorted(arm.gain_names):
            raise ConfigError(f"{key}.gains: expected one value per gain of arm '{arm.name}' {arm.gain_names}; "
                              f"got {sorted(gains)}")
        om = spec.get("omega_over_pi", case_omega(study["cases"][case]) / math.pi if case is not None else None)
        check_continuation(spec, start_value(arm, spec, om, gains), key)


def _schema_path(root) -> Path:
    return Path(root) / "workflow" / "schemas" / "config.schema.json"


def check_sweeps(config: dict, source: str = "config/config.yaml", root=".") -> dict:
    """Resolve and check every sweep of a configuration (after :func:`check_config`); ``{name: Sweep}``.

    Raises
    ------
    ConfigError
        Naming ``source``, the key path (``sweeps.<name>....``), the expected and the actual value.
    """
    if not config.get("sweeps"):
        return {}
    from .sweeps.spec import resolve_sweep  # (imports pandas: only for a config with sweeps)

    return {name: resolve_sweep(name, spec, source, root) for name, spec in config["sweeps"].items()}


def check_config(config: dict, source: str = "config/config.yaml", root=".") -> dict:
    """Validate a study configuration and every arm it names; return ``{study: arm}``.

    Raises
    ------
    ConfigError
        Naming ``source`` (or the arm file), the key path, the expected and the actual value.
    """
    schema = json.loads(_schema_path(root).read_text(encoding="utf-8"))
    validate(config, schema, source)
    from .validity import resolve_thresholds

    resolve_thresholds(config.get("validity"), f"{source}: validity")
    arms = {}
    table_names, figure_names = {}, {}
    for sid, study in config.get("studies", {}).items():
        where = f"studies.{sid}"
        arm_path = arm_file_path(study["arm"], root)
        if not arm_path.is_file():
            raise ConfigError(f"{source}: {where}.arm: expected an existing arm file; got {study['arm']!r}")
        arm = load_arm(arm_path)
        arms[sid] = arm
        clm = study.get("closed_loop_modes")
        if clm and "arm" in clm and not arm_file_path(clm["arm"], root).is_file():
            raise ConfigError(f"{source}: {where}.closed_loop_modes.arm: expected an existing arm file; "
                              f"got {clm['arm']!r}")
        for cid in study["cases"]:
            c = resolve_study(study, cid)
            key = f"{where}.cases.{cid}"
            if not c["levels"]:
                raise ConfigError(f"{source}: {key}.levels: missing (and no {where}.taguchi.levels default)")
            if sorted(c["levels"]) != sorted(arm.gain_names):
                raise ConfigError(
                    f"{source}: {key}.levels: expected one entry per gain of arm '{arm.name}' {arm.gain_names}; "
                    f"got {list(c['levels'])}"
                )
            for g, vals in c["levels"].items():
                if len(vals) != 3 or not (vals[0] < vals[1] < vals[2]):
                    raise ConfigError(f"{source}: {key}.levels.{g}: expected three increasing numbers; got {vals}")
            for ref in study.get("robustness", {}).get("cases", []):
                if ref not in study["cases"]:
                    raise ConfigError(f"{source}: {where}.robustness.cases: expected a case of study '{sid}' "
                                      f"{sorted(study['cases'])}; got {ref!r}")
            spec = _robustness_spec(study, cid)
            if spec is not None:
                owner = key if "robustness" in study["cases"][cid] else where
                if "parameters" not in spec:
                    raise ConfigError(f"{source}: {owner}.robustness: missing required key(s) ['parameters'] "
                                      f"(neither here nor in {where}.robustness)")
                _check_uncertainty(arm, spec, source, f"{owner}.robustness")
            tr = c["transient"]
            if tr is not None and len(tr["x0"]) != 2 * arm.n:
                raise ConfigError(
                    f"{source}: {key}.transient.x0: expected {2 * arm.n} entries [y; dy] for arm '{arm.name}'; "
                    f"got {len(tr['x0'])}"
                )
        _check_continuations(arm, study, source, where)
        if "fastest_decay" in study:  # every gain in the box, 0 < low < high (the schema checks the types)
            from .design.fastest import check_box, check_polish

            check_box(study["fastest_decay"]["box"], arm.gain_names, where=f"{source}: {where}.fastest_decay.box")
            check_polish(study["fastest_decay"].get("polish"), where=f"{source}: {where}.fastest_decay.polish")
        if "schedule" in study:
            lo, hi = study["schedule"]["omega_over_pi"]
            if not lo < hi:
                raise ConfigError(f"{source}: {where}.schedule.omega_over_pi: expected [start, stop] with start < stop; "
                                  f"got {study['schedule']['omega_over_pi']}")
            resolve_schedule(study)
            if not study.get("taguchi", {}).get("levels"):
                raise ConfigError(f"{source}: {where}.schedule: needs {where}.taguchi.levels (the fallback design)")
        for kind, names, registry, reserved in (("tables", table_names, TABLE_KINDS, RESERVED_TABLES),
                                                ("figures", figure_names, FIGURE_KINDS, RESERVED_FIGURES)):
            for name, spec in study.get(kind, {}).items():
                if name in reserved:
                    raise ConfigError(
                        f"{source}: {where}.{kind}.{name}: name reserved for a built-in {kind[:-1]} {sorted(reserved)}"
                    )
                if spec["kind"] not in registry:
                    raise ConfigError(
                        f"{source}: {where}.{kind}.{name}.kind: expected one of {sorted(registry)}; got {spec['kind']!r}"
                    )
                if name in names:
                    raise ConfigError(f"{source}: {where}.{kind}.{name}: name already used by study '{names[name]}'")
                names[name] = sid
                refs = list(spec.get("cases", [])) + ([spec["case"]] if "case" in spec else [])
                for ref in refs:
                    if ref not in study["cases"]:
                        raise ConfigError(
                            f"{source}: {where}.{kind}.{name}: expected a case of study '{sid}' "
                            f"{sorted(study['cases'])}; got {ref!r}"
                        )
                if kind == "figures" and spec["kind"] == "transient":
                    for ref in refs:
                        if resolve_study(study, ref)["transient"] is None:
                            raise ConfigError(f"{source}: {where}.figures.{name}: case {ref!r} has no transient settings")
    return arms
