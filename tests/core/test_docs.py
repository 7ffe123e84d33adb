"""impulsekit.core.docs.fill_doc: shared docstring fragments, rendered complete."""

from __future__ import annotations

import numpydoc.docscrape
import numpydoc.validate
import pytest

import impulsekit.model
from impulsekit.core.docs import fill_doc

FRAGMENT = """\
x : float
    The abscissa,
    over two lines.
"""


def test_placeholders_become_the_fragment_at_their_indent():
    @fill_doc(xs=FRAGMENT)
    def f(x):
        """Twice x.

        Parameters
        ----------
        {xs}

        Returns
        -------
        float
            2 x.
        """
        return 2 * x

    lines = f.__doc__.splitlines()
    assert lines[4:7] == ["        x : float", "            The abscissa,", "            over two lines."]
    assert "{xs}" not in f.__doc__
    errors = [code for code, _ in numpydoc.validate.validate(numpydoc.docscrape.get_doc_object(f))["errors"]]
    assert not {"PR01", "PR02", "PR04", "GL08"} & set(errors)


def test_unknown_or_missing_placeholders_are_refused():
    def g():
        """Doc.

        {typo}
        """

    with pytest.raises(ValueError, match=r"placeholder \{typo\} names no fragment"):
        fill_doc(xs=FRAGMENT)(g)

    def h():
        """No placeholder."""

    with pytest.raises(ValueError, match="has no placeholder of xs"):
        fill_doc(xs=FRAGMENT)(h)


def test_every_posture_method_documents_its_parameters_in_full():
    for name in ("inertia", "gravity", "impulse", "impulse_report", "impulse_vector", "effective_mass", "inverse_dynamics"):
        doc = getattr(impulsekit.model.Model, name).__doc__
        assert "{" + "posture" not in doc and "check_limits : bool, default True" in doc and "guess : array_like" in doc
        assert "q : array_like, shape (n,) or (N, n)" in doc
