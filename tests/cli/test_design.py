"""``impulsekit design`` and ``sensitivity`` as a user runs them: the optimum written back into the spec, bad input refused with exit 2."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from impulsekit.cli import main
from impulsekit.modeling.spec import load_spec

SPEC = Path(__file__).resolve().parents[2] / "examples" / "human_arm_design.toml"


def test_the_optimum_is_written_back_as_the_specs_defaults(tmp_path, capsys):
    spec = tmp_path / SPEC.name
    shutil.copy(SPEC, spec)
    best = tmp_path / "best.toml"
    code = main(["design", str(spec), "--point", "0.5,-0.3", "--budget", "upper + fore <= 0.59", "--starts", "1", "--write-spec", str(best), "--json"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    got = {p.name: p.value for p in load_spec(best).parameters if p.base}
    want = {p["name"]: p["value"] for p in doc["parameters"]}  # JSON: 12 significant digits
    assert got.keys() == want.keys() and all(abs(got[k] - want[k]) <= 1e-11 for k in got)
    assert abs(got["upper"] + got["fore"] - 0.59) < 1e-9  # the budget is active
    # everything else of the file is as it was
    assert [ln for ln in best.read_text().splitlines() if "value =" not in ln] == [ln for ln in spec.read_text().splitlines() if "value =" not in ln]
    # the spec itself is not overwritten
    assert main(["design", str(spec), "--point", "0.5,-0.3", "--starts", "1", "--write-spec", str(spec)]) == 2
    assert "--write-spec" in capsys.readouterr().err and spec.read_bytes() == SPEC.read_bytes()


def test_bad_input_is_one_line_and_exit_2(capsys):
    for argv, message in [
        (["design", str(SPEC), "--point", "0.5,-0.3", "--budget", "upper + fore"], "expected EXPRESSION <= NUMBER"),
        (["design", str(SPEC)], "expected exactly one of --point, --stroke and --workspace"),
        (["design", "testbed", "--point", "0.5,-0.3"], "the model has no parameters"),
        (["sensitivity", str(SPEC), "--q", "0.3,0.8,-0.2", "--param", "upper=0.9"], "upper = 0.9 outside its bounds"),
    ]:
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], (argv, err)
