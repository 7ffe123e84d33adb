"""C code generation: the C package of a model rendered from its in-memory artifact (casadi functions).

Imported by modeling (at derive time), by the compiled runtime and by the command line; imports
only :mod:`impulsekit.core`.
"""
