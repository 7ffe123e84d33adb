"""Every public name of impulsekit has a numpydoc docstring, and the entry points' examples run.

The walk covers every module of ``impulsekit`` (``impulsekit.modeling.*`` and
``impulsekit.codegen.*`` included; ``impulsekit.generated`` holds data, not code). A public
name is a module, or a class or function defined in its module (not re-exported from
elsewhere) whose name does not start with ``_``, and the public methods and properties of a
public class. The command functions ``cmd_*`` of ``impulsekit.cli`` are documented through
their ``--help`` texts, not docstrings, and are left out.

Each docstring must parse as numpydoc (``numpydoc.docscrape``, no warning) and pass these
checks of ``numpydoc.validate``: it exists (GL08), has only known sections (GL06), documents
every parameter beyond ``self``/``cls`` and no other (PR01, PR02; a class documents its
constructor's), gives each parameter a type (PR04, PR10), and has a Returns section when the
function returns a value (RT01) and a Yields section when it yields (YD01).

``python -m tests.test_docstrings`` (from the repository root) prints the counts: public names, and how many pass.
"""

from __future__ import annotations

import doctest
import importlib
import inspect
import pkgutil
import warnings

import numpydoc.docscrape
import numpydoc.validate
import pytest

CHECKED = ("GL08", "GL06", "PR01", "PR02", "PR04", "PR10", "RT01", "YD01")

# The public entry points (load, Model's evaluation methods, the optimisers, the trajectory,
# export, experiment analysis, the sweep, design): each has an Examples section, and every
# example of their modules runs as a doctest (test below).
ENTRY_POINTS = (
    "impulsekit.model.load",
    "impulsekit.model.Model.impulse",
    "impulsekit.model.Model.impulse_report",
    "impulsekit.model.Model.impulse_vector",
    "impulsekit.model.Model.effective_mass",
    "impulsekit.model.Model.evaluate",
    "impulsekit.model.Model.inertia",
    "impulsekit.model.Model.gravity",
    "impulsekit.model.Model.contact_position",
    "impulsekit.model.Model.contact_jacobian",
    "impulsekit.model.Model.inverse_dynamics",
    "impulsekit.model.Model.forward_dynamics",
    "impulsekit.analysis.impulse_map",
    "impulsekit.analysis.stroke_profile",
    "impulsekit.optimize.posture_optimizer.optimize",
    "impulsekit.optimize.posture_optimizer.PostureOptimizer.solve",
    "impulsekit.optimize.posture_optimizer.PostureOptimizer.solve_points",
    "impulsekit.optimize.stroke.StrokeOptimizer.solve",
    "impulsekit.optimize.trajectory.TrajectoryOptimizer.solve",
    "impulsekit.experiment.forces.read_forces",
    "impulsekit.experiment.windows.window_impulses",
    "impulsekit.experiment.synthetic.synthesize_forces",
    "impulsekit.experiment.analyse.analyse_experiment",
    "impulsekit.compiled.export_c",
    "impulsekit.sweep.sweepfile.load_sweep",
    "impulsekit.sweep.run.run_sweep",
    "impulsekit.design.sensitivity.impulse_sensitivity",
    "impulsekit.design.sensitivity.optimal_impulse_sensitivity",
    "impulsekit.design.problem.design",
)


def _modules():
    import impulsekit.modeling  # its folder is not under impulsekit's (setuptools package-dir)

    names = {"impulsekit", "impulsekit.modeling"}
    for pkg in (impulsekit, impulsekit.modeling):
        for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
            parts = info.name.split(".")
            if parts[1] == "generated" or any(p.startswith("_") for p in parts):
                continue
            names.add(info.name)
    return [importlib.import_module(n) for n in sorted(names)]


def _members(cls):
    for name, member in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(member, (staticmethod, classmethod)):
            member = member.__func__
        if inspect.isfunction(member) or isinstance(member, property):
            yield name, member


def public_names() -> list[tuple[str, object]]:
    """Every public module, class, function, method and property, as (qualified name, object)."""
    out: list[tuple[str, object]] = []
    for mod in _modules():
        out.append((mod.__name__, mod))
        for name, obj in vars(mod).items():
            if name.startswith("_") or not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            if getattr(obj, "__module__", None) != mod.__name__:
                continue  # imported from elsewhere
            if mod.__name__.startswith("impulsekit.cli") and name.startswith("cmd_"):
                continue  # documented by the subcommand's --help
            out.append((f"{mod.__name__}.{name}", obj))
            if inspect.isclass(obj):
                out.extend((f"{mod.__name__}.{name}.{m}", member) for m, member in _members(obj))
    return out


