"""A failed run says so (issue 9, item 16): a controller that fails on most steps, or a
platform that leaves the workspace, ends with ``completed=False``, the reason, and a
non-zero exit status on the command line.  Item 13 (memory): the compiled loop samples
the disturbance chunk by chunk."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest
import yaml

import cdpr
from cdpr.control import FeedbackLinearizationController, LinearTrajectory
from cdpr.sim import OwnPlant, simulate
from cdpr.sim import runner as runner_module


@pytest.fixture(scope="module")
def P():
    return cdpr.models.load("paper_planar")


def _controller(robot, **kw):
    traj = LinearTrajectory(robot.motion, np.array([0.55, 0.5, 0.0]), np.array([0.0, 0.1, 0.0]))
    return FeedbackLinearizationController(robot, traj, [100.0] * 3, [20.0] * 3, **kw)


@pytest.mark.parametrize("compiled", [True, False])
def test_item16_controller_failing_on_most_steps_is_not_completed(P, compiled):
    weak = dataclasses.replace(P, tension_max=np.full(4, 1.2))  # gravity needs more than 4 x 1.2 N
    res = simulate(_controller(weak), OwnPlant(weak), duration=0.2, control_period=1e-3,
                   initial_pose=[0.55, 0.5, 0.0], compiled=compiled)
    assert res.solver_failures > 0.05 * len(res.time)
    assert not res.completed and "the controller failed on" in res.message and "allowed" in res.message


def test_item16_a_few_failures_are_allowed_and_the_fraction_is_a_parameter(P):
    weak = dataclasses.replace(P, tension_max=np.full(4, 1.2))
    res = simulate(_controller(weak), OwnPlant(weak), duration=0.05, control_period=1e-3,
                   initial_pose=[0.55, 0.5, 0.0], max_failure_fraction=1.0)
    assert res.completed and res.solver_failures > 0
    ok = simulate(_controller(P), OwnPlant(P), duration=0.1, control_period=1e-3, initial_pose=[0.5, 0.5, 0.0])
    assert ok.completed and ok.message == "completed"


@pytest.mark.parametrize("compiled", [True, False])
def test_item16_spinning_platform_left_the_workspace(P, compiled):
    res = simulate(_controller(P), OwnPlant(P), duration=0.1, control_period=1e-3,
                   initial_pose=[0.55, 0.5, 0.0], initial_twist=[0.0, 0.0, 1e5], compiled=compiled)
    assert not res.completed and "left the workspace" in res.message and "rad/s" in res.message
    assert len(res.time) >= 1 and np.linalg.norm(res.twist[-1, 2:]) > 1000.0
    assert all(len(getattr(res, f)) == len(res.time) for f in ("pose", "commanded", "actual", "lam_min", "status"))


def test_item16_position_far_outside_the_anchors(P):
    res = simulate(_controller(P), OwnPlant(P), duration=0.02, control_period=1e-3,
                   initial_pose=[0.55, 0.5, 0.0], initial_twist=[0.0, 90.0, 0.0], max_speed=1e9)
    assert not res.completed and "far outside the anchors' box" in res.message


def test_item16_failed_run_exits_non_zero_on_the_command_line(P, tmp_path):
    robot = cdpr.robot_to_dict(dataclasses.replace(P, tension_max=np.full(4, 1.2), name="weak"))
    (tmp_path / "weak.yaml").write_text(yaml.safe_dump(robot))
    case = {"name": "weak", "title": "too weak", "robot": "weak.yaml",
            "trajectory": {"type": "line", "start": [0.55, 0.5, 0.0], "velocity": [0.0, 0.0, 0.0]},
            "initial_pose": [0.5, 0.5, 0.0], "duration": 0.1, "control_period": 0.001,
            "metrics_window": [0.0, 0.1], "plant": {"type": "own", "step": 0.0001, "winch_mode": "force"},
            "controller": {"kp": [100.0] * 3, "kd": [20.0] * 3, "tension_method": "lp"}}
    (tmp_path / "weak_case.yaml").write_text(yaml.safe_dump(case))
    proc = subprocess.run([sys.executable, "-m", "cdpr", "simulate", str(tmp_path / "weak_case.yaml"),
                           "--out", str(tmp_path / "out"), "--quiet"], capture_output=True, text=True, timeout=300)
    assert proc.returncode != 0, proc.stdout + proc.stderr
    assert "the controller failed on" in proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr


def test_item13_disturbance_sampled_per_chunk(P, monkeypatch):
    """The compiled loop never asks the disturbance for more than CHUNK_STEPS steps at once,
    and the log is the same as with one chunk."""
    from cdpr.sim.disturbance import SinusoidDisturbance

    seen: list[int] = []

    class Recording(SinusoidDisturbance):
        def at(self, times):
            seen.append(int(np.size(times)))
            return super().at(times)

    dist = Recording(np.array([0.0, 5.0, 0.0]), 2.0, 0.0)

    def run(chunk):
        monkeypatch.setattr(runner_module, "CHUNK_STEPS", chunk)
        return simulate(_controller(P), OwnPlant(P, disturbance=dist), duration=0.1, control_period=1e-3,
                        initial_pose=[0.5, 0.5, 0.0])

    small = run(30)
    sub = 10  # control period / plant step (1e-3 / 1e-4)
    assert seen and max(seen) <= 30 * sub * 3
    seen.clear()
    whole = run(10**6)
    assert max(seen) == 100 * sub * 3
    np.testing.assert_allclose(small.pose, whole.pose, rtol=0, atol=1e-12)


@pytest.mark.parametrize("compiled", [True, False])
def test_item15_controller_and_plant_winch_modes_must_agree(P, compiled):
    """One rule for every loop: a controller commanding force winches and a plant with
    length winches (or the other way) is refused before anything runs."""
    for ctl_mode, plant_mode in (("force", "length"), ("length", "force")):
        ctl = _controller(P, winch_mode=ctl_mode)
        with pytest.raises(ValueError, match="use the same winch mode for both"):
            simulate(ctl, OwnPlant(P, plant_mode), duration=0.01, control_period=1e-3, compiled=compiled)


# --- issue 18, item 6: the failure fraction does not flip with the run's length ---------------
def _hanging_point():
    """A point mass hung from four cables (tensions >= 0.5 N): it cannot be pulled down faster
    than gravity, so a circle in a vertical plane started at full speed downwards fails for its
    first steps, until the platform catches up."""
    anchors = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]])
    return cdpr.CableRobot(name="hanging", motion=cdpr.robot.MOTION_PATTERNS["3T"], anchors=anchors,
                           attachments=np.zeros((4, 3)), cable_stiffness=np.full(4, 2000.0),
                           tension_min=np.full(4, 0.5), tension_max=np.full(4, 100.0), mass=0.5,
                           inertia=np.zeros((0, 0)), center_of_mass=np.zeros(3), gravity=np.array([0, 0, -9.81]))


def test_item6_start_up_failures_judged_the_same_in_a_short_and_a_long_run():
    from cdpr.control.trajectories import CircleTrajectory

    robot = _hanging_point()
    traj = CircleTrajectory(robot.motion, np.array([0.5, 0.5, 0.5]), 0.055, 1.0, (0, 2), np.pi)
    runs = []
    for duration in (0.2, 1.5):
        ctl = FeedbackLinearizationController(robot, traj, [100.0] * 3, [20.0] * 3)
        runs.append(simulate(ctl, OwnPlant(robot), duration, 1e-3, initial_pose=traj.evaluate(0.0)[0]))
    short, long = runs
    # the same 13 start-up failures: more than 5% of the short run's 200 steps, less of the long run's
    assert short.solver_failures == long.solver_failures == 13
    assert np.flatnonzero(short.status).max() < 20
    assert short.completed and long.completed, (short.message, long.message)


def _log(k: int, failed) -> tuple:
    res = cdpr.sim.SimulationResult(
        motion="2T", cable_names=["a", "b", "c"], time=np.arange(k) * 1e-3, pose=np.full((k, 2), 0.5),
        reference=np.full((k, 2), 0.5), error=np.zeros((k, 2)), twist=np.zeros((k, 2)), commanded=np.ones((k, 3)),
        actual=np.ones((k, 3)), slack=np.zeros((k, 3), bool), lam_min=np.ones(k), lam_max=np.ones(k),
        status=np.zeros(k, np.int64), messages={int(s): f"failed at {s}" for s in failed})
    return res, np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]), [int(s) for s in failed]


def test_item6_a_burst_of_failures_is_not_diluted_by_a_long_run():
    """60 failures within 0.1 s of a 20 s run (0.3% of it) fail it: more than 5% of half a second."""
    res, anchors, missed = _log(20_000, np.arange(10_000, 10_060))
    out = runner_module.judge_run(res, anchors, missed, control_period=1e-3)
    assert not out.completed
    assert "failed on 60 steps between t = 10 s and 10.059 s" in out.message
    assert "5%, 25 of 500 steps, allowed in any 0.5 s" in out.message and "the first: failed at 10000" in out.message
    # 25 (5% of a window) is allowed, 26 not, in a long run and in a short one
    for k in (20_000, 100):
        assert runner_module.judge_run(*_log(k, np.arange(50, 75)), control_period=1e-3).completed
        assert not runner_module.judge_run(*_log(k, np.arange(50, 76)), control_period=1e-3).completed


def test_item6_property_a_longer_run_never_turns_a_failure_into_a_success():
    """Random failure patterns: the verdict on every prefix of a log is monotone in its length
    (once a run has failed, a longer one with the same steps has failed too), and a prefix is
    judged by its steps alone (the same count of start-up failures in any length)."""
    rng = np.random.default_rng(6)
    for _ in range(20):
        k = 3000
        failed = np.flatnonzero(rng.uniform(size=k) < rng.uniform(0.0, 0.08))
        verdicts = []
        for length in range(50, k + 1, 50):
            res, anchors, missed = _log(length, failed[failed < length])
            verdicts.append(runner_module.judge_run(res, anchors, missed, control_period=1e-3).completed)
        assert all(not b for a, b in zip(verdicts, verdicts[1:]) if not a)  # once False, False after
        counts = []
        for n in range(50, k + 1, 50):  # the most failures in any 500 consecutive steps, by brute force
            mask = np.isin(np.arange(n), failed).astype(int)
            counts.append(max(mask[i:i + 500].sum() for i in range(max(1, n - 499))))
        assert verdicts == [c <= 25 for c in counts]


def test_item6_failure_window_is_a_parameter_and_checked(P):
    with pytest.raises(ValueError, match="failure_window"):
        simulate(_controller(P), OwnPlant(P), duration=0.01, control_period=1e-3, failure_window=0.0)
    weak = dataclasses.replace(P, tension_max=np.full(4, 1.2))
    res = simulate(_controller(weak), OwnPlant(weak), duration=0.05, control_period=1e-3,
                   initial_pose=[0.55, 0.5, 0.0], failure_window=10.0)  # 50 failures of a 10 000-step window
    assert res.completed and res.solver_failures == 50


# --- issue 18, item 10: which plant ran ------------------------------------------------------
def test_item10_the_result_says_which_plant_ran(P):
    res = simulate(_controller(P), OwnPlant(P), duration=0.01, control_period=1e-3, initial_pose=[0.5, 0.5, 0.0],
                   metadata={"plant": "something else"})
    assert res.metadata["plant"] == "own" and res.metadata["plant_step"] == 1e-4
    assert res.metadata["winch_mode"] == "force" and res.robot is P
    from cdpr.sim.mujoco_plant import MujocoPlant

    res = simulate(_controller(P), MujocoPlant(P), duration=0.01, control_period=1e-3, initial_pose=[0.5, 0.5, 0.0])
    assert res.metadata["plant"] == "mujoco"
