"""The controller with sagging cables (docs/sag.md, "The controller with sag"): on a robot
with massive cables it commands the unstrained lengths whose catenaries pull with its
tensions at the reference, never takes the straight-cable compiled step, and holds a static
pose on the sagging plant where the straight-cable controller cannot."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import cdpr
from cdpr import statics
from cdpr.control import FeedbackLinearizationController, MeasuredState
from cdpr.control.trajectories import LinearTrajectory
from cdpr.dynamics import gravity_term
from cdpr.robot import MOTION_PATTERNS, CableRobot
from cdpr.sim import OwnPlant, simulate


def hanging_robot(mass_per_length: float = 0.5) -> CableRobot:
    """A 20 kg point mass under four cables from the top corners of a 10 x 8 x 6 m frame
    (degree of redundancy 1: ``lp`` has a compiled step on the massless robot)."""
    return CableRobot(name="hang-sag", motion=MOTION_PATTERNS["3T"],
                      anchors=np.array([[0, 0, 6.0], [10, 0, 6], [10, 8, 6], [0, 8, 6]]), attachments=None,
                      cable_stiffness=np.full(4, 3e4), tension_min=1.0, tension_max=1e4, mass=20.0, inertia=None,
                      center_of_mass=None, gravity=np.array([0, 0, -9.81]),
                      cable_mass_per_length=mass_per_length, cable_ea=2e5)


def still(robot: CableRobot, x: np.ndarray) -> LinearTrajectory:
    return LinearTrajectory(robot.motion, np.array(x, dtype=float), np.zeros(robot.dof))


def test_sag_robot_never_takes_the_compiled_step_nor_the_fused_loop():
    x = np.array([4.0, 3.5, 2.0])
    straight, sag = hanging_robot(0.0), hanging_robot(0.5)
    assert FeedbackLinearizationController(straight, still(straight, x), 100.0, 20.0, winch_mode="length").compiled
    c = FeedbackLinearizationController(sag, still(sag, x), 100.0, 20.0, winch_mode="length")
    assert not c.compiled
    with pytest.raises(ValueError, match="no compiled step"):
        c.step_params()
    c.reset()
    assert not c.compiled
    # compiled=True (the default) runs the same step-by-step loop as compiled=False
    runs = [simulate(c, OwnPlant(sag, "length", step=1e-3), 0.05, 0.005, initial_pose=x + 0.01, compiled=flag)
            for flag in (True, False)]
    np.testing.assert_array_equal(runs[0].pose, runs[1].pose)
    np.testing.assert_array_equal(runs[0].commanded, runs[1].commanded)
    # and the fused loop refuses such a plant outright
    from cdpr.sim.runner import _simulate_compiled

    with pytest.raises(ValueError, match="sagging cables"):
        _simulate_compiled(c, OwnPlant(sag, "length", step=1e-3), 2, 0.005, None, {}, 2)


@pytest.mark.parametrize("method", ["lp", "qp"])
def test_rest_lengths_are_the_catenary_lengths_of_the_tensions_at_the_reference(method):
    """One step at the reference: the commanded rest lengths make, by statics.wrench of the
    catenaries there, the wrench the controller asked for, and each cable pulls with its
    commanded tension; the straight l - t/k would not."""
    robot = hanging_robot()
    x = np.array([4.0, 3.5, 2.0])
    c = FeedbackLinearizationController(robot, still(robot, x), 100.0, 20.0, tension_method=method,
                                        winch_mode="length")
    state = MeasuredState(x.copy(), np.zeros(3))
    cmd = c.step(0.0, state)
    w, _ = c.wrench(0.0, state)
    np.testing.assert_allclose(w, gravity_term(robot, x), rtol=1e-12)
    got = statics.cable_statics(robot, x, cmd.rest_lengths)
    assert np.abs(got.wrench - w).max() < 1e-7 * np.linalg.norm(w)
    np.testing.assert_allclose(got.tensions, cmd.tensions, rtol=1e-9)
    straight = robot.cable_lengths(x) - cmd.tensions / robot.cable_stiffness
    assert np.abs(statics.wrench(robot, x, straight) - w).max() > 1.0  # N: the sag matters here
    # the logged stiffness is the sagging robot's at those lengths
    lam = np.linalg.eigvalsh(statics.stiffness(robot, x, cmd.rest_lengths))
    assert c.log.lam_min[-1] == pytest.approx(lam[0], rel=1e-6)


def test_sag_aware_controller_holds_a_static_pose_on_the_sagging_plant():
    """cogiro_steel (8 mm steel wire rope, 0.26 kg/m) at home, length winches, qp: the
    sag-aware controller holds the pose (pose error below 1e-9 m, the plant's tensions the
    commanded ones to 1e-6 N, the plant's cable wrench gravity's to 1e-6 N); the straight
    controller (cogiro_steel_straight, the same cables without mass) on the same plant misses
    the pose by millimetres and the tensions by tens of newtons."""
    sag = cdpr.models.load("cogiro_steel")
    straight = cdpr.models.load("cogiro_steel_straight")
    x = sag.home()
    out = {}
    for robot in (sag, straight):
        c = FeedbackLinearizationController(robot, still(robot, x), 100.0, 20.0, tension_method="qp",
                                            winch_mode="length")
        plant = OwnPlant(sag, "length", step=5e-4)
        res = simulate(c, plant, 0.3, 0.005, initial_pose=x)
        assert res.completed, res.message
        pos = np.linalg.norm(res.error[1:, :3], axis=1).max()
        rot = np.linalg.norm(res.error[1:, 3:], axis=1).max()
        tension = np.abs(res.actual[1:] - res.commanded[1:]).max()
        rest = plant.held_command  # the rest lengths the winches hold now
        wrench = np.abs(statics.wrench(sag, res.pose[-1], rest) - gravity_term(sag, res.pose[-1])).max()
        out[robot.name] = (pos, rot, tension, wrench)
    pos, rot, tension, wrench = out["cogiro_steel"]
    assert pos < 1e-9 and rot < 1e-9 and tension < 1e-6 and wrench < 1e-6
    pos, rot, tension, _ = out["cogiro_steel_straight"]
    assert pos > 5e-4 and tension > 10.0


def test_anchor_tensions_exceed_the_attachments_by_the_weight_of_the_rise():
    """The tensions torque mode's holding torque carries on a sagging robot: the anchor's, which
    exceed the attachment's by the weight of the rise (T_A - T_B = w h up to the strain term)."""
    robot = hanging_robot()
    x = np.array([4.0, 3.5, 2.0])
    c = FeedbackLinearizationController(robot, still(robot, x), 100.0, 20.0, tension_method="qp",
                                        winch_mode="length")
    t = cdpr.distribute_tensions(robot, x, gravity_term(robot, x), method="qp").tensions
    TA = c.anchor_tensions(x, t)
    L0 = c.sag_rest_lengths(x, t)
    rise = robot.anchors[:, 2] - x[2]
    w = robot.cable_mass_per_length * 9.81
    # h = (V L0 + W L0 / 2) / EA + (T_A - T_B) / w: the strain term is below T L0 / EA
    assert np.all(np.abs(TA - t - w * rise) <= w * L0 * (TA / 2e5) * 1.01)
    assert np.all(TA - t > 0.9 * w * rise)


