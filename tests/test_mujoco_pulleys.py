"""The MuJoCo plant's physical pulleys (issue 20; docs/pulleys.md, "In the MuJoCo plant").

Each cable over a pulley is a tendon that MuJoCo wraps over a wheel (a cylinder geom) on a
swivelling body, through a cable guide; these tests bind what MuJoCo computes to the pulley
model of :mod:`cdpr.pulleys`: the lengths, the forces on the platform, the swivel's and the
guide's equilibrium (zero moment, a minimum of the length, with the stiffness derived in the
docs), the co-simulation against the own plant, a static equilibrium and the MJCF export.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

import cdpr  # noqa: E402
from cdpr.control import Command, FeedbackLinearizationController, QuinticTrajectory  # noqa: E402
from cdpr.pulleys import pulley_geometry  # noqa: E402
from cdpr.robot import perturb_pose, pose_arrays  # noqa: E402
from cdpr.sim import SinusoidDisturbance, make_plant, robot_to_mjcf, simulate  # noqa: E402
from cdpr.sim.mjcf import GUIDE, PLANAR_WRAP_MAX, home_qpos, mjcf_pulleys, pulley_joint_state  # noqa: E402
from cdpr.sim.mujoco_plant import MujocoPlant  # noqa: E402
from conftest import random_pose, random_robot, with_pulleys  # noqa: E402


def pulley_robot(rng: np.random.Generator, motion: str):
    """A seeded random robot with pulleys (conftest) MuJoCo can load: a 3R3T platform gets an
    inertia whose principal moments satisfy the triangle inequality (MuJoCo refuses others)."""
    robot = with_pulleys(rng, random_robot(rng, motion))
    if motion == "3R3T":
        Q = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        robot = dataclasses.replace(robot, inertia=Q @ np.diag(rng.uniform(0.2, 0.3, 3)) @ Q.T)
    return robot


def attachment_points(robot, pose) -> np.ndarray:
    """B = p + R b (n, d) at one pose (array form or :class:`~cdpr.robot.Pose`)."""
    p, R, _ = pose_arrays(robot, pose)
    return p[0] + robot.attachments @ R[0].T


def geometry(robot, pose):
    return pulley_geometry(robot.anchors, robot.pulley_axes, robot.pulley_radii, attachment_points(robot, pose),
                           robot.length_offsets)


def plant_poses(rng, robot, count, tries=400):
    """Up to ``count`` random poses the MuJoCo plant takes (planar: no wrap beyond
    ``PLANAR_WRAP_MAX``), from at most ``tries`` draws (see :func:`plant_robot`)."""
    out = []
    for _ in range(tries):
        if len(out) == count:
            break
        x = random_pose(rng, robot)
        if robot.motion.dim == 3 or np.all(geometry(robot, x).wrap_angles[0] <= PLANAR_WRAP_MAX):
            out.append(x)
    return out


def plant_robot(rng, motion, count):
    """A seeded random pulley robot (:func:`pulley_robot`) and ``count`` poses its MuJoCo plant
    takes: robots are drawn until one has them."""
    for _ in range(50):
        robot = pulley_robot(rng, motion)
        poses = plant_poses(rng, robot, count)
        if len(poses) == count:
            return robot, poses
    raise AssertionError(f"no seeded {motion} pulley robot with {count} poses its MuJoCo plant takes")


def cable_lengths_in_mujoco(plant: MujocoPlant) -> np.ndarray:
    """The tendons' lengths less the straight part before each pulley, plus the length offsets."""
    return plant.data.ten_length - plant._pulleys.upstream + plant.robot.length_offsets


MOTIONS = ["3T", "3R3T", "2T", "1R2T"]


