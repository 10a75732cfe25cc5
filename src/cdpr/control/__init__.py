"""Trajectories and the task-space feedback-linearisation controller."""

from .controller import WINCH_MODES, Command, FeedbackLinearizationController, MeasuredState, pose_error
from .trajectories import (
    CircleTrajectory,
    LinearTrajectory,
    QuinticTrajectory,
    Trajectory,
    WaypointTrajectory,
    so3_left_jacobian,
    trajectory_from_dict,
)

__all__ = [
    "Command", "CircleTrajectory", "FeedbackLinearizationController", "LinearTrajectory", "MeasuredState",
    "QuinticTrajectory", "Trajectory", "WINCH_MODES", "WaypointTrajectory", "pose_error",
    "so3_left_jacobian", "trajectory_from_dict",
]
