"""Single against dual-arm sawing: the comparison's numbers against direct evaluations."""

from __future__ import annotations

import json

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.posture import PostureSolver
from impulsekit.studies.dual import compare


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("dual")
    return compare(out, step=0.05), out


def test_dual_arm_follows_the_single_arm_and_closes_the_loop(result):
    res, out = result
    single, dual = ik.load("human_arm"), ik.load("dual_arm")
    q = PostureSolver(single, "straight_wrist").posture([0.55, -0.3])
    asm = dual.assemble(q)
    assert asm.assembled[0]
    J = asm.joints[0]
    np.testing.assert_allclose(J[:3], q)  # the left arm is the single arm
    np.testing.assert_allclose(dual.contact_position(joints=J), single.contact_position(q), atol=1e-12)
    assert J[dual.joints.index("right/elbow")] >= 0
    # a second arm on the saw adds inertia: more impulse, bounded by the chip's own mass
    for mat, mc in (("soft", 0.35), ("hard", 0.7)):
        s = single.impulse(q, (1, 0), 0.6, mat)
        d = dual.impulse(None, (1, 0), 0.6, mat, joints=J)
        assert s < d < 0.6 * mc
    files = json.loads((out / "single_vs_dual_arm.json").read_text())
    assert files["materials"]["soft"]["lower"]["mean_ratio"] == pytest.approx(res["materials"]["soft"]["lower"]["mean_ratio"])


def test_means_agree_with_the_csv(result):
    res, out = result
    for mat in ("soft", "hard"):
        vals = {}
        for label in ("single", "dual"):
            a = np.genfromtxt(out / f"{label}_arm_{mat}_map.csv", delimiter=",", skip_header=2)
            vals[label] = a
        s, d = vals["single"], vals["dual"]
        lower = (s[:, 1] < 0) & (s[:, 2] == 1) & (d[:, 2] == 1)
        assert res["materials"][mat]["lower"]["mean_ratio"] == pytest.approx(np.mean(d[lower, 3] / s[lower, 3]), rel=1e-12)
        assert res["materials"][mat]["lower"]["mean_ratio"] > 1
    assert (out / "single_vs_dual_arm.png").stat().st_size > 10_000
