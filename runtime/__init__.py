"""impulsekit: the external impulse an arm delivers to a workpiece, from symbolic KIC dynamics.

>>> import impulsekit as ik
>>> m = ik.load("human_arm")
>>> round(m.impulse([0.3, 1.2, 0.0], direction=(1, 0), speed=0.6, workpiece_mass=0.35), 4)  # doctest: +SKIP

The package is three layers that point one way: :mod:`impulsekit.core` (errors, artifact
reading, JSON, numeric helpers; imports nothing else of the package),
:mod:`impulsekit.modeling` (the sympy derivation, imported only by ``impulsekit derive``)
and the evaluation side (casadi and numpy, never sympy), with the command line on top.
The evaluation API below is imported on first use, so ``import impulsekit.modeling`` does
not load the evaluation side.
"""

from __future__ import annotations

if __name__ != "impulsekit":  # the repository's runtime/ folder imported under its bare name
    raise ImportError(f"this folder is the impulsekit package: `import impulsekit`, not `import {__name__}`")

from impulsekit.core.errors import (  # noqa: E402  (after the guard on purpose)
    ArtifactError,
    AssemblyError,
    ImpulsekitError,
    InputError,
    SingularPostureError,
    SpecError,
    UnreachableError,
    UnsupportedExpressionError,
)

_LAZY = {
    "MATERIALS": "impulsekit.model",
    "ImpulseReport": "impulsekit.model",
    "Model": "impulsekit.model",
    "load": "impulsekit.model",
    "workpiece_inverse_mass": "impulsekit.model",
    "bundled_models": "impulsekit.catalog",
    "visible_models": "impulsekit.catalog",
    "view": "impulsekit.viewer",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'impulsekit' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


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
    "view",
    "visible_models",
    "workpiece_inverse_mass",
]
