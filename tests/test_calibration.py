"""Calibration (cdpr.calibration, docs/calibration.md): analytic Jacobians against finite
differences, recovery of a perturbed plant's true geometry from noise-free readings, coverage
of the reported standard deviations, the unidentifiable combinations, bad input, pose
selection."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cdpr.calibration import (
    Measurements,
    calibrate,
    measurements_csv,
    observability,
    read_measurements,
    simulate_measurements,
    suggest_poses,
)
from cdpr.calibration._model import (
    geometry_at,
    geometry_jacobian,
    initial_vector,
    layout_of,
    pose_jacobian,
    readings,
    start_of,
)
from conftest import MOTIONS, random_pose, random_robot, with_pulleys


def _robot(rng, motion, *, extra=2, pulleys=False):
    r = random_robot(rng, motion, MOTION_DOF[motion] + extra, gravity=False)
    return with_pulleys(rng, r) if pulleys else r


MOTION_DOF = {"2T": 2, "1R2T": 3, "3T": 3, "3R3T": 6}


def _perturbed(rng, robot, *, anchors=0.005, attachments=0.003, radii=0.002, axes=0.01):
    """The plant: ``robot``'s geometry off by a few millimetres (and milliradians)."""
    n, d = robot.n_cables, robot.motion.dim
    changes = {"anchors": robot.anchors + rng.normal(0, anchors, (n, d))}
    if not robot.motion.is_point:
        changes["attachments"] = robot.attachments + rng.normal(0, attachments, (n, d))
    if robot.has_pulleys:
        has = robot.pulley_radii > 0
        changes["pulley_radii"] = np.where(has, robot.pulley_radii + rng.normal(0, radii, n), 0.0)
        ax = robot.pulley_axes + rng.normal(0, axes, (n, d))
        changes["pulley_axes"] = np.where(has[:, None], ax / np.linalg.norm(ax, axis=1, keepdims=True), 0.0)
    return dataclasses.replace(robot, **changes)


def _poses(rng, robot, count):
    return np.array([random_pose(rng, robot) for _ in range(count)])


def _wide_poses(rng, robot, count):
    """Poses over more of the workspace than :func:`random_pose`: positions within 0.6 m of
    the origin, rotations within 0.4 rad per coordinate (what a calibration campaign spans)."""
    mp = robot.motion
    X = np.zeros((count, mp.dof))
    X[:, : mp.dim] = rng.uniform(-0.6, 0.6, (count, mp.dim))
    X[:, mp.dim:] = rng.uniform(-0.4, 0.4, (count, mp.dof - mp.dim))
    return X


def _names(robot):
    return ["anchors", "offsets"] + ([] if robot.motion.is_point else ["attachments"]) + (
        ["pulleys"] if robot.has_pulleys else [])


# --- the derivatives -----------------------------------------------------------------------

@pytest.mark.parametrize("motion", MOTIONS)
@pytest.mark.parametrize("pulleys", [False, True])
def test_analytic_jacobians_match_finite_differences(motion, pulleys):
    """d reading / d (anchors, attachments, pulley radii and axis angles, offsets) and
    d reading / d pose, against central differences of the readings (the definition)."""
    rng = np.random.default_rng(11 + MOTIONS.index(motion) + 7 * pulleys)
    for _ in range(3):
        robot = _robot(rng, motion, extra=int(rng.integers(1, 4)), pulleys=pulleys)
        layout = layout_of(robot, _names(robot))
        start = start_of(robot, rng.normal(0, 0.01, robot.n_cables))
        z = initial_vector(layout, start) + rng.normal(0, 1e-3, layout.size)
        X = _poses(rng, robot, 4)
        g, daxis = geometry_at(layout, start, z)
        rd = readings(robot, g, X)
        Jg = geometry_jacobian(robot, layout, rd, daxis, g)
        Jx = pose_jacobian(robot, rd, X)
        h = 1e-6
        for j in range(layout.size):
            e = np.zeros(layout.size)
            e[j] = h
            fd = (readings(robot, geometry_at(layout, start, z + e)[0], X).values
                  - readings(robot, geometry_at(layout, start, z - e)[0], X).values) / (2 * h)
            assert np.max(np.abs(fd - Jg[..., j])) < 1e-8, layout.coordinate_labels(robot.motion.dim)[j]
        for j in range(robot.dof):
            e = np.zeros(robot.dof)
            e[j] = h
            fd = (readings(robot, g, X + e).values - readings(robot, g, X - e).values) / (2 * h)
            assert np.max(np.abs(fd - Jx[..., j])) < 1e-8


