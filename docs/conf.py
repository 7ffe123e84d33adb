"""Sphinx configuration of the impulsekit documentation.

Build (warnings are errors, the pages' examples run):

    python -m sphinx -W --keep-going -b html docs docs/_build/html
"""

from __future__ import annotations

import ast
import importlib.util
import pkgutil
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

project = "impulsekit"
author = "the impulsekit authors"
copyright = "the impulsekit authors, BSD-3-Clause"
release = version = __import__("importlib.metadata").metadata.version("impulsekit")

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    # MathJax served from the built site itself (sphinx-mathjax-offline copies a packaged
    # MathJax 3 into _static/mathjax): the equations render with no network, behind a firewall
    "sphinx-mathjax-offline",
    "numpydoc",
    "myst_parser",
    "ikexec",  # docs/_ext: the pages' examples run in every build
    "ikcli",  # docs/_ext: the command reference, from impulsekit.cli.build_parser()
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "_exec", "examples/README.md"]
templates_path = ["_templates"]

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
myst_dmath_double_inline = True

# API reference: one page per module, generated from the docstrings (docs/api/).
autosummary_generate = True
autosummary_imported_members = False
# Modules that other modules use and a user does not call: left out of the API reference (their
# docstrings stay in the code). The module template drops them from each package's list; the
# exclusion also covers stub pages that an earlier build left in api/generated/.
INTERNAL_MODULES = [
    "impulsekit.core.angles", "impulsekit.core.atomic", "impulsekit.core.buffers", "impulsekit.core.casadi_record",
    "impulsekit.core.destination", "impulsekit.core.docs", "impulsekit.core.halton", "impulsekit.core.jsonout",
    "impulsekit.core.newton", "impulsekit.core.portable", "impulsekit.core.sizes",
    "impulsekit.codegen.ctext", "impulsekit.codegen.render", "impulsekit.codegen.threaded_loop",
    "impulsekit.optimize.messages", "impulsekit.optimize.task_keys",
    "impulsekit.sweep.lifeline", "impulsekit.sweep.lock", "impulsekit.sweep.worker",
]
autosummary_context = {"internal": {}}  # package -> the short names of its internal submodules (what the template lists)
for _m in INTERNAL_MODULES:
    autosummary_context["internal"].setdefault(_m.rpartition(".")[0], []).append(_m.rpartition(".")[2])
exclude_patterns += [f"api/generated/{m}.rst" for m in INTERNAL_MODULES]


def _reexports(internal: list[str]) -> dict[str, list[tuple[str, str]]]:
    """Per documented module with an ``__all__``, the names it re-exports from another documented
    module, each as (name, its home's full name, or "" where its home gives it no summary): the template documents each
    name once, on its home's page, and the re-exporting page links there (a name in search once,
    not once per import path).

    Read from the sources' ``__all__`` and ``from ... import`` lines (``find_spec`` imports only
    the parent packages); a name whose home is an internal module stays documented where it is
    re-exported (its only page)."""
    roots = re.findall(r"^   (impulsekit[\w.]*)$", (HERE / "api" / "index.rst").read_text(), flags=re.M)
    trees: dict[str, ast.Module | None] = {}

    def tree(module: str):
        if module not in trees:
            try:
                spec = importlib.util.find_spec(module)
            except (ImportError, ValueError):
                spec = None
            origin = spec.origin if spec and spec.origin and spec.origin.endswith(".py") else None
            trees[module] = ast.parse(Path(origin).read_text()) if origin else None
        return trees[module]

    def imports(module: str) -> dict[str, tuple[str, str]]:  # local name -> (source module, its name there)
        out = {}
        for node in ast.walk(tree(module) or ast.Module(body=[], type_ignores=[])):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                out.update({a.asname or a.name: (node.module, a.name) for a in node.names})
        return out

    def documented(module: str) -> bool:
        return module not in internal and any(module == r or module.startswith(r + ".") for r in roots)

    def home(module: str, name: str) -> tuple[str, str]:
        seen = set()
        while (module, name) not in seen:  # follow re-imports to where the name is defined
            seen.add((module, name))
            src = imports(module).get(name)
            if src is None or tree(src[0]) is None:
                return module, name
            module, name = src
        return module, name

    out: dict[str, list[tuple[str, str]]] = {}
    names = set(roots)
    for root in roots:
        spec = importlib.util.find_spec(root)
        if spec and spec.submodule_search_locations:
            names.update(i.name for i in pkgutil.walk_packages(spec.submodule_search_locations, root + "."))
    for module in sorted(n for n in names if documented(n)):
        t = tree(module)
        exported = next((ast.literal_eval(n.value) for n in (t.body if t else []) if isinstance(n, ast.Assign)
                         and any(isinstance(x, ast.Name) and x.id == "__all__" for x in n.targets)), None)
        for name in exported or ():
            where, real = home(module, name)
            if where != module and documented(where):
                out.setdefault(module, []).append((name, f"{where}.{real}" if _summarised(tree(where), real) else ""))
    return out


