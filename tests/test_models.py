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


# --- the pulley variants (issue 20) ------------------------------------------------------------------------------
PULLEY_VARIANTS = {"paper_planar_pulleys": "paper_planar", "ipanema2_pulleys": "ipanema2"}
HOMED = {"paper_planar_homed": ("paper_planar", "paper_planar_pulleys"), "ipanema2_homed": ("ipanema2",
                                                                                           "ipanema2_pulleys")}


def test_pulley_variants_and_homed_models_are_listed():
    names = cdpr.models.list_models()
    for n in list(PULLEY_VARIANTS) + list(HOMED):
        assert n in names


@pytest.mark.parametrize("name,base", list(PULLEY_VARIANTS.items()))
def test_pulley_variant_is_its_robot_with_pulleys(name, base):
    r, b = cdpr.models.load(name), cdpr.models.load(base)
    assert r.has_pulleys and not b.has_pulleys
    for f in ("anchors", "attachments", "cable_stiffness", "tension_min", "tension_max", "inertia", "center_of_mass",
              "gravity", "home_pose"):
        np.testing.assert_array_equal(getattr(r, f), getattr(b, f), err_msg=f)
    assert (r.mass, r.motion.name, list(r.cable_names)) == (b.mass, b.motion.name, list(b.cable_names))
    np.testing.assert_array_equal(r.pulley_radii, 0.025)
    np.testing.assert_array_equal(r.length_offsets, 0.0)
    # the notes say where the radius and the axes come from
    assert {"pulley_radius", "pulley_axis"} <= set(r.notes)
    # the pulleys make every cable longer at home, by more than a point-anchor length could err
    assert np.all(r.cable_lengths(r.home()) > b.cable_lengths(b.home()) + 1e-3)


def test_paper_pulleys_wrap_and_stay_valid_along_the_paper_trajectory():
    r = cdpr.models.load("paper_planar_pulleys")
    np.testing.assert_array_equal(r.pulley_axes, [[0, 1], [0, 1], [0, -1], [0, -1]])
    assert "Chosen" in r.notes["pulley_radius"] and "2DIPAnema2.wcrfx" in r.notes["pulley_radius"]
    from cdpr.pulleys import PULLEY_OK, geometry_of, robot_pulleys
    from cdpr.robot import pose_arrays

    poses = np.array([[0.55, 0.5 + 0.1 * t, 0.0] for t in np.linspace(0.0, 2.5, 26)] + [[0.5, 0.5, 0.0]])
    p, R, _ = pose_arrays(r, poses)
    B = p[:, None, :] + np.einsum("kij,nj->kni", R, r.attachments)
    g = geometry_of(r.anchors, robot_pulleys(r), B)
    assert np.all(g.status == PULLEY_OK)
    home = np.degrees(g.wrap_angles[-1])
    np.testing.assert_allclose(home, home[0])
    assert 35 < home[0] < 45  # "about 40 degrees at the home pose" (notes.pulley_axis)
    for x in poses:
        assert cdpr.wrench_closure(r, x).closure


def test_ipanema2_pulleys_wrap_as_its_notes_say():
    r = cdpr.models.load("ipanema2_pulleys")
    np.testing.assert_array_equal(r.pulley_axes, np.tile([0.0, 0.0, 1.0], (8, 1)))
    assert "WireX" in r.notes["pulley_radius"] and "IPAnema2.wcrfx" in r.notes["pulley_radius"]
    assert any("WireX" in ref for ref in r.references)
    from cdpr.pulleys import PULLEY_OK, geometry_of, robot_pulleys
    from cdpr.robot import pose_arrays

    p, R, _ = pose_arrays(r, r.home())
    B = p[:, None, :] + np.einsum("kij,nj->kni", R, r.attachments)
    g = geometry_of(r.anchors, robot_pulleys(r), B)
    assert np.all(g.status == PULLEY_OK)
    wrap = np.degrees(g.wrap_angles[0])
    assert np.all(np.abs(wrap[:4] - 110) < 8) and np.all(np.abs(wrap[4:] - 60) < 8), wrap  # "about 110 / 60"
    assert cdpr.wrench_closure(r, r.home()).closure


@pytest.mark.parametrize("name", list(HOMED))
def test_homed_models_match_the_pulley_robot_at_home(name):
    """A homed point-anchor model's length offsets are the pulley robot's lengths at home minus
    the point-anchor lengths there (to the micrometre they are written with)."""
    point, pulleys = (cdpr.models.load(n) for n in HOMED[name])
    homed = cdpr.models.load(name)
    assert not homed.has_pulleys
    np.testing.assert_array_equal(homed.anchors, point.anchors)
    expected = pulleys.cable_lengths(pulleys.home()) - point.cable_lengths(point.home())
    np.testing.assert_allclose(homed.length_offsets, expected, rtol=0, atol=0.5e-6)
    np.testing.assert_allclose(homed.cable_lengths(homed.home()), pulleys.cable_lengths(pulleys.home()), atol=0.5e-6)
    assert "length_offset" in homed.notes


@pytest.mark.parametrize("name", list(PULLEY_VARIANTS) + list(HOMED))
def test_cdpr_info_works_on_the_new_models(name):
    from click.testing import CliRunner

    from cdpr.cli import main

    r = CliRunner().invoke(main, ["info", name])
    assert r.exit_code == 0, r.output
    assert f"robot:        {cdpr.models.load(name).name}" in r.output and "closure:      yes" in r.output
