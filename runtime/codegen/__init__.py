"""C code generation: the C package of a model rendered from its in-memory artifact (casadi functions).

Imported by modeling (at derive time), by the compiled runtime and by the command line; imports
only :mod:`impulsekit.core` and casadi. The stages: :mod:`~impulsekit.codegen.plan` (which
functions, C names, signatures), :mod:`~impulsekit.codegen.ctext` (casadi's C and the few
rewrites of it), :mod:`~impulsekit.codegen.render` (header, source), :mod:`~impulsekit.codegen.usage`
(example, Makefile, README), :mod:`~impulsekit.codegen.package` (all files, written atomically),
:mod:`~impulsekit.codegen.threaded_loop` (the compiled runtime's batch loop).
"""

from impulsekit.codegen.package import EXPORT_JSON, check_out_dir, export_package, render, write_package
from impulsekit.codegen.plan import ExportPlan, check_prefix, ordered_functions, plan_export

__all__ = ["EXPORT_JSON", "ExportPlan", "check_out_dir", "check_prefix", "export_package", "ordered_functions", "plan_export", "render", "write_package"]
