"""Encoder sensing (issue 21, "What the controller knows"; docs/sensing.md): the plant's encoders,
the controller's estimator, both loops, the case field, the result log and the command line.

Checked against the definitions: the true pose of seeded random robots of every motion pattern,
with and without pulleys (exact lengths give it to 1e-9 m); quantised lengths give the least-squares
error the Jacobian predicts, ``dX = J^+ q`` for the quantisation error ``q``, within the bound
``|dX_j| <= sum_i |J^+_ji| resolution / 2``; the twist filter's step response in closed form.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from importlib import resources

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

import cdpr
from cdpr._model import INFEASIBLE, OPTIMAL, SOLVER_ERROR, kernel_array
from cdpr.cases import CaseFileError, case_from_dict, load_case, run_case
from cdpr.cli import main
from cdpr.control.controller import pose_error
from cdpr.control.estimation import EncoderEstimator
from cdpr.robot import perturb_pose, pose_arrays, pose_coordinates
from cdpr.sensing import (
    EncoderSensing,
    PoseMeasurement,
    VelocityFilter,
    length_resolution_from_winch,
    sensing_from_dict,
)
from cdpr.sim import SimulationResult
from cdpr.sim.sensors import NOISE_BLOCK_STEPS, EncoderSensor, NoiseStream
from conftest import MOTIONS, random_pose, random_robot, with_pulleys


def _near(robot, x, rng, step):
    """A pose about ``step`` (m and rad) away from x, array form."""
    g = perturb_pose(robot.motion, x, rng.normal(scale=step, size=robot.dof))
    return pose_coordinates(robot.motion, g.position, g.rotation)[0]


def _pose_gap(robot, x, y):
    """The largest difference of position (m) and rotation matrix entries between two poses."""
    (p, R, _), (q, S, _) = pose_arrays(robot, x), pose_arrays(robot, y)
    return max(float(np.abs(p - q).max()), float(np.abs(R - S).max()))


def _robots(seed, pulleys):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(8):
        r = random_robot(rng, MOTIONS[k % 4])
        out.append((with_pulleys(rng, r) if pulleys else r, rng))
    return out


# --- the estimator against the true pose ------------------------------------------------------
@pytest.mark.parametrize("pulleys", [False, True], ids=["point-anchors", "pulleys"])
def test_estimator_recovers_the_pose_from_exact_lengths(pulleys):
    worst = 0.0
    for robot, rng in _robots(11 + pulleys, pulleys):
        for step in (1e-3, 1e-2):  # one control period away, and ten times more
            x = random_pose(rng, robot)
            est = EncoderEstimator(robot, EncoderSensing(1.0), 1e-3)
            L = robot.cable_lengths(x)  # the NumPy definition
            est.params = est.params._replace(home_lengths=kernel_array(L))  # counts 0 read the exact lengths
            guess = _near(robot, x, rng, step)
            est.state.fk_pose[:] = guess
            state = est.estimate(np.zeros(robot.n_cables, dtype=np.int64))
            assert est.codes == [OPTIMAL], (robot.name, step)
            worst = max(worst, _pose_gap(robot, state.pose, x))
            assert np.all(state.twist == 0.0)  # the first step: at rest
    assert worst <= 1e-9, worst


@pytest.mark.parametrize("pulleys", [False, True], ids=["point-anchors", "pulleys"])
def test_quantised_lengths_give_the_error_the_jacobian_predicts(pulleys):
    """``dX = J^+ q`` to second order (q the quantisation error of each length), and within
    ``sum_i |J^+_ji| res / 2``; nothing else moves the estimate."""
    res = 1e-5
    for robot, rng in _robots(21 + pulleys, pulleys):
        cal = random_pose(rng, robot)
        sensing = EncoderSensing(res, calibration_pose=cal)
        sensor, est = EncoderSensor(robot, sensing, 1e-3), EncoderEstimator(robot, sensing, 1e-3)
        for _ in range(3):
            x = _near(robot, cal, rng, 0.02)
            counts = sensor.counts(x, 0)
            q = robot.cable_lengths(cal) + counts * res - robot.cable_lengths(x)
            assert np.all(np.abs(q) <= res / 2 * (1 + 1e-9))
            est.reset()
            state = est.estimate(counts)
            assert est.codes == [OPTIMAL]
            dx = pose_error(robot.motion.name, state.pose, x)  # est - true, rotations as a rotation vector
            Jp = np.linalg.pinv(robot.jacobian(x))
            predicted = Jp @ q
            bound = np.abs(Jp).sum(axis=1) * res / 2
            assert np.all(np.abs(dx) <= bound * 1.001 + 1e-12), (robot.name, dx, bound)
            assert np.abs(dx - predicted).max() <= 1e-3 * np.abs(predicted).max() + 1e-12, (robot.name, dx, predicted)


def test_sensor_counts_are_the_quantised_true_lengths():
    rng = np.random.default_rng(5)
    for k in range(8):
        robot = random_robot(rng, MOTIONS[k % 4])
        robot = with_pulleys(rng, robot) if k >= 4 else robot
        cal = random_pose(rng, robot)
        res = 10 ** rng.uniform(-6, -4)
        sensor = EncoderSensor(robot, EncoderSensing(res, calibration_pose=cal), 1e-3)
        x = _near(robot, cal, rng, 0.05)
        expected = np.floor((robot.cable_lengths(x) - robot.cable_lengths(cal)) / res + 0.5)
        assert np.array_equal(sensor.counts(x, 7), expected.astype(np.int64))
        assert sensor.counts(x, 7).dtype == np.int64


def test_length_noise_is_seeded_and_the_same_however_the_steps_are_cut():
    a = NoiseStream(3, 1, 4).rows(0, 3 * NOISE_BLOCK_STEPS + 5)
    b = np.concatenate([NoiseStream(3, 1, 4).rows(k, min(k + 777, 3 * NOISE_BLOCK_STEPS + 5))
                        for k in range(0, 3 * NOISE_BLOCK_STEPS + 5, 777)])
    assert np.array_equal(a, b)
    assert not np.array_equal(a, NoiseStream(4, 1, 4).rows(0, len(a)))
    assert abs(a.std() - 1.0) < 0.02 and abs(a.mean()) < 0.02
    robot = cdpr.models.load("paper_planar")
    s = EncoderSensor(robot, EncoderSensing(1e-6, length_noise=1e-5), 1e-3, seed=9)
    x = robot.home() + np.array([0.01, 0.02, 0.03])
    noisy = np.array([s.counts(x, k) for k in range(400)])
    exact = EncoderSensor(robot, EncoderSensing(1e-6), 1e-3).counts(x, 0)
    err = (noisy - exact) * 1e-6
    assert abs(err.std() - 1e-5) < 1.5e-6 and abs(err.mean()) < 2e-6
    assert np.array_equal(noisy[17], s.counts(x, 17))  # step 17 reads the same noise again


def test_twist_filter_step_response_is_the_first_order_closed_form():
    """A 2T platform moving at a constant velocity v from rest: the finite difference is v
    exactly (fine counts), so the low-pass gives ``v (1 - (1 - a)^(k - 1))`` at step k >= 1."""
    robot = random_robot(np.random.default_rng(2), "2T", 4)
    T, res, v = 1e-3, 1e-12, np.array([0.1, -0.05])
    vf = VelocityFilter(cutoff=20.0)
    sensing = EncoderSensing(res, velocity_filter=vf, calibration_pose=np.zeros(2))
    sensor, est = EncoderSensor(robot, sensing, T), EncoderEstimator(robot, sensing, T)
    a = vf.coefficient(T)
    assert a == pytest.approx(1 - math.exp(-2 * math.pi * 20.0 * T))
    for k in range(200):
        state = est.estimate(sensor.counts(v * k * T, k))
        expected = v * (1 - (1 - a) ** k) if k >= 1 else np.zeros(2)  # k differences so far
        assert np.abs(state.twist - expected).max() <= 1e-6, k
        assert np.abs(state.pose - v * k * T).max() <= 1e-9


# --- failures ------------------------------------------------------------------------------------
def test_inconsistent_lengths_fail_and_the_estimate_is_propagated():
    robot = cdpr.models.load("paper_planar")
    T, res = 1e-3, 1e-6
    sensing = EncoderSensing(res, max_residual=1e-4)
    sensor, est = EncoderSensor(robot, sensing, T), EncoderEstimator(robot, sensing, T)
    x0, v = robot.home(), np.array([0.1, 0.0, 0.2])
    for k in range(50):
        state = est.estimate(sensor.counts(x0 + v * k * T, k))
    assert est.failures == 0
    before = state
    bad = sensor.counts(x0 + v * 50 * T, 50)
    bad[1] += int(0.05 / res)  # cable 1 reads 5 cm longer: no pose has these lengths
    after = est.estimate(bad)
    assert est.codes[-1] == INFEASIBLE and est.failures == 1
    assert np.allclose(after.pose, before.pose + before.twist * T, atol=1e-15)
    assert np.array_equal(after.twist, before.twist)
    # too few iterations from far away: SOLVER_ERROR, propagated alike
    est2 = EncoderEstimator(robot, dataclasses.replace(sensing, max_iterations=1), T)
    est2.estimate(sensor.counts(x0 + np.array([0.2, 0.2, 0.3]), 0))
    assert est2.codes == [SOLVER_ERROR] and np.array_equal(est2.state.pose, x0)


def test_a_run_whose_forward_kinematics_fails_says_so():
    """A residual bound below what quantisation leaves: every step fails, the controller steps
    from a propagated estimate, and the run is judged failed by the controller-failure rule."""
    case = load_case("tracking_lbsc_encoders")
    case = dataclasses.replace(case, sensing=dataclasses.replace(case.sensing, max_residual=1e-12))
    res = run_case(case, duration=0.2)
    assert not res.completed
    assert "forward kinematics from the encoder counts failed" in res.message
    e = res.metadata["estimation"]
    k = len(res.time)  # step 0 reads the calibration pose, where the counts are 0 and the lengths exact
    assert e["fk_failures"] == k - 1 and e["fk_failed_steps"] == [[1, k - 1]]
    assert res.estimation_status[0] == OPTIMAL and np.all(res.estimation_status[1:] == INFEASIBLE)
    assert np.all(res.estimated_pose == res.estimated_pose[0])  # propagated from rest: the controller is blind


# --- fusion of a pose measurement ---------------------------------------------------------------
@pytest.mark.parametrize("motion", ["1R2T", "3R3T"])
def test_pose_measurement_removes_a_model_error(motion):
    """The plant's anchors 5 mm off the model's: forward kinematics is biased; exact pose
    measurements at 100 Hz with 20 ms latency remove the bias ((1 - gain)^j)."""
    rng = np.random.default_rng(8)
    model = random_robot(rng, motion, 8 if motion == "3R3T" else 4)
    real = dataclasses.replace(model, anchors=model.anchors + rng.normal(scale=0.005, size=model.anchors.shape))
    T = 1e-3
    x = random_pose(rng, model)
    cal = _near(model, x, rng, 0.05)  # zeroed elsewhere: the model's error shows in the length changes
    errs = {}
    for name, meas in (("none", None), ("fused", PoseMeasurement(100.0, np.zeros(model.dof), 0.02, 0.3))):
        sensing = EncoderSensing(1e-7, pose_measurement=meas, calibration_pose=cal)
        sensor, est = EncoderSensor(real, sensing, T), EncoderEstimator(model, sensing, T)
        assert (sensor.measurement_every, sensor.latency_steps) == ((10, 20) if meas else (0, 0))
        for k in range(1000):
            sensor.record(k, x)
            state = est.estimate(sensor.counts(x, k), sensor.arriving(k))
        errs[name] = np.abs(pose_error(motion, state.pose, x)).max()
    assert errs["none"] > 1e-4  # the model error shows
    assert errs["fused"] < 1e-4 * errs["none"], errs


# --- runs ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tracking_runs():
    return run_case(load_case("tracking_lbsc")), run_case(load_case("tracking_lbsc_encoders"))


def test_encoder_run_of_the_papers_tracking_case_tracks_as_the_pose_run(tracking_runs):
    """Measured (docs/sensing.md): peak error over 0.5-1.7 s 0.1936 mm with the pose, 0.1812 mm
    with 6.1 um encoders; the platforms' paths at most 0.20 mm apart there, and 2.5 mm in the
    initial transient (the twist filter's 3 ms lag at speeds of 0.3 m/s)."""
    pose, enc = tracking_runs
    assert pose.completed and enc.completed and not pose.estimated and enc.estimated
    w = pose.window(0.5, 1.7)
    peak_pose, peak_enc = pose.position_error[w].max(), enc.position_error[w].max()
    assert abs(peak_enc - peak_pose) < 0.05e-3, (peak_pose, peak_enc)
    gap = np.linalg.norm(enc.pose[:, :2] - pose.pose[:, :2], axis=1)
    assert gap[w].max() < 0.3e-3 and gap.max() < 4e-3, (gap[w].max(), gap.max())
    # the estimate against the truth: within the quantisation's bound (J^+ of the model)
    robot = enc.robot
    bound = max(np.abs(np.linalg.pinv(robot.jacobian(x))).sum(axis=1).max() for x in enc.pose[::100]) * 6.1359e-6 / 2
    assert np.abs(enc.estimation_error).max() <= 1.01 * bound
    assert enc.metadata["estimation"]["fk_failures"] == 0
    # the twist: a 50 Hz low-pass lags the true twist by about 3 ms of its change
    assert np.abs(enc.estimated_twist[500:, :2] - enc.twist[500:, :2]).max() < 5e-3


def test_compiled_and_step_by_step_loops_agree_with_noise_a_measurement_and_an_event():
    case = load_case("tracking_lbsc_encoders")
    sensing = dataclasses.replace(case.sensing, length_noise=2e-6, seed=4,
                                  pose_measurement=PoseMeasurement(50.0, np.array([1e-3, 1e-3, 1e-2]), 0.013))
    event = cdpr.sim.CableEvent(0.25, 2, "winch_lock", 0.01)
    runs = []
    for compiled in (True, False):
        c = dataclasses.replace(case, sensing=sensing, events=[event])
        from cdpr.sim import make_plant, simulate

        ctl = cdpr.control.FeedbackLinearizationController(
            c.robot, c.trajectory, c.kp, c.kd, tension_method=c.tension_method, tension_options=c.tension_options,
            winch_mode=c.winch_mode)
        pl = make_plant("own", c.robot, c.winch_mode, c.plant_step, c.disturbance)
        runs.append(simulate(ctl, pl, 0.4, c.control_period, initial_pose=c.initial_pose, sensing=sensing,
                             seed=sensing.seed, events=[event], compiled=compiled))
    a, b = runs
    for f in ("pose", "twist", "commanded", "estimated_pose", "estimated_twist", "estimation_status"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert a.metadata["estimation"] == b.metadata["estimation"]


def test_noise_std_is_refused_under_encoder_sensing():
    from cdpr.sim import make_plant, simulate

    c = load_case("tracking_lbsc_encoders")
    ctl = cdpr.control.FeedbackLinearizationController(c.robot, c.trajectory, c.kp, c.kd, winch_mode=c.winch_mode)
    pl = make_plant("own", c.robot, c.winch_mode, c.plant_step, c.disturbance)
    with pytest.raises(ValueError, match="noise_std must be 0 under encoder sensing"):
        simulate(ctl, pl, 0.01, 1e-3, sensing=c.sensing, noise_std=1e-3)


def test_an_encoder_result_round_trips_and_its_fields_are_checked(tmp_path, tracking_runs):
    _, enc = tracking_runs
    enc.save(tmp_path)
    back = SimulationResult.load(tmp_path)
    for f in ("pose", "estimated_pose", "estimated_twist", "estimation_status", "time"):
        assert np.array_equal(getattr(back, f), getattr(enc, f)), f
    assert back.metadata["estimation"] == enc.metadata["estimation"]
    assert back.metadata["sensing"]["length_resolution"] == 6.1359e-06
    meta_path = tmp_path / "tracking_lbsc_encoders.json"
    meta = json.loads(meta_path.read_text())
    meta["estimated"] = "yes"
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="field 'estimated'"):
        SimulationResult.load(tmp_path)
    meta["estimated"] = False  # the CSV's estimate columns no longer expected
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="unexpected"):
        SimulationResult.load(tmp_path)
    # a pose-sensing result has no estimate, and says so
    pose = dataclasses.replace(enc, estimated_pose=None, estimated_twist=None, estimation_status=None)
    pose.save(tmp_path / "p")
    assert not SimulationResult.load(tmp_path / "p").estimated
    with pytest.raises(ValueError, match="no estimate"):
        _ = pose.estimation_error