# --- the reproduction's sag studies (cdpr.reproduce.sag) ---------------------------------------------------------
def _fd_lam_min(robot: CableRobot, x: np.ndarray, L0: np.ndarray, h: float = 1e-6) -> float:
    """lambda_min(sym K) of K = -d wrench / dX by central differences of statics.wrench (3T: X the position)."""
    K = np.empty((3, 3))
    for j in range(3):
        d = np.zeros(3)
        d[j] = h
        K[:, j] = -(statics.wrench(robot, x + d, L0) - statics.wrench(robot, x - d, L0)) / (2 * h)
    return float(np.linalg.eigvalsh(0.5 * (K + K.T))[0])


def test_stiffness_study_numbers_are_their_definitions():
    """(b) on the hanging robot: 'believed' is the straight LBSC's own lambda_min (>= the bound),
    'actual' the sagging robot's at the straight controller's lengths by finite differences of
    statics.wrench, 'weightless' the straight elastic cables k = EA / L0 at those lengths, and
    the sag-aware LBSC's lambda_min meets the bound where it succeeds."""
    from cdpr.reproduce.sag import stiffness_study

    sag = hanging_robot(0.5)
    straight = dataclasses.replace(sag, cable_mass_per_length=np.zeros(4))
    poses = np.array([[4.0, 3.5, 2.0], [5.0, 4.0, 2.5]])
    sigma = 800.0
    st = stiffness_study(sag, straight, sigma, poses)
    for k, x in enumerate(poses):
        w = gravity_term(sag, x)
        res = cdpr.distribute_tensions(straight, x, w, method="lbsc", sigma_min=sigma)
        assert res.success and st["straight_status"][k] == "optimal"
        L0 = straight.cable_lengths(x) - res.tensions / straight.cable_stiffness
        assert st["believed"][k] == pytest.approx(res.min_eigenvalue, rel=1e-6) and st["believed"][k] >= sigma - 1e-6
        assert st["actual"][k] == pytest.approx(_fd_lam_min(sag, x, L0), rel=1e-5)
        ks = sag.axial_rigidity / L0  # the weightless cables: straight springs of EA / L0
        elastic = dataclasses.replace(straight, cable_stiffness=ks)
        assert st["weightless"][k] == pytest.approx(_fd_lam_min(elastic, x, L0), rel=1e-5)
        assert st["actual"][k] < st["weightless"][k]  # the sag softens
        assert st["wrench_error_n"][k] == pytest.approx(np.abs(statics.wrench(sag, x, L0) - w).max(), rel=1e-9)
        if st["aware_status"][k] == "optimal":
            assert st["aware_lam_min"][k] >= sigma * (1 - 1e-6)


