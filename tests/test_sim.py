"""Co-simulation: own plant against MuJoCo, closed loop against eq. (5), slack, integrator order."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import cdpr
from cdpr.control import Command, FeedbackLinearizationController, LinearTrajectory, QuinticTrajectory
from cdpr.sim import ConstantDisturbance, OwnPlant, SimulationResult, SinusoidDisturbance, make_plant, simulate


def recorded_commands(robot, mode, steps, period, disturbance, x0):
    """A command sequence from a closed-loop run on the own plant (then replayed open loop)."""
    traj = QuinticTrajectory(robot.motion, x0, x0 + np.r_[0.02 * np.ones(robot.motion.dim),
                                                          0.02 * np.ones(robot.motion.rot_dof)], steps * period)
    # the commands come from the trajectory; the plant that produces them is the own one
    ctl = FeedbackLinearizationController(robot, traj, kp=100, kd=20, winch_mode=mode)
    plant = OwnPlant(robot, mode, 1e-4, disturbance)
    plant.reset(x0)
    cmds = []
    for k in range(steps):
        c = ctl.step(k * period, plant.state())
        cmds.append(c)
        plant.advance(period, c)
    return cmds


def replay(robot, mode, cmds, step, dist, x0):
    """Largest pose difference between the two plants on one command sequence."""
    plants = [make_plant(k, robot, mode, step, dist) for k in ("own", "mujoco")]
    for p in plants:
        p.reset(x0)
    worst = 0.0
    for c in cmds:
        for p in plants:
            p.advance(1e-3, c)
        worst = max(worst, np.abs(plants[0].state().pose - plants[1].state().pose).max())
        np.testing.assert_allclose(plants[0].cable_tensions(), plants[1].cable_tensions(),
                                   atol=1e-4 * robot.cable_stiffness.max() + 1e-9)
    assert np.abs(plants[0].state().pose - x0).max() > 1e-2  # they really moved
    return worst


@pytest.mark.parametrize("name", ["paper_planar", "ipanema2"])
@pytest.mark.parametrize("mode", ["force", "length"])
def test_own_plant_and_mujoco_agree_on_the_same_commands(name, mode):
    """Both plants, open loop on one command sequence (0.3 s), with and without a disturbance.

    Without a disturbance they integrate the same equations with the same RK4 and agree to
    rounding (1e-9 m).  With one, MuJoCo holds ``xfrc_applied`` over each step while the own
    plant evaluates the disturbance at the RK stages: a first-order difference, shown by its
    scaling with the step (a quarter of the step, a quarter of the difference), and below
    5e-5 m at the 1e-4 s step used in the case studies (1% of the paper's 6e-3 m error).
    """
    robot = cdpr.models.load(name)
    x0 = np.array([0.55, 0.55, 0.0]) if name == "paper_planar" else robot.home()
    amp = np.zeros(robot.dof)
    amp[1] = 5.0
    dist = SinusoidDisturbance(amp, 2.0, 0.0, 10.0)
    cmds = recorded_commands(robot, mode, 300, 1e-3, dist, x0)
    assert replay(robot, mode, cmds, 1e-4, None, x0) < 1e-9
    d1 = replay(robot, mode, cmds, 1e-4, dist, x0)
    d4 = replay(robot, mode, cmds, 2.5e-5, dist, x0)
    assert d1 < 5e-5, d1
    assert 3.0 < d1 / d4 < 5.0, (d1, d4)


@pytest.mark.parametrize("name,kp,kd", [("paper_planar", 25.0, 10.0), ("paper_planar", 100.0, 4.0),
                                         ("ipanema2", 64.0, 16.0)])
def test_closed_loop_error_follows_equation_5(name, kp, kd):
    """Ideal force actuation, fast loop: e(t) is the solution of e'' + Kd e' + Kp e = 0."""
    robot = cdpr.models.load(name)
    x0 = robot.home()
    v = np.zeros(robot.dof)
    v[1] = 0.1
    traj = LinearTrajectory(robot.motion, x0, v)
    e0 = np.zeros(robot.dof)
    e0[0], e0[-1] = 0.02, 0.01  # start off the reference in x and in the last rotation/coordinate
    ctl = FeedbackLinearizationController(robot, traj, kp=kp, kd=kd, winch_mode="force")
    plant = OwnPlant(robot, "force", 2e-5)
    res = simulate(ctl, plant, 1.0, 2e-4, initial_pose=x0 - e0)
    assert res.completed and res.solver_failures == 0
    t = res.time
    # analytic solution per coordinate, e(0) = e0, e'(0) = v (the platform starts at rest)
    lam = np.roots([1.0, kd, kp])
    for j in range(robot.dof):
        a0, b0 = e0[j], v[j]
        if np.isclose(lam[0], lam[1]):
            s = lam[0].real
            e = (a0 + (b0 - s * a0) * t) * np.exp(s * t)
        else:
            c2 = (b0 - lam[0] * a0) / (lam[1] - lam[0])
            c1 = a0 - c2
            e = np.real(c1 * np.exp(lam[0] * t) + c2 * np.exp(lam[1] * t))
        # zero-order hold at 5 kHz delays the loop by ~1e-4 s: a 1e-3 relative effect
        np.testing.assert_allclose(res.error[:, j], e, atol=2e-2 * max(abs(a0), abs(b0) / np.sqrt(kp), 1e-3))


@pytest.mark.parametrize("kind", ["own", "mujoco"])
def test_slack_cable_gives_no_force(kind):
    robot = cdpr.models.load("paper_planar")
    x = np.array([0.5, 0.5, 0.0])
    plant = make_plant(kind, robot, "length", 1e-4, ConstantDisturbance(np.array([-60.0, -60.0, 0.0])))
    plant.reset(x)
    L = robot.cable_lengths(x)
    rest = L - 5.0 / robot.cable_stiffness  # 5 N pretension at the start
    cmd = Command(np.full(4, 5.0), rest, "length")
    plant.advance(0.05, cmd)  # a large push toward anchor 1 (0, 0)
    t = plant.cable_tensions()
    Lnow = robot.cable_lengths(plant.state().pose)
    assert Lnow[0] < rest[0]  # cable 1 shorter than its rest length: slack
    assert t[0] == 0.0
    assert t[2] > 5.0  # the opposite cable is stretched
    np.testing.assert_allclose(t[1:], robot.cable_stiffness[1:] * np.maximum(Lnow[1:] - rest[1:], 0), rtol=1e-9)


def test_rk4_order_by_step_halving():
    robot = cdpr.models.load("ipanema2")
    x0 = robot.home()
    x0[:3] += [0.0003, -0.0002, 0.0003]
    x0[3:] = [0.0002, -0.0001, 0.0003]
    # stiff elastic cables (20 kN/m), pretensioned so that none goes slack (a kink in the
    # force law would lower the order): the smooth case the order statement is about
    eq = cdpr.distribute_tensions(robot, robot.home(), cdpr.gravity_term(robot, robot.home()),
                                  tension_min=150.0)  # equilibrium tensions, all at least 150 N
    rest = robot.cable_lengths(robot.home()) - eq.tensions / robot.cable_stiffness
    cmd = Command(eq.tensions, rest, "length")
    finals = []
    for h in [4e-4, 2e-4, 1e-4, 5e-5]:
        p = OwnPlant(robot, "length", h, SinusoidDisturbance(np.array([3.0, 0, 0, 0, 0, 0.5]), 3.0))
        p.reset(x0)
        for _ in range(20):
            p.advance(0.01, cmd)
            assert p.cable_tensions().min() > 0
        s = p.state()
        finals.append(np.concatenate([s.pose, s.twist]))
    d1 = np.abs(finals[0] - finals[1]).max()
    d2 = np.abs(finals[1] - finals[2]).max()
    d3 = np.abs(finals[2] - finals[3]).max()
    assert 10 < d1 / d2 < 24 and 10 < d2 / d3 < 24, (d1, d2, d3)


@pytest.mark.parametrize("name", cdpr.models.list_models())
@pytest.mark.parametrize("kind", ["own", "mujoco"])
def test_every_model_runs_closed_loop_on_both_plants(name, kind):
    robot = cdpr.models.load(name)
    winch = "force"
    if robot.has_sag:  # sagging cables: the own plant in length (or torque) mode only (docs/sag.md)
        with pytest.raises(ValueError, match="sagging"):
            make_plant(kind, robot, "force", 1e-4)
        if kind == "mujoco":
            return
        winch = "length"
    x0 = robot.home()
    end = x0.copy()
    end[: robot.motion.dim] += 0.02
    traj = QuinticTrajectory(robot.motion, x0, end, 0.2)
    ctl = FeedbackLinearizationController(robot, traj, kp=100, kd=20, tension_method="lp", winch_mode=winch)
    res = simulate(ctl, make_plant(kind, robot, winch, 1e-4), 0.3, 1e-3)
    assert res.completed, res.message
    assert res.solver_failures == 0, res.messages
    assert res.position_error.max() < 2e-3


def test_result_save_load_and_plot(tmp_path):
    robot = cdpr.models.load("paper_planar")
    traj = LinearTrajectory(robot.motion, np.array([0.55, 0.5, 0.0]), np.array([0.0, 0.1, 0.0]))
    ctl = FeedbackLinearizationController(robot, traj, kp=25, kd=10, tension_method="lbsc",
                                          tension_options={"sigma_min": 50.0}, winch_mode="length")
    res = simulate(ctl, OwnPlant(robot, "length", 1e-4), 0.1, 1e-3, initial_pose=[0.5, 0.5, 0.0],
                   metadata={"sigma_min": 50.0})
    assert res.lam_min.min() >= 50.0 - 1e-6
    res.save(tmp_path, "case")
    # no temporary left; the robot it ran on beside the log
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.csv", "case.json", "case.robot.yaml"]
    back = SimulationResult.load(tmp_path, "case")
    np.testing.assert_array_equal(back.pose, res.pose)
    np.testing.assert_array_equal(back.commanded, res.commanded)
    assert back.metadata == {"sigma_min": 50.0, "plant": "own", "plant_step": 1e-4, "winch_mode": "length",
                             "wrench_missed_steps": []}
    assert back.robot is not None and cdpr.robot_to_dict(back.robot) == cdpr.robot_to_dict(robot)
    header = (tmp_path / "case.csv").read_text().splitlines()[0].split(",")
    assert header[:7] == ["t", "x", "y", "phi", "x_ref", "y_ref", "phi_ref"]
    fig = res.plot(title="x")
    assert len(fig.axes) == 6  # the 2 x 3 panels of plot_result
    json.loads((tmp_path / "case.json").read_text())


def test_diverging_plant_stops_with_message_and_keeps_log():
    robot = cdpr.models.load("paper_planar")
    traj = LinearTrajectory(robot.motion, np.array([0.5, 0.5, 0.0]), np.zeros(3))
    ctl = FeedbackLinearizationController(robot, traj, kp=25, kd=10)
    plant = OwnPlant(robot, "force", 1e-4, ConstantDisturbance(np.array([1e5, 0.0, 0.0]), start=0.05))
    res = simulate(ctl, plant, 1.0, 1e-3)
    assert not res.completed
    assert any(w in res.message for w in ("longer than physically possible", "NaN", "left the workspace"))
    assert 40 < len(res.time) < 1000


def test_controller_failure_gives_safe_command_and_is_logged():
    robot = cdpr.models.load("paper_planar")
    traj = LinearTrajectory(robot.motion, np.array([0.55, 0.5, 0.0]), np.array([0.0, 0.1, 0.0]))
    ctl = FeedbackLinearizationController(robot, traj, kp=1e6, kd=10)  # huge gain: infeasible wrench
    from cdpr.control import MeasuredState

    cmd = ctl.step(0.0, MeasuredState(np.array([0.3, 0.5, 0.0]), np.zeros(3)))
    assert np.all(cmd.tensions >= robot.tension_min) and np.all(cmd.tensions <= robot.tension_max)
    assert ctl.log.status[0] != 0 and "infeasible" in ctl.log.messages[0]


@pytest.mark.parametrize("method,opts", [("lp", {}), ("lbsc", {"sigma_min": 50.0}), ("lbsc", {"sigma_min": 80.0})])
@pytest.mark.parametrize("mode", ["force", "length"])
def test_compiled_loop_gives_the_same_log_as_the_python_loop(method, opts, mode):
    """Including steps the compiled solver hands back (an unreachable bound, infeasible wrenches)."""
    robot = dataclasses.replace(cdpr.models.load("paper_planar"), tension_max=np.full(4, 60.0))
    # (a 60 N upper limit makes some steps infeasible under the disturbance)
    traj = LinearTrajectory(robot.motion, np.array([0.55, 0.5, 0.0]), np.array([0.0, 0.1, 0.0]))
    dist = SinusoidDisturbance(np.array([0.0, 40.0, 0.0]), 2.0, 0.2, 0.6)
    logs = []
    for compiled in (True, False):
        ctl = FeedbackLinearizationController(robot, traj, kp=100, kd=20, tension_method=method,
                                              tension_options=opts, winch_mode=mode)
        res = simulate(ctl, OwnPlant(robot, mode, 1e-4, dist), 0.8, 1e-3, initial_pose=[0.5, 0.5, 0.0],
                       compiled=compiled)
        logs.append(res)
    a, b = logs
    assert a.completed and b.completed
    np.testing.assert_array_equal(a.status, b.status)
    assert a.messages == b.messages
    for name in ["pose", "twist", "commanded", "actual", "error", "lam_min", "lam_max"]:
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-9, err_msg=name)
    if method == "lbsc" and opts["sigma_min"] == 80.0:
        assert a.solver_failures > 0  # the hand-back path was exercised