@pytest.mark.parametrize("motion", MOTIONS)
def test_tendon_lengths_and_forces_are_the_pulley_models(motion):
    """At random poses of seeded random pulley robots, with the swivels and guides where the
    model puts them (``reset``): each tendon's length (less the upstream part, plus the length
    offset) is ``robot.cable_lengths`` (measured: below 1e-11 m; the sites are written to 12
    digits), and the generalised force of a unit tension (``qfrc_actuator``, one cable at a
    time) is the structure matrix's column on the platform and 0 on every swivel and guide
    hinge: the model's swivel and wrap angles are their equilibrium."""
    rng = np.random.default_rng(2001 + MOTIONS.index(motion))
    worst_length = worst_column = worst_hinge = 0.0
    for _ in range(4):
        robot, poses = plant_robot(rng, motion, 3)
        plant = MujocoPlant(robot, "force")
        m, nq = robot.dof, plant._nq
        assert plant.model.nq == nq + plant._pulleys.n_joints and plant.model.nv == m + plant._pulleys.n_joints
        for x in poses:
            plant.reset(x)
            np.testing.assert_allclose(plant.state().pose, x, rtol=0, atol=1e-14)
            worst_length = max(worst_length, np.abs(cable_lengths_in_mujoco(plant) - robot.cable_lengths(x)).max())
            AT = robot.structure_matrix(x)
            _, R, _ = pose_arrays(robot, x)
            for i in range(robot.n_cables):
                plant.data.ctrl[:] = 0.0
                plant.data.ctrl[i] = 1.0  # a pull of 1 N
                mujoco.mj_forward(plant.model, plant.data)
                q = plant.data.qfrc_actuator.copy()
                platform = q[:m].copy()
                if motion == "3R3T":  # the free joint's moment is in the body frame
                    platform[3:] = R[0] @ platform[3:]
                worst_column = max(worst_column, np.abs(platform - AT[:, i]).max())
                worst_hinge = max(worst_hinge, np.abs(q[m:]).max(initial=0.0))
    assert worst_length < 1e-9, worst_length
    assert worst_column < 1e-9, worst_column  # N per N of tension, N m per N
    assert worst_hinge < 1e-10, worst_hinge  # N m per N of tension


@pytest.mark.parametrize("motion", ["3T", "3R3T"])
def test_swivel_and_guide_equilibria_are_length_minima_with_the_derived_stiffness(motion):
    """Turning a swivel by ``d`` or a guide by ``g`` off the model's angles lengthens its tendon
    by ``k d^2 / 2`` with the stiffness derived in docs/pulleys.md: ``rho_B rho_S / |B - S|``
    for the swivel (B and the guide S turning apart about the axis) and ``G (1 + G / |B - S|)``
    for the guide (G the guide distance from the exit point C): the equilibria are minima, so
    the tension turns the wheel after the cable (a cylinder alone would not: docs)."""
    rng = np.random.default_rng(2011 if motion == "3T" else 2012)
    checked = 0
    for _ in range(3):
        robot, poses = plant_robot(rng, motion, 3)
        plant = MujocoPlant(robot, "force")
        lay = mjcf_pulleys(robot)
        for x in poses:
            geo = geometry(robot, x)
            B = attachment_points(robot, x)
            for j, i in enumerate(lay.cables):
                r = robot.pulley_radii[i]
                G = np.sqrt(GUIDE ** 2 - 1.0) * r
                S = geo.exit_points[0, i] - G * geo.units[0, i]  # the guide, on the free segment
                e = geo.swivel[0, i]
                rho_B = (B[i] - robot.anchors[i]) @ e
                rho_S = (S - robot.anchors[i]) @ e
                free = np.linalg.norm(B[i] - S)
                stiff = {0: rho_B * rho_S / free, 1: G * (1.0 + G / free)}
                for which, k in stiff.items():
                    for delta in (1e-3, -1e-3):
                        plant.reset(x)
                        L0 = plant.data.ten_length[i]
                        plant.data.qpos[plant._nq + 2 * j + which] += delta
                        mujoco.mj_forward(plant.model, plant.data)
                        rise = plant.data.ten_length[i] - L0
                        assert rise > 0.0, (i, which, rise)
                        np.testing.assert_allclose(rise, 0.5 * k * delta ** 2, rtol=5e-3, atol=1e-14)
                        checked += 1
    assert checked >= 40