def test_workspace_study_masks_are_the_sag_methods_answers():
    from cdpr.reproduce.sag import workspace_study

    sag = hanging_robot(0.5)
    straight = dataclasses.replace(sag, cable_mass_per_length=np.zeros(4))
    poses = np.array([[5.0, 4.0, 2.0], [1.0, 1.0, 4.5], [8.5, 1.5, 1.0]])
    st = workspace_study(sag, straight, 800.0, poses)
    assert st["total"] == 3 and st["sag_count"] == sum(st["sag"]) and st["straight_count"] == sum(st["straight"])
    for k, x in enumerate(poses):
        w = gravity_term(sag, x)
        aware = cdpr.distribute_tensions(sag, x, w, method="lbsc", sigma_min=800.0)
        plain = cdpr.distribute_tensions(straight, x, w, method="lbsc", sigma_min=800.0)
        assert st["sag"][k] == aware.success and st["straight"][k] == plain.success
    assert st["weightless_count"] == sum(st["weightless"])


def test_sag_cases_pair_the_controllers_on_one_plant():
    from cdpr.cases import load_case
    from cdpr.reproduce.run import check_reproduction, kernel_family, reproduction_jobs
    from cdpr.reproduce.sag import SAG_CASES, SAG_PAIRS

    for robot, (s_name, a_name) in SAG_PAIRS.items():
        s, a = load_case(s_name), load_case(a_name)
        assert a.robot.name == robot and a.robot.has_sag and a.plant_robot is None
        assert s.robot.name == f"{robot}_straight" and not s.robot.has_sag and s.real_robot.name == robot
        np.testing.assert_array_equal(s.robot.cable_stiffness, a.robot.cable_stiffness)
        np.testing.assert_array_equal(s.robot.anchors, a.robot.anchors)
        assert (s.duration, s.control_period, s.trajectory_spec) == (a.duration, a.control_period, a.trajectory_spec)
        assert kernel_family(s) == "plant robot" and kernel_family(a) == "python loop"
    cases = check_reproduction(names=SAG_CASES)
    assert [j.case for j in reproduction_jobs(cases, [], None, None) if j.case] == SAG_CASES