def test_a_fk_status_that_is_not_an_integer_is_refused(tmp_path, tracking_runs):
    _, enc = tracking_runs
    bad = dataclasses.replace(enc, estimation_status=enc.estimation_status.astype(float) + 0.5)
    with pytest.raises(ValueError, match="column 'fk_status'"):
        bad.save(tmp_path)


# --- the case file ------------------------------------------------------------------------------
def _data():
    return yaml.safe_load((resources.files("cdpr.cases") / "tracking_lbsc_encoders.yaml").read_text())


def test_the_shipped_case_and_pose_sensing():
    c = load_case("tracking_lbsc_encoders")
    assert c.sensing is not None and c.sensing.length_resolution == 6.1359e-06
    assert c.sensing.length_resolution == pytest.approx(length_resolution_from_winch(0.02, 5, 4096), rel=1e-5)
    assert load_case("tracking_lbsc").sensing is None
    for spec in ("pose", {"type": "pose"}, None):
        d = _data()
        d["sensing"] = spec
        assert case_from_dict(d, "c.yaml").sensing is None


BAD_FIELDS = [
    ("laser", "sensing"),
    ({"type": "camera", "length_resolution": 1e-5}, "sensing.type"),
    ({"type": "pose", "length_resolution": 1e-5}, "sensing.length_resolution"),
    ({"type": "encoders"}, "sensing.length_resolution"),
    ({"length_resolution": -1e-5}, "sensing.length_resolution"),
    ({"length_resolution": 0}, "sensing.length_resolution"),
    ({"length_resolution": True}, "sensing.length_resolution"),
    ({"length_resolution": "1e-5"}, "sensing.length_resolution"),
    ({"length_resolution": 1e-5, "length_noise": -1.0}, "sensing.length_noise"),
    ({"length_resolution": 1e-5, "resolution": 1.0}, "sensing.resolution"),
    ({"length_resolution": 1e-5, "velocity_filter": {"type": "kalman"}}, "sensing.velocity_filter.type"),
    ({"length_resolution": 1e-5, "velocity_filter": {"cutoff": 0.0}}, "sensing.velocity_filter.cutoff"),
    ({"length_resolution": 1e-5, "velocity_filter": {"cutoff": float("inf")}}, "sensing.velocity_filter.cutoff"),
    ({"length_resolution": 1e-5, "velocity_filter": {"order": 2}}, "sensing.velocity_filter.order"),
    ({"length_resolution": 1e-5, "velocity_filter": None}, "sensing.velocity_filter"),
    ({"length_resolution": 1e-5, "pose_measurement": {"noise": 1e-3}}, "sensing.pose_measurement.rate"),
    ({"length_resolution": 1e-5, "pose_measurement": {"rate": 0}}, "sensing.pose_measurement.rate"),
    ({"length_resolution": 1e-5, "pose_measurement": {"rate": 5000.0}}, "sensing.pose_measurement.rate"),
    ({"length_resolution": 1e-5, "pose_measurement": {"rate": 50, "noise": [1e-3, 1e-3]}},
     "sensing.pose_measurement.noise"),
    ({"length_resolution": 1e-5, "pose_measurement": {"rate": 50, "noise": [1e-3, -1.0, 0.0]}},
     "sensing.pose_measurement.noise[1]"),
    ({"length_resolution": 1e-5, "pose_measurement": {"rate": 50, "latency": -0.01}},
     "sensing.pose_measurement.latency"),
    ({"length_resolution": 1e-5, "pose_measurement": {"rate": 50, "gain": 1.5}}, "sensing.pose_measurement.gain"),
    ({"length_resolution": 1e-5, "pose_measurement": {"rate": 50, "gain": 0.0}}, "sensing.pose_measurement.gain"),
    ({"length_resolution": 1e-5, "pose_measurement": [50]}, "sensing.pose_measurement"),
    ({"length_resolution": 1e-5, "calibration_pose": [0.5, 0.5]}, "sensing.calibration_pose"),
    ({"length_resolution": 1e-5, "calibration_pose": [0.5, "a", 0.0]}, "sensing.calibration_pose[1]"),
    # cable 0's attachment point on its anchor (0, 0): no geometry, no calibration
    ({"length_resolution": 1e-5, "calibration_pose": [0.15, 0.075, 0.0]}, "sensing.calibration_pose"),
    ({"length_resolution": 1e-5, "max_residual": 0.0}, "sensing.max_residual"),
    ({"length_resolution": 1e-5, "max_iterations": 0}, "sensing.max_iterations"),
    ({"length_resolution": 1e-5, "max_iterations": 2.5}, "sensing.max_iterations"),
    ({"length_resolution": 1e-5, "seed": -1}, "sensing.seed"),
    ({"length_resolution": 1e-5, "seed": True}, "sensing.seed"),
]


