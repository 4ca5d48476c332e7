"""flexstudy: dynamic stability and inverse dynamics of flexible-link manipulators.

The functional core of the flexstudy pipeline; it knows nothing of Snakemake.

>>> import flexstudy
>>> arm = flexstudy.load_arm("config/arms/single_link.yaml")
>>> rho = flexstudy.multipliers(arm, 2 * 3.141592653589793, {"kp1": [1.0], "kd1": [0.5]})

:func:`load_arm` and :func:`arm_from_dict` are imported on first use, so that
``import flexstudy.io`` (every workflow job) or ``import flexstudy.report.plots`` does not load the
arm models and the JSON Schema validator.
"""

from __future__ import annotations

import importlib

from ._version import __version__
from .errors import ConfigError, FlexStudyError, NumericalError, UnstableError
from .engine.stability import floquet, multipliers, rho_max  # numpy only; eager, so that `flexstudy.floquet` is the function

#: public name -> submodule defining it
_LAZY = {
    "load_arm": "models.arms",
    "arm_from_dict": "models.arms",
}

__all__ = [
    "load_arm",
    "arm_from_dict",
    "floquet",
    "multipliers",
    "rho_max",
    "FlexStudyError",
    "ConfigError",
    "NumericalError",
    "UnstableError",
]



def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
