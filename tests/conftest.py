"""Shared fixtures: models are derived once per session into a temporary directory."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "modeling" / "specs"


@pytest.fixture(scope="session")
def derive_spec(tmp_path_factory):
    """derive_spec(path_or_text, name=None) -> ik.Model, derived into a session temp dir (cached)."""
    import impulsekit as ik
    from impulsekit.modeling.export import derive
    from impulsekit.modeling.spec import load_spec

    cache: dict = {}
    root = tmp_path_factory.mktemp("derived")

    def _derive(spec_path: str | Path, **kw):
        key = (str(spec_path), tuple(sorted(kw.items())))
        if key not in cache:
            spec = load_spec(spec_path, **kw)
            out = root / f"{spec.name}_{len(cache)}"
            derive(spec, out)
            cache[key] = ik.load(out)
        return cache[key]

    return _derive


@pytest.fixture(scope="session")
def human_arm():
    import impulsekit as ik
    return ik.load("human_arm")


@pytest.fixture(scope="session")
def testbed():
    import impulsekit as ik
    return ik.load("testbed")
