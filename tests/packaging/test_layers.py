"""Layers point one way: no import cycles (imports inside functions count), modeling never
imports the evaluation side, the evaluation side never imports sympy or modeling."""

from __future__ import annotations

import ast
import subprocess
import sys

from tests.packaging.layers import ALLOWED, ROOT, cycles, graph, imports, layer, modules


def test_the_walker_sees_imports_inside_functions_and_relative_ones():
    mods = modules()
    assert "impulsekit.core.errors" in mods and "impulsekit.modeling.sx.translate" in mods and "impulsekit.generated" in mods
    # a cycle planted through an import inside a function is found
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles():
    found = cycles(graph())
    assert not found, "import cycles (imports inside functions included): " + "; ".join(" <-> ".join(c) for c in found)


def test_layers_point_one_way():
    mods = modules()
    bad = []
    for m in mods:
        for target, line in imports(m, mods):
            if target in mods and target != m and layer(target) not in ALLOWED[layer(m)]:
                bad.append(f"{mods[m].relative_to(ROOT)}:{line}: {layer(m)} module {m} imports {layer(target)} module {target}")
    assert not bad, "\n".join(bad)


def test_nothing_imports_the_package_root_or_hides_imports():
    """Submodules import the module that defines a name, never the facade ``impulsekit`` itself,
    and no module but the facade resolves imports by string (importlib.import_module,
    __import__), which would hide an edge from this walk."""
    mods = modules()
    bad = []
    for m, path in mods.items():
        if m == "impulsekit":
            continue
        bad += [f"{path.relative_to(ROOT)}:{line}: imports the package root" for target, line in imports(m, mods) if target == "impulsekit"]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call):
                f = node.func
                called = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
                if called in ("import_module", "__import__"):
                    bad.append(f"{path.relative_to(ROOT)}:{node.lineno}: {called}() hides an import")
    assert not bad, "\n".join(bad)


def test_evaluation_side_never_imports_sympy_even_inside_functions():
    mods = modules()
    bad = [f"{mods[m].relative_to(ROOT)}:{line}: {t}" for m in mods if layer(m) in ("core", "codegen", "evaluation", "root")
           for t, line in imports(m, mods) if t == "sympy" or t.startswith("sympy.")]
    assert not bad, "\n".join(bad)


def test_importing_modeling_does_not_load_the_evaluation_side():
    code = (
        "import sys\n"
        "import impulsekit.modeling.derive, impulsekit.modeling.spec\n"
        "from tests.packaging.layers import layer\n"
        "bad = sorted(k for k in sys.modules if k.startswith('impulsekit') and layer(k) in ('evaluation', 'cli'))\n"
        "assert not bad, bad\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