def test_hinge_rates_at_reset_follow_the_models_angles():
    """``reset`` with a twist starts each swivel and guide at the rates of the model's swivel and
    wrap angles (central differences of the angles along the twist), so a moving start does
    not kick the wheels."""
    rng = np.random.default_rng(2021)
    for motion in ("3T", "3R3T"):
        robot = pulley_robot(rng, motion)
        x = random_pose(rng, robot)
        v = rng.normal(size=robot.dof) * 0.3
        q, qd = pulley_joint_state(robot, x, v)
        h = 1e-6
        ahead, behind = perturb_pose(robot.motion, x, h * v), perturb_pose(robot.motion, x, -h * v)
        k = mjcf_pulleys(robot).cables
        fd = np.empty_like(qd)
        fd[0::2] = (geometry(robot, ahead).swivel_angles[0, k] - geometry(robot, behind).swivel_angles[0, k]) / (2 * h)
        fd[1::2] = (geometry(robot, ahead).wrap_angles[0, k] - geometry(robot, behind).wrap_angles[0, k]) / (2 * h)
        np.testing.assert_allclose(qd, fd, rtol=1e-6, atol=1e-8)
        plant = MujocoPlant(robot, "force")
        plant.reset(x, v)
        np.testing.assert_allclose(plant.data.qpos[plant._nq:], q, rtol=0, atol=0)
        np.testing.assert_allclose(plant.data.qvel[robot.dof:], qd, rtol=0, atol=0)
        np.testing.assert_allclose(plant.state().twist, v, rtol=0, atol=1e-14)


def _closed_loop(robot, kind, mode, disturbance, step=1e-4):
    x0 = robot.home()
    end = x0.copy()
    end[: robot.motion.dim] += 0.05
    traj = QuinticTrajectory(robot.motion, x0, end, 0.3)
    ctl = FeedbackLinearizationController(robot, traj, kp=100, kd=20, tension_method="lp", winch_mode=mode)
    res = simulate(ctl, make_plant(kind, robot, mode, step, disturbance), 0.4, 1e-3)
    assert res.completed and res.solver_failures == 0, res.message
    return res


@pytest.mark.parametrize("name", ["ipanema2", "spatial_point", "paper_planar"])
@pytest.mark.parametrize("mode", ["force", "length"])
def test_own_plant_and_mujoco_agree_with_pulleys(name, mode):
    """A zoo robot with seeded random pulleys, the pulley model's controller tracking a 5 cm
    move for 0.4 s on both plants, without and with a disturbance: the peak position errors
    agree to 5 % and the two runs' poses to 5 % of the peak error.  The differences are the
    swivels' and guides' small lag behind the cable in MuJoCo (the own plant's pulleys follow
    the cable exactly).  On the planar robot an attachment point crosses a pulley's axis behind
    its anchor, where the model's pulley flips and the cable direction jumps: MuJoCo flips the
    wheel at the crossing, in a step split there, and the own plant's RK4 steps across the jump
    (1e-4 s: 6.7e-6 m from its own 1e-6 s run, where MuJoCo's is 4.8e-9 m), so the own plant
    runs at 1e-5 s there (6.1e-7 m).  Measured: peaks 0.00007 % to 2.3 % apart."""
    rng = np.random.default_rng(2031)
    robot = with_pulleys(rng, cdpr.models.load(name))
    amp = np.zeros(robot.dof)
    amp[1] = 5.0
    for dist in (None, SinusoidDisturbance(amp, 2.0, 0.0, 10.0)):
        own = _closed_loop(robot, "own", mode, dist, 1e-5 if robot.motion.dim == 2 else 1e-4)
        muj = _closed_loop(robot, "mujoco", mode, dist)
        peak_own, peak_muj = own.position_error.max(), muj.position_error.max()
        assert peak_own > 1e-5  # it really tracked something
        assert abs(peak_muj - peak_own) <= 0.05 * peak_own, (peak_own, peak_muj)
        diff = np.abs(own.pose - muj.pose).max()
        assert diff <= 0.05 * peak_own, (diff, peak_own)


