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


def test_public_names_of_design_notes(paper_robot):
    assert (paper_robot.n_cables, paper_robot.dof, paper_robot.motion) == (4, 3, "1R2T")
    assert paper_robot.motion.dim == 2 and paper_robot.motion.rot_dof == 1
    assert paper_robot.jacobian([0.55, 0.6, 0.0]).shape == (4, 3)
    assert paper_robot.structure_matrix([0.55, 0.6, 0.0]).shape == (3, 4)
    s = cdpr.stiffness(paper_robot, [0.55, 0.6, 0.0], np.full(4, 5.0))
    assert s.K.shape == s.elastic.shape == s.tension.shape == (3, 3)
    for res in (cdpr.distribute_tensions(paper_robot, [0.55, 0.6, 0.0], np.zeros(3), method="lp"),
                cdpr.lbsc(paper_robot, [0.55, 0.6, 0.0], np.zeros(3), 10.0)):
        assert res.tensions.shape == (4,) and res.success and res.status == 0 and res.message