@pytest.mark.parametrize("spec,field", BAD_FIELDS, ids=[f for _, f in BAD_FIELDS])
def test_bad_sensing_fields_are_value_errors_naming_file_and_field(spec, field):
    d = _data()
    d["sensing"] = copy.deepcopy(spec)
    with pytest.raises(CaseFileError) as info:
        case_from_dict(d, "enc.yaml")
    msg = str(info.value)
    assert msg.startswith("enc.yaml: ") and f"field '{field}'" in msg and "\n" not in msg, msg


def test_sensing_from_dict_reads_every_field():
    s = sensing_from_dict({"type": "encoders", "length_resolution": 2e-6, "length_noise": 1e-6,
                           "velocity_filter": {"type": "lowpass", "cutoff": 30},
                           "pose_measurement": {"rate": 100, "noise": [1e-3, 2e-3, 3e-3], "latency": 0.02,
                                                "gain": 0.5},
                           "calibration_pose": [0.5, 0.5, 0.0], "max_residual": 1e-4, "max_iterations": 20,
                           "seed": 3}, 3, 1e-3)
    assert s is not None and s.pose_measurement is not None
    assert (s.length_resolution, s.length_noise, s.velocity_filter.cutoff, s.max_residual, s.max_iterations,
            s.seed) == (2e-6, 1e-6, 30.0, 1e-4, 20, 3)
    assert s.pose_measurement.steps(1e-3) == (10, 20) and s.pose_measurement.gain == 0.5
    assert np.array_equal(s.pose_measurement.noise, [1e-3, 2e-3, 3e-3])
    again = sensing_from_dict(s.as_dict(), 3, 1e-3)
    assert again is not None and again.as_dict() == s.as_dict()