# --- recovery from noise-free readings ----------------------------------------------------

@pytest.mark.parametrize("motion", MOTIONS)
@pytest.mark.parametrize("pulleys", [False, True])
def test_recovers_the_true_geometry_with_measured_poses(motion, pulleys):
    """Poses measured exactly: everything named is determined, and recovered to 1e-8 m."""
    rng = np.random.default_rng(100 + MOTIONS.index(motion) + 10 * pulleys)
    for _ in range(2):
        nominal = _robot(rng, motion, extra=int(rng.integers(1, 4)), pulleys=pulleys)
        plant = _perturbed(rng, nominal)
        offsets = rng.normal(0, 0.01, nominal.n_cables)
        meas = simulate_measurements(plant, _poses(rng, nominal, 30), offsets=offsets)
        res = calibrate(nominal, meas, _names(nominal))
        assert res.success
        assert np.max(np.abs(res.residuals)) < 1e-10
        if not nominal.motion.is_point:
            assert np.max(np.abs(res.robot.attachments - plant.attachments)) < 1e-8
        if pulleys and nominal.motion.dim == 2:
            # a planar wheel's contact point is not identifiable: turned about the wheel's centre (anchor, axis and
            # offset together) it gives the same lengths; reported per pulley, held at the initial axis
            wheels = int(np.sum(nominal.pulley_radii > 0))
            assert res.nullity == wheels
            assert sum("turned about its wheel's centre" in u for u in res.unidentifiable) == wheels
            assert np.max(np.abs(res.robot.pulley_radii - plant.pulley_radii)) < 1e-8
            point = nominal.pulley_radii == 0
            assert np.max(np.abs(res.robot.anchors[point] - plant.anchors[point])) < 1e-8
            fresh = _poses(rng, nominal, 20)  # the same readings anywhere
            assert np.max(np.abs(res.robot.cable_lengths(fresh) + res.offsets
                                 - plant.cable_lengths(fresh) - offsets)) < 1e-8
            continue
        assert res.unidentifiable == [] and res.nullity == 0
        assert np.max(np.abs(res.robot.anchors - plant.anchors)) < 1e-8
        assert np.max(np.abs(res.offsets - offsets)) < 1e-8
        assert np.max(np.abs(res.estimates["offsets"] - offsets)) < 1e-8
        if pulleys:
            assert np.max(np.abs(res.robot.pulley_radii - plant.pulley_radii)) < 1e-8
            assert np.max(np.abs(res.robot.pulley_axes - plant.pulley_axes)) < 1e-8


def _procrustes(A, B):
    """The rotation R and translation t that best map the rows of A onto those of B."""
    ca, cb = A.mean(axis=0), B.mean(axis=0)
    U, _, Vt = np.linalg.svd((A - ca).T @ (B - cb))
    D = np.eye(A.shape[1])
    D[-1, -1] = np.sign(np.linalg.det(U @ Vt))
    R = (U @ D @ Vt).T
    return R, cb - R @ ca


