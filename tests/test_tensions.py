"""Tension methods checked against generic solvers (SciPy's linprog, cvxpy + Clarabel)."""

from __future__ import annotations

import dataclasses
import functools

import cvxpy as cp
import numpy as np
import pytest
from scipy.optimize import linprog

import cdpr
from cdpr.tensions import Status
from conftest import random_pose, random_robot

# (motion, cables): planar 4, 5, 6; spatial 7, 8, 10; point masses
LAYOUTS = [("1R2T", 4), ("1R2T", 5), ("1R2T", 6), ("3R3T", 7), ("3R3T", 8), ("3R3T", 10),
           ("2T", 3), ("2T", 4), ("3T", 5), ("3T", 6)]


def make_cases(seed: int, count: int):
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < count:
        motion, n = LAYOUTS[len(cases) % len(LAYOUTS)]
        robot = random_robot(rng, motion, n)
        robot = dataclasses.replace(robot, tension_min=np.full(n, 1.0), tension_max=np.full(n, 300.0),
                                    cable_stiffness=rng.uniform(2000.0, 20000.0, n))  # stiff against tension terms
        x = random_pose(rng, robot)
        if not cdpr.wrench_closure(robot, x).closure:
            continue
        t_true = rng.uniform(5.0, 200.0, n)
        w = robot.structure_matrix(x) @ t_true
        cases.append((robot, x, w))
    return cases


CASES = make_cases(seed=10, count=200)
IDS = [f"{r.motion.name}-{r.n_cables}-{i}" for i, (r, _, _) in enumerate(CASES)]


def check_feasible(robot, x, w, t, rel=1e-9):
    AT = robot.structure_matrix(x)
    assert np.linalg.norm(AT @ t - w) <= rel * max(1.0, np.linalg.norm(w)) + 1e-9
    assert np.all(t >= robot.tension_min - 1e-7) and np.all(t <= robot.tension_max + 1e-7)


@pytest.mark.parametrize("robot,x,w", CASES, ids=IDS)
def test_lp_matches_linprog(robot, x, w):
    res = cdpr.distribute_tensions(robot, x, w, method="lp")
    AT = robot.structure_matrix(x)
    ref = linprog(np.ones(robot.n_cables), A_eq=AT, b_eq=w,
                  bounds=list(zip(robot.tension_min, robot.tension_max)), method="highs")
    assert ref.success and res.success, res.message
    check_feasible(robot, x, w, res.tensions)
    assert res.tensions.sum() == pytest.approx(ref.fun, rel=1e-7)


@pytest.mark.parametrize("robot,x,w", CASES[::4], ids=IDS[::4])
def test_infeasible_wrench_detected_by_both(robot, x, w):
    w_big = w * 1e3
    AT = robot.structure_matrix(x)
    ref = linprog(np.ones(robot.n_cables), A_eq=AT, b_eq=w_big,
                  bounds=list(zip(robot.tension_min, robot.tension_max)), method="highs")
    assert ref.status == 2
    for method in ["lp", "qp", "improved-closed-form"]:
        res = cdpr.distribute_tensions(robot, x, w_big, method=method)
        assert not res.success and res.status == Status.INFEASIBLE, method
        assert "infeasible" in res.message
        assert np.all(res.tensions >= robot.tension_min - 1e-9) and np.all(res.tensions <= robot.tension_max + 1e-9)


def cvx_lbsc(robot, x, w, sigma=None):
    """The reference: cvxpy + Clarabel on the same LMI; sigma None maximises lambda_min."""
    AT = robot.structure_matrix(x)
    N = cdpr.tensions.null_space_basis(AT)
    tp = np.linalg.pinv(AT) @ w
    aff = cdpr.affine_stiffness(robot, x, tp, N)
    a = cp.Variable(N.shape[1])
    S = aff.K0 + sum(a[k] * aff.Kk[k] for k in range(N.shape[1]))
    S = 0.5 * (S + S.T)
    t = tp + N @ a
    cons = [t >= robot.tension_min, t <= robot.tension_max]
    if sigma is None:
        lam = cp.Variable()
        prob = cp.Problem(cp.Maximize(lam), cons + [S - lam * np.eye(robot.dof) >> 0])
    else:
        prob = cp.Problem(cp.Minimize(cp.sum(t)), cons + [S - sigma * np.eye(robot.dof) >> 0])
    prob.solve(solver=cp.CLARABEL)
    return prob.status, prob.value


