"""The MuJoCo plant with sagging cables as lumped-mass chains (cdpr.sim.mujoco_chain,
docs/sag.md "The MuJoCo plant with sagging cables"): a hanging chain settles on the elastic
catenary, CoGiRo with steel ropes holds at home with the qp tensions, the sag-aware controller
tracks on it as on the own plant while the straight one shows the sag's error, bad input is
refused.  Runtime about 1.5 min on the 2-core development machine (the closed loops most of it)."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

import cdpr
from cdpr import catenary
from cdpr.cases import load_case, run_case
from cdpr.control import Command
from cdpr.dynamics import gravity_term
from cdpr.sim import make_plant
from cdpr.sim.mujoco_chain import ChainCables, MujocoChainPlant, hanging_chain_mjcf

G = np.array([0.0, 0.0, -9.81])


@pytest.mark.parametrize("stretch", [1.0, 1.02, 1.15], ids=["taut", "moderate", "deep"])
def test_a_hanging_chain_settles_on_the_elastic_catenary(stretch):
    """An 8 mm steel rope (0.26 kg/m, EA 2.9 MN) between B and A 10 m apart horizontally and
    3 m up, of L0 the chord (taut: the sag is its own weight's), 2 % and 15 % longer; settled
    from the chord (strong drag: it changes nothing at rest): each node on the catenary at its
    s_k to 1 % of the sag, the end forces at B and A the catenary's to 1 %."""
    mu, EA, N = 0.26, 2.9e6, 10
    B, A = np.array([0.0, 0.0, 1.0]), np.array([8.0, 6.0, 4.0])
    chord = float(np.linalg.norm(A - B))
    L0 = stretch * chord
    w = mu * 9.81
    drag = 0.2
    xml = hanging_chain_mjcf(A, B, L0, mu, EA, G, segments=N, timestep=1e-4, drag_time=drag)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    chains = ChainCables(model, np.array([0]), np.array([mu]), np.array([EA]), N, G, drag, planar=False)
    chains.set_lengths(model, np.array([L0]))
    assert model.opt.timestep * chains.omega_max(np.array([L0])) <= 1.0
    mujoco.mj_step(model, data, nstep=60000)  # 6 s: 30 drag times
    mujoco.mj_forward(model, data)
    assert np.abs(data.qvel).max() < 1e-4
    lh = float(np.linalg.norm((A - B)[:2]))
    sol = catenary.solve(lh, float(A[2] - B[2]), L0, w, EA)
    assert sol.success
    e_h = np.r_[(A - B)[:2] / lh, 0.0]
    ref = catenary.shape(sol.H, sol.V, L0, w, EA, points=N + 1)
    expect = B + ref[:, 1:2] * e_h + ref[:, 2:3] * np.array([0.0, 0.0, 1.0])
    u = (A - B) / chord
    off = expect - B - np.outer((expect - B) @ u, u)
    sag = float(np.linalg.norm(off, axis=1).max())
    nodes = chains.node_positions(data)[0]
    err = float(np.linalg.norm(nodes - expect[1:-1], axis=1).max())
    assert err < 0.01 * sag, (err, sag)
    at_b, at_a = chains.end_forces(model, data)
    f_b = sol.H * e_h + sol.V * np.array([0.0, 0.0, 1.0])
    f_a = sol.H * e_h + (sol.V + w * L0) * np.array([0.0, 0.0, 1.0])  # the anchor on the cable, negated: toward A
    np.testing.assert_allclose(at_b[0], f_b, atol=0.01 * np.linalg.norm(f_b))
    np.testing.assert_allclose(at_a[0], f_a, atol=0.01 * np.linalg.norm(f_a))
    # and the chain is not the straight cable: the sag is there (> 2 cm at the taut span)
    assert sag > 0.02


def qp_hold(robot, x):
    res = cdpr.distribute_tensions(robot, x, gravity_term(robot, x), method="qp")
    assert res.success
    return res.tensions, res.unstrained_lengths


def test_cogiro_steel_holds_at_home_with_the_qp_lengths():
    """cogiro_steel at home, the rest lengths statics.unstrained_lengths gives for the qp
    tensions that hold its weight, 1 s: the platform stays within 0.2 mm and 0.2 mrad (measured
    about 0.07 mm: the chains start on the catenary, a few 1e-3 of the sag off their own
    equilibrium), the tensions at the attachments are the qp ones to 2 % (measured 1 %)."""
    robot = cdpr.models.load("cogiro_steel")
    x = robot.home()
    t, L0 = qp_hold(robot, x)
    plant = make_plant("mujoco", robot, "length", 5e-4)
    assert isinstance(plant, MujocoChainPlant) and plant.substeps >= 1
    np.testing.assert_allclose(plant.rest_lengths(), L0, rtol=1e-12)  # held from the reset on
    cmd = Command(t, L0, "length")
    drift = 0.0
    for _ in range(20):
        plant.advance(0.05, cmd)
        drift = max(drift, float(np.abs(plant.state().pose[:3] - x[:3]).max()))
        assert np.abs(plant.state().pose[3:] - x[3:]).max() < 2e-4
    assert drift < 2e-4
    np.testing.assert_allclose(plant.cable_tensions(), t, rtol=0.02)
    # the anchors carry the cables' weight besides: T_A > T_B by about w times the rise
    assert np.all(plant.anchor_tensions() > plant.cable_tensions())
    # a broken cable pulls nothing at once; its chain stays on its anchor (within its length of it)
    plant.fail_cable(0, "cable_break")
    plant.advance(0.05, cmd)
    assert plant.cable_tensions()[0] == 0.0
    reach = np.linalg.norm(plant.node_positions()[0] - robot.anchors[0], axis=1)
    assert np.all(reach < 1.01 * L0[0]) and np.abs(plant.state().pose[:3] - x[:3]).max() < 0.05


def _tracking(case, plant):
    res = run_case(case, plant=plant)
    assert res.completed, res.message
    err = np.abs(res.position_error)
    return float(err.max()), float(np.sqrt(np.mean(err ** 2))), float(err[res.window(*case.metrics_window)].max())


def test_closed_loop_on_the_chains_as_on_the_own_plant():
    """sag_steel_aware shortened to its 2 s motion (the 2 m line), sag-aware controller: on the
    chain plant the run completes and the tracking errors are of the own plant's size (measured
    on the full 3 s case: max 8.8 mm against 12.0 mm, rms 4.6 mm against 6.0 mm; the chain
    plant's winch moves through the period, centred on the command, where the own plant holds
    it, hence a little less lag)."""
    case = load_case("sag_steel_aware")
    short = dataclasses.replace(case, duration=2.0, metrics_window=(1.5, 2.0))
    own = _tracking(short, "own")
    chain = _tracking(short, "mujoco")
    assert 0.5 < chain[0] / own[0] < 2.0 and 0.5 < chain[1] / own[1] < 2.0, (own, chain)


def test_the_straight_controller_shows_the_sag_on_the_chains():
    """Holding cogiro_steel's start pose of the sag cases (x = -1 m, z = 2 m) for 1 s: the
    straight-cable controller (cogiro_steel_straight, l - t/k) on the chain plant misses it by
    millimetres as on the own plant (within 30 % of it), the sag-aware one by the chains'
    discretisation only (below 0.2 mm)."""
    from cdpr.control import FeedbackLinearizationController
    from cdpr.control.trajectories import LinearTrajectory
    from cdpr.sim import simulate

    sag, straight = cdpr.models.load("cogiro_steel"), cdpr.models.load("cogiro_steel_straight")
    x = np.array([-1.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    out = {}
    for ctl_robot, kind in ((straight, "own"), (straight, "mujoco"), (sag, "mujoco")):
        ctl = FeedbackLinearizationController(ctl_robot, LinearTrajectory(sag.motion, x, np.zeros(6)), 100.0, 20.0,
                                              tension_method="qp", winch_mode="length")
        res = simulate(ctl, make_plant(kind, sag, "length", 5e-4), 1.0, 0.01, initial_pose=x)
        assert res.completed, res.message
        out[ctl_robot.name, kind] = float(np.linalg.norm(res.error[-1, :3]))
    own, chain = out["cogiro_steel_straight", "own"], out["cogiro_steel_straight", "mujoco"]
    assert own > 1e-3 and abs(chain / own - 1.0) < 0.3, out
    assert out["cogiro_steel", "mujoco"] < 2e-4, out


def test_refusals_name_what(tmp_path):
    sag = cdpr.models.load("cogiro_steel")
    with pytest.raises(ValueError, match="'length' winches only.*'force'"):
        MujocoChainPlant(sag, "force")
    with pytest.raises(ValueError, match="'length' winches only.*'torque'"):
        make_plant("mujoco", sag, "torque", 5e-4)
    with pytest.raises(ValueError, match="no cable with mass"):
        MujocoChainPlant(cdpr.models.load("cogiro_steel_straight"), "length")
    for bad in (1, 2.5, True, "10"):
        with pytest.raises(ValueError, match="segments"):
            MujocoChainPlant(sag, "length", 5e-4, segments=bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="drag_time"):
        MujocoChainPlant(sag, "length", 5e-4, drag_time=0.0)
    with pytest.raises(ValueError, match="plant step"):
        MujocoChainPlant(sag, "length", -1.0)
    plant = MujocoChainPlant(sag, "length", 5e-4)
    t, L0 = qp_hold(sag, sag.home())
    with pytest.raises(ValueError, match="rest_lengths.*cable 2"):
        plant.advance(0.01, Command(t, np.where(np.arange(8) == 2, -1.0, L0), "length"))
    with pytest.raises(ValueError, match="whole number of plant steps"):
        plant.advance(0.0102, Command(t, L0, "length"))
    # a case file may name the MuJoCo plant for a sagging robot
    text = (load_case.__globals__["case_path"]("sag_steel_aware")).read_text()
    f = tmp_path / "chain.yaml"
    f.write_text(text.replace("plant: {type: own,", "plant: {type: mujoco,"))
    case = load_case(f)
    assert case.plant == "mujoco"


def planar_mixed_robot():
    """A 10 kg planar (1R2T) platform under four cables from the top of a 6 x 4 m frame, gravity
    along -y in the plane; cables 0 and 2 of 0.3 kg/m (EA 1e5 N), 1 and 3 massless (3e4 N/m)."""
    from cdpr.robot import MOTION_PATTERNS, CableRobot

    return CableRobot(name="planar-mixed", motion=MOTION_PATTERNS["1R2T"],
                      anchors=np.array([[0.0, 4.0], [6.0, 4.0], [6.0, 3.0], [0.0, 3.0]]),
                      attachments=np.array([[-0.2, 0.1], [0.2, 0.1], [0.2, -0.1], [-0.2, -0.1]]),
                      cable_stiffness=np.full(4, 3e4), tension_min=5.0, tension_max=2e3, mass=10.0,
                      inertia=np.array([[0.2]]), center_of_mass=np.zeros(2), gravity=np.array([0.0, -9.81]),
                      cable_mass_per_length=np.array([0.3, 0.0, 0.3, 0.0]), cable_ea=np.array([1e5, 0, 1e5, 0]))


def test_a_planar_robot_mixing_chains_and_straight_cables_holds_and_feels_a_push():
    """Planar, two chains (2-slide nodes in the plane) and two straight tendons: at the qp
    lengths the platform stays within 0.5 mm over 0.5 s and the tensions are the qp ones to 3 %
    (measured 2.2 %: these cables sag deeply, 40-50 N on 0.3 kg/m, and the chains, started on the
    catenary, still swing); a constant 20 N push along +x moves it along +x."""
    robot = planar_mixed_robot()
    x = np.array([3.0, 1.5, 0.0])
    t, L0 = qp_hold(robot, x)
    plant = make_plant("mujoco", robot, "length", 2e-4)
    assert isinstance(plant, MujocoChainPlant)
    plant.reset(x)
    assert plant.node_positions().shape == (2, 9, 3) and np.all(plant.node_positions()[..., 2] == 0.0)
    cmd = Command(t, L0, "length")
    for _ in range(50):
        plant.advance(0.01, cmd)
    assert np.abs(plant.state().pose - x).max() < 5e-4
    np.testing.assert_allclose(plant.cable_tensions(), t, rtol=0.03)
    from cdpr.sim import ConstantDisturbance

    pushed = MujocoChainPlant(robot, "length", 2e-4, ConstantDisturbance(np.array([20.0, 0.0, 0.0])))
    pushed.reset(x)
    for _ in range(5):
        pushed.advance(0.01, cmd)
    plant.reset(x)
    for _ in range(5):
        plant.advance(0.01, cmd)
    assert pushed.state().pose[0] - plant.state().pose[0] > 1e-5
