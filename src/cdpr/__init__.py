"""cdpr: cable-driven parallel robots.

Kinematics, dynamics, Cartesian stiffness, tension distribution, lower-bound stiffness
control (LBSC) and co-simulation.  Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

from . import models, winches
from .caspr import CasprError, list_cable_sets, load_caspr
from .dynamics import coriolis, forward_dynamics, gravity_term, inverse_dynamics, mass_matrix
from .kinematics import (
    cable_lengths,
    cable_vectors,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    structure_matrix,
    unit_vectors,
    wrench_closure,
)
from .planning import PlannedTrajectory, SplinePath, TrajectoryPath, time_optimal
from .robot import MOTION_PATTERNS, CableRobot, MotionPattern, Pose
from .robot_file import RobotFileError, dump_robot, load_robot, robot_from_dict, robot_to_dict, save_robot
from .statics import EquilibriumReport, static_equilibrium
from .stiffness import (
    AffineStiffness,
    StiffnessResult,
    affine_stiffness,
    rotation_weights,
    stiffness,
    structure_matrix_derivative,
    symmetric_eigenvalues,
)
from .tensions import METHODS, NullSpaceTracker, Status, TensionBatchResult, TensionResult, distribute_tensions, lbsc

__version__ = "0.1.0"

__all__ = [
    "METHODS", "NullSpaceTracker", "Status", "TensionBatchResult", "TensionResult", "distribute_tensions", "lbsc",
    "CasprError", "list_cable_sets", "load_caspr", "EquilibriumReport", "static_equilibrium",
    "PlannedTrajectory", "SplinePath", "TrajectoryPath", "time_optimal",
    "AffineStiffness", "CableRobot", "MOTION_PATTERNS", "MotionPattern", "Pose", "RobotFileError",
    "StiffnessResult", "affine_stiffness", "cable_lengths", "cable_vectors", "coriolis",
    "dump_robot", "forward_dynamics", "forward_kinematics", "gravity_term", "inverse_dynamics",
    "inverse_kinematics", "jacobian", "load_robot", "mass_matrix", "models", "robot_from_dict",
    "robot_to_dict", "rotation_weights", "save_robot", "stiffness", "structure_matrix",
    "structure_matrix_derivative", "symmetric_eigenvalues", "unit_vectors", "winches", "wrench_closure",
]
