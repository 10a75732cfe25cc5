"""Tension distribution and LBSC with sagging cables (docs/sag.md, "Tension distribution with
sag", "LBSC with sag"): the exact sag wrench met (cdpr.statics), lp and qp against SciPy's
SLSQP on the exact equations from several starts, LBSC against a brute-force scan of the
solution curve at redundancy 1 and its bound in statics.stiffness, the massless limit, honest
statuses for requests a cable's weight puts out of reach."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.optimize import minimize

from cdpr import catenary, statics
from cdpr.dynamics import gravity_term
from cdpr.kinematics import cable_vectors
from cdpr.tensions import Status, distribute_tensions
from conftest import random_pose, random_robot


def sag_case(seed: int, motion: str, n: int, frac: float = 0.1, ea: float = 5e4):
    """(sagging robot, pose, wrench, straight robot): a conftest random robot with gravity
    9.81 m/s^2 down the last axis (so that the platform hangs), minimum tensions 5 N, a pose
    near the origin where the straight lp holds the platform's weight with tensions below
    300 N, and cables weighing ``frac`` times the straight answer's median tension per mean
    cable length (each cable's weight about 5-20 % of its tension), EA ``ea`` N."""
    rng = np.random.default_rng(seed)
    r = random_robot(rng, motion, n)
    g = np.zeros(r.motion.dim)
    g[-1] = -9.81
    r = dataclasses.replace(r, gravity=g, tension_min=np.full(n, 5.0))
    for _ in range(400):
        x = random_pose(rng, r)
        w = gravity_term(r, x)
        res = distribute_tensions(r, x, w, "lp")
        if res.success and res.tensions.max() < 300.0:
            break
    else:
        raise AssertionError("no pose found")
    L = r.cable_lengths(x)
    mu = frac * float(np.median(res.tensions)) / float(L.mean()) / 9.81
    rs = dataclasses.replace(r, name=r.name + "-sag", cable_mass_per_length=np.full(n, mu), cable_ea=np.full(n, ea))
    return rs, x, w, r


def exact_wrench(robot, x, t):
    """The wrench of tensions t by cdpr.statics alone (its unstrained lengths, its forces)."""
    return statics.wrench(robot, x, statics.unstrained_lengths(robot, x, t))


def wrench_tol(w, forces, t):
    U = np.abs(forces).sum() / max(float(np.min(t)), 1e-9)
    return 1e-8 * max(1.0, float(np.linalg.norm(w))) * max(1.0, U)


# seeds whose pose the sequential linearisation settles at (found by scanning seeds 0-11;
# the others are the cases the SLSQP fallback and the honest statuses cover)
CASES = [(0, "3R3T", 8), (6, "3R3T", 8), (2, "3R3T", 7), (0, "1R2T", 4), (2, "1R2T", 4), (0, "3T", 5),
         (0, "2T", 3), (3, "2T", 3), (5, "3T", 5)]


@pytest.mark.parametrize("seed,motion,n", CASES, ids=[f"{m}-{n}-{s}" for s, m, n in CASES])
@pytest.mark.parametrize("method", ["lp", "qp"])
def test_the_exact_sag_wrench_is_met(seed, motion, n, method):
    robot, x, w, straight = sag_case(seed, motion, n)
    res = distribute_tensions(robot, x, w, method)
    assert res.success, res.message
    t = res.tensions
    # the weight of each cable is 3-30 % of its tension: sag matters
    weight = robot.cable_weights * res.unstrained_lengths
    assert 0.02 < float(np.median(weight / t)) < 0.3
    # statics at the result's own unstrained lengths gives the request
    st = statics.cable_statics(robot, x, res.unstrained_lengths)
    assert np.linalg.norm(st.wrench - w) <= wrench_tol(w, st.forces, t)
    np.testing.assert_allclose(st.tensions, t, rtol=1e-9)
    np.testing.assert_allclose(res.forces, st.forces, rtol=1e-12, atol=1e-12)
    assert np.all(t >= robot.tension_min - 1e-9) and np.all(t <= robot.tension_max + 1e-9)
    # and the forces are off the chords (the straight answer would not do)
    u = cable_vectors(robot, x)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    cosines = np.sum(res.forces * u, axis=1) / t
    assert np.max(np.arccos(np.clip(cosines, -1, 1))) > 1e-3
    t_straight = distribute_tensions(straight, x, w, method).tensions
    assert np.linalg.norm(exact_wrench(robot, x, np.maximum(t_straight, res.extra["tension_min"])) - w) > 1e-3


def _slsqp_best(robot, x, w, lo, hi, objective, starts):
    """The least objective SLSQP reaches on the exact sag wrench equation (statics alone,
    finite-difference Jacobian) within [lo, hi] from each start; inf if none meets it."""
    best = np.inf
    for t0 in starts:
        out = minimize(objective, t0, method="SLSQP", bounds=list(zip(lo, hi)),
                       constraints=[{"type": "eq", "fun": lambda t: exact_wrench(robot, x, np.clip(t, lo, hi)) - w}],
                       options={"ftol": 1e-12, "maxiter": 300})
        t = np.clip(out.x, lo, hi)
        if np.linalg.norm(exact_wrench(robot, x, t) - w) < 1e-6 * max(1.0, float(np.linalg.norm(w))):
            best = min(best, float(objective(t)))
    return best


@pytest.mark.parametrize("seed,motion,n", CASES[:6], ids=[f"{m}-{n}-{s}" for s, m, n in CASES[:6]])
def test_lp_and_qp_costs_against_slsqp_on_the_exact_equations(seed, motion, n):
    robot, x, w, _ = sag_case(seed, motion, n)
    rng = np.random.default_rng(seed + 100)
    for method, objective in (("lp", lambda t: float(np.sum(t))), ("qp", lambda t: float(t @ t))):
        res = distribute_tensions(robot, x, w, method)
        assert res.success, res.message
        lo = res.extra["tension_min"]
        hi = np.minimum(robot.tension_max, 3.0 * res.tensions.max() + 50.0)
        starts = [res.tensions * (1 + 0.2 * rng.uniform(-1, 1, n)) for _ in range(3)] + \
            [rng.uniform(lo, np.minimum(hi, 2 * res.tensions.max())) for _ in range(2)]
        best = _slsqp_best(robot, x, w, lo, hi, objective, [np.clip(s, lo, hi) for s in starts])
        mine = objective(res.tensions)
        assert np.isfinite(best)
        # no start finds a lower cost; the answer is SLSQP's optimum to 1e-6 relative
        assert mine <= best * (1 + 1e-6) + 1e-9, (method, mine, best)


def _curve(robot, x, w, j, tj, t_init, lo, hi):
    """The point of the exact sag solution curve (redundancy 1) with tension j fixed at tj:
    Newton on the other tensions with a finite-difference Jacobian of statics' wrench; None
    where it does not converge within the catenary's reach."""
    t = t_init.copy()
    t[j] = tj
    others = np.flatnonzero(np.arange(t.size) != j)
    for _ in range(30):
        try:
            r = exact_wrench(robot, x, t) - w
        except ValueError:
            return None
        if np.linalg.norm(r) < 1e-9 * max(1.0, float(np.linalg.norm(w))):
            return t
        J = np.empty((w.size, others.size))
        for k, i in enumerate(others):
            h = 1e-6 * max(1.0, t[i])
            e = np.zeros(t.size)
            e[i] = h
            try:
                J[:, k] = (exact_wrench(robot, x, t + e) - exact_wrench(robot, x, t - e)) / (2 * h)
            except ValueError:
                return None
        t[others] -= np.linalg.solve(J, r)
        if np.any(t[others] <= 0.0):
            return None
    return None


def _lam(robot, x, t):
    K = statics.stiffness(robot, x, statics.unstrained_lengths(robot, x, t))
    return float(np.linalg.eigvalsh(0.5 * (K + K.T))[0])


R1 = [(0, "1R2T", 4), (2, "1R2T", 4), (0, "2T", 3), (2, "2T", 3)]


def _scan_curve(robot, x, w, lp, lo, hi, j):
    """The exact sag solution curve (redundancy 1) scanned by tension j (241 points between its
    limits), the others by Newton: [(t, cost, lambda_min)] of the points within the limits."""
    pts = []
    prev = lp.tensions.copy()
    for tj in np.linspace(lo[j], hi[j], 241):
        t = _curve(robot, x, w, j, tj, prev, lo, hi)
        if t is None:
            continue
        prev = t
        if np.all(t >= lo - 1e-9) and np.all(t <= hi + 1e-9):
            pts.append((t, float(t.sum()), _lam(robot, x, t)))
    return pts


def _brute_force_best(robot, x, w, pts, sigma, j, lo, hi):
    """The least cost meeting the bound on the scanned curve, refined by bisection on the
    bound between the grid points where it changes."""
    ok = [p for p in pts if p[2] >= sigma]
    assert ok
    best = min(p[1] for p in ok)
    k = int(np.argmin([p[1] if p[2] >= sigma else np.inf for p in pts]))
    for a, b in ((k - 1, k), (k, k + 1)):
        if 0 <= a and b < len(pts) and (pts[a][2] >= sigma) != (pts[b][2] >= sigma):
            ta, tb = pts[a][0][j], pts[b][0][j]
            for _ in range(40):  # bisection on the bound along the curve
                tm = 0.5 * (ta + tb)
                t = _curve(robot, x, w, j, tm, pts[a][0], lo, hi)
                if t is None:
                    break
                if (_lam(robot, x, t) >= sigma) == (pts[a][2] >= sigma):
                    ta = tm
                else:
                    tb = tm
            t = _curve(robot, x, w, j, tb if pts[a][2] < sigma else ta, pts[a][0], lo, hi)
            if t is not None and _lam(robot, x, t) >= sigma - 1e-9 and np.all(t >= lo - 1e-9):
                best = min(best, float(t.sum()))
    return best


def _assert_lbsc_certified(robot, x, w, res, sigma):
    """The bound in statics.stiffness and the wrench in statics.wrench at the result's lengths."""
    K = statics.stiffness(robot, x, res.unstrained_lengths)
    assert np.linalg.eigvalsh(0.5 * (K + K.T))[0] >= sigma - 1e-6 * max(1.0, abs(sigma))
    assert np.linalg.norm(statics.wrench(robot, x, res.unstrained_lengths) - w) < 1e-7 * max(1.0, np.linalg.norm(w))


@pytest.mark.parametrize("seed,motion,n", R1, ids=[f"{m}-{n}-{s}" for s, m, n in R1])
def test_lbsc_against_a_brute_force_scan_of_the_solution_curve(seed, motion, n, monkeypatch):
    import cdpr.tensions._sag as sag

    robot, x, w, _ = sag_case(seed, motion, n)
    lp = distribute_tensions(robot, x, w, "lp")
    assert lp.success
    lo = lp.extra["tension_min"]
    hi = np.minimum(robot.tension_max, 400.0)
    j = int(np.argmax(np.abs(lp.null_space[:, 0])))
    # the curve by one tension, the others by Newton: (t, cost, lambda_min) along it
    pts = _scan_curve(robot, x, w, lp, lo, hi, j)
    assert len(pts) > 20
    lams = np.array([p[2] for p in pts])
    lam_lp = _lam(robot, x, lp.tensions)
    sigma = lam_lp + 0.5 * (lams.max() - lam_lp)  # active at the optimum, reachable
    best = _brute_force_best(robot, x, w, pts, sigma, j, lo, hi)
    res = distribute_tensions(robot, x, w, "lbsc", sigma_min=sigma, tension_max=hi)
    assert res.success, res.message
    _assert_lbsc_certified(robot, x, w, res, sigma)
    cost = float(res.tensions.sum())
    # equal to 1e-8 (measured: 1e-10 or better): no lower point on the curve was missed
    assert abs(cost / best - 1.0) <= 1e-8, (cost, best)
    # the nonlinear fallback (SciPy SLSQP on the exact equations and bound) from the first
    # linearisation's iterate: the same optimum, to 1e-7 (measured: 1e-9 or better)
    monkeypatch.setattr(sag, "FALLBACK_AFTER", 1)
    forced = distribute_tensions(robot, x, w, "lbsc", sigma_min=sigma, tension_max=hi)
    assert forced.success, forced.message
    assert "SLSQP" in forced.message
    _assert_lbsc_certified(robot, x, w, forced, sigma)
    assert abs(float(forced.tensions.sum()) / best - 1.0) <= 1e-7, (forced.tensions.sum(), best)
    monkeypatch.undo()
    # a bound above the curve's largest lambda_min: INFEASIBLE, with the tensions of largest
    # lambda_min (certified, and the scan's largest to 1e-6: no higher point was missed)
    above = lams.max() + 0.05 * (lams.max() - lam_lp)
    out = distribute_tensions(robot, x, w, "lbsc", sigma_min=above, tension_max=hi)
    assert out.status == Status.INFEASIBLE and not out.success, out.message
    lam_out = _lam(robot, x, out.tensions)
    assert out.min_eigenvalue == pytest.approx(lam_out, rel=1e-9, abs=1e-9)
    assert np.linalg.norm(statics.wrench(robot, x, out.unstrained_lengths) - w) < 1e-7 * max(1.0, np.linalg.norm(w))
    assert np.all(out.tensions >= lo - 1e-9) and np.all(out.tensions <= hi + 1e-9)
    assert lams.max() * (1 - 1e-6) <= lam_out < above, (lam_out, lams.max())


@pytest.mark.parametrize("seed,motion,n", [(0, "3R3T", 8), (6, "3R3T", 8), (0, "3T", 5)])
def test_lbsc_bound_met_in_the_sag_stiffness(seed, motion, n):
    robot, x, w, straight = sag_case(seed, motion, n)
    lp = distribute_tensions(robot, x, w, "lp")
    lam_lp = _lam(robot, x, lp.tensions)
    for sigma in (lam_lp - 1.0, lam_lp + 20.0):
        res = distribute_tensions(robot, x, w, "lbsc", sigma_min=sigma)
        if not res.success:
            assert res.status in (Status.INFEASIBLE, Status.SOLVER_ERROR) and res.message
            continue
        K = statics.stiffness(robot, x, res.unstrained_lengths)
        lam = float(np.linalg.eigvalsh(0.5 * (K + K.T))[0])
        assert lam >= sigma - 1e-6 * max(1.0, abs(sigma))
        assert res.min_eigenvalue == pytest.approx(lam, rel=1e-9, abs=1e-9)
        assert res.tensions.sum() >= lp.tensions.sum() * (1 - 1e-9)
    # the straight LBSC's belief: its tensions on the sagging robot miss the wrench
    ts = distribute_tensions(straight, x, w, "lbsc", sigma_min=lam_lp).tensions
    assert np.linalg.norm(exact_wrench(robot, x, np.maximum(ts, lp.extra["tension_min"])) - w) > 1e-3


def test_lbsc_resolves_every_pose_near_the_fibre_robots_home():
    """cogiro_sag (3R3T, 8 cables, r = 2), 100 seeded poses near home (position +-0.3 m,
    rotations +-0.1 rad), the gravity load, a bound near the edge of reach (30 kN/m: about a
    quarter of the poses cannot meet it): every pose a certified success or a certified
    INFEASIBLE (before the nonlinear fallback: 2 of 30 such poses were SOLVER_ERROR)."""
    import cdpr

    robot = cdpr.models.load("cogiro_sag")
    sigma = 3.0e4
    rng = np.random.default_rng(1)
    counts = {Status.OPTIMAL: 0, Status.INFEASIBLE: 0}
    for _ in range(100):
        x = robot.home()
        x[:3] += rng.uniform(-0.3, 0.3, 3)
        x[3:] += rng.uniform(-0.1, 0.1, 3)
        w = gravity_term(robot, x)
        res = distribute_tensions(robot, x, w, "lbsc", sigma_min=sigma)
        assert res.status in counts, res.message
        counts[res.status] += 1
        # either way: tensions within the limits used whose exact sag wrench is the request, and
        # min_eigenvalue the exact stiffness' at their lengths
        lo = res.extra["tension_min"]
        assert np.all(res.tensions >= lo - 1e-9) and np.all(res.tensions <= robot.tension_max + 1e-9)
        st = statics.cable_statics(robot, x, res.unstrained_lengths, with_stiffness=True)
        assert np.linalg.norm(st.wrench - w) <= wrench_tol(w, st.forces, res.tensions)
        lam = float(np.linalg.eigvalsh(0.5 * (st.K + st.K.T))[0])
        assert res.min_eigenvalue == pytest.approx(lam, rel=1e-9)
        if res.success:
            assert lam >= sigma * (1 - 1e-6)
        else:  # the largest lambda_min found is below the bound, and above the lp tensions'
            assert lam < sigma and "unreachable" in res.message
            lp = distribute_tensions(robot, x, w, "lp")
            assert lam >= _lam(robot, x, lp.tensions)
    assert counts[Status.OPTIMAL] > 50 and counts[Status.INFEASIBLE] > 10, counts


@pytest.mark.parametrize("method", ["lp", "qp", "lbsc", "closed-form", "improved-closed-form"])
def test_the_massless_limit_is_todays_answer(method):
    robot, x, w, straight = sag_case(0, "3T", 5) if method == "closed-form" else sag_case(0, "3R3T", 8)
    opts = {"sigma_min": 10.0} if method == "lbsc" else {}
    ref = distribute_tensions(straight, x, w, method, **opts)
    assert ref.success
    errors = []
    for scale in (1e-2, 1e-4, 1e-6):
        light = dataclasses.replace(robot, cable_mass_per_length=robot.cable_mass_per_length * scale)
        res = distribute_tensions(light, x, w, method, **opts)
        assert res.success, res.message
        errors.append(float(np.max(np.abs(res.tensions - ref.tensions))))
    assert errors[2] < 1e-4 * ref.tensions.max()
    assert errors[2] < errors[1] < errors[0]
    # mass exactly zero: today's robot, today's path (no sag fields)
    zero = dataclasses.replace(robot, cable_mass_per_length=np.zeros(robot.n_cables))
    same = distribute_tensions(zero, x, w, method, **opts)
    np.testing.assert_array_equal(same.tensions, ref.tensions)
    assert same.unstrained_lengths is None and same.forces is None


def _sag_of(robot, x, L0, i):
    """Cable i's largest distance from its chord, from 4001 points of catenary.shape."""
    v = cable_vectors(robot, x)[i]
    up = -robot.gravity / np.linalg.norm(robot.gravity)
    h = float(v @ up)
    lh = float(np.linalg.norm(v - h * up))
    wgt = float(robot.cable_weights[i])
    sol = catenary.solve(lh, h, L0, wgt, float(robot.axial_rigidity[i]))
    P = catenary.shape(sol.H, sol.V, L0, wgt, float(robot.axial_rigidity[i]), points=4001)
    c = np.hypot(lh, h)
    return float(np.max((h * P[:, 1] - lh * P[:, 2]) / c)), c


def test_sag_ratio_raises_the_minimum_tensions():
    robot, x, w, _ = sag_case(0, "3T", 5, frac=0.2)
    plain = distribute_tensions(robot, x, w, "lp")
    ratio = 0.01
    sags = [_sag_of(robot, x, plain.unstrained_lengths[i], i) for i in range(robot.n_cables)]
    assert max(s / c for s, c in sags) > ratio  # some cable sags more than 1 % of its chord without the option
    res = distribute_tensions(robot, x, w, "lp", sag_ratio=ratio)
    assert res.success, res.message
    assert "sag ratio" in res.message
    for i in range(robot.n_cables):
        s, c = _sag_of(robot, x, res.unstrained_lengths[i], i)
        assert s <= ratio * c * (1 + 1e-6)
        if res.tensions[i] <= res.extra["tension_min"][i] * (1 + 1e-9):  # held at its sag minimum: sags just that
            assert s == pytest.approx(ratio * c, rel=1e-6)
    assert res.tensions.sum() > plain.tensions.sum()
    for bad in (0.0, -0.1, np.nan, "0.1", True):
        with pytest.raises(ValueError, match="sag_ratio"):
            distribute_tensions(robot, x, w, "lp", sag_ratio=bad)


def test_a_limit_below_what_the_weight_allows_is_honest():
    robot, x, w, _ = sag_case(0, "1R2T", 4, frac=0.2)
    # the least tension each cable's weight allows here (a scan over unstrained lengths)
    least = []
    for i in range(robot.n_cables):
        v = cable_vectors(robot, x)[i]
        up = -robot.gravity / np.linalg.norm(robot.gravity)
        h = float(v @ up)
        lh = float(np.linalg.norm(v - h * up))
        c = np.hypot(lh, h)
        T = [catenary.solve(lh, h, L, float(robot.cable_weights[i]), float(robot.axial_rigidity[i])).tension
             for L in np.linspace(0.99 * c, 4 * c, 4000)]
        least.append(min(T))
    least = np.array(least)
    assert np.all(least > 0.5)
    # a minimum below it: the answer keeps every cable above it, and says it raised the minimum
    res = distribute_tensions(robot, x, w, "lp", tension_min=0.1)
    assert res.success, res.message
    assert "own weight" in res.message
    assert np.all(res.tensions >= least * (1 - 1e-6))
    np.testing.assert_allclose(res.extra["tension_min"], least * (1 + 1e-3), rtol=1e-5)
    # a maximum below it: out of reach, with the cable and its least tension named
    tmax = np.full(robot.n_cables, 1000.0)
    k = int(np.argmax(least))
    tmax[k] = 0.5 * least[k]
    for method in ("lp", "qp", "lbsc"):
        opts = {"sigma_min": 1.0} if method == "lbsc" else {}
        bad = distribute_tensions(robot, x, w, method, tension_min=0.1, tension_max=tmax, **opts)
        assert bad.status == Status.INFEASIBLE and not bad.success
        assert f"cable {k}" in bad.message and "own weight" in bad.message
    # methods and options that have no meaning with sag are refused, saying why
    with pytest.raises(ValueError, match="not affine"):
        distribute_tensions(robot, x, w, "stiffness-equality", desired_stiffness=np.eye(3))
    with pytest.raises(ValueError, match="beta"):
        distribute_tensions(robot, x, w, "lp", beta=np.ones(1))


def test_not_converged_is_a_status(monkeypatch):
    import cdpr.tensions._sag as sag

    robot, x, w, _ = sag_case(0, "3R3T", 8)
    monkeypatch.setattr(sag, "MAX_ITERATIONS", 1)
    monkeypatch.setattr(sag, "FALLBACK_AFTER", 99)
    res = distribute_tensions(robot, x, w, "lp")
    assert res.status == Status.SOLVER_ERROR and not res.success
    assert "not converged" in res.message


def test_a_batch_is_each_pose_alone():
    robot, x, w, straight = sag_case(0, "1R2T", 4)
    X = np.array([x, x + 0.01, x - 0.01, x + np.array([0.25, -0.25, 0.0])])
    W = np.array([gravity_term(robot, xi) for xi in X])
    weak = dataclasses.replace(robot, tension_max=np.full(4, 80.0))  # some poses out of reach
    for rob, method, opts in ((robot, "lp", {}), (weak, "lp", {}), (robot, "lbsc", {"sigma_min": 1.0})):
        batch = distribute_tensions(rob, X, W, method, **opts)
        assert batch.unstrained_lengths.shape == (4, 4) and batch.forces.shape == (4, 4, 2)
        for k in range(4):
            one = distribute_tensions(rob, X[k], W[k], method, **opts)
            assert batch.status[k] == int(one.status)
            if one.tensions is None:
                assert np.all(np.isnan(batch.tensions[k]))
                assert np.all(np.isnan(batch.unstrained_lengths[k])) and np.all(np.isnan(batch.forces[k]))
                continue
            np.testing.assert_allclose(batch.tensions[k], one.tensions, rtol=1e-12)
            np.testing.assert_allclose(batch.unstrained_lengths[k], one.unstrained_lengths, rtol=1e-12)
            np.testing.assert_allclose(batch.forces[k], one.forces, rtol=1e-12, atol=1e-12)
            # the lengths are the statics' own: they give the forces and, on success, the wrench
            st = statics.cable_statics(rob, X[k], batch.unstrained_lengths[k])
            np.testing.assert_allclose(st.forces, batch.forces[k], rtol=1e-9, atol=1e-9)
            if batch.success[k]:
                assert np.linalg.norm(st.wrench - W[k]) <= wrench_tol(W[k], st.forces, batch.tensions[k])
    statuses = distribute_tensions(weak, X, W, "lp").status
    assert np.any(statuses != int(Status.OPTIMAL)) and np.any(statuses == int(Status.OPTIMAL))
    # a robot without cable mass: no sag fields, as its one-pose result
    plain = distribute_tensions(straight, X, W, "lp")
    assert plain.unstrained_lengths is None and plain.forces is None


def test_chord_sag_kernel_against_the_shape():
    from cdpr.tensions._sag_kernels import chord_sag, sag_ratio_tension

    rng = np.random.default_rng(5)
    for _ in range(20):
        lh, h = rng.uniform(0.5, 5.0), rng.uniform(-3.0, 3.0)
        wgt, EA = rng.uniform(0.5, 5.0), rng.uniform(1e4, 1e6)
        c = np.hypot(lh, h)
        L0 = c * rng.uniform(0.999, 1.3)
        sol = catenary.solve(lh, h, L0, wgt, EA)
        P = catenary.shape(sol.H, sol.V, L0, wgt, EA, points=20001)
        brute = float(np.max((h * P[:, 1] - lh * P[:, 2]) / c))
        assert chord_sag(lh, h, L0, wgt, EA, sol.H, sol.V) == pytest.approx(brute, rel=1e-6, abs=1e-12)
        t = sag_ratio_tension(lh, h, wgt, EA, 0.02, 0.0)
        L, H, V = catenary.unstrained_length(lh, h, t, wgt, EA)
        assert chord_sag(lh, h, L, wgt, EA, H, V) == pytest.approx(0.02 * c, rel=1e-6)


def test_workspace_with_sag_is_the_sag_methods_pose_by_pose():
    import warnings

    from cdpr import workspace as ws

    robot, x, _, _ = sag_case(0, "1R2T", 4)
    rng = np.random.default_rng(11)
    X = np.array([x] + [x + rng.uniform(-0.25, 0.25, 3) * np.array([1, 1, 0.5]) for _ in range(11)])
    lp = distribute_tensions(robot, x, gravity_term(robot, x), "lp")
    sigma = 3.0 * _lam(robot, x, lp.tensions)
    weak = dataclasses.replace(robot, tension_max=np.full(4, 80.0))  # some poses out of reach
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # every pose settles here
        res = ws.evaluate(weak, X, ["wrench-closure", "wrench-feasible"])
        stiff_res = ws.evaluate(robot, X, [f"stiffness-feasible:{sigma}"], metrics=["lbsc-cost"])
    assert "sag" in res.parameters["wrench-feasible"]["method"]
    assert "sag" in stiff_res.parameters["stiffness-feasible"]["method"]
    feasible = res.masks["wrench-feasible"]
    stiff = stiff_res.masks["stiffness-feasible"]
    assert 0 < feasible.sum() < len(X) and 0 < stiff.sum() < len(X)
    for q, xq in enumerate(X):
        w = gravity_term(robot, xq)
        one = distribute_tensions(weak, xq, w, "lp")
        assert feasible[q] == one.success
        if one.success:  # certified by the definition: the exact sag wrench
            assert np.linalg.norm(exact_wrench(weak, xq, one.tensions) - w) < 1e-7 * max(1, np.linalg.norm(w))
        else:  # no tensions within the limits give it: a generic solver gets no closer
            lo = one.extra["tension_min"]
            best = np.inf
            for t0 in (one.tensions, np.full(4, 40.0), np.full(4, 79.0)):
                out = minimize(lambda t: float(np.sum((exact_wrench(weak, xq, t) - w) ** 2)), np.clip(t0, lo, 80.0),
                               method="L-BFGS-B", bounds=list(zip(lo, np.full(4, 80.0))))
                best = min(best, float(np.sqrt(out.fun)))
            assert best > 1e-4
        st = distribute_tensions(robot, xq, w, "lbsc", sigma_min=sigma)
        assert stiff[q] == st.success
        if st.success:
            K = statics.stiffness(robot, xq, st.unstrained_lengths)
            assert np.linalg.eigvalsh(0.5 * (K + K.T))[0] >= sigma * (1 - 1e-6)
            assert stiff_res.metrics["lbsc-cost"][q] == pytest.approx(st.tensions.sum(), rel=1e-12)
        else:
            assert np.isnan(stiff_res.metrics["lbsc-cost"][q])
    # what assumes straight cables is refused, saying so
    refused = (("interference-free", None), ("wrench-feasible", "capacity-margin"),
               ("wrench-feasible", "condition-number"), (f"stiffness-feasible:{sigma}", "max-min-eigenvalue"))
    for cond, metric in refused:
        with pytest.raises(ValueError, match="sagging cables"):
            ws.evaluate(robot, X, [cond], metrics=[metric] if metric else None)


def test_workspace_says_where_the_sag_method_did_not_settle(monkeypatch):
    import cdpr.tensions._sag as sag
    from cdpr import workspace as ws

    robot, x, _, _ = sag_case(0, "1R2T", 4)
    monkeypatch.setattr(sag, "MAX_ITERATIONS", 1)
    monkeypatch.setattr(sag, "FALLBACK_AFTER", 99)
    with pytest.warns(RuntimeWarning, match="did not settle"):
        res = ws.evaluate(robot, np.array([x]), ["wrench-feasible"])
    assert not res.masks["wrench-feasible"][0]
