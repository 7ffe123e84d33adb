"""The impulse geometry's reported numbers are closed-form (eqs. 15-18), never read off samples:
along a direction, its principal axes, and the planar curves' areas; checked against Pinocchio's
I* and G on a spatial arm and against a dense quadrature on the planar human arm."""

from __future__ import annotations

import math

import numpy as np
import pytest

from impulsekit.analysis import impulse_geometry
from tests.support import randomarms as ra


@pytest.fixture(scope="module")
def spatial(derive_spec):
    arm = ra.spatial_arm(**ra.SPATIAL_CASES["spatial6"])
    return arm, derive_spec(arm.urdf_path(), **arm.derive_kwargs()), ra.PinocchioArm(arm)


def test_along_a_direction_is_exact_and_independent_of_the_samples_on_a_spatial_arm(spatial):
    arm, model, pin = spatial
    rng = np.random.default_rng(26)
    for q in arm.random_q(rng, 3):
        n = ra.random_unit(rng, 3)
        G, inertia = pin.contact_jacobian(q), pin.inertia(q)
        mobility = float(n @ G @ np.linalg.solve(inertia, G.T) @ n)  # Pinocchio's I* and G, not the model's
        walker = 1.0 / math.sqrt(float(n @ G @ np.linalg.inv(inertia) @ np.linalg.inv(inertia) @ G.T @ n))
        got = [impulse_geometry(model, q, "soft", 0.3, samples=s, check_limits=False).radius_along(n) for s in (36, 360, 2000)]
        assert got[0] == got[1] == got[2]  # the samples only draw the surface
        assert got[0]["normalized"] == pytest.approx(1.3 / mobility, rel=1e-12)
        assert got[0]["normalized_workpiece"] == pytest.approx(1.3 / (mobility + 1 / 0.35), rel=1e-12)
        assert got[0]["walker"] == pytest.approx(walker, rel=1e-10)
        # the effective mass along n (the impulse's own path) is the normalised radius without e
        assert model.effective_mass(q, n, check_limits=False) == pytest.approx(got[0]["normalized"] / 1.3, rel=1e-12)


@pytest.mark.parametrize("which", ["normalized", "normalized_workpiece", "walker"])
def test_principal_axes_are_orthonormal_and_bound_every_sampled_radius(spatial, which):
    arm, model, _ = spatial
    q = arm.random_q(np.random.default_rng(3))
    g = impulse_geometry(model, q, samples=4000, check_limits=False)
    dirs, radii = g.axes(which)
    np.testing.assert_allclose(dirs @ dirs.T, np.eye(3), atol=1e-12)
    assert np.all(np.diff(radii) <= 0)
    for d, r in zip(dirs, radii):
        assert g.radius_along(d)[which] == pytest.approx(r, rel=1e-10)
    sampled = getattr(g, which)
    assert radii[-1] * (1 - 1e-12) <= sampled.min() and sampled.max() <= radii[0] * (1 + 1e-12)


def test_the_planar_areas_are_closed_form(human_arm):
    q = [0.3, 1.2, 0.0]
    g = impulse_geometry(human_arm, q, "hard", 0.2, samples=360)
    dense = impulse_geometry(human_arm, q, "hard", 0.2, samples=200_000)
    th = np.arctan2(dense.directions[:, 1], dense.directions[:, 0])
    for which in ("normalized", "normalized_workpiece", "walker"):
        r = getattr(dense, which)
        quad = 0.5 * np.sum(r**2) * (2 * math.pi / len(th))  # the rectangle rule: spectral for a periodic integrand
        assert g.area(which) == pytest.approx(quad, rel=1e-12), which
        assert g.area(which) == impulse_geometry(human_arm, q, "hard", 0.2, samples=36).area(which)