def lam_min(robot, x, t):
    return float(cdpr.stiffness(robot, x, t).min_eigenvalue)


@functools.lru_cache(maxsize=None)
def lbsc_reference(i: int):
    """(lambda_min at the LP optimum, best lambda_min within the limits) for case i."""
    robot, x, w = CASES[i]
    lp = cdpr.distribute_tensions(robot, x, w, method="lp")
    status, lam_best = cvx_lbsc(robot, x, w)
    assert status in ("optimal", "optimal_inaccurate")
    return lam_min(robot, x, lp.tensions), lam_best, lp.tensions


def active_bound(i: int) -> float | None:
    lam_lp, lam_best, _ = lbsc_reference(i)
    lo = max(lam_lp, 0.0)
    if lam_best - lo > 1e-3 * max(1.0, abs(lam_best)):
        return lo + 0.5 * (lam_best - lo)
    return None


@pytest.mark.parametrize("i", range(len(CASES)), ids=IDS)
def test_lbsc_matches_cvxpy(i):
    robot, x, w = CASES[i]
    lam_lp, lam_best, t_lp = lbsc_reference(i)
    sigma = active_bound(i)
    if sigma is not None:
        res = cdpr.lbsc(robot, x, w, sigma)
        ref_status, ref_cost = cvx_lbsc(robot, x, w, sigma)
        assert ref_status in ("optimal", "optimal_inaccurate") and res.success, res.message
        check_feasible(robot, x, w, res.tensions)
        assert res.tensions.sum() == pytest.approx(ref_cost, rel=1e-6)
        assert res.min_eigenvalue >= sigma - 1e-6 * max(1.0, sigma)
        assert res.min_eigenvalue == pytest.approx(lam_min(robot, x, res.tensions), rel=1e-9, abs=1e-9)
    elif lam_lp > 0:  # an inactive bound returns the LP optimum
        res = cdpr.lbsc(robot, x, w, 0.5 * lam_lp)
        assert res.success
        assert res.tensions.sum() == pytest.approx(t_lp.sum(), rel=1e-7)
    # unreachable bound: failure, and the tensions maximise lambda_min
    bad = cdpr.lbsc(robot, x, w, max(lam_best, 0.0) + 1.0 + 0.1 * abs(lam_best))
    assert not bad.success and bad.status == Status.INFEASIBLE and "unreachable" in bad.message
    check_feasible(robot, x, w, bad.tensions)
    assert bad.min_eigenvalue == pytest.approx(lam_best, rel=1e-6, abs=1e-6 * max(1.0, abs(lam_best)))


def test_most_lbsc_cases_have_an_active_bound():
    active = [i for i in range(len(CASES)) if active_bound(i) is not None]
    assert len(active) >= 0.5 * len(CASES)
    # and both the exact (r = 1) and the conic (r >= 2) paths are exercised
    reds = {CASES[i][0].redundancy for i in active}
    assert 1 in reds and len(reds - {1}) >= 2


@pytest.mark.parametrize("robot,x,w", CASES[::3], ids=IDS[::3])
def test_qp_matches_cvxpy(robot, x, w):
    res = cdpr.distribute_tensions(robot, x, w, method="qp")
    t = cp.Variable(robot.n_cables)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(t)),
                      [robot.structure_matrix(x) @ t == w, t >= robot.tension_min, t <= robot.tension_max])
    prob.solve(solver=cp.CLARABEL)
    assert res.success, res.message
    check_feasible(robot, x, w, res.tensions, rel=1e-8)
    assert res.tensions @ res.tensions == pytest.approx(prob.value, rel=1e-6)


@pytest.mark.parametrize("robot,x,w", CASES[::2], ids=IDS[::2])
def test_closed_forms_meet_wrench_and_limits(robot, x, w):
    for method in ["closed-form", "improved-closed-form"]:
        res = cdpr.distribute_tensions(robot, x, w, method=method)
        if res.success:
            check_feasible(robot, x, w, res.tensions)
        else:
            assert res.status == Status.INFEASIBLE
    cf = cdpr.distribute_tensions(robot, x, w, method="closed-form")
    icf = cdpr.distribute_tensions(robot, x, w, method="improved-closed-form")
    if cf.success:
        assert icf.success and np.allclose(cf.tensions, icf.tensions)


