"""The package's import graph, read from the source (every import, inside functions too).

Module names are the installed ones: ``runtime/x.py`` is ``impulsekit.x``, ``modeling/x.py``
``impulsekit.modeling.x``, ``generated/`` ``impulsekit.generated`` (pyproject's package-dir).
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FOLDERS = {"runtime": "impulsekit", "modeling": "impulsekit.modeling", "generated": "impulsekit.generated"}


def modules() -> dict[str, Path]:
    """Every module of the package: installed dotted name -> source file."""
    out: dict[str, Path] = {}
    for folder, name in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT / folder).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([name, *parts])] = path
    return out


def _is_package(name: str, mods: dict[str, Path]) -> bool:
    return mods[name].name == "__init__.py"


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def imports(name: str, mods: dict[str, Path]) -> list[tuple[str, int]]:
    """``(imported name, line)`` for every import statement of module ``name``, at any depth.

    ``from X import a`` counts as an import of ``X.a`` when that is a module, else of ``X``.
    Relative imports are resolved against the module's package. Imports under
    ``if TYPE_CHECKING:`` are left out: they never run.
    """
    tree = ast.parse(mods[name].read_text(), filename=str(mods[name]))
    typing_only = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If) and _is_type_checking(node.test)
                   for stmt in node.body for n in ast.walk(stmt)}
    package = name if _is_package(name, mods) else name.rpartition(".")[0]
    found: list[tuple[str, int]] = []
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            found += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for a in node.names:
                sub = f"{target}.{a.name}"
                found.append((sub if sub in mods else target, node.lineno))
    return found


def graph() -> dict[str, set[str]]:
    """Edges between the package's own modules (imports of outside packages left out)."""
    mods = modules()
    return {m: {t for t, _ in imports(m, mods) if t in mods and t != m} for m in mods}


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def layer(name: str) -> str:
    """The layer a module belongs to: core, codegen, modeling, generated, cli, root or evaluation."""
    for prefix, lay in (("impulsekit.core", "core"), ("impulsekit.codegen", "codegen"), ("impulsekit.modeling", "modeling"),
                        ("impulsekit.generated", "generated"), ("impulsekit.cli", "cli"), ("impulsekit.__main__", "cli")):
        if name == prefix or name.startswith(prefix + "."):
            return lay
    return "root" if name == "impulsekit" else "evaluation"


ALLOWED = {
    # layer -> the layers of the package it may import
    "core": {"core"},
    "codegen": {"core", "codegen"},
    "modeling": {"core", "codegen", "modeling"},
    "generated": set(),
    "evaluation": {"core", "codegen", "evaluation", "generated"},
    "cli": {"core", "codegen", "modeling", "evaluation", "cli"},
    "root": {"core"},
}
