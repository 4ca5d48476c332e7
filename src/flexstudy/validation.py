"""Validation of arm files and study configurations against their JSON Schemas.

Messages name the file, the key path, what was expected and what was found,
e.g. ``config/arms/steel.yaml: parameters.length: expected a number > 0; got -0.5``.
"""

from __future__ import annotations

import functools
import json
import math
import re
from importlib import resources

from .errors import ConfigError

__all__ = ["load_schema", "validate", "check_finite", "key_path", "parameter_units"]


@functools.cache
def load_schema(name: str) -> dict:
    """Load a schema shipped with the package (``arm``); read once per process and shared (read only)."""
    text = resources.files("flexstudy").joinpath("schemas", f"{name}.schema.json").read_text()
    return json.loads(text)


_UNIT_RE = re.compile(r",\s*([^,()]+?)\s*(?:\([^()]*\))?\.?\s*$")


@functools.cache
def _parameter_units(kind: str) -> tuple:
    props = load_schema("arm").get("$defs", {}).get(kind, {}).get("properties", {})
    out = []
    for name, spec in props.items():
        m = _UNIT_RE.search(str(spec.get("description", "")))
        if m:
            out.append((name, m.group(1)))
    return tuple(out)


def parameter_units(kind: str) -> dict:
    """``{parameter: unit}`` of an arm kind's ``parameters``, read from the arm schema's descriptions
    (they end in ``", <unit>."``, e.g. ``"m_E, kg."``); parameters whose description names no unit
    are left out."""
    return dict(_parameter_units(kind))


def key_path(path) -> str:
    parts = []
    for p in path:
        if isinstance(p, int):
            parts.append(f"[{p}]")
        else:
            parts.append(("." if parts else "") + str(p))
    return "".join(parts) or "(top level)"


def _describe(err) -> str:
    v = err.validator
    val = err.validator_value
    inst = err.instance
    if v == "type":
        return f"expected {val}; got {inst!r} ({type(inst).__name__})"
    if v == "exclusiveMinimum":
        return f"expected a number > {val}; got {inst!r}"
    if v == "minimum":
        return f"expected a number >= {val}; got {inst!r}"
    if v == "maximum":
        return f"expected a number <= {val}; got {inst!r}"
    if v == "exclusiveMaximum":
        return f"expected a number < {val}; got {inst!r}"
    if v == "enum":
        return f"expected one of {val}; got {inst!r}"
    if v == "const":
        return f"expected {val!r}; got {inst!r}"
    if v == "required":
        missing = [k for k in val if k not in inst]
        return f"missing required key(s) {missing}"
    if v == "additionalProperties":
        allowed = sorted(err.schema.get("properties", {}))
        extra = sorted(k for k in inst if k not in err.schema.get("properties", {}))
        return f"unknown key(s) {extra}; expected only {allowed}"
    if v == "pattern":
        return f"expected a string matching {val}; got {inst!r}"
    if v in ("minItems", "maxItems"):
        return f"expected a list with {'at least' if v == 'minItems' else 'at most'} {val} items; got {len(inst)}"
    return f"{err.message}"


def check_finite(data, source: str, path=()):
    """Reject NaN and infinite numbers anywhere in ``data`` (JSON Schema lets them through)."""
    if isinstance(data, dict):
        for k, v in data.items():
            check_finite(v, source, path + (k,))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            check_finite(v, source, path + (i,))
    elif isinstance(data, float) and not math.isfinite(data):
        raise ConfigError(f"{source}: {key_path(path)}: expected a finite number; got {data!r}")


def validate(data, schema: dict, source: str) -> None:
    """Validate ``data`` against ``schema``; raise :class:`ConfigError` on the first (most relevant) error."""
    check_finite(data, source)
    import jsonschema

    cls = jsonschema.validators.validator_for(schema)
    errors = list(cls(schema).iter_errors(data))
    if errors:
        err = jsonschema.exceptions.best_match(errors)
        # descend into if/then/allOf wrappers to the leaf error
        while err.context:
            err = jsonschema.exceptions.best_match(err.context)
        raise ConfigError(f"{source}: {key_path(err.absolute_path)}: {_describe(err)}")