def test_closed_form_is_the_mean_tension_projection(paper_robot):
    x, w = [0.55, 0.6, 0.0], np.array([1.0, -2.0, 0.01])
    res = cdpr.distribute_tensions(paper_robot, x, w, method="closed-form")
    tm = 0.5 * (paper_robot.tension_min + paper_robot.tension_max)
    AT = paper_robot.structure_matrix(x)
    np.testing.assert_allclose(res.tensions, tm + np.linalg.pinv(AT) @ (w - AT @ tm))


@pytest.mark.parametrize("robot,x,w", CASES[::5], ids=IDS[::5])
def test_pinv_is_minimum_norm(robot, x, w):
    res = cdpr.distribute_tensions(robot, x, w, method="pinv")
    np.testing.assert_allclose(res.tensions, np.linalg.pinv(robot.structure_matrix(x)) @ w, atol=1e-9)
    within = np.all(res.tensions >= robot.tension_min - 1e-9) and np.all(res.tensions <= robot.tension_max + 1e-9)
    assert res.success == bool(within)


@pytest.mark.parametrize("robot,x,w", CASES[:30], ids=IDS[:30])
def test_stiffness_equality(robot, x, w):
    lp = cdpr.distribute_tensions(robot, x, w, method="lp")
    Kd = cdpr.stiffness(robot, x, lp.tensions).K  # reachable by construction
    res = cdpr.distribute_tensions(robot, x, w, method="stiffness-equality", desired_stiffness=Kd)
    assert res.success, res.message
    check_feasible(robot, x, w, res.tensions)
    np.testing.assert_allclose(cdpr.stiffness(robot, x, res.tensions).K, Kd, atol=1e-6 * np.abs(Kd).max())
    far = cdpr.distribute_tensions(robot, x, w, method="stiffness-equality",
                                   desired_stiffness=Kd + np.diag(np.arange(1.0, robot.dof + 1) * 1e3))
    assert not far.success and far.status == Status.INFEASIBLE


def test_lp_paper_beta_objective(paper_robot):
    x, w = [0.55, 0.6, 0.0], np.zeros(3)
    base = cdpr.distribute_tensions(paper_robot, x, w, method="lp")
    N = base.null_space
    up = cdpr.distribute_tensions(paper_robot, x, w, method="lp", beta=-np.sign(N.sum(axis=0)))
    assert up.success and up.tensions.max() == pytest.approx(100.0)  # pushed to the upper limit


def test_null_space_tracker_is_continuous_along_trajectory():
    robot = cdpr.models.load("ipanema2")
    tracker = cdpr.NullSpaceTracker()
    prev_raw, prev = None, None
    jumps_raw = 0
    for s in np.linspace(0.0, 1.0, 200):
        x = np.array([1.5 * s - 0.75, 1.0 * np.sin(3 * s), 3.0 + 0.5 * s, 0.2 * s, -0.1 * s, 0.3 * s])
        raw = cdpr.tensions.null_space_basis(robot.structure_matrix(x))
        N = tracker.align(raw)
        assert np.allclose(N.T @ N, np.eye(2), atol=1e-12)
        assert np.allclose(robot.structure_matrix(x) @ N, 0, atol=1e-12)
        if prev is not None:
            assert np.linalg.norm(N - prev) < 0.1
            jumps_raw += np.linalg.norm(raw - prev_raw) > 0.5
        prev, prev_raw = N, raw
    # the paper's concern is real: the raw SVD basis does jump along this path
    assert jumps_raw > 0
    r1 = cdpr.models.load("paper_planar")
    t1 = cdpr.NullSpaceTracker()
    res = [cdpr.distribute_tensions(r1, [0.55, 0.5 + 0.01 * k, 0.0], np.zeros(3), tracker=t1) for k in range(30)]
    for a, b in zip(res[:-1], res[1:]):
        assert float(a.null_space[:, 0] @ b.null_space[:, 0]) > 0.99


