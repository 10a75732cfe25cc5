"""The own plant with sagging cables (quasi-static elastic catenaries, docs/sag.md): at rest it
holds where statics.wrench balances gravity, it conserves energy (the catenary force field has
a potential), it converges with the step size; the winch carries the anchor's tension."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.optimize import fsolve

import cdpr
from cdpr import statics
from cdpr.control import Command
from cdpr.dynamics import gravity_term
from cdpr.robot import MOTION_PATTERNS, CableRobot
from cdpr.sim.plant import OwnPlant


def hanging_robot(**changes) -> CableRobot:
    """A 20 kg point mass under four 0.5 kg/m cables from the top corners of a 10 x 8 x 6 m frame."""
    robot = CableRobot(name="hang-sag", motion=MOTION_PATTERNS["3T"],
                       anchors=np.array([[0, 0, 6.0], [10, 0, 6], [10, 8, 6], [0, 8, 6]]), attachments=None,
                       cable_stiffness=np.full(4, 3e4), tension_min=1.0, tension_max=1e4, mass=20.0, inertia=None,
                       center_of_mass=None, gravity=np.array([0, 0, -9.81]), cable_mass_per_length=0.5,
                       cable_ea=2e5)
    return dataclasses.replace(robot, **changes) if changes else robot


X_REST = np.array([4.0, 3.5, 2.0])


def holding_lengths(robot: CableRobot, x: np.ndarray) -> np.ndarray:
    """Unstrained lengths whose sag-aware wrench holds the weight at x: three cables solved for,
    the fourth at the qp tension's length (a generic solver on statics.wrench)."""
    g = gravity_term(robot, x)
    t = cdpr.distribute_tensions(robot, x, g, method="qp").tensions
    L0 = statics.unstrained_lengths(robot, x, t)
    sol = fsolve(lambda L: statics.wrench(robot, x, np.r_[L, L0[3]]) - g, L0[:3], xtol=1e-13)
    L0 = np.r_[sol, L0[3]]
    assert np.abs(statics.wrench(robot, x, L0) - g).max() < 1e-8
    return L0


def test_plant_at_rest_holds_where_statics_balances_gravity():
    robot = hanging_robot()
    L0 = holding_lengths(robot, X_REST)
    plant = OwnPlant(robot, "length", step=1e-3)
    plant.reset(X_REST)
    cmd = Command(np.zeros(4), L0, "length")
    plant.advance(1.0, cmd)
    s = plant.state()
    assert np.abs(s.pose - X_REST).max() < 1e-9 and np.abs(s.twist).max() < 1e-8
    np.testing.assert_allclose(plant.cable_tensions(), statics.cable_statics(robot, X_REST, L0).tensions, rtol=1e-9)
    # and away from it the sag-aware wrench, not the straight one, is what moves the platform
    straight_L0 = robot.cable_lengths(X_REST) - statics.cable_statics(robot, X_REST, L0).tensions / (2e5 / L0)
    plant.reset(X_REST)
    plant.advance(0.05, Command(np.zeros(4), straight_L0, "length"))
    assert np.abs(plant.state().pose - X_REST).max() > 1e-4


def _potential(robot: CableRobot, L0: np.ndarray, x0: np.ndarray, x: np.ndarray) -> float:
    """U(x) - U(x0) = -int (wrench + m g) . dx along the segment x0 -> x (Gauss-Legendre, 24 points)."""
    s, wts = np.polynomial.legendre.leggauss(24)
    s, wts = 0.5 * (s + 1.0), 0.5 * wts
    d = x - x0
    force = [statics.wrench(robot, x0 + sk * d, L0) + robot.mass * robot.gravity for sk in s]
    return -float(sum(wk * np.dot(f, d) for wk, f in zip(wts, force)))


def test_energy_is_conserved_in_free_oscillation():
    robot = hanging_robot()
    L0 = holding_lengths(robot, X_REST)
    x_start = X_REST + np.array([0.02, -0.015, 0.03])
    plant = OwnPlant(robot, "length", step=2e-4)
    plant.reset(x_start)
    cmd = Command(np.zeros(4), L0, "length")
    E0 = _potential(robot, L0, X_REST, x_start)
    assert E0 > 0.1  # the start stores energy (J)
    energies = []
    for _ in range(20):
        plant.advance(0.01, cmd)
        s = plant.state()
        energies.append(0.5 * robot.mass * float(s.twist @ s.twist) + _potential(robot, L0, X_REST, s.pose))
    assert np.abs(np.array(energies) - E0).max() < 1e-6 * E0


def test_sagging_plant_converges_with_the_step():
    robot = hanging_robot(cable_mass_per_length=1.5, cable_ea=5e4)  # heavier and softer: more sag
    L0 = holding_lengths(robot, X_REST) * (1 + np.array([2e-3, -1e-3, 0.0, 1e-3]))
    finals = {}
    for h in (2e-3, 1e-3, 5e-4, 2.5e-4):
        plant = OwnPlant(robot, "length", step=h)
        plant.reset(X_REST)
        plant.advance(0.2, Command(np.zeros(4), L0, "length"))
        finals[h] = plant.state_vector.copy()
    ref = finals[2.5e-4]
    e1 = np.abs(finals[2e-3] - ref).max()
    e2 = np.abs(finals[1e-3] - ref).max()
    e3 = np.abs(finals[5e-4] - ref).max()
    d = robot.motion.dim
    assert np.abs(ref[:d] - X_REST[:d]).max() > 1e-3  # it moved (measured 18 mm)
    assert e3 > 1e-13  # the differences are the step's, above rounding (measured e1 4.7e-10, e3 1.7e-12)
    assert e1 / e2 > 10 and e2 / e3 > 10  # fourth order (16 with a converged reference)


