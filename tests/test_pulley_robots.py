"""Robots with swivelling exit pulleys (issue 20): the robot file, and every layer checked
against definitions on seeded random robots of all four motion patterns: lengths against the
pulley model at the attachment points (itself checked against the numerical shortest path in
``test_pulleys.py``), the Jacobian against finite differences of the lengths, the stiffness
against finite differences of the elastic cable wrench, least-cost tensions against SciPy's
``linprog``, and LBSC's bound recomputed from the finite-difference stiffness.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml
from scipy.optimize import linprog

import cdpr
from cdpr.pulleys import pulley_geometry
from cdpr.robot import perturb_pose, pose_arrays
from cdpr.robot_file import RobotFileError, dump_robot, robot_from_dict
from conftest import MOTIONS, fd_stiffness, random_pose, random_robot, robot_cases, with_pulleys

CASES = robot_cases(seed=2020, count=40, pulleys=True)
IDS = [f"{r.motion.name}-{i}" for i, (r, _) in enumerate(CASES)]


def attachment_points(robot, x):
    p, R, _ = pose_arrays(robot, x)
    return p[:, None, :] + np.einsum("kij,nj->kni", R, robot.attachments)


@pytest.mark.parametrize("robot,x", CASES, ids=IDS)
def test_lengths_are_the_pulley_model_at_the_attachment_points(robot, x):
    g = pulley_geometry(robot.anchors, robot.pulley_axes, robot.pulley_radii, attachment_points(robot, x),
                        robot.length_offsets)
    np.testing.assert_allclose(robot.cable_lengths(x), g.lengths[0], rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(cdpr.unit_vectors(robot, x), g.units[0], rtol=0, atol=1e-15)
    # the free segments end at the exit points (at the anchors for point anchors)
    np.testing.assert_allclose(cdpr.cable_vectors(robot, x), g.exit_points[0] - attachment_points(robot, x)[0],
                               atol=1e-14)
    assert robot.has_pulleys and np.any(robot.pulley_radii == 0.0)


@pytest.mark.parametrize("robot,x", CASES, ids=IDS)
def test_jacobian_is_the_derivative_of_the_lengths(robot, x):
    """J = dl/dX by central differences (step 1e-6) in the local pose coordinates."""
    h = 1e-6
    fd = np.empty((robot.n_cables, robot.dof))
    for j in range(robot.dof):
        e = np.zeros(robot.dof)
        e[j] = h
        fd[:, j] = (robot.cable_lengths(perturb_pose(robot.motion, x, e))
                    - robot.cable_lengths(perturb_pose(robot.motion, x, -e))) / (2 * h)
    np.testing.assert_allclose(robot.jacobian(x), fd, rtol=0, atol=1e-8)


@pytest.mark.parametrize("robot,x", CASES, ids=IDS)
def test_stiffness_is_minus_the_derivative_of_the_elastic_wrench(robot, x):
    rng = np.random.default_rng(7)
    t = rng.uniform(5.0, 200.0, robot.n_cables)
    fd = fd_stiffness(robot, x, t)
    S = cdpr.stiffness(robot, x, t)
    scale = np.abs(fd).max()
    np.testing.assert_allclose(S.K, fd, atol=1e-6 * scale)
    J = robot.jacobian(x)
    np.testing.assert_allclose(S.elastic, J.T @ np.diag(robot.cable_stiffness) @ J, rtol=1e-12, atol=1e-10 * scale)


def test_the_pulley_changes_the_stiffness():
    """The tension term with pulleys differs from the point-anchor one at the same tensions (the
    exit point moves with the platform): the finite differences above see it, and so must the
    model; a robot whose pulleys shrink to nothing gives the point-anchor stiffness back."""
    robot, x = CASES[1]
    point = dataclasses.replace(robot, pulley_radii=np.zeros(robot.n_cables), length_offsets=None)
    t = np.full(robot.n_cables, 100.0)
    K_pulley, K_point = cdpr.stiffness(robot, x, t).tension, cdpr.stiffness(point, x, t).tension
    assert np.abs(K_pulley - K_point).max() > 1e-3 * np.abs(K_point).max()
    tiny = dataclasses.replace(robot, pulley_radii=np.where(robot.pulley_radii > 0, 1e-13, 0.0), length_offsets=None)
    np.testing.assert_allclose(tiny.cable_lengths(x), point.cable_lengths(x), rtol=0, atol=1e-12)
    np.testing.assert_allclose(tiny.jacobian(x), point.jacobian(x), rtol=0, atol=1e-11)
    np.testing.assert_allclose(cdpr.stiffness(tiny, x, t).K, cdpr.stiffness(point, x, t).K, rtol=1e-9, atol=1e-8)


def tension_cases(count: int):
    rng = np.random.default_rng(2021)
    out = []
    while len(out) < count:
        motion = MOTIONS[len(out) % 4]
        robot = random_robot(rng, motion, cdpr.robot.MOTION_PATTERNS[motion].dof + 2)
        robot = with_pulleys(rng, dataclasses.replace(robot, tension_min=1.0, tension_max=300.0,
                                                      cable_stiffness=rng.uniform(2000.0, 20000.0, robot.n_cables)))
        x = random_pose(rng, robot)
        if not cdpr.wrench_closure(robot, x).closure:
            continue
        w = robot.structure_matrix(x) @ rng.uniform(5.0, 200.0, robot.n_cables)
        out.append((robot, x, w))
    return out


TENSION_CASES = tension_cases(16)
TENSION_IDS = [f"{r.motion.name}-{i}" for i, (r, _, _) in enumerate(TENSION_CASES)]


@pytest.mark.parametrize("robot,x,w", TENSION_CASES, ids=TENSION_IDS)
def test_least_cost_tensions_match_linprog(robot, x, w):
    res = cdpr.distribute_tensions(robot, x, w, method="lp")
    AT = robot.structure_matrix(x)
    ref = linprog(np.ones(robot.n_cables), A_eq=AT, b_eq=w, bounds=list(zip(robot.tension_min, robot.tension_max)),
                  method="highs")
    assert ref.success and res.success, res.message
    assert res.tensions.sum() == pytest.approx(ref.fun, rel=1e-7)
    np.testing.assert_allclose(AT @ res.tensions, w, atol=1e-7 * max(1.0, np.linalg.norm(w)))


@pytest.mark.parametrize("robot,x,w", TENSION_CASES, ids=TENSION_IDS)
def test_lbsc_bound_holds_in_the_finite_difference_stiffness(robot, x, w):
    """LBSC with a bound between the least-cost tensions' lambda_min and the best reachable:
    the bound holds in sym(-dw/dX) computed by finite differences at those tensions."""
    lp = cdpr.distribute_tensions(robot, x, w, method="lp")
    lam_lp = float(np.linalg.eigvalsh(0.5 * (fd_stiffness(robot, x, lp.tensions) +
                                             fd_stiffness(robot, x, lp.tensions).T))[0])
    best = cdpr.lbsc(robot, x, w, 1e9)  # unreachable: the tensions that maximise lambda_min
    assert not best.success
    assert best.min_eigenvalue >= lam_lp - 1e-6 * max(1.0, abs(lam_lp))
    sigma = lam_lp + 0.5 * (best.min_eigenvalue - lam_lp)
    res = cdpr.lbsc(robot, x, w, sigma)
    assert res.success, res.message
    K = fd_stiffness(robot, x, res.tensions)
    lam = float(np.linalg.eigvalsh(0.5 * (K + K.T))[0])
    assert lam >= sigma - 1e-5 * max(1.0, abs(sigma))
    assert res.min_eigenvalue == pytest.approx(lam, rel=1e-5, abs=1e-5)


# --- the robot file ----------------------------------------------------------------------

def pulley_file(robot) -> dict:
    return yaml.safe_load(dump_robot(robot))


def test_robot_file_round_trip():
    robot, x = CASES[3]
    data = pulley_file(robot)
    cables = data["cables"]
    assert sum("pulley" in c for c in cables) == int(np.sum(robot.pulley_radii > 0))
    back = robot_from_dict(data, "r.yaml")
    np.testing.assert_array_equal(back.pulley_radii, robot.pulley_radii)
    used = robot.pulley_radii > 0  # a point anchor's axis is not used (not written)
    np.testing.assert_allclose(back.pulley_axes[used], robot.pulley_axes[used], atol=1e-15)
    np.testing.assert_array_equal(back.length_offsets, robot.length_offsets)
    np.testing.assert_allclose(back.cable_lengths(x), robot.cable_lengths(x), rtol=1e-15, atol=1e-14)


def test_robot_file_axis_is_normalised():
    robot = cdpr.models.load("paper_planar")
    data = pulley_file(robot)
    data["cables"][2]["pulley"] = {"radius": 0.02, "axis": [0, -3]}
    back = robot_from_dict(data, "r.yaml")
    np.testing.assert_array_equal(back.pulley_axes[2], [0.0, -1.0])
    assert back.pulley_radii[2] == 0.02 and back.has_pulleys


@pytest.mark.parametrize("pulley,field,match", [
    ({"radius": 0, "axis": [0, 1]}, "cables[1].pulley.radius", "positive finite"),
    ({"radius": -0.01, "axis": [0, 1]}, "cables[1].pulley.radius", "positive finite"),
    ({"radius": float("nan"), "axis": [0, 1]}, "cables[1].pulley.radius", "positive finite"),
    ({"radius": True, "axis": [0, 1]}, "cables[1].pulley.radius", "a number"),
    ({"radius": 0.02, "axis": [0, 0]}, "cables[1].pulley.axis", "nonzero"),
    ({"radius": 0.02, "axis": [0, float("inf")]}, "cables[1].pulley.axis[1]", "finite"),
    ({"radius": 0.02, "axis": [0, 1, 0]}, "cables[1].pulley.axis", "2 numbers"),
    ({"radius": 0.02}, "cables[1].pulley.axis", "required"),
    ({"radius": 0.02, "axis": [0, 1], "width": 1}, "cables[1].pulley.width", "no such key"),
    ("big", "cables[1].pulley", "a mapping"),
    ({"radius": 0.5, "axis": [0, 1]}, "cables[1].pulley", "inside or on the pulley's wheel"),
])
def test_bad_pulley_refused_by_field(pulley, field, match):
    data = pulley_file(cdpr.models.load("paper_planar"))
    data["cables"][1]["pulley"] = pulley
    with pytest.raises(RobotFileError) as info:
        robot_from_dict(data, "mine.yaml")
    msg = str(info.value)
    assert msg.startswith(f"mine.yaml: field '{field}'") and match in msg, msg


@pytest.mark.parametrize("value,match", [(-0.1, ">= 0"), (float("nan"), ">= 0"), ("long", "a number")])
def test_bad_length_offset_refused_by_field(value, match):
    data = pulley_file(cdpr.models.load("paper_planar"))
    data["cables"][0]["length_offset"] = value
    with pytest.raises(RobotFileError, match=r"mine.yaml: field 'cables\[0\].length_offset'.*" + match):
        robot_from_dict(data, "mine.yaml")


def test_pulley_on_the_axis_at_home_refused():
    """An attachment point on a pulley's swivel axis at the home pose is a singular pose: the
    robot is refused naming the pulley."""
    robot = cdpr.models.load("paper_planar")
    data = pulley_file(robot)
    home = robot.home()
    B = home[:2] + robot.attachments[0]  # rotation 0 at home
    data["cables"][0]["pulley"] = {"radius": 0.01, "axis": (B - robot.anchors[0]).tolist()}
    with pytest.raises(RobotFileError, match=r"field 'cables\[0\].pulley'.*swivel axis"):
        robot_from_dict(data, "mine.yaml")


def test_pose_inside_a_wheel_is_a_clear_error():
    robot, x = CASES[0]
    i = int(np.flatnonzero(robot.pulley_radii > 0)[0])
    # move the platform so that cable i's attachment point sits on its wheel's centre
    B = attachment_points(robot, x)[0, i]
    g = pulley_geometry(robot.anchors, robot.pulley_axes, robot.pulley_radii, attachment_points(robot, x))
    shifted = np.array(x, dtype=float)
    shifted[: robot.motion.dim] += g.centers[0, i] - B
    with pytest.raises(ValueError, match=rf"cable {i}\): invalid: the attachment point is inside"):
        robot.cable_lengths(shifted)
    with pytest.raises(ValueError, match="inside"):
        cdpr.stiffness(robot, shifted, np.ones(robot.n_cables))


def test_cli_names_the_field(tmp_path):
    from click.testing import CliRunner

    from cdpr.cli import main

    data = pulley_file(cdpr.models.load("paper_planar"))
    data["cables"][1]["pulley"] = {"radius": 0.02, "axis": [0, 0]}
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(data))
    res = CliRunner().invoke(main, ["info", str(path)])
    assert res.exit_code != 0 and "Traceback" not in res.output
    assert "field 'cables[1].pulley.axis'" in res.output and len(res.output.strip().splitlines()) == 1, res.output


# --- the controller and the own plant -----------------------------------------------------

def paper_robot_with_pulleys(radius: float = 0.025):
    """The paper's robot with a pulley at every motor: each cable comes along the frame's
    side post to its corner (down the posts at the bottom, up at the top) and wraps the wheel
    toward the plate."""
    robot = cdpr.models.load("paper_planar")
    axes = np.array([[0.0, -1.0], [0.0, -1.0], [0.0, 1.0], [0.0, 1.0]])
    return dataclasses.replace(robot, name="paper-planar-pulleys", pulley_radii=np.full(4, radius), pulley_axes=axes)


@pytest.mark.parametrize("mode", ["force", "length"])
def test_compiled_loop_equals_the_python_loop_with_pulleys(mode):
    from cdpr.control import FeedbackLinearizationController, LinearTrajectory
    from cdpr.sim import OwnPlant, SinusoidDisturbance, simulate

    robot = paper_robot_with_pulleys()
    traj = LinearTrajectory(robot.motion, np.array([0.55, 0.5, 0.0]), np.array([0.0, 0.1, 0.0]))
    dist = SinusoidDisturbance(np.array([0.0, 20.0, 0.0]), 2.0, 0.2, 0.6)
    runs = []
    for compiled in (True, False):
        ctl = FeedbackLinearizationController(robot, traj, kp=100, kd=20, tension_method="lbsc",
                                              tension_options={"sigma_min": 50.0}, winch_mode=mode)
        runs.append(simulate(ctl, OwnPlant(robot, mode, 1e-4, dist), 0.4, 1e-3, initial_pose=[0.5, 0.5, 0.0],
                             compiled=compiled))
    a, b = runs
    assert a.completed and b.completed
    np.testing.assert_array_equal(a.status, b.status)
    for name in ["pose", "twist", "commanded", "actual", "error", "lam_min"]:
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-9, err_msg=name)


def test_own_plant_holds_a_static_equilibrium_over_pulleys():
    """Length-mode winches at the rest lengths of equilibrium tensions (the pulley model's):
    the platform stays put; the point-anchor rest lengths at the same tensions do not hold it."""
    from cdpr.messages import Command
    from cdpr.sim import OwnPlant

    robot = dataclasses.replace(paper_robot_with_pulleys(), gravity=[0.0, -9.81])
    x = np.array([0.45, 0.55, 0.05])
    res = cdpr.static_equilibrium(robot, x, method="lp")
    assert res.success, res.message
    t = res.tensions
    for model, held in [(robot, True), (dataclasses.replace(robot, pulley_radii=np.zeros(4)), False)]:
        rest = model.cable_lengths(x) - t / model.cable_stiffness
        plant = OwnPlant(robot, "length", 1e-4)
        plant.reset(x)
        plant.advance(0.2, Command(t, rest, "length"))
        moved = np.abs(plant.state().pose - x).max()
        assert (moved < 1e-9) if held else (moved > 1e-3), (model.name, moved)


def test_spatial_model_with_pulleys_and_a_home_pose():
    """IPAnema 2 (a 3R3T robot whose home pose is stored read-only) takes pulleys: the home
    pose is checked against them (SciPy's rotations refuse read-only arrays: copied)."""
    base = cdpr.models.load("ipanema2")
    robot = dataclasses.replace(base, pulley_radii=np.full(base.n_cables, 0.05),
                                pulley_axes=np.tile([0.0, 0.0, 1.0], (base.n_cables, 1)))
    assert robot.has_pulleys and robot.home_pose is not None and not robot.home_pose.flags.writeable
    assert np.all(robot.cable_lengths(robot.home()) > base.cable_lengths(base.home()) - 0.1)


@pytest.mark.parametrize("compiled", [True, False])
def test_controller_rest_lengths_come_from_the_pulley_model(compiled):
    """In length mode the controller commands l0 = l(X_d) - t / k with the pulley model's
    lengths at the desired pose (its compiled step and its general path alike)."""
    from cdpr.control import FeedbackLinearizationController, LinearTrajectory, MeasuredState

    robot = paper_robot_with_pulleys(0.05)
    xd = np.array([0.45, 0.55, 0.02])
    traj = LinearTrajectory(robot.motion, xd, np.zeros(3))
    method, opts = ("lbsc", {"sigma_min": 30.0}) if compiled else ("qp", {})  # qp: no compiled step
    ctl = FeedbackLinearizationController(robot, traj, kp=100, kd=20, tension_method=method, tension_options=opts,
                                          winch_mode="length")
    cmd = ctl.step(0.0, MeasuredState(xd, np.zeros(3)))
    np.testing.assert_allclose(cmd.rest_lengths, robot.cable_lengths(xd) - cmd.tensions / robot.cable_stiffness,
                               rtol=0, atol=1e-12)
    point = dataclasses.replace(robot, pulley_radii=np.zeros(4))
    assert np.abs(cmd.rest_lengths - (point.cable_lengths(xd) - cmd.tensions / robot.cable_stiffness)).min() > 1e-3