def test_singular_pose_is_a_reported_failure():
    robot = cdpr.CableRobot(name="line", motion="2T", anchors=[[0, 0], [1, 0], [2, 0]],
                            attachments=np.zeros((3, 2)), cable_stiffness=100.0, tension_min=0.0,
                            tension_max=10.0, mass=1.0, inertia=np.zeros((0, 0)), center_of_mass=[0, 0],
                            gravity=[0, 0])
    for method in cdpr.METHODS:
        kw = {"lbsc": {"sigma_min": 1.0}, "stiffness-equality": {"desired_stiffness": np.eye(2)}}.get(method, {})
        res = cdpr.distribute_tensions(robot, [0.5, 0.0], [1.0, 0.0], method=method, **kw)
        assert res.status == Status.SINGULAR and not res.success and "singular" in res.message


@pytest.mark.parametrize("kwargs,match", [
    ({"method": "magic"}, "unknown tension method 'magic'"),
    ({"method": "lp", "speed": 3}, "unknown option 'speed' for method 'lp'"),
    ({"method": "lbsc"}, "needs sigma_min"),
    ({"method": "lbsc", "sigma_min": np.nan}, "sigma_min must be a finite number"),
    ({"method": "lbsc", "sigma_min": "stiff"}, "sigma_min must be a finite number"),
    ({"method": "lbsc", "sigma_min": 1.0, "weights": [1, 1]}, "weights must be 3 positive"),
    ({"method": "lp", "tension_min": 5.0, "tension_max": 1.0}, "min 5.0 > max 1.0"),
    ({"method": "lp", "tension_min": -1.0}, "must be >= 0"),
    ({"method": "lp", "cost": [1, 2]}, r"cost must have shape \(4,\)"),
    ({"method": "stiffness-equality"}, "needs desired_stiffness"),
])
def test_bad_options(paper_robot, kwargs, match):
    with pytest.raises(ValueError, match=match):
        cdpr.distribute_tensions(paper_robot, [0.55, 0.6, 0.0], np.zeros(3), **kwargs)


@pytest.mark.parametrize("pose,wrench,match", [
    ([0.55, 0.6, 0.0], [0.0, np.nan, 0.0], "NaN"),
    ([0.55, 0.6, 0.0], [0.0, 0.0], r"wrench must have shape \(3,\)"),
    ([0.55, np.inf, 0.0], [0.0, 0.0, 0.0], "NaN or infinite"),
    ([0.55, 0.6], [0.0, 0.0, 0.0], "shape"),
])
def test_bad_pose_or_wrench(paper_robot, pose, wrench, match):
    with pytest.raises(ValueError, match=match):
        cdpr.lbsc(paper_robot, pose, wrench, 1.0)


def test_lbsc_weights_for_mixed_units(paper_robot):
    x, w = [0.55, 0.6, 0.0], np.zeros(3)
    wts = cdpr.rotation_weights(paper_robot, 0.05)
    res = cdpr.lbsc(paper_robot, x, w, 30.0, weights=wts)
    assert res.success
    K = cdpr.stiffness(paper_robot, x, res.tensions).K
    assert cdpr.symmetric_eigenvalues(K, wts)[0] >= 30.0 - 1e-6


@pytest.mark.parametrize("m", [2, 3, 4, 6])
def test_psd_interval_against_its_definition(m):
    """The interval's ends make lambda_min vanish; inside it is >= 0, just outside < 0."""
    from scipy.linalg import eigvalsh

    rng = np.random.default_rng(m)
    checked = 0
    for k in range(300):
        A = rng.normal(size=(m, m))
        A = A + A.T + rng.uniform(0, 2 * m) * np.eye(m)
        B = rng.normal(size=(m, m))
        B = B + B.T
        if k % 5 == 0:
            v = rng.normal(size=m)
            B = np.outer(v, v) * rng.choice([-1, 1])  # rank one, one-sided
        lo, hi = cdpr.tensions.psd_interval(A, B)
        lam = lambda a: eigvalsh(A + a * B)[0]  # noqa: E731
        if lo > hi:
            assert all(lam(a) < 1e-9 for a in np.linspace(-100, 100, 401))
            continue
        checked += 1
        if np.isfinite(lo) and np.isfinite(hi):
            mid = 0.5 * (lo + hi)
        else:
            mid = lo + 1 if np.isfinite(lo) else hi - 1 if np.isfinite(hi) else 0.0
        assert lam(mid) >= -1e-9
        for end, out in ((lo, -1), (hi, 1)):
            if np.isfinite(end):
                assert abs(lam(end)) <= 1e-7 * (1 + abs(end)) * max(1, np.abs(B).max())
                step = 1e-4 * (1 + abs(end))
                assert lam(end + out * step) < 0
    assert checked > 100