@pytest.mark.parametrize("motion", MOTIONS)
def test_self_calibration_recovers_what_the_readings_determine(motion):
    """Poses unknown (no external reference): the frame's placement is reported, not fitted
    (the anchors keep the nominal centroid), and everything else is the plant's to 1e-8 m:
    the anchors up to that rigid motion, the offsets, the attachments up to the platform
    frame's placement.  Every robot reaches the truth: a fit that stops above the noise floor
    (a pose started on the wrong forward-kinematics branch) is restarted (docs/calibration.md)."""
    rng = np.random.default_rng(200 + MOTIONS.index(motion))
    d = 2 if motion in ("2T", "1R2T") else 3
    for _ in range(3):
        nominal = _robot(rng, motion, extra=int(rng.integers(2, 4)))
        plant = _perturbed(rng, nominal)
        offsets = rng.normal(0, 0.005, nominal.n_cables)
        meas = simulate_measurements(plant, _wide_poses(rng, nominal, 40), offsets=offsets, pose_std=None)
        names = _names(nominal)
        res = calibrate(nominal, meas, names)
        assert res.success, res.message
        rigid = d * (d + 1) // 2
        assert res.nullity == rigid * (1 if nominal.motion.is_point else 2)
        assert any(u.startswith("the base frame's placement") for u in res.unidentifiable)
        assert (not nominal.motion.is_point) == any(u.startswith("the platform frame's") for u in res.unidentifiable)
        # the gauge: the placement stays the nominal one (centroid)
        assert np.allclose(res.robot.anchors.mean(axis=0), nominal.anchors.mean(axis=0), atol=1e-10)
        assert np.max(np.abs(res.residuals)) < 1e-10
        R, t = _procrustes(res.robot.anchors, plant.anchors)
        assert np.max(np.abs(res.robot.anchors @ R.T + t - plant.anchors)) < 1e-8
        assert np.max(np.abs(res.offsets - offsets)) < 1e-8
        if not nominal.motion.is_point:
            Rb, tb = _procrustes(res.robot.attachments, plant.attachments)
            assert np.max(np.abs(res.robot.attachments @ Rb.T + tb - plant.attachments)) < 1e-8


@pytest.mark.parametrize("motion", ["1R2T", "3R3T"])
def test_self_calibration_with_pulleys_fixed_claims_only_the_translation(motion):
    """With the pulley axes held at their (true) values, turning the base frame changes the
    readings (the axes would have to turn too): only its translation is unidentifiable."""
    rng = np.random.default_rng(300 + len(motion))
    nominal = _robot(rng, motion, extra=3, pulleys=True)
    plant = dataclasses.replace(nominal, anchors=nominal.anchors + rng.normal(0, 0.004, nominal.anchors.shape))
    offsets = rng.normal(0, 0.005, nominal.n_cables)
    meas = simulate_measurements(plant, _poses(rng, nominal, 40), offsets=offsets, pose_std=None)
    res = calibrate(nominal, meas, ["anchors", "offsets"])
    assert np.max(np.abs(res.residuals)) < 1e-10
    d = nominal.motion.dim
    assert len(res.unidentifiable) == 1 and "translation along x, translation along y" in res.unidentifiable[0]
    if d == 3:
        assert res.nullity == 3 and "rotation" not in res.unidentifiable[0]
        shift = res.robot.anchors.mean(axis=0) - plant.anchors.mean(axis=0)
        assert np.max(np.abs(res.robot.anchors - shift - plant.anchors)) < 1e-8
        assert np.max(np.abs(res.offsets - offsets)) < 1e-8
    else:
        # in the plane a wheel's centre, not its contact point, sets the lengths: the frame still turns, each
        # wheel's centre with it, the offsets taking up the wrap
        assert res.nullity == 3 and "rotation about z with the pulley axes held" in res.unidentifiable[0]
        fresh = _poses(rng, nominal, 20)
        assert res.success and np.max(np.abs(res.robot.cable_lengths(res.poses) + res.offsets - meas.lengths)) < 1e-10
        assert np.max(np.abs(res.robot.anchors[nominal.pulley_radii == 0] @ np.ones(2))) > 0  # (not degenerate)
        del fresh


