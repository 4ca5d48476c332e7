"""Validation of arm files and study configurations against their JSON Schemas.

Messages name the file, the key path, what was expected and what was found,
e.g. ``config/arms/steel.yaml: parameters.length: expected a number > 0; got -0.5``.

A process that calls :func:`remember_validations` (the workflow does, for the checks it makes before
any job) remembers successful validations in the on-disk cache (:func:`flexstudy.cache.cache_dir`,
folder ``validations``), by a digest of what was validated: the data, the schema and the versions
of the validator.  The same content is then not validated again, and the JSON Schema validator is
not imported (it takes longer to import than everything else a no-op run of the workflow does with
the configuration).  Anything that changes the data, the schema or the validator changes the digest,
so a configuration is never accepted without having been validated in that form; a data structure
that JSON does not represent exactly (e.g. integer keys) is validated every time.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import re
from importlib import metadata, resources
from pathlib import Path

from .cache import cache_dir, write_atomic
from .errors import ConfigError

__all__ = ["load_schema", "validate", "check_finite", "key_path", "parameter_units", "remember_validations",
           "remembered", "memo_key", "memo_get", "memo_put"]

_REMEMBER = False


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
    """Validate ``data`` against ``schema``; raise :class:`ConfigError` on the first (most relevant) error.

    After :func:`remember_validations`, a validation that passed is remembered (see the module's
    docstring) and not repeated for the same data and schema."""
    check_finite(data, source)
    key = memo_key("flexstudy", data, schema) if _REMEMBER else None
    if key is not None and memo_get(key) is not None:
        return
    import jsonschema

    cls = jsonschema.validators.validator_for(schema)
    errors = list(cls(schema).iter_errors(data))
    if errors:
        err = jsonschema.exceptions.best_match(errors)
        # descend into if/then/allOf wrappers to the leaf error
        while err.context:
            err = jsonschema.exceptions.best_match(err.context)
        raise ConfigError(f"{source}: {key_path(err.absolute_path)}: {_describe(err)}")
    if key is not None:
        memo_put(key, True)


# -- the memo of successful validations


def remember_validations(on: bool = True) -> None:
    """Remember this process's successful validations in the on-disk cache (see the module's
    docstring), or stop doing so.  Off by default: a job or a library user validates every time,
    and a study of many variants of an arm leaves no entry per variant."""
    global _REMEMBER
    _REMEMBER = bool(on)


def remembered(kind: str, data: dict, schema_text: str, run, packages: tuple = ("jsonschema", "referencing")) -> None:
    """Run the validation ``run(data)``, which may fill in defaults in ``data`` (a dict, in place), or,
    after :func:`remember_validations`, take its outcome from the memo when the same ``data``,
    ``schema_text`` and versions of ``packages`` passed it before.  ``kind`` names the validation.

    The workflow validates its config this way with Snakemake's ``snakemake.utils.validate``.
    """
    key = memo_key(kind, data, schema_text, packages) if _REMEMBER else None
    got = memo_get(key) if key is not None else None
    if isinstance(got, dict):
        data.clear()
        data.update(got)
        return
    run(data)
    if key is not None:
        memo_put(key, data)


@functools.cache
def _versions(packages: tuple) -> str:
    out = []
    for name in packages:
        try:
            out.append(f"{name}=={metadata.version(name)}")
        except metadata.PackageNotFoundError:
            out.append(f"{name} (not installed)")
    return ";".join(out)


def _same(a, b) -> bool:
    """``a`` and ``b`` equal, with the same types throughout (``1`` is not ``1.0`` nor ``True``, a
    tuple is not a list, an ``OrderedDict`` is not a dict) and dicts in the same key order."""
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def _canonical(value) -> str | None:
    """``value`` as JSON, keys in their order (a config's order is part of what Snakemake's validation
    returns), or None when JSON does not give back exactly ``value``."""
    try:
        text = json.dumps(value, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError):
        return None
    return text if _same(json.loads(text), value) else None


def memo_key(kind: str, data, schema, packages: tuple = ("jsonschema", "referencing")) -> str | None:
    """Digest of one validation: ``kind`` (who validates), ``data``, ``schema`` (a dict, or the
    schema file's text) and the versions of ``packages``; None when the memo cannot be used (the
    cache is switched off, or JSON does not represent ``data`` exactly)."""
    if cache_dir() is None:
        return None
    text = _canonical(data)
    if text is None:
        return None
    schema_text = schema if isinstance(schema, str) else _canonical(schema)
    if schema_text is None:
        return None
    h = hashlib.sha256()
    for part in (kind, _versions(tuple(packages)), schema_text, text):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


def _memo_path(key: str) -> Path | None:
    folder = cache_dir()
    return None if folder is None else folder / "validations" / f"{key}.json"


def memo_get(key: str):
    """What :func:`memo_put` stored under ``key`` (a JSON value), or None."""
    path = _memo_path(key)
    if path is None:
        return None
    try:
        return json.loads(path.read_text(encoding="utf-8"))["value"]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def memo_put(key: str, value) -> None:
    """Remember that the validation ``key`` passed, with its outcome ``value`` (JSON; e.g. the data
    with the schema's defaults filled in).  Written under a temporary name and renamed, so a
    half-written entry never exists; a value JSON does not represent exactly, or a cache that
    cannot be written, is skipped (the validation then runs again next time)."""
    path = _memo_path(key)
    text = _canonical(value)
    if path is None or text is None:
        return
    try:
        write_atomic(path, '{"value":' + text + "}")
    except OSError:
        return
