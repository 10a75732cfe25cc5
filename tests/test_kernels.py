"""Every compiled kernel against its Python definition, on seeded robots of all four patterns.

The definitions are the batched NumPy functions of :mod:`cdpr.kinematics`,
:mod:`cdpr.dynamics` and :mod:`cdpr.stiffness` (themselves tested against finite
differences and momentum), NumPy/SciPy linear algebra, and the general (Python) paths of
the tension methods, the controller and the runner.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import cdpr
from cdpr import _dynamics_kernels as dk
from cdpr import _kinematics_kernels as kk
from cdpr import _linalg as la
from cdpr import _model
from cdpr import _stiffness_kernels as sk
from cdpr._model import kernel_array, robot_model
from cdpr.control import FeedbackLinearizationController, MeasuredState, QuinticTrajectory, _step_kernels, pose_error
from cdpr.robot import Pose, pose_arrays
from cdpr.sim import OwnPlant, SinusoidDisturbance, simulate
from cdpr.sim import _plant_kernels as pk
from cdpr.tensions import _problem_kernels as tk
from conftest import MOTIONS, random_pose, random_robot, robot_cases

CASES = robot_cases(seed=21, count=24) + robot_cases(seed=22, count=12, pulleys=True)
IDS = [f"{r.motion}-{'pulleys-' if r.has_pulleys else ''}{k}" for k, (r, _) in enumerate(CASES)]


def lifted(v):
    v = np.asarray(v, dtype=float)
    return v if v.shape[-1] == 3 else np.concatenate([v, np.zeros(v.shape[:-1] + (1,))], axis=-1)


def frame_of(robot, x):
    p, R, _ = pose_arrays(robot, x)
    R3 = np.eye(3)
    R3[: R.shape[1], : R.shape[2]] = R[0]
    return kernel_array(lifted(p[0])), R3


# --- small dense linear algebra --------------------------------------------------------

@pytest.mark.parametrize("m", [1, 2, 3, 4, 6])
def test_symmetric_eigenvalues_match_lapack(m):
    rng = np.random.default_rng(m)
    for k in range(60):
        A = rng.normal(size=(m, m)) * 10.0 ** rng.uniform(-3, 3)
        S = A + A.T
        if k % 5 == 0 and m > 1:  # repeated eigenvalues
            Q = np.linalg.qr(rng.normal(size=(m, m)))[0]
            d = np.repeat(rng.normal(size=(m + 1) // 2), 2)[:m]
            S = Q @ np.diag(d) @ Q.T
        ref = np.linalg.eigvalsh(S)
        scale = max(1.0, np.abs(ref).max())
        np.testing.assert_allclose(la.sym_eigvals(kernel_array(S)), ref, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(la.sym_eigvals_jacobi(kernel_array(S)), ref, rtol=0, atol=1e-12 * scale)
        assert la.lam_min(kernel_array(S)) == pytest.approx(ref[0], rel=0, abs=1e-12 * scale)
        K = S + rng.normal(size=(m, m))  # unsymmetric: extremes of its symmetric part
        lo, hi = la.sym_eig_extremes(kernel_array(K))
        ev = np.linalg.eigvalsh(0.5 * (K + K.T))
        assert (lo, hi) == pytest.approx((ev[0], ev[-1]), abs=1e-11 * max(1.0, np.abs(ev).max()))


@pytest.mark.parametrize("m", [1, 2, 3, 6])
def test_small_solvers_match_numpy(m):
    rng = np.random.default_rng(10 + m)
    for _ in range(20):
        A = rng.normal(size=(m, m))
        b = rng.normal(size=m)
        ok, x = la.solve_small(A, b)
        assert ok
        np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-9, atol=1e-12)
        P = A @ A.T + m * np.eye(m)
        ok, L = la.cholesky(P)
        assert ok
        np.testing.assert_allclose(L @ L.T, P, atol=1e-12)
        np.testing.assert_allclose(la.chol_inverse(L), np.linalg.inv(P), atol=1e-10)
        y = b.copy()
        la.chol_solve(P, y)
        np.testing.assert_allclose(y, np.linalg.solve(P, b), atol=1e-12)
    ok, _ = la.cholesky(-np.eye(m))
    assert not ok
    y = np.ones(m)
    la.chol_solve(-np.eye(m), y)  # not positive definite: NaN, which the integrator reports
    assert np.all(np.isnan(y))
    ok, _ = la.solve_small(np.zeros((m, m)), np.ones(m))
    assert not ok


@pytest.mark.parametrize("m", [1, 2, 3, 6])
def test_copy_sort_max_and_matrix_solve_match_numpy(m):
    """The loops kernels use instead of slice assignment, np.sort, np.abs().max() and
    np.linalg.solve (their compile time; docs/architecture.md)."""
    rng = np.random.default_rng(40 + m)
    for _ in range(10):
        A, B = rng.normal(size=(m, m)), rng.normal(size=(m, 2 * m))
        dst = rng.normal(size=(m + 3, 3 * m + 1))
        ref = dst.copy()
        ref[2:2 + m, 1:1 + 2 * m] = B
        la.copy_block(dst, 2, 1, B)
        np.testing.assert_array_equal(dst, ref)
        v, w = rng.normal(size=m + 4), rng.normal(size=m)
        ref = v.copy()
        ref[3:3 + m] = w
        la.copy_segment(v, 3, w)
        np.testing.assert_array_equal(v, ref)
        x = np.concatenate([rng.normal(size=m), [0.0, -0.0, 1.0, 1.0]])
        np.testing.assert_array_equal(la.sort_small(x), np.sort(x))
        assert la.abs_max(A) == np.abs(A).max() and la.abs_max(x) == np.abs(x).max()
        ok, X = la.solve_columns(A, B)
        assert ok
        np.testing.assert_allclose(X, np.linalg.solve(A, B), rtol=1e-9, atol=1e-11)
    assert la.abs_max(np.empty(0)) == 0.0 and la.sort_small(np.empty(0)).shape == (0,)
    ok, _ = la.solve_columns(np.zeros((m, m)), np.ones((m, 2)))
    assert not ok


@pytest.mark.parametrize("m", [1, 3, 6])
def test_array_expression_loops_equal_numpy_bit_for_bit(m):
    """The loops kernels use instead of array expressions (their compile time;
    docs/architecture.md) do the same floating-point operations: equal, not just close."""
    rng = np.random.default_rng(70 + m)
    for _ in range(10):
        A, B = rng.normal(size=(m, m)), rng.normal(size=(m, m))
        a = float(rng.normal())
        np.testing.assert_array_equal(la.pencil_at(A, B, a), A + a * B)
        F = A.copy()
        la.add_scaled(F, a, B)
        np.testing.assert_array_equal(F, A + a * B)
        np.testing.assert_array_equal(la.sym_part(A), 0.5 * (A + A.T))
        np.testing.assert_array_equal(la.minus_identity(A, a), A - a * np.eye(m))
        x, d = rng.normal(size=m), rng.normal(size=m)
        np.testing.assert_array_equal(la.vec_axpy(x, a, d), x + a * d)
        assert la.vec_min(x) == x.min()
        assert la.vec_sum(x) == sum(x.tolist())
    assert np.isnan(la.vec_min(np.array([1.0, np.nan, -1.0]))) and la.vec_min(np.empty(0)) == np.inf


def test_three_by_three_helpers_match_numpy():
    rng = np.random.default_rng(5)
    for _ in range(20):
        A, B = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
        a, b = rng.normal(size=3), rng.normal(size=3)
        np.testing.assert_allclose(la.mat3(A, B), A @ B, atol=1e-14)
        np.testing.assert_allclose(la.mat3_abt(A, B), A @ B.T, atol=1e-14)
        np.testing.assert_allclose(la.mat3vec(A, a), A @ a, atol=1e-14)
        np.testing.assert_allclose(la.matvec(A[:2], a), A[:2] @ a, atol=1e-14)
        np.testing.assert_allclose(la.cross(a, b), np.cross(a, b), atol=1e-14)
        np.testing.assert_allclose(la.skew3(a) @ b, np.cross(a, b), atol=1e-14)
        assert la.det3(A) == pytest.approx(np.linalg.det(A), abs=1e-12)
    assert la.all_finite(np.ones(3)) and not la.all_finite(np.array([1.0, np.nan]))


# --- kinematics, stiffness, dynamics -------------------------------------------------------

def test_rotations_match_scipy():
    rng = np.random.default_rng(3)
    vecs = list(rng.normal(size=(30, 3)))
    vecs += [np.zeros(3), np.array([np.pi - 1e-9, 0.0, 0.0]), np.array([0.0, 0.0, np.pi]), np.array([1e-9, 0, 0])]
    for v in vecs:
        ref = Rotation.from_rotvec(v)
        x = kernel_array(np.r_[0.0, 0.0, 0.0, v])
        np.testing.assert_allclose(kk.rotation_from_coords(_model.MOTION_3R3T, x), ref.as_matrix(), atol=1e-12)
        back = kk.rotation_log(ref.as_matrix())
        np.testing.assert_allclose(Rotation.from_rotvec(back).as_matrix(), ref.as_matrix(), atol=1e-8)
        q = ref.as_quat()  # x, y, z, w
        R = np.empty((3, 3))
        kk.quat_rotation_into(q[3], q[0], q[1], q[2], R)
        np.testing.assert_allclose(R, ref.as_matrix(), atol=1e-12)
    phi = 0.7
    np.testing.assert_allclose(kk.rotation_from_coords(_model.MOTION_1R2T, kernel_array([0.0, 0.0, phi]))[:2, :2],
                               cdpr.robot.planar_rotation(phi), atol=1e-15)


@pytest.mark.parametrize("robot,x", CASES, ids=IDS)
def test_mechanics_kernels_match_the_batched_definitions(robot, x):
    model = robot_model(robot)
    x = kernel_array(x)
    p, R = kk.frame(model, x)
    p_ref, R_ref = frame_of(robot, x)
    np.testing.assert_allclose(p, p_ref, atol=1e-15)
    np.testing.assert_allclose(R, R_ref, atol=1e-12)
    r, u, L = kk.cable_geometry(model, p, R)
    g = cdpr.kinematics.cable_geometry(robot, x)
    np.testing.assert_allclose(L, g.lengths[0], atol=1e-13)
    np.testing.assert_allclose(u, lifted(g.units[0]), atol=1e-13)
    np.testing.assert_allclose(r, lifted(g.r[0]), atol=1e-13)
    np.testing.assert_allclose(kk.cable_lengths_at(model, x), robot.cable_lengths(x), atol=1e-13)
    AT = kk.structure(model, r, u)
    np.testing.assert_allclose(AT, robot.structure_matrix(x), atol=1e-13)
    D = sk.derivative_blocks(model, p, r, u, L)
    np.testing.assert_allclose(np.moveaxis(D, 0, -1), cdpr.structure_matrix_derivative(robot, x), atol=1e-12)
    np.testing.assert_allclose(sk.derivative_blocks_at(model, p, R), D, atol=0)
    t = np.linspace(1.0, 30.0, robot.n_cables)
    S = cdpr.stiffness(robot, x, t)
    np.testing.assert_allclose(sk.stiffness_matrix(AT, D, model.stiffness, t), S.K, atol=1e-10)
    lo, hi = sk.stiffness_extremes_at(model, x, t)
    scale = max(1.0, np.abs(S.eigenvalues).max())
    assert (lo, hi) == pytest.approx((S.eigenvalues[0], S.eigenvalues[-1]), abs=1e-10 * scale)
    # the affine form, weighted symmetric parts
    tp = np.linspace(2.0, 5.0, robot.n_cables)
    N = np.linalg.qr(np.random.default_rng(1).normal(size=(robot.n_cables, 2)))[0]
    wts = np.linspace(0.5, 1.5, robot.dof)
    S0, Sk = sk.affine_symmetric(AT, model.stiffness, D, tp, kernel_array(N), wts)
    aff = cdpr.affine_stiffness(robot, x, tp, N)
    W = np.diag(wts)
    sym = lambda K: 0.5 * (K + K.T)  # noqa: E731
    np.testing.assert_allclose(S0, W @ sym(aff.K0) @ W, atol=1e-10)
    for k in range(2):
        np.testing.assert_allclose(Sk[k], W @ sym(aff.Kk[k]) @ W, atol=1e-10)


@pytest.mark.parametrize("robot,x", CASES, ids=IDS)
def test_dynamics_kernels_match_the_batched_definitions(robot, x):
    model = robot_model(robot)
    x = kernel_array(x)
    v = kernel_array(np.linspace(-1, 1, robot.dof))
    M_ref = cdpr.mass_matrix(robot, x)
    bias_ref = cdpr.coriolis(robot, x, v) + cdpr.gravity_term(robot, x)
    M, bias = dk.task_dynamics(model, x, v)
    np.testing.assert_allclose(M, M_ref, atol=1e-12)
    np.testing.assert_allclose(bias, bias_ref, atol=1e-11)
    _, R = kk.frame(model, x)
    tw = np.zeros(6)
    tw[model.idx] = v
    M2, b2 = np.empty_like(M), np.empty_like(bias)
    dk.dynamics_into(model, R, tw, M2, b2)  # the closed forms of the plant
    np.testing.assert_allclose(M2, M_ref, atol=1e-12)
    np.testing.assert_allclose(b2, bias_ref, atol=1e-11)


# --- the plant -----------------------------------------------------------------------------

def plant_state(robot, x, v):
    if robot.motion == "3R3T":
        q = Rotation.from_rotvec(x[3:]).as_quat()
        return kernel_array(np.r_[x[:3], q[3], q[:3], v])
    return kernel_array(np.r_[x, v])


@pytest.mark.parametrize("robot,x", CASES, ids=IDS)
@pytest.mark.parametrize("mode", ["force", "length"])
def test_plant_kernels_match_forward_dynamics(robot, x, mode):
    model = robot_model(robot)
    v = np.linspace(-0.5, 0.5, robot.dof)
    y = plant_state(robot, x, v)
    xs, vs = pk.state_coords(model.motion, y)
    np.testing.assert_allclose(xs, x, atol=1e-12)
    np.testing.assert_allclose(vs, v, atol=0)
    L = robot.cable_lengths(x)
    np.testing.assert_allclose(pk.state_lengths(model, y), L, atol=1e-13)
    code = _model.WINCH_CODES[mode]
    n = robot.n_cables
    cmd = kernel_array(np.linspace(5.0, 20.0, n) if mode == "force" else L - np.linspace(-1e-3, 4e-3, n))
    t = pk.cable_tensions(code, model.stiffness, L, cmd)
    t_ref = np.maximum(cmd, 0) if mode == "force" else robot.cable_stiffness * np.maximum(L - cmd, 0.0)
    np.testing.assert_allclose(t, t_ref, atol=1e-12)
    if mode == "length":
        assert np.any(t == 0.0) and np.any(t > 0.0)  # slack and taut cables both exercised
    wext = kernel_array(np.linspace(-2.0, 2.0, robot.dof))
    dy = np.empty_like(y)
    pk.plant_rhs(model, code, cmd, wext, y, dy, pk.plant_work(model))
    acc = cdpr.forward_dynamics(robot, x, v, robot.structure_matrix(x) @ t + wext)
    np.testing.assert_allclose(dy[-robot.dof:], acc, rtol=1e-9, atol=1e-9)
    # the external wrench moved to the COM for MuJoCo: same force, tau_c = tau_p - r_c x F
    qpos = y[: y.shape[0] - robot.dof]
    w6 = pk.com_wrench(model.motion, model.idx, model.com, kernel_array(qpos), wext)
    full = np.zeros(6)
    full[model.idx] = wext
    rc = frame_of(robot, x)[1] @ lifted(robot.center_of_mass)
    np.testing.assert_allclose(w6[:3], full[:3], atol=0)
    np.testing.assert_allclose(w6[3:], full[3:] - np.cross(rc, full[:3]), atol=1e-14)


# --- tensions ------------------------------------------------------------------------------

@pytest.mark.parametrize("robot,x", CASES, ids=IDS)
def test_problem_kernels_match_their_definitions(robot, x):
    model = robot_model(robot)
    w = kernel_array(np.linspace(-3, 3, robot.dof))
    p, R, AT, tp, N, s, lmin = tk.problem_at_coords(model, kernel_array(x), w)
    ATref = robot.structure_matrix(x)
    np.testing.assert_allclose(AT, ATref, atol=1e-13)
    np.testing.assert_allclose(tp, np.linalg.pinv(ATref) @ w, atol=1e-10)
    np.testing.assert_allclose(N.T @ N, np.eye(robot.redundancy), atol=1e-12)
    np.testing.assert_allclose(ATref @ N, 0.0, atol=1e-12)
    np.testing.assert_allclose(s, np.linalg.svd(ATref, compute_uv=False), atol=1e-12)
    assert lmin == pytest.approx(robot.cable_lengths(x).min(), abs=1e-14)
    assert not tk.is_singular(s)
    t = np.linspace(0.0, 9.0, robot.n_cables)
    assert tk.wrench_residual(AT, t, w) == pytest.approx(np.linalg.norm(ATref @ t - w), abs=1e-12)


def test_alpha_interval_is_the_set_of_alphas_within_the_limits():
    rng = np.random.default_rng(8)
    for k in range(200):
        n = int(rng.integers(2, 7))
        tp = rng.normal(size=n) * 5
        Nv = rng.normal(size=n)
        if k % 4 == 0:
            Nv[rng.integers(n)] = 0.0  # a cable the direction does not move
        tmin, tmax = np.zeros(n), np.full(n, rng.uniform(1, 10))
        lo, hi = tk.alpha_interval(tp, Nv, tmin, tmax)
        grid = np.linspace(-50, 50, 20001)
        t = tp[None, :] + grid[:, None] * Nv[None, :]
        inside = np.all((t >= tmin - 1e-9) & (t <= tmax + 1e-9), axis=1)
        if tk.interval_is_empty(lo, hi):
            assert not inside.any() or (inside.sum() <= 1)
        else:
            assert np.all(inside[(grid > lo + 1e-6) & (grid < hi - 1e-6)])
            assert not np.any(inside[(grid < lo - 1e-2) | (grid > hi + 1e-2)])


def test_interval_emptiness_and_the_pick():
    assert tk.interval_is_empty(np.inf, -np.inf)  # a fixed cable out of its limits
    assert tk.interval_is_empty(2.0, 1.0) and not tk.interval_is_empty(1.0, 1.0)
    assert not tk.interval_is_empty(1.0 + 1e-14, 1.0)  # rounding
    assert tk.interval_is_empty(np.nan, 1.0)
    assert not tk.interval_is_empty(-np.inf, np.inf)
    assert tk.pick_alpha(-1.0, 2.0, 3.0, 4.0, 0.5) == (-1.0, True)
    assert tk.pick_alpha(-1.0, 2.0, -3.0, 4.0, 0.5) == (2.0, True)
    assert tk.pick_alpha(-1.0, np.inf, -3.0, 4.0, 0.5)[1] is False
    assert tk.pick_alpha(-np.inf, np.inf, 0.0, 4.0, 0.0) == (0.0, True)
    # a flat cost (to rounding, relative to its norm): every alpha is optimal, the one closest to aref
    assert tk.pick_alpha(-1.0, 2.0, 1e-15, 4.0, 0.5) == (0.5, True)
    assert tk.pick_alpha(-1.0, 2.0, -1e-15, 4.0, 7.0) == (2.0, True)
    assert tk.pick_alpha(-1.0, 2.0, 1e-15, 1e-6, 0.5) == (-1.0, True)  # not flat against a small cost


def r1_robots():
    rng = np.random.default_rng(77)
    out = []
    for k in range(16):
        motion = MOTIONS[k % 4]
        r = random_robot(rng, motion, n=cdpr.MOTION_PATTERNS[motion].dof + 1)
        out.append((r, random_pose(rng, r)))
    return out


@pytest.mark.parametrize("robot,x", r1_robots(), ids=lambda v: getattr(v, "name", ""))
@pytest.mark.parametrize("method,opts", [("lbsc", {"sigma_min": 5.0}), ("lbsc", {"sigma_min": 1e5}),
                                         ("closed-form", {}), ("lp", {})])
def test_direct_routes_match_the_general_path(robot, x, method, opts):
    """An array pose takes the compiled one-call route where the registry says it serves;
    a Pose takes the general path; a list takes the same route as an array."""
    assert robot.redundancy == 1
    w = np.linspace(-2.0, 2.0, robot.dof)
    p, R, _ = pose_arrays(robot, x)
    fast = cdpr.distribute_tensions(robot, x, w, method=method, **opts)
    listed = cdpr.distribute_tensions(robot, list(x), list(w), method=method, **opts)
    general = cdpr.distribute_tensions(robot, Pose(p[0], R[0]), w, method=method, **opts)
    for res in (listed, general):
        assert res.status == fast.status and res.message == fast.message
        if fast.tensions is None:
            assert res.tensions is None
        else:
            np.testing.assert_allclose(res.tensions, fast.tensions, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("robot,x", r1_robots(), ids=lambda v: getattr(v, "name", ""))
@pytest.mark.parametrize("method,opts", [("lp", {}), ("lbsc", {"sigma_min": 20.0})])
def test_controller_compiled_step_matches_the_general_path(robot, x, method, opts):
    traj = QuinticTrajectory(robot.motion, x, x + 0.01, 1.0)
    state = MeasuredState(x + 0.002, np.linspace(-0.1, 0.1, robot.dof))
    logs = []
    for compiled in (True, False):
        ctl = FeedbackLinearizationController(robot, traj, kp=50, kd=10, tension_method=method,
                                              tension_options=opts, winch_mode="length")
        assert ctl.compiled
        cmds = [ctl.step(t, state, compiled=compiled) for t in (0.0, 0.3, 0.6)]
        logs.append((cmds, ctl.log))
    (ca, la_), (cb, lb) = logs
    assert la_.status == lb.status
    for a, b in zip(ca, cb):
        np.testing.assert_allclose(a.tensions, b.tensions, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(a.rest_lengths, b.rest_lengths, atol=1e-12)
    np.testing.assert_allclose(la_.lam_min, lb.lam_min, rtol=1e-9, atol=1e-9)


def test_pose_error_matches_its_definition():
    rng = np.random.default_rng(4)
    for _ in range(20):
        xd, x = rng.normal(size=6), rng.normal(size=6)
        e = pose_error("3R3T", xd, x)
        ref = (Rotation.from_rotvec(xd[3:]) * Rotation.from_rotvec(x[3:]).inv()).as_rotvec()
        np.testing.assert_allclose(e[:3], xd[:3] - x[:3], atol=1e-15)
        np.testing.assert_allclose(Rotation.from_rotvec(e[3:]).as_matrix(), Rotation.from_rotvec(ref).as_matrix(),
                                   atol=1e-9)
    e = _step_kernels.pose_error(_model.MOTION_1R2T, kernel_array([0.0, 0.0, 3.0]), kernel_array([0.0, 0.0, -3.0]))
    assert e[2] == pytest.approx(6.0 - 2 * np.pi)


# --- the fused loop against the Python loop, every motion pattern at r = 1 ------------------

def subset_robot(name: str, cables: list[int]):
    r = cdpr.models.load(name)
    return dataclasses.replace(
        r, name=f"{name}-{len(cables)}", anchors=r.anchors[cables], attachments=r.attachments[cables],
        cable_stiffness=r.cable_stiffness[cables], tension_min=r.tension_min[cables],
        tension_max=r.tension_max[cables], cable_names=[r.cable_names[i] for i in cables])


LOOP_ROBOTS = {
    "2T": lambda: dataclasses.replace(subset_robot("planar_point", [0, 1, 2]), home_pose=np.array([0.5, 0.4]),
                                      anchors=np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]])),  # a triangle
    "1R2T": lambda: cdpr.models.load("paper_planar"),
    "3T": lambda: subset_robot("spatial_point", [4, 5, 6, 7]),
    "3R3T": lambda: subset_robot("ipanema2", [0, 1, 2, 3, 5, 6, 7]),  # holds its weight at home
}


@pytest.mark.parametrize("motion", MOTIONS)
@pytest.mark.parametrize("method,opts", [("lp", {}), ("lbsc", {"sigma_min": 30.0})])
@pytest.mark.parametrize("mode", ["force", "length"])
def test_compiled_loop_matches_the_python_loop_for_every_motion_pattern(motion, method, opts, mode):
    robot = LOOP_ROBOTS[motion]()
    assert robot.motion == motion and robot.redundancy == 1
    x0 = robot.home()
    goal = x0.copy()
    goal[: robot.motion.dim] += 0.02
    traj = QuinticTrajectory(robot.motion, x0, goal, 0.2)
    dist = SinusoidDisturbance(np.linspace(0.5, 1.0, robot.dof), 5.0, 0.05, 0.15)
    runs = []
    for compiled in (True, False):
        ctl = FeedbackLinearizationController(robot, traj, kp=100, kd=20, tension_method=method,
                                              tension_options=opts, winch_mode=mode)
        assert ctl.compiled
        runs.append(simulate(ctl, OwnPlant(robot, mode, 1e-4, dist), 0.2, 1e-3, compiled=compiled))
    a, b = runs
    assert a.completed == b.completed and a.message == b.message
    np.testing.assert_array_equal(a.status, b.status)
    assert a.messages == b.messages
    assert np.sum(a.status == 0) > 0  # the compiled step did run
    for name in ["pose", "twist", "commanded", "actual", "error", "lam_min", "lam_max"]:
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-9, err_msg=name)


def test_robot_model_follows_the_robot():
    robot = cdpr.models.load("paper_planar")
    first = robot_model(robot)
    assert robot_model(robot) is first  # cached
    changed = dataclasses.replace(robot, tension_max=np.full(4, 60.0))
    assert robot_model(changed).tension_max[0] == 60.0
    robot.tension_max = np.full(4, 70.0)  # a changed robot gets a new model, never half of one
    assert robot_model(robot).tension_max[0] == 70.0
    for name, value in robot_model(robot)._asdict().items():
        if isinstance(value, np.ndarray):
            assert value.flags.c_contiguous and value.flags.writeable, name