def test_sag_study_hook_writes_its_figure_and_metrics(tmp_path, monkeypatch):
    """run.py's hook on short runs of the cases, the studies on two poses each: metrics['sag']
    holds the cases in order and the studies; sag.png is a PNG; the report's section states
    the numbers of the metrics."""
    import cdpr.reproduce.run as run
    from cdpr.cases import load_case, run_case
    from cdpr.reproduce import sag as sagmod

    small = {"cogiro_steel": sagmod.SAG_ROBOTS["cogiro_steel"]}
    monkeypatch.setattr(run, "sag_studies", lambda: sagmod.sag_studies(sagmod.line_poses(2), sagmod.grid_poses(2, 1),
                                                                       small))
    metrics: dict = {"sag": {"cases": {}}}
    runs = {}
    for name in reversed(sagmod.SAG_CASES):
        c = load_case(name)
        res = run_case(c, duration=0.05, progress=None)
        runs[name] = res
        metrics["sag"]["cases"][name] = m = sagmod.sag_case_metrics(res, c)
        e = np.linalg.norm(res.error[:, :3], axis=1)
        assert m["max_error_m"] == e.max() and m["final_error_m"] == e[-1]
        assert m["held_error_m"] == e[-1]  # a run shorter than the window: its last step
        assert m["max_tension_error_n"] == np.abs(res.actual[1:] - res.commanded[1:]).max()
    run._sag_study(runs, metrics, tmp_path)
    assert list(metrics["sag"]["cases"]) == sagmod.SAG_CASES
    assert (tmp_path / "sag.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    st = metrics["sag"]["studies"]["cogiro_steel"]
    assert len(st["stiffness"]["believed"]) == 2 and st["workspace"]["total"] == 2
    lines: list[str] = []
    sagmod.sag_section(lines.append, metrics["sag"])
    text = "\n".join(lines)
    assert "## Beyond the paper: sagging cables" in text and "`sag.png`" in text
    m = metrics["sag"]["cases"]["sag_steel_straight"]
    assert f"{m['held_error_m'] * 1e3:.3g} mm" in text
    assert f"{st['stiffness']['believed'][0]:.5g}" in text
    ws = st["workspace"]
    assert f"{ws['straight_count']} poses for the straight model, {ws['sag_count']} with sag" in text


def test_a_reproduction_shortened_below_the_sag_cases_period_runs_one_step_of_them():
    from cdpr.reproduce.run import check_reproduction, reproduction_jobs, sag_duration
    from cdpr.reproduce.sag import SAG_CASES

    cases = check_reproduction(0.001, names=["tracking"] + SAG_CASES)  # one period of the paper's cases
    jobs = {j.case: j for j in reproduction_jobs(cases, [], None, 0.001) if j.case}
    assert jobs["tracking"].steps == 1
    for n in SAG_CASES:
        assert jobs[n].steps == 1 and jobs[n].duration == cases[n].control_period == 0.01
    assert sag_duration(cases[SAG_CASES[0]], None) is None and sag_duration(cases[SAG_CASES[0]], 0.3) == 0.3
    for bad in (0.0, float("inf"), -1.0):
        assert sag_duration(cases[SAG_CASES[0]], bad) == bad or np.isnan(bad)
        with pytest.raises(ValueError):
            check_reproduction(bad, names=SAG_CASES)


def test_after_a_cable_breaks_torque_mode_still_holds_each_sagging_cables_anchor_tension():
    """Torque winches on the hanging robot, one cable broken: the motors still commanded hold,
    at rest on the reference, (r / G) times the anchor tension of their cable (which exceeds the
    commanded attachment tension by about the weight of the rise, as before the failure), and the
    broken cable's motor is off."""
    robot = winch_robot()
    x = np.array([4.0, 3.5, 2.0])
    c = FeedbackLinearizationController(robot, still(robot, x), 100.0, 20.0, tension_method="qp",
                                        winch_mode="torque")
    at_rest = MeasuredState(x, np.zeros(3))
    before = c.step(0.0, at_rest)
    c.lose_cable(0, "cable_break", 0.0)
    cmd = c.step(0.01, at_rest)
    assert cmd.torques is not None and before.torques is not None
    assert cmd.torques[0] == 0.0
    r, G = robot.winches[0, 0], robot.winches[0, 1]
    rise = robot.anchors[:, 2] - x[2]
    w = robot.cable_mass_per_length * 9.81
    for command in (before, cmd):
        held = command.torques * G / r  # the tension each drum holds
        live = slice(1, 4) if command is cmd else slice(0, 4)
        L0 = c.sag_rest_lengths(x, np.maximum(command.tensions, robot.tension_min))
        excess = held[live] - command.tensions[live]
        # T_A - T_B = w h up to the strain term (below T L0 / EA): not the attachment tension
        assert np.all(np.abs(excess - w[live] * rise[live]) <= w[live] * L0[live] * held[live] / 2e5 * 1.01), excess
        assert np.all(excess > 0.9 * w[live] * rise[live])


def winch_robot(mass_per_length: float = 0.5) -> CableRobot:
    """The hanging robot on torque winches (drum 5 cm, gear 20, 50 N m: 20 kN of drive)."""
    winch = [0.05, 20.0, 1e-4, 1e-3, 0.0, 50.0, 300.0, 4096.0]  # r m, G, J, b, tau_c, tau_max, omega_max, counts
    return dataclasses.replace(hanging_robot(mass_per_length), winches=np.tile(winch, (4, 1)))


def test_torque_winches_on_sagging_cables_hold_and_a_length_mode_robot_survives_a_break():
    """Closed loop on the sagging own plant: torque winches bring the platform from 10 mm off
    back to its reference (the plant starts with its cables holding the weight, docs/sag.md);
    in length mode a cable breaking at 0.3 s leaves the three others holding it."""
    from cdpr.sim.events import CableEvent

    x = np.array([4.0, 3.5, 2.0])
    robot = winch_robot()
    c = FeedbackLinearizationController(robot, still(robot, x), 25.0, 10.0, tension_method="qp", winch_mode="torque")
    res = simulate(c, OwnPlant(robot, "torque", 5e-5), 1.0, 0.001, initial_pose=x + np.array([0.01, 0.0, 0.0]))
    err = np.linalg.norm(res.pose - x, axis=1)
    assert res.completed and err[-1] < 1e-3 and err.max() < 0.0105, (err[-1], err.max())
    sagging = hanging_robot()
    c = FeedbackLinearizationController(sagging, still(sagging, x), 100.0, 20.0, tension_method="qp",
                                        winch_mode="length")
    res = simulate(c, OwnPlant(sagging, "length", 1e-4), 0.6, 0.01, initial_pose=x,
                   events=[CableEvent(0.3, 2, "cable_break")])
    assert res.completed and np.abs(res.pose - x).max() < 1e-5
    assert np.all(res.commanded[-1][[0, 1, 3]] > robot.tension_min[[0, 1, 3]]) and res.actual[-1][2] == 0.0