@pytest.mark.parametrize("m", [2, 3, 4, 6])
def test_psd_interval_of_a_singular_pencil(m):
    """A and B with a common null vector: det(A + alpha B) = 0 for every alpha, so the ends
    are no eigenvalues of the pencil; they are found by bisection (lambda_min concave)."""
    rng = np.random.default_rng(70 + m)
    Q = np.linalg.qr(rng.normal(size=(m, m)))[0]
    for k in range(6):
        a = rng.uniform(0.5, 3.0, size=m - 1)
        b = rng.uniform(-2.0, 2.0, size=m - 1)
        b[0] = [1.0, -1.0, 0.5, -0.5, 2.0, -2.0][k]
        A = Q @ np.diag(np.r_[a, 0.0]) @ Q.T  # the last column of Q: null for both
        B = Q @ np.diag(np.r_[b, 0.0]) @ Q.T
        lo, hi = cdpr.tensions.psd_interval(A, B)
        # the exact interval: a_i + alpha b_i >= 0 for every i
        lo_ref = max([-a[i] / b[i] for i in range(m - 1) if b[i] > 0], default=-np.inf)
        hi_ref = min([-a[i] / b[i] for i in range(m - 1) if b[i] < 0], default=np.inf)
        assert lo == pytest.approx(lo_ref, rel=1e-7, abs=1e-7)
        assert hi == pytest.approx(hi_ref, rel=1e-7, abs=1e-7)
    empty_A = Q @ np.diag(np.r_[-np.ones(m - 1), 0.0]) @ Q.T  # negative whatever alpha
    lo, hi = cdpr.tensions.psd_interval(empty_A, np.zeros((m, m)))
    assert lo > hi


@pytest.mark.parametrize("method", ["lbsc", "closed-form", "lp"])
def test_bad_arrays_refused_on_the_compiled_routes_too(paper_robot, method):
    kw = {"sigma_min": 1.0} if method == "lbsc" else {}
    with pytest.raises(ValueError, match="pose contains NaN"):
        cdpr.distribute_tensions(paper_robot, np.array([0.55, np.nan, 0.0]), np.zeros(3), method=method, **kw)
    with pytest.raises(ValueError, match="wrench contains NaN"):
        cdpr.distribute_tensions(paper_robot, np.array([0.55, 0.6, 0.0]), np.array([0.0, np.inf, 0.0]),
                                 method=method, **kw)


def test_compiled_routes_agree_with_the_general_path(paper_robot):
    """The one-call routes (array input) and the general path (list input) give one answer."""
    rng = np.random.default_rng(4)
    for _ in range(50):
        x = np.array([rng.uniform(0.4, 0.6), rng.uniform(0.4, 0.7), rng.uniform(-0.1, 0.1)])
        w = rng.normal(size=3) * [2.0, 2.0, 0.05]
        for method, kw in [("lbsc", {"sigma_min": 40.0}), ("closed-form", {})]:
            a = cdpr.distribute_tensions(paper_robot, x, w, method=method, **kw)
            b = cdpr.distribute_tensions(paper_robot, list(x), list(w), method=method, **kw)
            assert a.success == b.success and a.status == b.status
            np.testing.assert_allclose(a.tensions, b.tensions, rtol=1e-10, atol=1e-9)


