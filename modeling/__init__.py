"""impulsekit.modeling: the offline, symbolic side (spec -> sympy KIC model -> casadi -> artifacts).

Imports :mod:`impulsekit.core` and :mod:`impulsekit.codegen` below it, never the evaluation side.
"""

if __name__ != "impulsekit.modeling":
    raise ImportError(f"this folder is the package impulsekit.modeling: `import impulsekit.modeling`, not `import {__name__}`")