def test_torque_mode_winches_carry_the_anchor_tension():
    winch = [0.05, 10.0, 1e-3, 0.0, 0.0, 50.0, 500.0, 4096]  # r, G, J, b, tau_c, tau_max, omega_max, counts
    robot = hanging_robot(winches=np.tile(winch, (4, 1)))
    L0 = holding_lengths(robot, X_REST)
    st = statics.cable_statics(robot, X_REST, L0)
    w = robot.cable_weights
    T_anchor = np.hypot(st.end_forces[:, 0], st.end_forces[:, 1] + w * L0)
    assert np.all(T_anchor > st.tensions + 0.5 * w * L0 * 0.5)  # the anchor carries part of the cable's weight
    plant = OwnPlant(robot, "torque", step=2e-4)
    plant.reset(X_REST)
    plant.winch_zero_lengths = L0
    torques = 0.05 / 10.0 * T_anchor
    plant.advance(0.2, Command(np.zeros(4), None, "torque", torques))
    theta, omega = plant.winch_state
    assert np.abs(theta).max() < 1e-9 and np.abs(plant.state().pose - X_REST).max() < 1e-9
    # with the attachment's tension instead, the drums reel out
    plant.reset(X_REST)
    plant.winch_zero_lengths = L0
    plant.advance(0.05, Command(np.zeros(4), None, "torque", 0.05 / 10.0 * st.tensions))
    assert np.all(plant.winch_state[0] < -1e-4)


def test_refusals_and_a_cable_without_command():
    robot = hanging_robot()
    with pytest.raises(ValueError, match="sagging cables.*'length' or 'torque'"):
        OwnPlant(robot, "force")
    pytest.importorskip("mujoco")
    from cdpr.sim.mujoco_plant import MujocoPlant

    with pytest.raises(ValueError, match="massless and straight.*sagging"):
        MujocoPlant(robot, "length")
    plant = OwnPlant(robot, "length")  # no command yet: infinite rest lengths, nothing pulls
    np.testing.assert_array_equal(plant.cable_tensions(), 0.0)


def test_cogiro_sag_holds_at_home_and_is_softer_than_straight():
    """The zoo's sagging CoGiRo (3R3T): unstrained lengths that hold the platform at home by
    statics.wrench (six of eight solved for by fsolve) hold it in the plant too; its stiffness is
    below the straight cables' at the same tensions (lp's tensions, some at the 100 N limit)."""
    robot = cdpr.models.load("cogiro_sag")
    x = robot.home()
    g = gravity_term(robot, x)
    t = cdpr.distribute_tensions(robot, x, g, method="lp").tensions
    L0 = statics.unstrained_lengths(robot, x, t)

    def residual(L: np.ndarray) -> np.ndarray:
        return statics.wrench(robot, x, np.r_[L, L0[6:]]) - g

    L0 = np.r_[fsolve(residual, L0[:6], xtol=1e-13), L0[6:]]
    assert np.abs(statics.wrench(robot, x, L0) - g).max() < 1e-8
    plant = OwnPlant(robot, "length", step=1e-3)
    plant.reset(x)
    plant.advance(0.5, Command(np.zeros(8), L0, "length"))
    assert np.abs(plant.state().pose - x).max() < 1e-9
    st = statics.cable_statics(robot, x, L0, with_stiffness=True)
    sag_min = np.linalg.eigvalsh(0.5 * (st.K + st.K.T))[0]
    straight_min = cdpr.stiffness(robot, x, st.tensions).min_eigenvalue
    assert sag_min < 0.995 * straight_min  # about 1.7 % softer


def test_straight_controller_on_a_sagging_plant_runs_and_misses_the_sag():
    """A case on CoGiRo whose plant is cogiro_sag (the controller's model has straight cables):
    the compiled run completes, and the straight controller, which commands l - t/k, holds the
    platform worse than on the straight plant (0.96 mm against 0.04 mm at the end when measured)."""
    import copy

    from cdpr.cases import case_from_dict, run_case

    base = {
        "name": "cg", "robot": "cogiro",
        "trajectory": {"type": "line", "start": [0.0, 0.0, 2.0, 0.0, 0.0, 0.0], "velocity": [0.1, 0, 0, 0, 0, 0]},
        "initial_pose": [0.0, 0.0, 2.0, 0.0, 0.0, 0.0], "duration": 0.5, "control_period": 0.001,
        "plant": {"type": "own", "step": 0.0001, "winch_mode": "length"},
        "controller": {"kp": 100.0, "kd": 20.0, "tension_method": "qp"},
    }
    final = {}
    for plant_robot in (None, "cogiro_sag"):
        d = copy.deepcopy(base)
        if plant_robot:
            d["plant"]["robot"] = plant_robot
        r = run_case(case_from_dict(d, "cg.yaml"))
        assert r.completed
        final[plant_robot] = float(r.position_error[-1])
    assert final["cogiro_sag"] > 5 * final[None]