def test_measurement_noise_and_delay():
    robot = cdpr.models.load("paper_planar")
    traj = LinearTrajectory(robot.motion, np.array([0.55, 0.5, 0.0]), np.array([0.0, 0.1, 0.0]))

    def run(**kw):
        ctl = FeedbackLinearizationController(robot, traj, kp=100, kd=20, winch_mode="length")
        return simulate(ctl, OwnPlant(robot, "length", 1e-4), 0.5, 1e-3, initial_pose=[0.55, 0.5, 0.0], **kw)

    clean = run()
    noisy = run(noise_std=1e-4, seed=3)
    again = run(noise_std=1e-4, seed=3)
    delayed = run(delay_steps=5)
    np.testing.assert_array_equal(noisy.pose, again.pose)  # seeded: reproducible
    assert 1e-6 < np.abs(noisy.pose - clean.pose).max() < 1e-2
    assert np.abs(delayed.pose - clean.pose).max() > 1e-7
    assert noisy.completed and delayed.completed
    with pytest.raises(ValueError, match="delay_steps must be >= 0"):
        run(delay_steps=-1)


def test_compensation_off_is_honoured_and_lists_are_accepted():
    robot = cdpr.models.load("spatial_point")  # gravity along -z
    traj = QuinticTrajectory(robot.motion, robot.home(), robot.home(), 1.0)
    from cdpr.control import MeasuredState

    on = FeedbackLinearizationController(robot, traj, kp=0, kd=0)
    off = FeedbackLinearizationController(robot, traj, kp=0, kd=0, compensate=False)
    state = MeasuredState(list(robot.home()), [0.0, 0.0, 0.0])
    w_on = robot.structure_matrix(robot.home()) @ on.step(0.0, state).tensions
    w_off = robot.structure_matrix(robot.home()) @ off.step(0.0, state).tensions
    np.testing.assert_allclose(w_on, cdpr.gravity_term(robot, robot.home()), atol=1e-8)
    np.testing.assert_allclose(w_off, 0.0, atol=1e-8)
    r1 = cdpr.models.load("paper_planar")
    t1 = LinearTrajectory(r1.motion, np.array([0.55, 0.5, 0.0]), np.zeros(3))
    ctl = FeedbackLinearizationController(r1, t1, kp=0, kd=0, compensate=False)
    assert not ctl.compiled  # the compiled step always compensates: it must not be used here