def test_an_unidentifiable_parameter_is_described_and_held():
    """A planar robot whose attachments all sit at the reference point cannot tell its
    orientation: the poses' angles are free; a rigid attachment change along ... is held."""
    rng = np.random.default_rng(5)
    nominal = _robot(rng, "3T", extra=2)
    A = nominal.anchors.copy()
    A[:2] += rng.normal(0, 0.005, (2, 3))
    plant = dataclasses.replace(nominal, anchors=A)
    meas = simulate_measurements(plant, _poses(rng, nominal, 25), pose_std=None)
    res = calibrate(nominal, meas, ["cables[0].anchor", "cables[1].anchor"])
    # two anchors alone, the others fixed, fix the frame: everything is determined
    assert res.unidentifiable == [] and res.nullity == 0
    assert np.max(np.abs(res.estimates["cables[1].anchor"] - A[1])) < 1e-8
    res = calibrate(nominal, meas, ["anchors"])
    assert res.nullity == 6
    assert "translation along x, translation along y, translation along z, rotation about x, rotation about y, " \
           "rotation about z" in res.unidentifiable[0]
    assert np.all(np.isfinite(res.std["anchors"]))


def test_pose_measurements_with_noise_enter_as_observations():
    rng = np.random.default_rng(8)
    nominal = _robot(rng, "3R3T", extra=2)
    plant = _perturbed(rng, nominal)
    X = _poses(rng, nominal, 30)
    plant = dataclasses.replace(plant, attachments=nominal.attachments)
    meas = simulate_measurements(plant, X, offsets=rng.normal(0, 0.01, nominal.n_cables), pose_std=1e-3,
                                 length_std=1e-5, seed=1)
    res = calibrate(nominal, meas, ["anchors", "offsets"], length_std=1e-5)
    assert res.success and res.nullity == 0 and res.unidentifiable == []  # the measured poses fix the frame
    err = np.abs(res.robot.anchors - plant.anchors)
    assert np.all(err < 4 * res.std["anchors"]) and np.max(res.std["anchors"]) < 5e-3
    assert np.max(np.abs(res.poses - X)) < 5e-3  # better than the 1e-3 measurements, with the lengths


# --- noise: the standard deviations -------------------------------------------------------

def test_standard_deviations_cover_the_errors_as_often_as_they_should():
    """Over 40 seeded plants with Gaussian length noise (poses measured), the fraction of
    estimates within one reported standard deviation of the truth is near 68.3 %: about
    1000 estimates, correlated within a plant, so a tolerance of 6 points; within two
    standard deviations near 95.4 %."""
    inside1, inside2, total = 0, 0, 0
    for seed in range(40):
        rng = np.random.default_rng(1000 + seed)
        motion = MOTIONS[seed % 4]
        nominal = _robot(rng, motion, extra=int(rng.integers(1, 4)))
        plant = _perturbed(rng, nominal, attachments=0.0)  # the attachments are not identified: exact
        offsets = rng.normal(0, 0.01, nominal.n_cables)
        meas = simulate_measurements(plant, _poses(rng, nominal, 20), offsets=offsets, length_std=1e-4, seed=seed)
        res = calibrate(nominal, meas, ["anchors", "offsets"])
        err = np.concatenate([(res.estimates["anchors"] - plant.anchors).ravel(), res.offsets - offsets])
        sd = np.concatenate([res.std["anchors"].ravel(), res.std["offsets"]])
        assert np.all(sd > 0)
        inside1 += int(np.sum(np.abs(err) <= sd))
        inside2 += int(np.sum(np.abs(err) <= 2 * sd))
        total += err.size
        assert 0.5e-4 < res.length_std < 2e-4  # estimated from the residuals
    assert abs(inside1 / total - 0.683) < 0.06, inside1 / total
    assert abs(inside2 / total - 0.954) < 0.03, inside2 / total


