"""flexstudy: dynamic stability and inverse dynamics of flexible-link manipulators.

The functional core of the flexstudy pipeline; it knows nothing of Snakemake.

>>> import flexstudy
>>> arm = flexstudy.load_arm("config/arms/single_link.yaml")
>>> rho = flexstudy.multipliers(arm, 2 * 3.141592653589793, {"kp1": [1.0], "kd1": [0.5]})
"""

from .arms import arm_from_dict, load_arm
from .errors import ConfigError, FlexStudyError, NumericalError, UnstableError
from .stability import floquet, multipliers, rho_max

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

__version__ = "0.1.0"