def test_length_resolution_from_a_winch():
    assert length_resolution_from_winch(0.02, 5, 4096) == pytest.approx(2 * math.pi * 0.02 / (5 * 4096), rel=1e-15)
    for args in ((0.0, 5, 4096), (0.02, -1, 4096), (0.02, 5, float("nan")), (True, 5, 4096)):
        with pytest.raises(ValueError, match="must be a positive number"):
            length_resolution_from_winch(*args)


def test_two_process_control_takes_encoder_sensing():
    """Encoder sensing runs across processes too (tests/test_realtime_encoders.py): the case's
    controller is built, its client estimates from the plant's counts."""
    from cdpr.realtime.runs import case_controller

    c = load_case("tracking_lbsc_encoders")
    assert case_controller(c).robot is c.robot and c.sensing is not None


def test_cdpr_simulate_runs_an_encoder_case(tmp_path):
    r = CliRunner().invoke(main, ["simulate", "tracking_lbsc_encoders", "--duration", "0.3", "--out",
                                  str(tmp_path), "--quiet"], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    assert "encoder sensing: largest estimate error" in r.output and "failed on 0 of 300 steps" in r.output
    back = SimulationResult.load(tmp_path)
    assert back.estimated and back.estimated_pose.shape == (300, 3)


def test_model_of_the_estimator_is_the_controllers_robot():
    """Under plant.robot the sensor reads the plant's robot (pulleys) and the estimator inverts
    the controller's model (point anchors): the estimate is the model's forward kinematics of
    the plant's length changes, with the model's error in it."""
    c = load_case("pulleys_tracking_point")
    c = dataclasses.replace(c, sensing=EncoderSensing(1e-7, max_residual=0.05))
    res = run_case(c, duration=0.3)
    assert res.plant_robot is not None and res.estimated
    model, real = c.robot, c.plant_robot
    x = res.pose[-1]
    lengths = model.cable_lengths(model.home()) + real.cable_lengths(x) - real.cable_lengths(model.home())
    fk = cdpr.forward_kinematics(model, lengths, guess=res.estimated_pose[-1])
    assert np.abs(pose_error("1R2T", res.estimated_pose[-1], fk.pose)).max() < 1e-5  # quantisation of 0.1 um
    assert np.abs(res.estimation_error[-1]).max() > 1e-4  # the model's error


def test_move_pose_is_the_conventions_pose_change():
    """``move_pose`` (the estimator's and the pose sensor's pose arithmetic) against
    :func:`cdpr.robot.perturb_pose`, the definition of ``p + dp``, ``expm(skew(dtheta)) R``."""
    from cdpr._model import MOTION_CODES
    from cdpr.control._estimation_kernels import move_pose

    rng = np.random.default_rng(13)
    for k in range(16):
        robot = random_robot(rng, MOTIONS[k % 4])
        x, d = random_pose(rng, robot), rng.normal(scale=0.3, size=robot.dof)
        g = perturb_pose(robot.motion, x, d)
        got = move_pose(MOTION_CODES[robot.motion.name], kernel_array(x), kernel_array(d))
        assert _pose_gap(robot, got, pose_coordinates(robot.motion, g.position, g.rotation)[0]) <= 1e-12


def test_lbsc_reduces_the_disturbance_peak_under_encoder_sensing_as_under_the_pose():
    """Measured (docs/sensing.md): disturbance_lbsc 2.414 mm with the pose, 2.403 mm with
    encoders; without LBSC 4.112 and 4.114 mm."""
    pose, enc = run_case(load_case("disturbance_lbsc")), run_case(load_case("disturbance_lbsc_encoders"))
    w = pose.window(0.5, 1.7)
    assert enc.completed and abs(enc.position_error[w].max() - pose.position_error[w].max()) < 0.05e-3
    no_lbsc = run_case(dataclasses.replace(load_case("disturbance"), sensing=load_case("disturbance_lbsc_encoders")
                                           .sensing))
    assert no_lbsc.position_error[w].max() > 1.5 * enc.position_error[w].max()


def test_the_estimator_takes_whole_counts_only():
    robot = cdpr.models.load("paper_planar")
    est = EncoderEstimator(robot, EncoderSensing(1e-6), 1e-3)
    for bad in (np.array([0.0, 1.5, 0.0, 0.0]), np.array([0.0, np.nan, 0.0, 0.0]), np.zeros(3, dtype=np.int64)):
        with pytest.raises(ValueError, match="counts: expected"):
            est.estimate(bad)
    est.estimate(np.array([0.0, 2.0, -1.0, 0.0]))  # whole numbers as floats are counts
    assert est.codes == [OPTIMAL]


def test_the_resolution_comes_from_the_winches_when_not_given():
    """A robot whose winches all have one encoder resolution (paper_planar_winches: 2 pi r /
    (G counts)) gives sensing its length_resolution; without winches it is required, by field."""
    from cdpr.cases import CaseFileError, case_from_dict, case_path

    data = yaml.safe_load(case_path("tracking_torque").read_text())
    data["sensing"] = {"type": "encoders"}
    case = case_from_dict(data, "torque.yaml")
    w = case.robot.winches[0]
    assert case.sensing.length_resolution == pytest.approx(2 * np.pi * w[0] / (w[1] * w[7]), rel=1e-15)
    data["sensing"] = {"type": "encoders", "length_resolution": 1e-5}
    assert case_from_dict(data, "torque.yaml").sensing.length_resolution == 1e-5
    plain = yaml.safe_load(case_path("tracking_lbsc").read_text())
    plain["sensing"] = {"type": "encoders"}
    with pytest.raises(CaseFileError, match=r"plain.yaml: field 'sensing.length_resolution': expected a value"):
        case_from_dict(plain, "plain.yaml")


# --- torque winches: the encoders count the drums (docs/sensing.md, "Torque winches") --------------

def test_torque_mode_encoders_count_the_drums_rotation():
    """A drum's encoder counts the motor's rotation: ``floor(-theta counts / 2 pi + 1/2)`` with the
    encoders zeroed where the plant was reset (at the calibration pose), whatever the platform's
    pose (the cable's stretch is not counted); the counts are those of the rest lengths."""
    from cdpr.sim.plant import OwnPlant

    case = load_case("tracking_torque_drums")
    r = case.robot
    sensor = EncoderSensor(r, case.sensing, 1e-3, winch_mode="torque")
    assert sensor.drums and case.sensing.length_resolution == pytest.approx(2 * np.pi * 0.025 / (10 * 4096), 1e-12)
    plant = OwnPlant(r, "torque", 1e-4)
    plant.reset(r.home())
    rng = np.random.default_rng(3)
    for _ in range(20):
        theta = rng.uniform(-200.0, 200.0, r.n_cables)
        plant.winch_state = (theta, np.zeros(r.n_cables))
        expected = np.floor(-theta * r.winches[:, 7] / (2 * np.pi) + 0.5).astype(np.int64)
        for pose in (r.home(), r.home() + rng.normal(size=3) * 0.01):  # the platform's pose does not enter
            assert np.array_equal(sensor.counts(pose, 0, plant.rest_lengths()), expected)
    with pytest.raises(ValueError, match="rest lengths are needed"):
        sensor.counts(r.home(), 0)
    with pytest.raises(ValueError, match=r"length_resolution 1e-05 m: the torque winches' drum encoders count 3\.83"):
        EncoderSensor(r, dataclasses.replace(case.sensing, length_resolution=1e-5), 1e-3, winch_mode="torque")


def test_the_estimator_adds_the_stretch_of_its_tension_estimate():
    """From drum counts of the rest lengths ``l(x) - t / k`` and the tensions t (taken as they are:
    time constant 0), the forward kinematics recovers x to the quantisation's error; without the
    stretch correction the estimate is off by what ``(t - t_min) / k`` moves the pose."""
    rng = np.random.default_rng(5)
    for motion in ("1R2T", "3R3T"):
        robot = random_robot(rng, motion)
        sensing = EncoderSensing(1e-9)
        home_rest = robot.cable_lengths(robot.home()) - robot.tension_min / robot.cable_stiffness
        est = EncoderEstimator(robot, sensing, 1e-3, "torque", tension_time_constant=0.0)
        plain = EncoderEstimator(robot, sensing, 1e-3, "torque", stretch_correction=False)
        assert est.stretch and not plain.stretch
        x = _near(robot, robot.home(), rng, 0.003)
        t = rng.uniform(20.0, 60.0, robot.n_cables)
        rest = robot.cable_lengths(x) - t / robot.cable_stiffness
        counts = np.floor((rest - home_rest) / 1e-9 + 0.5).astype(np.int64)
        for _ in range(3):  # from the calibration pose, a few periods (the estimate's guess moves)
            got = est.estimate(counts, tensions=t).pose
            off = plain.estimate(counts, tensions=t).pose
        assert np.abs(pose_error(robot.motion.name, got, x)).max() < 1e-7
        assert np.abs(pose_error(robot.motion.name, off, x)).max() > 1e-4


def test_the_tension_estimate_is_the_low_passed_command():
    """``tension_time_constant`` tau: the estimate's tension moves toward each command by
    ``1 - exp(-T / tau)`` of the difference (a first-order low-pass discretised exactly), from
    the minimum tension; a command that is not finite counts as the minimum tension."""
    robot = load_case("tracking_torque_drums").robot
    est = EncoderEstimator(robot, EncoderSensing(3.835e-6), 1e-3, "torque", tension_time_constant=0.05)
    a = 1.0 - math.exp(-1e-3 / 0.05)
    want = robot.tension_min.copy()
    for k in range(40):
        cmd = np.full(4, 10.0) if k < 30 else np.array([np.nan, 10.0, 10.0, 10.0])
        est.estimate(np.zeros(4, dtype=np.int64), tensions=cmd)
        want += a * (np.where(np.isfinite(cmd), cmd, robot.tension_min) - want)
        np.testing.assert_allclose(est.state.tension, want, rtol=1e-13)


@pytest.fixture(scope="module")
def torque_runs():
    from cdpr.control import FeedbackLinearizationController
    from cdpr.sim import make_plant, simulate

    case = load_case("tracking_torque_drums")
    ctl = FeedbackLinearizationController(case.robot, case.trajectory, case.kp, case.kd, winch_mode="torque")
    pl = make_plant("own", case.robot, "torque", case.plant_step)
    plain = simulate(ctl, pl, case.duration, case.control_period, initial_pose=case.initial_pose,
                     sensing=dataclasses.replace(case.sensing, max_residual=0.05), stretch_correction=False)
    return run_case(load_case("tracking_torque")), run_case(case), plain


def test_drum_encoder_run_of_the_torque_tracking_case(torque_runs):
    """Measured (docs/sensing.md): tracking_torque with the true pose, peak error 2.31 mm over
    0.5-1.7 s; with the drums' encoders and the stretch correction 2.47 mm, the estimate within
    0.05 mm of the truth there (1.9 mm in the start), the paths at most 1.08 mm apart; without
    the correction (counts taken as changes of the geometric length) the estimate is off by up
    to 0.26 mm there and 3.4 mm at the start (and the default max_residual of 1 mm rejects it)."""
    pose, drums, plain = torque_runs
    assert pose.completed and drums.completed and plain.completed
    w = pose.window(0.5, 1.7)
    assert abs(drums.position_error[w].max() - pose.position_error[w].max()) < 0.5e-3
    assert drums.metadata["estimation"]["fk_failures"] == 0
    assert drums.metadata["encoder_stretch"] == {"correction": True, "tension_time_constant": pytest.approx(0.05)}
    err, err_plain = drums.estimation_position_error[w].max(), plain.estimation_position_error[w].max()
    assert err < 0.1e-3 and err_plain > 3 * err, (err, err_plain)
    gap = np.linalg.norm(drums.pose[w, :2] - pose.pose[w, :2], axis=1).max()
    assert gap < 1.5e-3, gap
    assert drums.has_winch_log and plain.metadata["encoder_stretch"] == {"correction": False}


def test_compiled_and_step_by_step_loops_agree_on_drum_encoders():
    from cdpr.control import FeedbackLinearizationController
    from cdpr.sim import make_plant, simulate

    case = load_case("tracking_torque_drums")
    sensing = dataclasses.replace(case.sensing, length_noise=2e-6, seed=4)
    runs = []
    for kind, compiled in (("own", True), ("own", False), ("mujoco", False)):
        ctl = FeedbackLinearizationController(case.robot, case.trajectory, case.kp, case.kd, winch_mode="torque")
        pl = make_plant(kind, case.robot, "torque", case.plant_step)
        runs.append(simulate(ctl, pl, 0.3, case.control_period, initial_pose=case.initial_pose, sensing=sensing,
                             seed=4, compiled=compiled))
    a, b, mj = runs
    for f in ("pose", "commanded", "estimated_pose", "estimated_twist", "estimation_status", "winch_angle"):
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=1e-9, atol=1e-9, err_msg=f)
    # MuJoCo's rest lengths are the own plant's: the same counts, so the same run to the plants' agreement
    np.testing.assert_allclose(a.estimated_pose, mj.estimated_pose, rtol=0, atol=1e-6)
