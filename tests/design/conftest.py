"""Parametric models derived once per session for the design tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from impulsekit.modeling import derive
from impulsekit.modeling.spec import load_spec, parse_spec
from tests.support.parametric import closed_spec

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="session")
def human_arm_design(tmp_path_factory):
    """The design example (examples/, not a bundled model): the paper's arm with its upper-arm and forearm lengths as parameters."""
    return derive.derive(load_spec(EXAMPLES / "human_arm_design.toml"), tmp_path_factory.mktemp("design") / "human_arm_design")


@pytest.fixture(scope="session")
def five_bar_design(tmp_path_factory):
    """A five-bar whose distal length, base spacing and proximal mass are parameters."""
    return derive.derive(parse_spec(closed_spec()), tmp_path_factory.mktemp("design") / "par_closed")
