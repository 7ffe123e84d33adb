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


def test_a_bare_name_is_looked_up_as_models_shows_and_a_shadowing_folder_is_named(workdir, caplog):
    """A folder ./human_arm holding another model no longer silently wins over the bundled one
    (``impulsekit models`` says the bundled one does): the name goes to the search path, a notice
    names the folder, and ./human_arm reaches it."""
    import logging

    _copy_model("testbed", workdir / "human_arm")
    winner = next(f for f in visible_models() if f.name == "human_arm" and f.wins)
    with caplog.at_level(logging.WARNING, logger="impulsekit.catalog"):
        assert resolve("human_arm").resolve() == winner.path
    assert any("./human_arm here is another model of that name" in r.getMessage() for r in caplog.records)
    assert load("./human_arm").name == "testbed" and load("human_arm").name == "human_arm"
    # a name found nowhere on the search path is still a folder here
    _copy_model("testbed", workdir / "mine")
    assert load("mine").name == "testbed"


def test_a_load_that_meets_a_swap_reads_the_folder_again(tmp_path, monkeypatch):
    """A derive swaps a new model in while a load reads the folder: the load reads the new folder
    (once), instead of reporting an intact folder as changed after generation."""
    import impulsekit.model as model_mod

    out = _copy_model("human_arm", tmp_path / "m")
    spare = _copy_model("human_arm", tmp_path / "spare")
    real = model_mod.load_functions
    calls = []

    def swapped_mid_read(path, manifest):
        calls.append(path)
        if len(calls) == 1:  # the first read meets the swap: the folder at the path is another one now
            out.rename(tmp_path / "old")
            spare.rename(out)
            raise ArtifactError(f"{path}/inertia.casadi: the file was changed after generation")
        return real(path, manifest)

    monkeypatch.setattr(model_mod, "load_functions", swapped_mid_read)
    assert load(out).name == "human_arm" and len(calls) == 2
    # without a swap the error stands
    calls.clear()
    monkeypatch.setattr(model_mod, "load_functions", lambda path, manifest: (_ for _ in ()).throw(ArtifactError("tampered")))
    with pytest.raises(ArtifactError, match="tampered"):
        load(out)