def problems(obj) -> list[str]:
    """The checked numpydoc problems of one object's docstring (empty when it passes)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            doc = numpydoc.docscrape.get_doc_object(obj.fget if isinstance(obj, property) else obj)
            if inspect.ismodule(obj):
                # numpydoc.validate cannot locate a module without a def or class line (a
                # package __init__ of imports): a module needs a docstring that parses
                # without warning (an unknown section warns)
                result = {"errors": [] if (obj.__doc__ or "").strip() else [("GL08", "The object does not have a docstring")]}
            else:
                result = numpydoc.validate.validate(doc)
        except Exception as exc:  # a docstring numpydoc cannot parse
            return [f"does not parse as numpydoc: {exc}"]
    found = [f"does not parse as numpydoc: {w.message}" for w in caught]
    if isinstance(obj, property):  # a property documents what it is, not parameters or returns
        checked = ("GL08", "GL06")
    elif inspect.isclass(obj) and issubclass(obj, BaseException) and "__init__" not in vars(obj):
        checked = ("GL08", "GL06")  # the exception's constructor is BaseException's
    else:
        checked = CHECKED
    found += [f"{code} {msg}" for code, msg in result["errors"] if code in checked]
    return found


def report() -> tuple[int, dict[str, list[str]]]:
    names = public_names()
    bad = {}
    for qual, obj in names:
        p = problems(obj)
        if p:
            bad[qual] = p
    return len(names), bad


def test_every_public_name_has_a_numpydoc_docstring():
    total, bad = report()
    assert total > 300  # the walk found the package
    lines = [f"{qual}: {'; '.join(p)}" for qual, p in sorted(bad.items())]
    assert not bad, f"{len(bad)} of {total} public names lack a numpydoc docstring:\n" + "\n".join(lines)


def test_the_checker_flags_what_it_should():
    def undocumented(q, direction):
        return q

    def no_returns(q, direction):
        """Impulse at a posture.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint values, rad or m.
        """
        return q

    def good(q):
        """Impulse at a posture.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint values, rad or m.

        Returns
        -------
        float
            The impulse, N s.
        """
        return q

    assert any(p.startswith("GL08") for p in problems(undocumented))
    found = problems(no_returns)
    assert any(p.startswith("PR01") and "direction" in p for p in found)
    assert any(p.startswith("RT01") for p in found)
    assert problems(good) == []


def _entry(qual: str):
    return numpydoc.validate.Validator._load_obj(qual)


@pytest.mark.parametrize("qual", ENTRY_POINTS)
def test_entry_points_have_examples(qual):
    doc = numpydoc.docscrape.get_doc_object(_entry(qual))
    assert any(">>>" in line for line in doc["Examples"]), f"{qual}: no Examples section with a doctest"


def _run_examples(name: str, examples) -> tuple[doctest.TestResults, str]:
    """Run doctests as a reader pastes them: each example in a namespace of its own imports only."""
    out: list[str] = []
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in examples:
        runner.run(test, out=out.append)
    return runner.summarize(verbose=False), "".join(out)


def test_entry_point_examples_run():
    modules = sorted({_entry(q).__module__ for q in ENTRY_POINTS})
    for name in modules:
        # globs={}: an example that leans on the module's own imports fails (a reader has none)
        res, out = _run_examples(name, doctest.DocTestFinder().find(importlib.import_module(name), name, globs={}))
        assert res.attempted > 0, f"{name}: no doctest ran"
        assert res.failed == 0, f"{name}: {res.failed} of {res.attempted} doctest examples failed:\n" + out


def test_the_example_runner_flags_a_wrong_output():
    def f():
        """Add.

        Examples
        --------
        >>> import math
        >>> round(math.pi, 4)
        3.1416
        >>> 1 + 1
        3
        >>> np.zeros(2)
        array([0., 0.])
        """

    res, out = _run_examples("f", doctest.DocTestFinder().find(f, "f", globs={}))
    assert (res.attempted, res.failed) == (4, 2), out
    assert "Expected:\n    3\nGot:\n    2" in out and "NameError: name 'np' is not defined" in out


if __name__ == "__main__":
    n, bad = report()
    documented = sum(1 for _, obj in public_names() if inspect.getdoc(obj.fget if isinstance(obj, property) else obj))
    print(f"{n} public names: {documented} with a docstring, {n - len(bad)} in numpydoc form ({100 * (n - len(bad)) / n:.0f} %)")
    for q, p in sorted(bad.items()):
        print(f"  {q}: {'; '.join(p)}")
