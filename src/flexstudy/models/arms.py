"""Arm files: read, validate and build the arm model.

An arm is one YAML file (``config/arms/*.yaml``) validated against
``flexstudy/schemas/arm.schema.json`` before anything is computed.
"""

from __future__ import annotations

import copy
import re
from pathlib import Path

import yaml

from ..errors import ConfigError
from . import MODEL_KINDS
from .modes import TipLoad, modal_constants
from .motion import HarmonicLaw
from ..validation import load_schema, validate

__all__ = ["load_arm", "arm_from_dict", "read_yaml", "parameter_path", "set_path", "NUMERICS_DEFAULTS", "OPTIONS_DEFAULTS"]

NUMERICS_DEFAULTS = {
    "method": "magnus4",
    "tol": 1e-10,
    "min_steps": 16,
    "stiffness_theta": 12.0,
    "periodic_points": 401,
    "periodic_substeps": 64,
}
_PARAM_DEFAULTS = {"gravity": 9.81, "payload_mass": 0.0}
#: model options of the single-link arm (arm file ``options``); all false is the paper's model
OPTIONS_DEFAULTS = {"geometric_stiffness": False, "foreshortening": False}


class YamlLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """Safe YAML loader that also reads ``7.11e10`` as a float (YAML 1.2), not a string.

    libyaml's parser where PyYAML has it (7 times faster: the arm files are read on every DAG build).
    """


YamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def read_yaml(path):
    """Read a YAML file with :class:`YamlLoader`; raise :class:`ConfigError` naming the file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read file ({exc.strerror})") from exc
    try:
        return yaml.load(text, Loader=YamlLoader)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from exc


def arm_from_dict(data: dict, source: str = "<dict>"):
    """Validate an arm description and build its model.

    Parameters
    ----------
    data : dict
        The content of an arm file.
    source : str
        Where it came from, for messages.

    Returns
    -------
    ArmModel

    Raises
    ------
    ConfigError
        Naming ``source``, the key path, the expected and the actual value.
    """
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: (top level): expected a mapping; got {type(data).__name__}")
    validate(data, load_schema("arm"), source)
    data = copy.deepcopy(data)
    cls = MODEL_KINDS[data["model"]]
    numerics = {**NUMERICS_DEFAULTS, **data.get("numerics", {})}
    builder = getattr(cls, "from_arm_data", None)
    if builder is not None:  # a kind that reads its own file layout (``chain``)
        return builder(data, source, numerics)
    params = {**_PARAM_DEFAULTS, **data["parameters"]}
    modes = data.get("modes", {})
    count = modes.get("count", 1)
    beta_l = modes.get("beta_l")
    if beta_l is not None and len(beta_l) != count:
        raise ConfigError(
            f"{source}: modes.beta_l: expected {count} value(s) (modes.count); got {len(beta_l)}"
        )
    if cls.kind == "tr_manipulator" and count != 1:
        raise ConfigError(f"{source}: modes.count: the T-R model supports exactly 1 assumed mode; got {count}")
    # repeated beta_l, a singular modal mass matrix, and (modes.check_roots) values off the roots
    shape = modes.get("shape", "clamped_free")
    load = {}
    if shape == "loaded":  # the hand-written kinds carry a tip point mass (no rotary inertia)
        load = {"tip_load": TipLoad(mass=float(params.get("payload_mass", 0.0))),
                "mass_per_length": float(params["density"]) * float(params["area"])}
    mc = modal_constants(params["length"], count, beta_l, check_roots=bool(modes.get("check_roots", False)),
                         source=source, key="modes.beta_l", shape=shape, **load)
    laws = [HarmonicLaw(float(m["offset"]), float(m["amplitude"]), m["waveform"]) for m in data["motion"]]
    options = {**OPTIONS_DEFAULTS, **data.get("options", {})} if cls.kind == "single_link" else {}
    return cls(name=data["name"], params=params, modes=mc, laws=laws, numerics=numerics, source=source,
               options=options)


def arm_file_path(path, root=".") -> Path:
    """Where an arm file named in a config is: as given (a relative path: to the working directory),
    else under ``root`` (the repository).  The caller checks that the result exists."""
    p = Path(path)
    return p if p.is_file() or p.is_absolute() else Path(root) / p


def load_arm(path):
    """Read and validate an arm file and return its model.

    Parameters
    ----------
    path : str or Path
        The YAML arm file.

    Returns
    -------
    ArmModel

    Raises
    ------
    ConfigError
        If the file is missing, not YAML, or fails validation; the message names the file and key.
    """
    return arm_from_dict(read_yaml(path), str(path))


# ------------------------------------------------------------------------------------------ key paths
_PATH_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\[[0-9]+\])?(\.[A-Za-z_][A-Za-z0-9_]*(\[[0-9]+\])?)*$")
_TOKEN_RE = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[([0-9]+)\]")


def _tokens(path: str) -> list:
    return [int(i) if i else n for n, i in _TOKEN_RE.findall(path)]


def _get(data, tokens):
    cur = data
    for t in tokens:
        if isinstance(t, int):
            if not isinstance(cur, list) or t >= len(cur):
                raise KeyError(t)
            cur = cur[t]
        else:
            if not isinstance(cur, dict) or t not in cur:
                raise KeyError(t)
            cur = cur[t]
    return cur


def set_path(data, tokens, value):
    """Write ``value`` at the key path ``tokens`` (from :func:`parameter_path`) of an arm file's content, in place."""
    cur = data
    for t in tokens[:-1]:
        cur = cur[t]
    cur[tokens[-1]] = value


def parameter_path(data: dict, name: str, where: str = "parameter", source: str = "<arm>") -> tuple[list, float]:
    """Key path (tokens) and nominal value of a numeric parameter of an arm file.

    ``name`` is a key path into the file (``parameters.length``, ``chain[1].body.payload.mass``) or a
    bare name of ``parameters`` (``length``, ``payload_mass``; the optional ones at their defaults).

    Raises
    ------
    ConfigError
        Naming ``source`` and ``where`` when the path does not exist or does not hold a number.
    """
    candidates = [name] if "." in name or "[" in name else [f"parameters.{name}", name]
    for cand in candidates:
        if not _PATH_RE.match(cand):
            continue
        toks = _tokens(cand)
        try:
            v = _get(data, toks)
        except KeyError:
            continue
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return toks, float(v)
        raise ConfigError(f"{source}: {where}: expected a path to a numeric parameter of the arm; "
                          f"{cand!r} holds {v!r}")
    if name.startswith("parameters.") or "." not in name:
        bare = name.split(".", 1)[-1]
        params = data.get("parameters")
        if isinstance(params, dict) and data.get("model") != "chain" and bare in _PARAM_DEFAULTS:
            return ["parameters", bare], float(_PARAM_DEFAULTS[bare])
    raise ConfigError(f"{source}: {where}: expected a numeric parameter of the arm "
                      f"({', '.join(_numeric_paths(data)[:40])}); got {name!r}")


def _numeric_paths(data, prefix="") -> list:
    out = []
    if isinstance(data, dict):
        for k, v in data.items():
            if k in ("motion", "numerics", "name", "description", "model"):
                continue
            out += _numeric_paths(v, f"{prefix}.{k}" if prefix else k)
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += _numeric_paths(v, f"{prefix}[{i}]")
    elif isinstance(data, (int, float)) and not isinstance(data, bool):
        out.append(prefix)
    return out
