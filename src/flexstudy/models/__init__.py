"""Arm models behind one interface, and the registry that maps a model kind to its class.

A model supplies, at given times, the linearized matrices :math:`M_L, C_L, K_L, h_L`
about its fundamental motion, its nonlinear equations of motion (mass matrix and
bias forces), the tip kinematics and the rigid (fundamental) actuator forces.
The Floquet engine, the Taguchi loop and the periodic solver only ever use this
interface.  Kind ``chain`` (:mod:`.chain`) derives the equations of any planar chain of
rigid and flexible bodies from its arm file (SymPy, :mod:`.symbolic`), so a new arm needs
no code; the two hand-written kinds stay as independent references.
"""

import importlib
from collections.abc import Mapping

from .base import ArmModel

__all__ = ["ArmModel", "ChainArm", "SingleLinkArm", "TRManipulatorArm", "MODEL_KINDS"]

#: model kind (the ``model`` key of an arm file) -> (module, class)
_KINDS = {
    "single_link": (".single_link", "SingleLinkArm"),
    "tr_manipulator": (".tr_manipulator", "TRManipulatorArm"),
    "chain": (".chain", "ChainArm"),
}
_CLASSES = {cls: mod for mod, cls in _KINDS.values()}


class _ModelKinds(Mapping):
    """Model kind -> class; a kind's module is imported when it is first looked up, so that checking a
    configuration imports only the models its arm files name (the chain kind brings its derivation)."""

    def __getitem__(self, kind):
        mod, cls = _KINDS[kind]
        return getattr(importlib.import_module(mod, __name__), cls)

    def __iter__(self):
        return iter(_KINDS)

    def __len__(self):
        return len(_KINDS)


#: model kind (the ``model`` key of an arm file) -> class
MODEL_KINDS = _ModelKinds()


def __getattr__(name):
    if name in _CLASSES:
        return getattr(importlib.import_module(_CLASSES[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
