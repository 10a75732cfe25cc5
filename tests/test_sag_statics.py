"""cdpr.statics at given unstrained lengths, every cable model: the straight elastic cable
(structure_matrix @ t, cdpr.stiffness), over pulleys, and the sagging catenary (stiffness
against finite differences of the wrench; the weightless limit)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import cdpr
from cdpr import statics
from cdpr.robot import CableRobot, perturb_pose
from conftest import MOTIONS, fd_stiffness_at_rest, random_pose, random_robot, robot_cases


def fd_wrench_stiffness(robot: CableRobot, x: np.ndarray, L0: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """-d statics.wrench / dX (m, m) by central differences at fixed unstrained lengths."""
    m = robot.dof
    fd = np.empty((m, m))
    for j in range(m):
        e = np.zeros(m)
        e[j] = h
        fd[:, j] = -(statics.wrench(robot, perturb_pose(robot.motion, x, e), L0)
                     - statics.wrench(robot, perturb_pose(robot.motion, x, -e), L0)) / (2 * h)
    return fd


def sag_robot(rng: np.random.Generator, motion: str, *, all_cables: bool = True) -> CableRobot:
    """A random robot whose cables (all, or all but one) weigh about 2 N/m, EA 1e4-1e5 N."""
    r = random_robot(rng, motion)
    n = r.n_cables
    g = float(np.linalg.norm(r.gravity))
    mu = np.full(n, rng.uniform(1.5, 2.5) / g)
    if not all_cables:
        mu[rng.integers(n)] = 0.0
    return dataclasses.replace(r, name=r.name + "-sag", cable_mass_per_length=mu,
                               cable_ea=rng.uniform(1e4, 1e5, n))


STRAIGHT = robot_cases(seed=31, count=24) + robot_cases(seed=32, count=12, pulleys=True)


@pytest.mark.parametrize("robot,x", STRAIGHT, ids=[f"{r.name}-{i}" for i, (r, _) in enumerate(STRAIGHT)])
def test_straight_cables_are_the_elastic_law(robot, x):
    rng = np.random.default_rng(7)
    L = robot.cable_lengths(x)
    L0 = L - rng.uniform(0.001, 0.05, robot.n_cables)
    slack = rng.integers(robot.n_cables)
    L0[slack] = L[slack] + 0.01  # one slack cable
    t = robot.cable_stiffness * np.maximum(L - L0, 0.0)
    np.testing.assert_allclose(statics.wrench(robot, x, L0), robot.structure_matrix(x) @ t, rtol=1e-13, atol=1e-12)
    F = statics.cable_forces(robot, x, L0)
    np.testing.assert_array_equal(F[slack], 0.0)
    np.testing.assert_allclose(np.linalg.norm(F, axis=1), t, rtol=1e-13, atol=1e-12)
    K = statics.stiffness(robot, x, L0)
    fd = fd_stiffness_at_rest(robot, x, L0)
    np.testing.assert_allclose(K, fd, atol=1e-6 * np.abs(fd).max())
    taut = np.ones(robot.n_cables)
    taut[slack] = 0.0
    ref = cdpr.stiffness(robot, x, t, cable_stiffness=robot.cable_stiffness * taut).K
    np.testing.assert_allclose(K, ref, rtol=1e-12, atol=1e-10 * np.abs(ref).max())
    # the inverse: these tensions at these lengths
    t_all = rng.uniform(1.0, 100.0, robot.n_cables)
    L0_t = statics.unstrained_lengths(robot, x, t_all)
    np.testing.assert_allclose(np.linalg.norm(statics.cable_forces(robot, x, L0_t), axis=1), t_all, rtol=1e-10)


SAG = []
_rng = np.random.default_rng(41)
for _k in range(24):
    _r = sag_robot(_rng, MOTIONS[_k % 4], all_cables=_k % 3 != 0)
    SAG.append((_r, random_pose(_rng, _r), _rng.uniform(10.0, 80.0, _r.n_cables)))


@pytest.mark.parametrize("robot,x,t", SAG, ids=[f"{r.motion.name}-{i}" for i, (r, _, _) in enumerate(SAG)])
def test_sag_tensions_wrench_and_stiffness(robot, x, t):
    L0 = statics.unstrained_lengths(robot, x, t)
    st = statics.cable_statics(robot, x, L0, with_stiffness=True)
    np.testing.assert_allclose(st.tensions, t, rtol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(st.forces, axis=1), t, rtol=1e-9)
    # the wrench is the sum of the forces and their moments about the reference point
    p, R, _ = cdpr.robot.pose_arrays(robot, x)
    r = (R[0] @ robot.attachments.T).T
    f = st.forces.sum(axis=0)
    if robot.motion.dim == 2:
        mom = np.sum(r[:, 0] * st.forces[:, 1] - r[:, 1] * st.forces[:, 0])
        expected = np.r_[f, mom] if robot.motion.name == "1R2T" else f
    else:
        mom = np.cross(r, st.forces).sum(axis=0)
        expected = np.r_[f, mom] if robot.motion.name == "3R3T" else f
    np.testing.assert_allclose(st.wrench, expected, rtol=1e-12, atol=1e-10)
    fd = fd_wrench_stiffness(robot, x, L0)
    np.testing.assert_allclose(st.K, fd, atol=2e-6 * np.abs(fd).max())
    # a sagging cable is softer than its straight elastic counterpart at the same tensions
    sag = robot.cable_mass_per_length > 0
    u_chord = -robot.jacobian(x)[:, : robot.motion.dim]
    along = np.einsum("nd,nd->n", st.forces, u_chord) / t
    assert np.all(along[sag] < 1.0) and np.all(along[sag] > 0.9)  # not along the chord


def test_weightless_limit_is_the_straight_robot():
    rng = np.random.default_rng(3)
    for motion in MOTIONS:
        base = random_robot(rng, motion)
        x = random_pose(rng, base)
        n = base.n_cables
        L = base.cable_lengths(x)
        L0 = L * (1.0 - rng.uniform(0.002, 0.02, n))
        EA = rng.uniform(1e4, 1e5, n)
        straight = dataclasses.replace(base, cable_stiffness=EA / L0)  # k = EA / L0
        w_ref = statics.wrench(straight, x, L0)
        K_ref = statics.stiffness(straight, x, L0)
        g = float(np.linalg.norm(base.gravity))
        prev = np.inf
        for w in (1e-2, 1e-4, 1e-6):
            light = dataclasses.replace(base, cable_mass_per_length=np.full(n, w / g), cable_ea=EA)
            err = np.abs(statics.wrench(light, x, L0) - w_ref).max()
            assert err <= 10 * w * L.max() + 1e-9 * np.abs(w_ref).max()
            assert err < prev
            prev = err
            K = statics.stiffness(light, x, L0)
            np.testing.assert_allclose(K, K_ref, atol=max(1e-3, 1e3 * w) * np.abs(K_ref).max())
        zero_g = dataclasses.replace(base, gravity=np.zeros(base.motion.dim), cable_mass_per_length=np.full(n, 0.1),
                                     cable_ea=EA)
        np.testing.assert_allclose(statics.wrench(zero_g, x, L0), w_ref, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(statics.stiffness(zero_g, x, L0), K_ref, rtol=1e-9, atol=1e-8 * np.abs(K_ref).max())


def test_vertical_cable_stiffness_matches_finite_differences():
    # a 3T point mass hanging straight below cable 0's anchor
    robot = CableRobot(name="hang", motion=cdpr.robot.MOTION_PATTERNS["3T"],
                       anchors=np.array([[0.0, 0.0, 2.0], [1.5, 0.0, 2.0], [-1.0, 1.2, 2.0], [-1.0, -1.3, 2.0]]),
                       attachments=None, cable_stiffness=np.full(4, 5e3), tension_min=1.0, tension_max=1e3, mass=2.0,
                       inertia=None, center_of_mass=None, gravity=np.array([0.0, 0.0, -9.81]),
                       cable_mass_per_length=0.2, cable_ea=2e4)
    x = np.array([0.0, 0.0, 0.5])
    L0 = statics.unstrained_lengths(robot, x, np.array([30.0, 10.0, 10.0, 10.0]))
    K = statics.stiffness(robot, x, L0)
    fd = fd_wrench_stiffness(robot, x, L0, h=1e-5)
    np.testing.assert_allclose(K, fd, atol=1e-5 * np.abs(fd).max())
    dF = statics.cable_statics(robot, x, L0).length_derivatives[0]
    step = 1e-7 * L0[0]
    fd0 = (statics.cable_forces(robot, x, L0 + [step, 0, 0, 0])[0]
           - statics.cable_forces(robot, x, L0 - [step, 0, 0, 0])[0]) / (2 * step)
    np.testing.assert_allclose(dF, fd0, rtol=1e-5, atol=1e-6 * np.abs(fd0).max())


def test_bad_input_named():
    robot, x, t = SAG[1]
    with pytest.raises(ValueError, match="unstrained_lengths"):
        statics.wrench(robot, x, np.ones(robot.n_cables + 1))
    L0 = statics.unstrained_lengths(robot, x, t)
    L0[0] = -1.0
    with pytest.raises(ValueError, match=r"unstrained_lengths\[0\]: a sagging cable"):
        statics.wrench(robot, x, L0)
    with pytest.raises(ValueError, match="tensions"):
        statics.unstrained_lengths(robot, x, -t)
    with pytest.raises(ValueError, match=r"tensions\[0\].*its own weight gives at least"):
        statics.unstrained_lengths(robot, x, np.r_[1e-3, t[1:]])
    with pytest.raises(ValueError, match="one pose"):
        statics.wrench(robot, np.stack([x, x]), L0)


@pytest.mark.parametrize("case", list(range(12)))
def test_force_length_derivatives_match_finite_differences(case):
    robot, x, t = SAG[case]
    L0 = statics.unstrained_lengths(robot, x, t)
    if case % 2:  # a straight robot of the same geometry, one cable slack
        robot = dataclasses.replace(robot, cable_mass_per_length=None, cable_ea=None)
        L0 = robot.cable_lengths(x) - t / robot.cable_stiffness
        L0[0] = robot.cable_lengths(x)[0] + 0.01
    st = statics.cable_statics(robot, x, L0)
    for i in range(robot.n_cables):
        step = 1e-7 * L0[i]
        plus, minus = L0.copy(), L0.copy()
        plus[i] += step
        minus[i] -= step
        fd = (statics.cable_forces(robot, x, plus)[i] - statics.cable_forces(robot, x, minus)[i]) / (2 * step)
        np.testing.assert_allclose(st.length_derivatives[i], fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max() + 1e-9)
    if case % 2:
        np.testing.assert_array_equal(st.length_derivatives[0], 0.0)


@pytest.mark.parametrize("name, sigma", [("cogiro_sag", 30000.0), ("cogiro_steel", 30000.0)])
def test_static_equilibrium_of_a_sagging_robot_is_the_catenarys(name, sigma):
    """The report's residual and stiffness are the catenary's at the tensions' unstrained
    lengths: the residual recomputed from statics.wrench, the stiffness against central
    differences of that wrench at fixed lengths, LBSC's bound met in it; the straight model's
    stiffness at the same tensions is another (the sag softens the robot)."""
    robot = cdpr.models.load(name)
    x = robot.home()
    rep = cdpr.static_equilibrium(robot, x, sigma_min=sigma)
    assert rep.success and rep.sagging_cables
    w = cdpr.gravity_term(robot, x)
    for h in (rep.least_cost, rep.lbsc):
        assert h is not None and h.result.unstrained_lengths is not None
        L0 = h.result.unstrained_lengths
        assert h.residual == pytest.approx(float(np.linalg.norm(statics.wrench(robot, x, L0) - w)), abs=1e-12)
        assert h.residual < 1e-6 * float(np.linalg.norm(w))
        fd = fd_wrench_stiffness(robot, x, L0, h=1e-6)
        np.testing.assert_allclose(h.stiffness_matrix, fd, rtol=1e-4, atol=1e-5 * np.abs(fd).max())
        np.testing.assert_allclose(h.eigenvalues, np.linalg.eigvalsh(0.5 * (fd + fd.T)), rtol=1e-4,
                                   atol=1e-5 * np.abs(fd).max())
    assert rep.lbsc is not None and rep.lbsc.eigenvalues[0] >= sigma * (1 - 1e-6)
    straight = cdpr.stiffness(robot, x, rep.least_cost.tensions)
    assert rep.least_cost.eigenvalues[0] < straight.eigenvalues[0]
    text = rep.summary()
    assert "unstrained lengths" in text and "elastic catenaries" in text and "straight-cable model" not in text
    plain = cdpr.static_equilibrium(cdpr.models.load("cogiro"))
    assert not plain.sagging_cables and "catenar" not in plain.summary()
    assert plain.least_cost.result.unstrained_lengths is None and "unstrained" not in plain.summary()


def test_cli_info_and_export_of_a_sagging_robot(tmp_path):
    from click.testing import CliRunner

    from cdpr.cli import main

    r = CliRunner().invoke(main, ["info", "cogiro_steel", "--tension", "300"])
    assert r.exit_code == 0, r.output
    robot = cdpr.models.load("cogiro_steel")
    assert "sag:          8 of 8 cables with mass" in r.output
    assert f"{robot.cable_mass_per_length[0]:.4g} kg/m" in r.output and "EA 2.9e+06 N (given)" in r.output
    K = statics.stiffness(robot, robot.home(), statics.unstrained_lengths(robot, robot.home(), np.full(8, 300.0)))
    low = np.linalg.eigvalsh(0.5 * (K + K.T))[0]
    line = next(ln for ln in r.output.splitlines() if ln.startswith("stiffness at 300 N"))
    assert "catenaries" in line and f"{low:.4f}"[:6] in line
    plain = CliRunner().invoke(main, ["info", "cogiro"])
    assert plain.exit_code == 0 and "sag:" not in plain.output
    out = tmp_path / "steel.xml"
    r = CliRunner().invoke(main, ["export-mjcf", "cogiro_steel", "--out", str(out)])
    assert r.exit_code == 0 and out.exists()
    assert "warning: 8 of 8 cables of cogiro_steel have mass" in r.output and "does not sag" in r.output
    r = CliRunner().invoke(main, ["export-mjcf", "cogiro", "--out", str(tmp_path / "plain.xml")])
    assert r.exit_code == 0 and "warning" not in r.output