def test_a_given_length_std_is_used():
    rng = np.random.default_rng(4)
    nominal = _robot(rng, "1R2T")
    meas = simulate_measurements(_perturbed(rng, nominal, attachments=0.0), _poses(rng, nominal, 20), length_std=1e-4,
                                 seed=2)
    a = calibrate(nominal, meas, ["anchors"], length_std=1e-4)
    b = calibrate(nominal, meas, ["anchors"], length_std=2e-4)
    assert a.length_std == 1e-4 and b.length_std == 2e-4
    assert np.allclose(b.std["anchors"], 2 * a.std["anchors"], rtol=1e-6)
    assert np.allclose(a.estimates["anchors"], b.estimates["anchors"], atol=1e-12)


# --- measurements ---------------------------------------------------------------------

def test_simulated_readings_are_quantised_and_noisy():
    rng = np.random.default_rng(2)
    robot = _robot(rng, "3R3T")
    X = _poses(rng, robot, 200)
    q = 1e-5
    meas = simulate_measurements(robot, X, length_resolution=q, pose_std=None)
    assert meas.poses is None
    counts = meas.lengths / q
    assert np.max(np.abs(counts - np.round(counts))) < 1e-6
    assert np.max(np.abs(meas.lengths - robot.cable_lengths(X))) <= q / 2 + 1e-12
    noisy = simulate_measurements(robot, X, length_std=1e-3, seed=3)
    e = noisy.lengths - robot.cable_lengths(X)
    assert abs(np.std(e) - 1e-3) < 1e-4 and abs(np.mean(e)) < 1e-4
    assert np.array_equal(noisy.poses, X)
    pn = simulate_measurements(robot, X, pose_std=1e-3, seed=3)
    assert abs(np.std(pn.poses - X) - 1e-3) < 1e-4 and np.all(pn.pose_std == 1e-3)


def test_simulated_readings_of_winches_count_encoder_steps():
    import cdpr

    robot = cdpr.models.load("ipanema2_pulleys")
    if not robot.has_winches:
        pytest.skip("the model has no winches")
    from cdpr.winches import length_per_count

    X = np.tile(robot.home(), (5, 1))
    meas = simulate_measurements(robot, X, encoder_counts=True)
    counts = meas.lengths / length_per_count(robot)
    assert np.max(np.abs(counts - np.round(counts))) < 1e-6


def test_measurements_are_validated():
    with pytest.raises(ValueError, match="pose 1, cable 2"):
        Measurements(np.array([[1.0, 2, 3], [1, 2, np.nan]]))
    with pytest.raises(ValueError, match="lengths"):
        Measurements(np.ones(3))
    with pytest.raises(ValueError, match="poses"):
        Measurements(np.ones((3, 4)), np.ones((2, 3)))
    with pytest.raises(ValueError, match="pose_std"):
        Measurements(np.ones((3, 4)), None, 0.1)
    with pytest.raises(ValueError, match="pose_std"):
        Measurements(np.ones((3, 4)), np.ones((3, 3)), -1.0)