def test_planar_wheel_flips_where_its_attachment_point_crosses_the_axis():
    """The paper's robot with the seeded random pulleys of the test above, whose cable 1 crosses
    its pulley's axis behind the anchor (the model's pulley flips there and the cable direction
    jumps): MuJoCo at 1e-4 s steps, the wheel flipped in a step split at the crossing, follows
    the own plant converged (1e-6 s steps) to 1e-7 m (measured 4.8e-9 m; the own plant at
    2e-6 s is 4.1e-8 m from it).  Flipping at the end of the control period instead was
    measured 1.1e-4 m off."""
    rng = np.random.default_rng(2031)
    robot = with_pulleys(rng, cdpr.models.load("paper_planar"))
    fine = _closed_loop(robot, "own", "force", None, 1e-6)
    sides = np.array([geometry(robot, x).swivel_angles[0] for x in fine.pose[::10]])
    k = mjcf_pulleys(robot).cables
    assert np.any(sides[:, k] != sides[0, k])  # a pulley flips in the run
    behind = [(geometry(robot, x).wrap_angles[0, k] > np.pi)[np.flatnonzero(sides[j, k] != sides[j + 1, k])]
              for j, x in enumerate(fine.pose[::10][:-1]) if np.any(sides[j, k] != sides[j + 1, k])]
    assert all(np.all(b) for b in behind)  # behind the anchor
    muj = _closed_loop(robot, "mujoco", "force", None)
    assert np.abs(muj.pose - fine.pose).max() < 1e-7


@pytest.mark.parametrize("name", ["pulleys_spatial_pulleys", "pulleys_tracking_point"])
def test_shipped_pulley_cases_agree_on_both_plants(name):
    """The pulley study's cases (plant.robot with pulleys: IPAnema 2 controlled with the pulley
    model, the paper's robot controlled with point anchors) run for 1 s on the own plant and on
    MuJoCo: the peak position errors in the metrics window agree to 5 % and the poses to 5 % of
    that peak, the tensions to 1 % of their peak.  Measured over the full 2 s: peaks 0.0012 %
    apart (IPAnema 2) and equal (the paper's robot), poses 1.5e-7 m and 2e-15 m apart."""
    from cdpr.cases import load_case, run_case

    case = load_case(name)
    start = case.metrics_window[0]
    own, muj = (run_case(case, plant=kind, duration=1.0) for kind in ("own", "mujoco"))
    assert own.completed and muj.completed, (own.message, muj.message)
    window = own.window(start, 1.0)
    peak_own, peak_muj = own.position_error[window].max(), muj.position_error[window].max()
    assert peak_own > 1e-5
    assert abs(peak_muj - peak_own) <= 0.05 * peak_own, (peak_own, peak_muj)
    assert np.abs(own.pose - muj.pose).max() <= 0.05 * peak_own
    assert np.abs(own.actual - muj.actual).max() <= 0.01 * np.abs(own.actual).max()
    if own.motion == "1R2T":  # fixed wheels that no attachment point crosses: exact, as without pulleys
        assert np.abs(own.pose - muj.pose).max() < 1e-9


