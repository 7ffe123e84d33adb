"""impulsekit runtime: load generated models and evaluate impulse (casadi + numpy, never sympy).

>>> import runtime
>>> m = runtime.load("human_arm")
>>> m.impulse([0.3, 1.2, 0.0], direction=(1, 0), speed=0.6, workpiece_mass=0.35)  # doctest: +SKIP
"""

from runtime.assembly import AssemblyError
from runtime.errors import (
    ArtifactError,
    ImpulsekitError,
    InputError,
    SingularPostureError,
    SpecError,
    UnreachableError,
    UnsupportedExpressionError,
)
from runtime.model import MATERIALS, ImpulseReport, Model, bundled_models, load, workpiece_inverse_mass

__all__ = [
    "ArtifactError",
    "AssemblyError",
    "ImpulseReport",
    "ImpulsekitError",
    "InputError",
    "MATERIALS",
    "Model",
    "SingularPostureError",
    "SpecError",
    "UnreachableError",
    "UnsupportedExpressionError",
    "bundled_models",
    "load",
    "workpiece_inverse_mass",
]