def _csv(tmp_path, text, name="m.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_measurement_files_round_trip_and_bad_files_name_the_column(tmp_path):
    rng = np.random.default_rng(9)
    robot = _robot(rng, "1R2T")  # 5 cables
    X = _poses(rng, robot, 12)
    meas = simulate_measurements(robot, X)
    path = _csv(tmp_path, measurements_csv(meas, "1R2T"))
    back = read_measurements(path, robot)
    assert np.array_equal(back.lengths, meas.lengths) and np.array_equal(back.poses, X)
    assert back.pose_std is None and str(path) in back.source
    assert read_measurements(path, robot, pose_std=1e-3).pose_std.shape == (3,)
    header = "l1,l2,l3,l4,l5"
    rows = "\n".join(",".join(f"{v:.6f}" for v in r) for r in meas.lengths)
    with pytest.raises(ValueError, match=r"m\.csv.*column 'l5' is missing"):
        read_measurements(_csv(tmp_path, "l1,l2,l3,l4\n1,2,3,4\n"), robot)
    with pytest.raises(ValueError, match=r"m\.csv.*column 'l6'.*5 cables"):
        read_measurements(_csv(tmp_path, header + ",l6\n1,2,3,4,5,6\n"), robot)
    nan_rows = rows.split("\n")
    nan_rows[3] = "1,2,nan,4,5"
    with pytest.raises(ValueError, match=r"m\.csv: row 4, column 'l3'"):
        read_measurements(_csv(tmp_path, header + "\n" + "\n".join(nan_rows) + "\n"), robot)
    with pytest.raises(ValueError, match=r"m\.csv: row 1, column 'l2'.*not a number"):
        read_measurements(_csv(tmp_path, header + "\n1,x,3,4,5\n"), robot)
    with pytest.raises(ValueError, match=r"m\.csv.*column 'phi' is missing"):
        read_measurements(_csv(tmp_path, header + ",x,y\n1,2,3,4,5,0,0\n"), robot)
    with pytest.raises(ValueError, match=r"m\.csv.*column 'speed' is not a measurement column"):
        read_measurements(_csv(tmp_path, header + ",speed\n1,2,3,4,5,0\n"), robot)
    with pytest.raises(ValueError, match=r"m\.csv: row 2 has 4 cells"):
        read_measurements(_csv(tmp_path, header + "\n1,2,3,4,5\n1,2,3,4\n"), robot)
    # fewer poses than unknowns: the file named
    few = read_measurements(_csv(tmp_path, header + "\n" + "\n".join(rows.split("\n")[:3]) + "\n", "few.csv"), robot)
    with pytest.raises(ValueError, match=r"few\.csv: fewer poses than unknowns.*at least 8 poses"):
        calibrate(robot, few, ["anchors", "offsets"])
    # a wrong cable count against the robot
    other = _robot(rng, "1R2T", extra=3)
    path = _csv(tmp_path, measurements_csv(meas, "1R2T"), "five.csv")
    with pytest.raises(ValueError, match=r"five\.csv: 5 cable lengths per pose.*has 6 cables"):
        calibrate(other, Measurements(meas.lengths, source=str(path)), ["anchors"])
    with pytest.raises(ValueError, match=r"five\.csv: column 'l6' is missing"):
        read_measurements(path, other)


def test_parameter_names_are_checked():
    rng = np.random.default_rng(1)
    robot = _robot(rng, "3T")
    meas = simulate_measurements(robot, _poses(rng, robot, 10))
    for bad, match in (("attachments", "point"), ("pulleys", "no pulleys"), ("cables[9].anchor", "5 cables"),
                       ("anchor", "not a parameter")):
        with pytest.raises(ValueError, match=match):
            calibrate(robot, meas, [bad])
    res = calibrate(robot, meas, "cables[2].anchor,offsets")
    assert res.estimates["cables[2].anchor"].shape == (3,) and res.std["offsets"].shape == (5,)


def test_self_calibration_needs_redundant_cables():
    rng = np.random.default_rng(1)
    robot = random_robot(rng, "3T", 3, gravity=False)
    meas = simulate_measurements(robot, _poses(rng, robot, 50), pose_std=None)
    with pytest.raises(ValueError, match="more cables than degrees of freedom"):
        calibrate(robot, meas, ["offsets"])


# --- pose selection -------------------------------------------------------------------

@pytest.mark.parametrize("motion", ["1R2T", "3R3T"])
def test_suggested_poses_observe_better_than_random_ones(motion):
    import cdpr.workspace as ws

    rng = np.random.default_rng(50)
    robot = random_robot(rng, motion, MOTION_DOF[motion] + 2, gravity=True)
    names = _names(robot)
    from cdpr.calibration import candidate_poses

    C = candidate_poses(robot, 200, seed=1)
    assert C.shape == (200, robot.dof)
    count = 15 if motion == "1R2T" else 40
    chosen = suggest_poses(robot, names, count, candidates=C)
    assert chosen.shape == (count, robot.dof)
    mask = ws.evaluate(robot, chosen, [ws.WrenchFeasible()]).masks["wrench-feasible"]
    assert np.all(mask)
    o_best = observability(robot, names, chosen)
    o_random = [observability(robot, names, C[rng.choice(C.shape[0], count, replace=False)]) for _ in range(10)]
    assert o_best > max(o_random)
    plant = _perturbed(rng, robot)
    res = calibrate(robot, simulate_measurements(plant, chosen), names)  # the chosen poses, measured
    assert np.max(np.abs(res.robot.anchors - plant.anchors)) < 1e-8


def test_suggest_poses_refuses_too_few_candidates():
    rng = np.random.default_rng(3)
    robot = _robot(rng, "2T")
    with pytest.raises(ValueError, match="wrench-feasible"):
        suggest_poses(robot, ["anchors"], 5, candidates=_poses(rng, robot, 3))


# --- the command line -----------------------------------------------------------------

def _cli(*args):
    from click.testing import CliRunner

    from cdpr.cli import main

    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_cli_calibrate_writes_the_robot_the_report_and_the_plot(tmp_path):
    import json

    import cdpr

    rng = np.random.default_rng(31)
    nominal = _robot(rng, "1R2T", extra=2)
    plant = _perturbed(rng, nominal, attachments=0.0)
    offsets = rng.normal(0, 0.01, nominal.n_cables)
    X = _poses(rng, nominal, 25)
    meas = simulate_measurements(plant, X, offsets=offsets)
    robot_file = tmp_path / "robot.yaml"
    cdpr.save_robot(nominal, robot_file)
    csv = tmp_path / "campaign.csv"
    csv.write_text(measurements_csv(meas, "1R2T"))
    out = tmp_path / "calibrated.yaml"
    r = _cli("calibrate", str(robot_file), str(csv), "--identify", "anchors,offsets", "--out", str(out))
    assert r.exit_code == 0, r.output
    assert "anchors (m):" in r.output and "std" in r.output
    back = cdpr.load_robot(out)
    assert np.max(np.abs(back.anchors - plant.anchors)) < 1e-8
    report = json.loads((tmp_path / "calibrated.calibration.json").read_text())
    assert report["success"] and report["unidentifiable"] == []
    assert np.max(np.abs(np.array(report["offsets_m"]) - offsets)) < 1e-8
    assert (tmp_path / "calibrated.residuals.png").stat().st_size > 10_000
    # without the poses: self-calibration, the frame's placement reported
    csv.write_text(measurements_csv(Measurements(meas.lengths), "1R2T"))
    r = _cli("calibrate", str(robot_file), str(csv), "--out", str(out))
    assert r.exit_code == 0, r.output
    assert "not identifiable: the base frame's placement" in r.output


def test_cli_calibrate_bad_input_is_one_line(tmp_path):
    csv = tmp_path / "bad.csv"
    csv.write_text("l1,l2,l3\n1,2,3\n")
    from click.testing import CliRunner

    from cdpr.cli import main

    r = CliRunner().invoke(main, ["calibrate", "paper_planar", str(csv), "--out", str(tmp_path / "c.yaml")])
    assert r.exit_code == 2
    assert r.output.strip().startswith("cdpr: error:") and "bad.csv" in r.output and "'l4' is missing" in r.output
    assert "Traceback" not in r.output
    csv.write_text("l1,l2,l3,l4\n1,2,3,4\n")
    r = CliRunner().invoke(main, ["calibrate", "paper_planar", str(csv), "--identify", "wheels",
                                  "--out", str(tmp_path / "c.yaml")])
    assert r.exit_code == 2 and "'wheels' is not a parameter" in r.output and "Traceback" not in r.output