def _summarised(module, name: str) -> bool:
    """Whether autosummary can summarise ``name`` of the parsed module: a def or class, or a
    constant with a docstring under it (a type alias, ``tuple[...]``, or a constant without one
    would show its type's docstring, ``int([x]) -> integer``)."""
    body = module.body if module else []
    for k, n in enumerate(body):
        if isinstance(n, (ast.FunctionDef, ast.ClassDef)) and n.name == name:
            return True
        if isinstance(n, (ast.Assign, ast.AnnAssign)) and name in [getattr(t, "id", None) for t in getattr(n, "targets", [getattr(n, "target", None)])]:
            after = body[k + 1] if k + 1 < len(body) else None
            documented = isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant) and isinstance(after.value.value, str)
            return documented and not isinstance(n.value, (ast.Subscript, ast.BinOp))
    return False


REEXPORTS = _reexports(INTERNAL_MODULES)
autosummary_context["reexported"] = {m: [n for n, _ in v] for m, v in REEXPORTS.items()}  # excluded from the module's page
autosummary_context["reexport_targets"] = {m: [t for _, t in v if t] for m, v in REEXPORTS.items()}  # linked from it
# a reference to a re-exported name by its package path (:class:`~impulsekit.optimize.Box`, or
# :class:`Box` in impulsekit.optimize's docstring) resolves to its home's entry (_reexport_reference)
REEXPORT_HOMES = {f"{m}.{n}": t for m, v in REEXPORTS.items() for n, t in v if t}
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types
autodoc_member_order = "bysource"
add_module_names = False
smartquotes = False  # "--step" stays two hyphens in the command reference and the prose

numpydoc_show_class_members = False  # autosummary lists them; numpydoc's tables would repeat them
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
# Docstring checks that fail the build (each a numpydoc validation code):
#   GL06  a section name numpydoc does not know (a misspelt "Parameters" hides the section)
#   GL07  sections out of the numpydoc order
#   PR02  a documented parameter the signature does not have (docs drifted from the code)
#   PR06  a parameter type written as a long name numpydoc reserves (e.g. "integer")
#   PR10  "name:type" without the space before the colon (numpydoc reads it as a name)
# Missing docstrings and missing sections (GL08, PR01, RT01) are listed by the test of
# issue 16b (every public name documented), not here.
numpydoc_validation_checks = {"GL06", "GL07", "PR02", "PR06", "PR10"}
# Two docstrings whose closing paragraph numpydoc reads as parameters (PR02, PR10); issue 16b
# rewrites them: drop this exclusion once that branch has merged.
numpydoc_validation_exclude = {r"\.read_forces$", r"\.analyse_experiment$"}

html_theme = "pydata_sphinx_theme"
html_title = "impulsekit"
html_static_path: list[str] = []
html_theme_options = {
    "navigation_depth": 3,
    "header_links_before_dropdown": 6,  # the five short sections, none hidden under "More"
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
# the front page links every section itself; the quickstart and the gallery are sections of one page
html_sidebars = {"**": ["sidebar-nav-bs"], "index": [], "quickstart": [], "gallery": []}
html_show_sourcelink = False

# Docstrings are plain text that writes |v_I| for a norm: escape the bars (outside inline
# literals and roles) so that reST does not read them as substitutions.
_LITERAL = re.compile(r"(``.*?``|:[a-z:]+:`.*?`|`.*?`)")


def _escape_bars(app, what, name, obj, options, lines):
    for i, line in enumerate(lines):
        body = line.lstrip()
        if "|" not in body or body.startswith(("| ", "+-", "+=")):
            continue
        parts = _LITERAL.split(line)
        lines[i] = "".join(p if k % 2 else p.replace("|", r"\|") for k, p in enumerate(parts))


def _numpydoc_template_once():
    """numpydoc (1.11) compiles its docstring template anew for every object it renders, some 3000
    per build and a fifth of the build's time: compile it once per builder, then reuse it."""
    import numpydoc.docscrape_sphinx as nds
    import numpydoc.numpydoc as nd

    if getattr(nd.get_doc_object, "_template_once", False) or not hasattr(nds, "get_doc_object_orig"):
        return  # done already, or a numpydoc whose internals differ: left as it is
    original, templates = nds.get_doc_object, {}

    def get_doc_object(obj, what=None, doc=None, config=None, builder=None):
        config = {} if config is None else config
        template = templates.get(id(builder))
        if template is None:
            out = original(obj, what=what, doc=doc, config=config, builder=builder)
            templates[id(builder)] = config["template"]
            return out
        config["template"] = template
        return nds.get_doc_object_orig(obj, what=what, doc=doc, config=config, class_doc=nds.SphinxClassDoc,
                                       func_doc=nds.SphinxFunctionDoc, obj_doc=nds.SphinxObjDoc)

    get_doc_object._template_once = True
    nd.get_doc_object = get_doc_object


def _reexport_reference(app, env, node, contnode):
    """Resolve a Python cross-reference to a re-exported name (or a member of one) at the name's home."""
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "")
    for name in (target, f"{node.get('py:module')}.{target}"):
        head = next((h for h in REEXPORT_HOMES if name == h or name.startswith(h + ".")), None)
        if head is not None:
            return env.domains["py"].resolve_xref(env, node["refdoc"], app.builder, node["reftype"], REEXPORT_HOMES[head] + name[len(head):],
                                                  node, contnode)
    return None


def setup(app):
    _numpydoc_template_once()
    app.connect("missing-reference", _reexport_reference)
    app.connect("autodoc-process-docstring", _escape_bars, priority=100)