@pytest.mark.parametrize("motion", ["3T", "3R3T", "1R2T"])
def test_static_equilibrium_at_the_models_rest_lengths(motion):
    """The platform held by length-mode winches at the rest lengths the pulley model gives for
    equilibrium tensions (at least 20 N) stays at the pose for 0.3 s, and the swivels and
    guides stay at the model's angles (measured: below 1e-9 m; 1.3e-9 rad on the stiffest
    3R3T swivel, where MuJoCo's equilibrium rounds a moment of a few 1e-9 N m per N)."""
    rng = np.random.default_rng(2041 + ["3T", "3R3T", "1R2T"].index(motion))
    for _ in range(20):
        robot = with_pulleys(rng, random_robot(rng, motion, cdpr.robot.MOTION_PATTERNS[motion].dof + 3))
        if motion == "3R3T":
            robot = dataclasses.replace(robot, inertia=np.diag([0.2, 0.25, 0.3]))
        poses = plant_poses(rng, robot, 1)
        if not poses:
            continue
        x = poses[0]
        eq = cdpr.distribute_tensions(robot, x, cdpr.gravity_term(robot, x), tension_min=20.0)
        if eq.success:
            break
    else:  # pragma: no cover - the seeds give feasible robots
        pytest.fail("no seeded robot holds its platform")
    rest = robot.cable_lengths(x) - eq.tensions / robot.cable_stiffness
    plant = MujocoPlant(robot, "length")
    plant.reset(x)
    cmd = Command(eq.tensions, rest, "length")
    for _ in range(30):
        plant.advance(1e-2, cmd)
    s = plant.state()
    np.testing.assert_allclose(s.pose, x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(s.twist, 0.0, rtol=0, atol=1e-8)
    np.testing.assert_allclose(plant.cable_tensions(), eq.tensions, rtol=1e-7)
    q, _ = pulley_joint_state(robot, x)
    np.testing.assert_allclose(plant.data.qpos[plant._nq:], q, rtol=0, atol=1e-8)


def test_a_pose_the_pulleys_cannot_take_is_refused_by_name():
    """Reset to a pose where an attachment point is on a swivel axis (spatial, planar):
    ``ValueError`` naming the cable, and the plant is left as it was."""
    rng = np.random.default_rng(2051)
    robot = pulley_robot(rng, "3T")
    i = int(mjcf_pulleys(robot).cables[0])
    plant = MujocoPlant(robot, "force")
    before = plant.data.qpos.copy()
    on_axis = robot.anchors[i] + 1.0 * robot.pulley_axes[i]  # a point mass: B = p
    with pytest.raises(ValueError, match=f"cable {i}'s pulley: singular"):
        plant.reset(on_axis)
    np.testing.assert_array_equal(plant.data.qpos, before)
    planar = pulley_robot(rng, "2T")
    j = int(mjcf_pulleys(planar).cables[0])
    A, a = planar.anchors[j], planar.pulley_axes[j]
    e = geometry(planar, planar.home()).swivel[0, j]
    behind = A - 1.0 * a + 1e-13 * e - planar.attachments[j]  # B_j on the axis, behind the pulley
    with pytest.raises(ValueError, match=f"cable {j}'s pulley: singular"):
        MujocoPlant(planar, "force").reset(behind)


def test_leaving_the_poses_the_pulleys_represent_ends_the_run_by_name():
    """A planar attachment point that crosses its pulley's axis flips the wheel over to its side
    (MuJoCo's lengths are the model's after the control period; a reset there places it so).
    A run that takes an attachment point where the MJCF's pulleys are not the model (a planar
    wrap beyond ``PLANAR_WRAP_MAX``; closer to a swivelling wheel's exit point than twice the
    cable guide's distance) ends as :class:`PlantDiverged` naming the cable, as the own plant's
    does where the pulley model has no answer; ``reset`` refuses the same poses (``ValueError``)."""
    from cdpr.sim import PlantDiverged

    rng = np.random.default_rng(2052)
    planar, _ = plant_robot(rng, "2T", 1)
    j = int(mjcf_pulleys(planar).cables[0])
    A, a = planar.anchors[j], planar.pulley_axes[j]
    side = np.array([-a[1], a[0]])
    home_side = np.sign((attachment_points(planar, planar.home())[j] - A) @ side)
    across = A + 1.0 * a - home_side * 0.2 * side - planar.attachments[j]  # B_j in front of the pulley, across
    geo_home, geo = geometry(planar, planar.home()), geometry(planar, across)
    k = mjcf_pulleys(planar).cables
    flipped = [int(i) for i in k if geo.swivel_angles[0, i] != geo_home.swivel_angles[0, i] or geo.status[0, i]]
    assert j in flipped
    plant = MujocoPlant(planar, "force")
    plant.data.qpos[:2] = across
    mujoco.mj_forward(plant.model, plant.data)
    assert abs(cable_lengths_in_mujoco(plant)[j] - planar.cable_lengths(across)[j]) > 1e-5  # on the wrong side
    plant.advance(1e-3, Command(np.zeros(planar.n_cables), None, "force"))  # the wheels flip over
    mujoco.mj_forward(plant.model, plant.data)
    x = plant.state().pose
    np.testing.assert_allclose(cable_lengths_in_mujoco(plant), planar.cable_lengths(x), rtol=0, atol=1e-9)
    fresh = MujocoPlant(planar, "force")
    fresh.reset(across)  # the wheels on B's sides from the start
    np.testing.assert_allclose(cable_lengths_in_mujoco(fresh), planar.cable_lengths(across), rtol=0, atol=1e-9)
    # B close behind the wheel: a wrap of 4.0 to 4.1 rad, beyond what the fixed wheel represents
    r, e = planar.pulley_radii[j], geo_home.swivel[0, j]
    for psi in np.linspace(-np.pi, 0.0, 2001):
        behind = A + r * e + 1.3 * r * (np.cos(psi) * a + np.sin(psi) * e) - planar.attachments[j]
        g = geometry(planar, behind)
        if g.status[0, j] == 0 and PLANAR_WRAP_MAX < g.wrap_angles[0, j] < 4.09:
            break
    else:  # pragma: no cover - the sweep crosses the range
        pytest.fail("no pose wraps the wheel by 4.0 to 4.09 rad")
    plant.reset(planar.home())
    plant.data.qpos[:2] = behind
    mujoco.mj_forward(plant.model, plant.data)
    with pytest.raises(PlantDiverged, match=f"cable {j} is wrapped 4.0.* rad around its wheel"):
        plant.advance(1e-3, Command(np.zeros(planar.n_cables), None, "force"))
    with pytest.raises(ValueError, match=f"cable {j}'s wrap angle 4.0.* rad is more than"):
        plant.reset(behind)

    robot, _ = plant_robot(rng, "3T", 1)
    i = int(mjcf_pulleys(robot).cables[0])
    r, e = robot.pulley_radii[i], geometry(robot, robot.home()).swivel[0, i]
    M = robot.anchors[i] + r * e
    near = M + 1.5 * r * robot.pulley_axes[i] - robot.attachments[i]  # |B - M| = 1.5 r: free length 1.12 r
    assert geometry(robot, near).status[0, i] == 0  # a pose of the model
    plant = MujocoPlant(robot, "force")
    plant.data.qpos[:3] = near
    mujoco.mj_forward(plant.model, plant.data)
    with pytest.raises(PlantDiverged, match=f"cable {i}'s attachment point is .* closer than twice"):
        plant.advance(1e-3, Command(np.zeros(robot.n_cables), None, "force"))
    with pytest.raises(ValueError, match=f"cable {i}'s free length .* is not more than twice"):
        plant.reset(near)


@pytest.mark.parametrize("motion", MOTIONS)
def test_mjcf_export_has_the_wheels_and_loads(motion, tmp_path):
    """``robot_to_mjcf`` and ``cdpr export-mjcf`` write a model MuJoCo loads with one wheel (a
    cylinder of the pulley's radius) per pulley, wrapped by its cable's tendon with a side site;
    swivel and guide hinges for spatial robots; the home keyframe puts them at the model's
    angles; the cables without a pulley stay site-to-site."""
    from click.testing import CliRunner

    from cdpr.cli import main
    from cdpr.robot_file import save_robot

    rng = np.random.default_rng(2061 + MOTIONS.index(motion))
    robot = pulley_robot(rng, motion)
    lay = mjcf_pulleys(robot)
    path = tmp_path / "pulleys.yaml"
    save_robot(robot, path)
    out = tmp_path / "pulleys.xml"
    r = CliRunner().invoke(main, ["export-mjcf", str(path), "--mode", "length", "--out", str(out)],
                           catch_exceptions=False)
    assert r.exit_code == 0, r.output
    assert out.read_text() == robot_to_mjcf(cdpr.load_robot(path), "length")
    model = mujoco.MjModel.from_xml_path(str(out))
    for i in range(robot.n_cables):
        adr, num = model.tendon_adr[i], model.tendon_num[i]
        kinds = list(model.wrap_type[adr:adr + num])
        if robot.pulley_radii[i] == 0.0:
            assert kinds == [mujoco.mjtWrap.mjWRAP_SITE] * 2
            continue
        geom = model.geom(f"wheel{i}")
        assert geom.type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER
        assert geom.size[0] == pytest.approx(robot.pulley_radii[i], rel=1e-15)
        w = adr + kinds.index(mujoco.mjtWrap.mjWRAP_CYLINDER)
        assert model.wrap_objid[w] == geom.id
        assert int(model.wrap_prm[w]) == model.site(f"side{i}").id  # the side site
        assert len(kinds) == (4 if robot.motion.dim == 3 else 3)  # upstream, wheel, (guide,) attachment
    assert model.njnt == (1 if motion == "3R3T" else robot.dof) + lay.n_joints
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    np.testing.assert_array_equal(data.qpos, home_qpos(robot))
    mujoco.mj_forward(model, data)
    L = data.ten_length - lay.upstream + robot.length_offsets
    np.testing.assert_allclose(L, robot.cable_lengths(robot.home()), rtol=0, atol=1e-9)