def _no_redundancy_cases(seed: int, count: int):
    """Seeded robots with n = m cables (degree of redundancy 0) of every motion pattern, a
    well-conditioned pose, and a wrench made by tensions within the limits."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        motion = ["2T", "1R2T", "3T", "3R3T"][len(out) % 4]
        robot = random_robot(rng, motion, cdpr.robot.MOTION_PATTERNS[motion].dof)
        x = random_pose(rng, robot)
        if np.linalg.cond(robot.structure_matrix(x)) > 1e4:
            continue
        w = robot.structure_matrix(x) @ rng.uniform(5.0, 500.0, robot.n_cables)
        out.append((robot, x, w))
    return out


@pytest.mark.parametrize("k,case", list(enumerate(_no_redundancy_cases(seed=19, count=12))))
def test_stiffness_equality_without_redundancy(k, case):
    """Issue 19 item 9: at r = 0 the unique tensions decide, as for the other methods (it
    raised "cannot reshape array of size 0")."""
    robot, x, w = case
    assert robot.redundancy == 0
    lp = cdpr.distribute_tensions(robot, x, w, method="lp")
    assert lp.success, lp.message
    Kd = cdpr.stiffness(robot, x, lp.tensions).K  # the stiffness at the unique tensions
    res = cdpr.distribute_tensions(robot, x, w, method="stiffness-equality", desired_stiffness=Kd)
    assert res.success and res.status == Status.OPTIMAL, res.message
    np.testing.assert_allclose(res.tensions, lp.tensions, rtol=1e-12, atol=1e-9)
    check_feasible(robot, x, w, res.tensions)
    for other in ["pinv", "qp"]:
        np.testing.assert_allclose(cdpr.distribute_tensions(robot, x, w, method=other).tensions, res.tensions,
                                   rtol=1e-9, atol=1e-9)
    # another stiffness cannot be had: INFEASIBLE, with the unique tensions (they still hold the wrench)
    far = cdpr.distribute_tensions(robot, x, w, method="stiffness-equality",
                                   desired_stiffness=Kd + np.eye(robot.dof) * 1e3)
    assert not far.success and far.status == Status.INFEASIBLE and "no redundancy" in far.message
    np.testing.assert_allclose(far.tensions, lp.tensions, rtol=1e-12, atol=1e-9)
    # a wrench the unique tensions cannot hold within the limits: INFEASIBLE as lp says
    big = w * 1e3
    lp_big = cdpr.distribute_tensions(robot, x, big, method="lp")
    se_big = cdpr.distribute_tensions(robot, x, big, method="stiffness-equality", desired_stiffness=Kd)
    assert lp_big.status == se_big.status == Status.INFEASIBLE
    np.testing.assert_allclose(se_big.tensions, lp_big.tensions, rtol=1e-9, atol=1e-9)


def test_lbsc_one_call_route_gives_the_general_paths_whole_result(paper_robot):
    """The r = 1 LBSC route packs the problem's arrays into one from the kernel (issue 18 item
    21): every field of its result, on every outcome (met, bound unreachable, wrench out of
    reach) and with a tracker, is the general path's."""
    rng = np.random.default_rng(21)
    fields = ["tensions", "alpha", "null_space", "particular", "min_eigenvalue", "wrench_residual"]
    seen = set()
    for k in range(30):
        x = np.array([rng.uniform(0.4, 0.6), rng.uniform(0.4, 0.7), rng.uniform(-0.1, 0.1)])
        w = rng.normal(size=3) * [2.0, 2.0, 0.05] * (1e3 if k % 5 == 4 else 1.0)
        sigma = [40.0, 1e6, -50.0][k % 3]
        ta, tb = cdpr.NullSpaceTracker(), cdpr.NullSpaceTracker()
        for tracker_a, tracker_b in [(None, None), (ta, tb), (ta, tb)]:
            kw_a = {} if tracker_a is None else {"tracker": tracker_a}
            kw_b = {} if tracker_b is None else {"tracker": tracker_b}
            a = cdpr.lbsc(paper_robot, x, w, sigma, **kw_a)
            b = cdpr.lbsc(paper_robot, list(x), list(w), sigma, **kw_b)
            seen.add(a.status)
            assert (a.success, a.status, a.message) == (b.success, b.status, b.message)
            for f in fields:
                va, vb = getattr(a, f), getattr(b, f)
                assert (va is None) == (vb is None), f
                if va is not None:
                    np.testing.assert_allclose(va, vb, rtol=1e-9, atol=1e-9, err_msg=f)
            np.testing.assert_allclose(ta.last(a.null_space), tb.last(b.null_space), atol=1e-12)
    assert seen == {Status.OPTIMAL, Status.INFEASIBLE}
