"""No success with a wrong answer (issue 9, items 1-4 and 6): each reproducer of the issue,
and a property-based suite over random robots of every motion pattern and every method.

The property suite runs a fixed number of examples with a fixed seed (``derandomize``);
``CDPR_HYPOTHESIS_EXAMPLES=2000 pytest tests/test_trustworthy_tensions.py`` runs more.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.linalg import eigvalsh
from scipy.optimize import linprog

import cdpr
from cdpr.robot import CableRobot
from cdpr.tensions import Status
from conftest import MOTIONS, random_pose, random_robot


@pytest.fixture(scope="module")
def P():
    return cdpr.models.load("paper_planar")


def planar_robot(anchors, attachments, **kw) -> CableRobot:
    n = len(anchors)
    args = dict(name="reproducer", motion="1R2T", anchors=np.array(anchors, float),
                attachments=np.array(attachments, float), cable_stiffness=np.full(n, 1000.0),
                tension_min=np.full(n, 1.0), tension_max=np.full(n, 100.0), mass=1.0, inertia=0.01,
                center_of_mass=np.zeros(2), gravity=np.zeros(2))
    args.update(kw)
    return CableRobot(**args)


def wrench_feasible(robot, pose, wrench, tmin, tmax) -> bool:
    """Whether some tensions within [tmin, tmax] produce the wrench (scipy's HiGHS, an LP)."""
    AT = cdpr.structure_matrix(robot, pose)
    bounds = [(lo, None if not np.isfinite(hi) else hi) for lo, hi in zip(tmin, tmax)]
    res = linprog(np.zeros(robot.n_cables), A_eq=AT, b_eq=wrench, bounds=bounds, method="highs")
    return res.status == 0


def lam_min_of(robot, pose, tensions, weights=None) -> float:
    """Smallest eigenvalue of the (weighted) symmetric stiffness, from the stiffness module."""
    S = cdpr.stiffness(robot, pose, tensions).symmetric
    if weights is not None:
        S = S * np.sqrt(np.outer(weights, weights))
    return float(eigvalsh(S)[0])


def assert_honest_success(robot, pose, wrench, res, tmin=None, tmax=None, sigma=None):
    """What a success promises: finite tensions within the limits that produce the wrench,
    and for LBSC the bound (checked independently of the solver)."""
    tmin = robot.tension_min if tmin is None else np.broadcast_to(tmin, robot.n_cables)
    tmax = robot.tension_max if tmax is None else np.broadcast_to(tmax, robot.n_cables)
    t = res.tensions
    assert t is not None and np.all(np.isfinite(t)), res
    assert np.all(t >= tmin - 1e-9 * np.maximum(1, tmin)), res
    assert np.all(t <= tmax + 1e-9 * np.maximum(1, np.where(np.isfinite(tmax), tmax, 0))), res
    AT = cdpr.structure_matrix(robot, pose)
    tol = 1e-8 * max(1.0, np.linalg.norm(wrench)) * max(1.0, np.linalg.norm(AT))
    assert np.linalg.norm(AT @ t - wrench) <= tol, res
    if sigma is not None:
        assert lam_min_of(robot, pose, t) >= sigma - 1e-6 * max(1.0, abs(sigma)) - 1e-7 * np.abs(
            cdpr.stiffness(robot, pose, t).K).max(), res


# --- item 1: a cable the null space does not move, out of its limits ---------------------------------------

@pytest.mark.parametrize("method,kw", [("qp", {}), ("lp", {}), ("lbsc", {"sigma_min": 1.0}), ("lp", {"beta": [0.0]})])
def test_item1_fixed_cable_out_of_limits_is_infeasible(P, method, kw):
    pose, w = [0.5, 0.075, 0.0], [0.0, 2.0, 0.1]
    res = cdpr.distribute_tensions(P, pose, w, method=method, **kw)
    assert not res.success and res.status == Status.INFEASIBLE, res
    assert not wrench_feasible(P, pose, w, P.tension_min, P.tension_max)
    assert np.all(res.tensions >= P.tension_min) and np.all(res.tensions <= P.tension_max)


# --- item 2: a success always meets the LBSC bound -----------------------------------------------------------

@pytest.mark.parametrize("direct", [True, False])
def test_item2_lbsc_success_meets_its_bound(direct):
    R = planar_robot([[0, 0], [0, 1], [0, 0], [1, 0]], [[0, 0], [0, 1e-10], [0, 0.25], [0, 0]])
    pose, w = np.array([0.5, 0.5, 0.0]), np.zeros(3)
    res = cdpr.distribute_tensions(R, pose, w, method="lbsc", sigma_min=1.0, direct=direct)
    if res.success:
        assert_honest_success(R, pose, w, res, sigma=1.0)
    else:
        assert res.status in (Status.INFEASIBLE, Status.SINGULAR, Status.SOLVER_ERROR)
        if res.status == Status.INFEASIBLE and "wrench cannot" in res.message:
            assert not wrench_feasible(R, pose, w, R.tension_min, R.tension_max)


def test_item2_bound_not_met_is_never_success(P, monkeypatch):
    """A solver's OPTIMAL whose eigenvalue is below the bound is turned into INFEASIBLE by the one gate."""
    from cdpr.tensions import _lbsc

    real = _lbsc.lbsc_1d

    def lying(*args):
        code, a, lam = real(*args)
        return 0, a, lam - 10.0  # claims OPTIMAL with an eigenvalue below the bound

    monkeypatch.setattr(_lbsc, "lbsc_1d", lying)
    res = cdpr.distribute_tensions(P, [0.55, 0.3, 0.0], [0.0, 5.0, 0.0], method="lbsc", sigma_min=50.0, direct=False)
    assert not res.success and res.status == Status.INFEASIBLE and "bound is not met" in res.message


# --- item 3: the success rule -----------------------------------------------------------------------------------

@pytest.mark.parametrize("method", ["lp", "qp", "lbsc", "closed-form", "improved-closed-form", "pinv",
                                    "stiffness-equality"])
def test_item3_huge_wrench_is_not_success(P, method):
    kw = {"lbsc": {"sigma_min": 1.0}, "stiffness-equality": {"desired_stiffness": np.eye(3)}}.get(method, {})
    res = cdpr.distribute_tensions(P, [0.55, 0.3, 0.0], [1e308, 0.0, 0.0], method=method, **kw)
    assert not res.success
    assert res.status != Status.OPTIMAL


@pytest.mark.parametrize("method", ["closed-form", "improved-closed-form"])
def test_item3_closed_forms_with_a_1e16_limit_do_not_pass_a_wrench_error(P, method):
    res = cdpr.distribute_tensions(P, [0.55, 0.3, 0.0], [0.0, 5.0, 0.0], method=method, tension_max=1e16)
    assert not res.success and res.status == Status.SOLVER_ERROR, res
    assert res.wrench_residual > 1e-3 and "residual" in res.message


def test_item3_closed_form_compiled_route_is_certified_too(P):
    """The compiled one-call route gives the gate's answer (same status and tensions)."""
    fast = cdpr.distribute_tensions(P, np.array([0.55, 0.3, 0.0]), [0.0, 5.0, 0.0], method="closed-form")
    slow = cdpr.distribute_tensions(P, np.array([0.55, 0.3, 0.0]), [0.0, 5.0, 0.0], method="closed-form",
                                    direct=False)
    assert fast.success and slow.success
    np.testing.assert_allclose(fast.tensions, slow.tensions, rtol=1e-12)
    assert fast.wrench_residual == pytest.approx(slow.wrench_residual, abs=1e-12)


def test_item3_near_degenerate_anchors_are_not_success():
    """Two anchors 1e-6 m apart on one line with the attachment: the structure matrix is
    rank-deficient to working precision; no method may claim a success with a residual."""
    R = planar_robot([[0, 0], [1e-6, 0], [2, 0], [1, 2]], [[0, 0], [0, 0], [0, 0], [0, 0]])
    pose, w = np.array([1.0, 1.0, 0.0]), np.array([0.0, 5.0, 0.3])
    for method in ["lp", "qp", "closed-form", "lbsc"]:
        kw = {"sigma_min": 1.0} if method == "lbsc" else {}
        res = cdpr.distribute_tensions(R, pose, w, method=method, **kw)
        if res.success:
            assert_honest_success(R, pose, w, res, sigma=kw.get("sigma_min"))
        else:
            assert res.status in (Status.SINGULAR, Status.INFEASIBLE, Status.SOLVER_ERROR)


def test_item3_stiffness_equality_success_has_the_desired_stiffness(P):
    pose = np.array([0.55, 0.3, 0.0])
    t_ref = cdpr.distribute_tensions(P, pose, [0.0, 5.0, 0.0], method="lbsc", sigma_min=50.0).tensions
    Kd = cdpr.stiffness(P, pose, t_ref).K
    res = cdpr.distribute_tensions(P, pose, [0.0, 5.0, 0.0], method="stiffness-equality", desired_stiffness=Kd)
    assert res.success, res
    np.testing.assert_allclose(cdpr.stiffness(P, pose, res.tensions).K, Kd, atol=1e-6 * np.abs(Kd).max())
    off = Kd + np.diag([99.0, 0.0, 0.0])
    res2 = cdpr.distribute_tensions(P, pose, [0.0, 5.0, 0.0], method="stiffness-equality", desired_stiffness=off)
    assert not res2.success


# --- item 4: equal limits, zero-length cables, infinite limits ------------------------------------------------

@pytest.mark.parametrize("method,kw", [("lp", {}), ("qp", {}), ("lbsc", {"sigma_min": 1.0}), ("closed-form", {}),
                                       ("improved-closed-form", {})])
def test_item4_equal_limits_give_an_answer_not_a_scipy_error(P, method, kw):
    res = cdpr.distribute_tensions(P, [0.55, 0.3, 0.0], [0.0, 50.0, 0.0], method=method, tension_min=5.0,
                                   tension_max=5.0, **kw)
    assert not res.success and res.status == Status.INFEASIBLE
    np.testing.assert_array_equal(res.tensions, 5.0)


@pytest.mark.parametrize("method", ["lp", "lbsc", "closed-form", "qp"])
def test_item4_zero_length_cable_is_a_clear_error(P, method):
    kw = {"sigma_min": 1.0} if method == "lbsc" else {}
    a, b = P.anchors[0], P.attachments[0]
    pose = np.array([a[0] - b[0], a[1] - b[1], 0.0])
    with pytest.raises(ValueError, match="zero length"):
        cdpr.distribute_tensions(P, pose, [0.0, 5.0, 0.0], method=method, **kw)


def test_item4_zero_length_cable_in_simulate_is_a_clear_error(P):
    from cdpr.control import FeedbackLinearizationController, LinearTrajectory
    from cdpr.sim import OwnPlant, simulate

    a, b = P.anchors[0], P.attachments[0]
    pose = np.array([a[0] - b[0], a[1] - b[1], 0.0])
    ctrl = FeedbackLinearizationController(P, LinearTrajectory(P.motion, pose, np.zeros(3)), [100.0] * 3, [20.0] * 3,
                                           tension_method="lp")
    with pytest.raises(ValueError, match="zero length"):
        simulate(ctrl, OwnPlant(P), duration=0.01, control_period=1e-3, initial_pose=pose)


def test_item4_qp_on_a_3t_robot_with_infinite_limits():
    S = cdpr.models.load("spatial_point")
    w = np.array([0.0, 0.0, 10.0])
    res = cdpr.distribute_tensions(S, S.home_pose, w, method="qp", tension_max=np.inf)
    assert res.success, res
    assert_honest_success(S, S.home_pose, w, res, tmax=np.full(S.n_cables, np.inf))


# --- item 6: any finite bound -------------------------------------------------------------------------------------

@pytest.mark.parametrize("direct", [True, False])
def test_item6_negative_bound_is_a_request(P, direct):
    pose, w = np.array([0.55, 0.3, 0.0]), np.array([0.0, 5.0, 0.0])
    res = cdpr.distribute_tensions(P, pose, w, method="lbsc", sigma_min=-100.0, direct=direct)
    assert res.success and res.min_eigenvalue >= -100.0 - 1e-6
    lp = cdpr.distribute_tensions(P, pose, w, method="lp")
    if lam_min_of(P, pose, lp.tensions) >= -100.0:  # the bound is inactive: the least-cost tensions
        np.testing.assert_allclose(res.tensions, lp.tensions, atol=1e-9)


def test_item6_negative_bound_in_a_case_file(tmp_path):
    from importlib import resources

    import yaml

    from cdpr.cases import load_case

    text = (resources.files("cdpr.cases") / "disturbance_lbsc.yaml").read_text()
    data = yaml.safe_load(text)
    data["controller"]["tension_options"]["sigma_min"] = -5.0
    data["robot"] = "paper_planar"
    (tmp_path / "neg.yaml").write_text(yaml.safe_dump(data))
    assert load_case(tmp_path / "neg.yaml").tension_options["sigma_min"] == -5.0


# --- the property-based suite -------------------------------------------------------------------------------------

EXAMPLES = int(os.environ.get("CDPR_HYPOTHESIS_EXAMPLES", "40"))
METHODS = ["pinv", "lp", "closed-form", "improved-closed-form", "qp", "lbsc"]


@settings(max_examples=EXAMPLES, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(seed=st.integers(0, 2**31 - 1), motion=st.sampled_from(MOTIONS), extra=st.integers(1, 3),
       method=st.sampled_from(METHODS), wscale=st.sampled_from([0.0, 1.0, 30.0, 1e4]),
       sigma=st.sampled_from([-50.0, 0.0, 10.0, 500.0, 1e5]), direct=st.booleans())
def test_property_success_is_honest(seed, motion, extra, method, wscale, sigma, direct):
    rng = np.random.default_rng(seed)
    robot = random_robot(rng, motion, cdpr.robot.MOTION_PATTERNS[motion].dof + extra)
    pose = random_pose(rng, robot)
    w = rng.normal(size=robot.dof) * wscale
    kw = {"sigma_min": sigma} if method == "lbsc" else {}
    try:
        res = cdpr.distribute_tensions(robot, pose, w, method=method, direct=direct, **kw)
    except ValueError as exc:  # only a clear refusal of the request, never another exception
        assert "zero length" in str(exc)
        return
    assert res.status in set(Status)
    assert res.success == (res.status == Status.OPTIMAL)
    if res.success:
        assert_honest_success(robot, pose, w, res, sigma=kw.get("sigma_min"))
        return
    if res.status == Status.INFEASIBLE and method in ("lp", "qp") or "wrench cannot be produced" in res.message:
        assert not wrench_feasible(robot, pose, w, robot.tension_min, robot.tension_max), res
    if res.tensions is not None and res.status == Status.INFEASIBLE and method != "pinv":
        assert np.all(res.tensions >= robot.tension_min - 1e-9) and np.all(res.tensions <= robot.tension_max + 1e-9)


# --- item 7: batches ------------------------------------------------------------------------------------------

def _batch_case(rng, robot, k):
    X = np.array([random_pose(rng, robot) for _ in range(k)])
    W = rng.normal(size=(k, robot.dof)) * 20.0
    W[::7] *= 1e3  # some out of reach
    return X, W


@pytest.mark.parametrize("motion", MOTIONS)
@pytest.mark.parametrize("method,kw", [("lp", {}), ("lbsc", {"sigma_min": 30.0}), ("closed-form", {}), ("qp", {}),
                                       ("lbsc", {"sigma_min": -5.0})])
def test_item7_batch_equals_pose_by_pose(motion, method, kw):
    rng = np.random.default_rng(70 + MOTIONS.index(motion))
    robot = random_robot(rng, motion, cdpr.robot.MOTION_PATTERNS[motion].dof + 1)
    X, W = _batch_case(rng, robot, 25)
    batch = cdpr.distribute_tensions(robot, X, W, method=method, **kw)
    assert isinstance(batch, cdpr.TensionBatchResult) and len(batch) == 25
    for i in range(25):
        one = cdpr.distribute_tensions(robot, X[i], W[i], method=method, **kw)
        assert batch.status[i] == int(one.status) and batch.success[i] == one.success
        assert batch.messages[i] == one.message
        if one.tensions is None:
            assert np.all(np.isnan(batch.tensions[i]))
        else:
            np.testing.assert_allclose(batch.tensions[i], one.tensions, rtol=1e-9, atol=1e-9)
        if one.success:
            assert_honest_success(robot, X[i], W[i], one, sigma=kw.get("sigma_min"))
    assert batch.count(Status.OPTIMAL) == int(batch.success.sum())


def test_item7_one_wrench_for_all_and_pose_objects(P):
    X = np.array([[0.55, 0.3 + 0.01 * k, 0.0] for k in range(10)])
    w = np.array([0.0, 5.0, 0.0])
    a = cdpr.lbsc(P, X, w, 50.0)
    b = cdpr.lbsc(P, X, np.tile(w, (10, 1)), 50.0)
    np.testing.assert_array_equal(a.tensions, b.tensions)
    assert a.all_success and np.all(a.min_eigenvalue >= 50.0 - 1e-6)
    poses = cdpr.Pose(X[:, :2], np.broadcast_to(np.eye(2), (10, 2, 2)))
    c = cdpr.distribute_tensions(P, poses, w, method="lbsc", sigma_min=50.0)
    np.testing.assert_allclose(c.tensions, a.tensions, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("pose,wrench,kw,match", [
    (np.array([[0.55, 0.3, 0.0], [np.nan, 0.3, 0.0]]), np.zeros(3), {}, "pose 1 of the batch contains NaN"),
    (np.array([[0.55, 0.3, 0.0]] * 2), np.array([[0, 1, 0], [0, np.inf, 0]]), {}, "wrench 1 of the batch"),
    (np.array([[0.55, 0.3, 0.0]] * 2), np.zeros((3, 3)), {}, r"wrench must have shape \(3,\) .* or \(2, 3\)"),
    (np.zeros((2, 2)), np.zeros(3), {}, r"shape \(N, 3\); got \(2, 2\)"),
    (np.array([[0.55, 0.3, 0.0]] * 2), np.zeros(3), {"tracker": cdpr.NullSpaceTracker()}, "tracker follows"),
])
def test_item7_bad_batches_are_named(P, pose, wrench, kw, match):
    with pytest.raises(ValueError, match=match):
        cdpr.distribute_tensions(P, pose, wrench, method="lp", **kw)
