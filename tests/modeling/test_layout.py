"""The modeling side's module layout: no import cycles (imports inside functions count), plain-data spec, facades.

Imports are read from the source with :mod:`ast` (every ``import`` statement anywhere in a
module, including inside functions and ``if TYPE_CHECKING:`` blocks), so a cycle hidden
behind a function-level import fails here as well.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

MODELING = Path(__file__).resolve().parents[2] / "modeling"
PREFIX = "impulsekit.modeling"


def _module_name(path: Path) -> str:
    rel = path.relative_to(MODELING).with_suffix("")
    parts = [p for p in rel.parts if p != "__init__"]
    return ".".join([PREFIX, *parts])


MODULES = {_module_name(p): p for p in sorted(MODELING.rglob("*.py"))}


def _imports(path: Path) -> set[str]:
    """The impulsekit modules a file imports anywhere in it (``from a import b`` counts as a.b when that is a module)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("impulsekit"))
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("impulsekit"):
            for a in node.names:
                sub = f"{node.module}.{a.name}"
                out.add(sub if sub in MODULES else node.module)
    return out


def _graph() -> dict[str, set[str]]:
    return {name: {m for m in _imports(path) if m in MODULES} for name, path in MODULES.items()}


def test_modules_are_found():
    for name in ("spec", "spec.types", "spec.checks", "spec.parse", "spec.urdf", "symbolic.kic", "symbolic.kinematics",
                 "symbolic.dynamics", "symbolic.constraints", "symbolic.impulse", "symbolic.ladder"):
        assert f"{PREFIX}.{name}" in MODULES, name


def test_no_import_cycles_in_modeling():
    graph = _graph()
    state: dict[str, int] = {}  # 1: on the stack, 2: done
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                cycle = stack[stack.index(t):] + [t]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_submodules_do_not_import_their_own_facade():
    """Code inside a package imports the defining submodule, never the package's __init__ (which imports it back)."""
    graph = _graph()
    for name, deps in graph.items():
        if MODULES[name].name == "__init__.py":
            continue
        package = name.rsplit(".", 1)[0]
        assert package not in deps, f"{name} imports its own package facade {package}"


@pytest.mark.parametrize("name", [m for m in MODULES if m.startswith(f"{PREFIX}.spec")])
def test_spec_is_plain_data(name):
    """The spec side builds frozen plain data: it never imports sympy or casadi, nor the symbolic side."""
    src = MODULES[name].read_text()
    tree = ast.parse(src)
    names = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    names |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert not names & {"sympy", "casadi"}, f"{name} imports {names & {'sympy', 'casadi'}}"
    assert not any(m.startswith(f"{PREFIX}.symbolic") for m in _imports(MODULES[name])), name


def test_spec_types_import_nothing_of_impulsekit():
    assert _imports(MODULES[f"{PREFIX}.spec.types"]) == set()


def test_facades_re_export_the_defining_objects():
    """Old import paths keep working and name the very objects their defining modules hold."""
    import impulsekit.modeling.spec as spec
    import impulsekit.modeling.symbolic.kic as kic
    from impulsekit.modeling.spec import checks, parse, types, urdf
    from impulsekit.modeling.symbolic import dynamics, impulse, kinematics

    assert spec.load_spec is parse.load_spec and spec.parse_spec is parse.parse_spec
    for n in ("ArmSpec", "Chain", "Closure", "Frame", "Joint", "Link", "PART_RE", "NAME_RE"):
        assert getattr(spec, n) is getattr(types, n), n
    from impulsekit.core import angles

    assert spec.rpy_matrix is angles.rpy_matrix  # one rotation helper, shared with the viewer
    assert spec.check_inertia is checks.check_inertia and spec.chain_from_urdf is urdf.chain_from_urdf
    assert kic.ImpulseDynamics is impulse.ImpulseDynamics and kic.DynamicsModel is dynamics.DynamicsModel
    for n in ("num", "num_matrix", "JointKin", "BodyKin", "ArmKinematics"):
        assert getattr(kic, n) is getattr(kinematics, n), n
    assert issubclass(kic.SymbolicArm, kinematics.ArmKinematics) and issubclass(kic.SymbolicArm, impulse.ImpulseDynamics)
    assert issubclass(kic.ReducedArm, impulse.ImpulseDynamics) and not issubclass(kic.ReducedArm, kinematics.ArmKinematics)

