"""The model zoo loads, and the paper's robot is wrench-closure along the paper's trajectory."""

from __future__ import annotations

import numpy as np
import pytest

import cdpr


def test_listing_has_required_models():
    names = cdpr.models.list_models()
    for n in ["paper_planar", "planar_point", "spatial_point", "ipanema2", "cogiro"]:
        assert n in names
    assert cdpr.models.paper_planar().n_cables == 4
    with pytest.raises(ValueError, match="unknown model 'nope'.*paper_planar"):
        cdpr.models.load("nope")


@pytest.mark.parametrize("name", cdpr.models.list_models())
def test_every_model_documents_its_choices(name):
    r = cdpr.models.load(name)
    assert r.description and r.notes


def test_paper_robot_geometry_and_closure_along_trajectory(paper_robot):
    np.testing.assert_array_equal(paper_robot.anchors, [[0, 0], [1, 0], [1, 1], [0, 1]])
    assert (paper_robot.motion.name, paper_robot.redundancy) == ("1R2T", 1)
    for t in np.linspace(0.0, 2.5, 26):
        for x in ([0.55, 0.5 + 0.1 * t, 0.0], [0.5, 0.5, 0.0]):
            res = cdpr.wrench_closure(paper_robot, x)
            assert res.closure, (t, res.message)


def test_spatial_published_models():
    ip = cdpr.models.load("ipanema2")
    assert (ip.motion.name, ip.n_cables) == ("3R3T", 8)
    assert cdpr.wrench_closure(ip, ip.home()).closure
    cg = cdpr.models.load("cogiro")
    assert (cg.motion.name, cg.n_cables) == ("3R3T", 8)
    assert cg.references and ip.references
    # CoGiRo is suspended: all anchors above the platform, no wrench closure, gravity needed
    assert not cdpr.wrench_closure(cg, cg.home()).closure
