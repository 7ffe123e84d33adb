"""Where models are found: a path, $IMPULSEKIT_PATH, ./generated, then the bundled package."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from impulsekit.catalog import bundled_dir, resolve, search_path, visible_models
from impulsekit.core.errors import ArtifactError
from impulsekit.model import load


def _copy_model(src: str, dst: Path) -> Path:
    shutil.copytree(bundled_dir() / src, dst)
    return dst


@pytest.fixture()
def workdir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("IMPULSEKIT_PATH", raising=False)
    return tmp_path


def test_bundled_models_are_found_through_the_package(workdir):
    assert resolve("human_arm").resolve() == (bundled_dir() / "human_arm").resolve()
    assert [o for o, _ in search_path()] == ["./generated", "bundled"]


def test_search_order_path_then_local_generated_then_bundled(workdir, monkeypatch):
    user = workdir / "mine"
    _copy_model("testbed", user / "human_arm")  # a user's model that happens to share a bundled name
    _copy_model("testbed", workdir / "generated" / "testbed")
    assert resolve("testbed").resolve() == (workdir / "generated" / "testbed").resolve()
    assert resolve("human_arm").resolve() == (bundled_dir() / "human_arm").resolve()
    monkeypatch.setenv("IMPULSEKIT_PATH", f"{workdir / 'nowhere'}:{user}")
    assert resolve("human_arm").resolve() == (user / "human_arm").resolve()
    assert load("human_arm").name == "testbed"  # the file's own model name: it is the user's folder that won
    found = {(f.name, f.origin): f for f in visible_models()}
    assert found[("human_arm", "IMPULSEKIT_PATH")].wins and not found[("human_arm", "bundled")].wins
    assert found[("testbed", "./generated")].wins and not found[("testbed", "bundled")].wins
    assert found[("five_bar", "bundled")].wins


def test_a_folder_without_a_manifest_is_not_a_model(workdir):
    (workdir / "generated" / "human_arm").mkdir(parents=True)  # e.g. a protobuf package's folder
    (workdir / "generated" / "human_arm" / "messages_pb2.py").write_text("")
    assert resolve("human_arm").resolve() == (bundled_dir() / "human_arm").resolve()
    with pytest.raises(ArtifactError, match=r"generated/human_arm: no manifest.json"):
        resolve(workdir / "generated" / "human_arm")
    with pytest.raises(ArtifactError, match=r"unknown model 'no_such_arm'.*known: .*human_arm"):
        resolve("no_such_arm")
