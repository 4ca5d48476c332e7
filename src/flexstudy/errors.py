"""Exception hierarchy of flexstudy.

Every error the library raises on bad input or numerical failure derives from
:class:`FlexStudyError`, so callers can catch one type.  Messages name the
file or argument, the key, the expected and the actual value.
"""

__all__ = ["FlexStudyError", "ConfigError", "NumericalError", "UnstableError"]


class FlexStudyError(Exception):
    """Base class of all flexstudy errors."""


class ConfigError(FlexStudyError, ValueError):
    """An arm file, a study configuration or an argument is invalid."""


class NumericalError(FlexStudyError, ArithmeticError):
    """A computation produced a non-finite or otherwise unusable result."""


class UnstableError(NumericalError):
    """The closed-loop homogeneous system is not asymptotically stable."""
