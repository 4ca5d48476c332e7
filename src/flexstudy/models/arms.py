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

__all__ = ["load_arm", "arm_from_dict", "read_yaml", "NUMERICS_DEFAULTS", "OPTIONS_DEFAULTS"]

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
