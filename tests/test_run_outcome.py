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
