"""Forward kinematics (issue 21's compiled solver): random poses of seeded random robots of
every motion pattern, with and without pulleys, recovered from their exact lengths; quantised
lengths against the first-order error they predict; inconsistent lengths against SciPy's
least-squares optimum; the honest failures."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

import cdpr
from cdpr.robot import perturb_pose, pose_arrays
from conftest import robot_cases

CASES = robot_cases(seed=2100, count=48) + robot_cases(seed=2101, count=24, pulleys=True)
IDS = [f"{r.motion.name}-{'pulleys-' if r.has_pulleys else ''}{i}" for i, (r, _) in enumerate(CASES)]


def pose_distance(robot, x, y) -> float:
    """Largest difference of position (m) and rotation matrix entries between two poses."""
    (p, R, _), (q, S, _) = pose_arrays(robot, x), pose_arrays(robot, y)
    return max(float(np.abs(p - q).max()), float(np.abs(R - S).max()))


def guess_near(robot, x, rng, scale=0.05):
    dx = rng.normal(scale=scale, size=robot.dof)
    g = perturb_pose(robot.motion, x, dx)
    R = np.eye(robot.motion.dim) if g.rotation is None else g.rotation
    return cdpr.robot.pose_coordinates(robot.motion, g.position, R)[0]


@pytest.mark.parametrize("robot,x", CASES, ids=IDS)
def test_exact_lengths_give_the_pose_back(robot, x):
    rng = np.random.default_rng(7)
    L = robot.cable_lengths(x)
    res = cdpr.forward_kinematics(robot, L, guess_near(robot, x, rng))
    assert res.success and res.status == 0, res.message
    assert pose_distance(robot, res.pose, x) < 1e-9
    assert np.abs(res.residual).max() < 1e-11 and res.nfev < 20
    ref = cdpr.forward_kinematics(robot, L, guess_near(robot, x, rng), method="least-squares")
    assert ref.success and pose_distance(robot, ref.pose, res.pose) < 1e-7


@pytest.mark.parametrize("robot,x", CASES[::3], ids=IDS[::3])
def test_quantised_lengths_give_the_predicted_error(robot, x):
    """Lengths rounded to 10 um (an encoder's quantum): the pose moves by the least-squares
    solution of J dX = dl to first order (the rest is second order in dl)."""
    q = 1e-5
    L = robot.cable_lengths(x)
    dl = np.round(L / q) * q - L
    res = cdpr.forward_kinematics(robot, L + dl, x)
    J = robot.jacobian(x)
    dx = np.linalg.lstsq(J, dl, rcond=None)[0]
    predicted = perturb_pose(robot.motion, x, dx)
    Rp = np.eye(robot.motion.dim) if predicted.rotation is None else predicted.rotation
    xp = cdpr.robot.pose_coordinates(robot.motion, predicted.position, Rp)[0]
    gain = 1.0 / np.linalg.svd(J, compute_uv=False).min()
    assert pose_distance(robot, res.pose, xp) < 50 * (gain * np.abs(dl).max()) ** 2 + 1e-12
    assert pose_distance(robot, res.pose, x) > 0.1 * np.abs(dx).max()  # the error is there


@pytest.mark.parametrize("robot,x", CASES[::4], ids=IDS[::4])
def test_inconsistent_lengths_fail_with_the_least_squares_pose(robot, x):
    """Lengths no pose has: status 1, and the residual is the least-squares minimum (SciPy's
    from the same start, in the same local coordinates)."""
    if robot.redundancy == 0:
        pytest.skip("as many cables as freedoms: every nearby set of lengths has a pose")
    rng = np.random.default_rng(11)
    L = robot.cable_lengths(x) + rng.normal(scale=0.02, size=robot.n_cables)
    res = cdpr.forward_kinematics(robot, L, x)
    assert not res.success and res.status == 1 and "not reproduced" in res.message
    base = cdpr.robot.Pose(*[a[0] for a in pose_arrays(robot, x)[:2]])
    sol = least_squares(lambda d: robot.cable_lengths(perturb_pose(robot.motion, base, d)) - L, np.zeros(robot.dof),
                        xtol=1e-15, ftol=1e-15, gtol=1e-15)
    assert np.sum(res.residual ** 2) <= np.sum(sol.fun ** 2) * (1 + 1e-9) + 1e-20
    assert np.sum(res.residual ** 2) == pytest.approx(np.sum(sol.fun ** 2), rel=1e-6)


def test_honest_failures():
    robot, x = CASES[1]
    L = robot.cable_lengths(x)
    far = cdpr.forward_kinematics(robot, L, guess_near(robot, x, np.random.default_rng(3), 0.3), max_nfev=1)
    assert not far.success and far.status == 4 and "not converged in 1 iterations" in far.message
    pulley_robot, y = next((r, y) for r, y in CASES if r.has_pulleys)
    i = int(np.flatnonzero(pulley_robot.pulley_radii > 0)[0])
    g = cdpr.pulleys.pulley_geometry(pulley_robot.anchors, pulley_robot.pulley_axes, pulley_robot.pulley_radii,
                                     pose_arrays(pulley_robot, y)[0][:, None, :] + np.einsum(
                                         "kij,nj->kni", pose_arrays(pulley_robot, y)[1], pulley_robot.attachments))
    inside = np.array(y, dtype=float)
    B = pose_arrays(pulley_robot, y)[0][0] + pose_arrays(pulley_robot, y)[1][0] @ pulley_robot.attachments[i]
    inside[: pulley_robot.motion.dim] += g.centers[0, i] - B  # cable i's attachment on its wheel's centre
    res = cdpr.forward_kinematics(pulley_robot, pulley_robot.cable_lengths(y), inside)
    assert not res.success and res.status == 2 and "singular" in res.message and np.all(np.isnan(res.residual))


@pytest.mark.parametrize("kwargs,match", [
    ({"method": "newton"}, "method: expected one of levenberg-marquardt, least-squares"),
    ({"tol": 0.0}, "tol must be a positive"),
    ({"tol": float("nan")}, "tol must be a positive"),
    ({"max_nfev": 0}, "max_nfev must be a positive integer"),
    ({"max_nfev": True}, "max_nfev must be a positive integer"),
    ({"guess": [0.5, 0.5]}, r"guess: a 1R2T pose array must be 3 finite numbers; got shape \(2,\)"),
    ({"guess": [0.5, np.nan, 0.0]}, "NaN or inf"),
])
def test_bad_arguments(paper_robot, kwargs, match):
    L = paper_robot.cable_lengths(paper_robot.home())
    with pytest.raises(ValueError, match=match):
        cdpr.forward_kinematics(paper_robot, L, **kwargs)
