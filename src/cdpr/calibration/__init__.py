"""Calibration: identify a robot's geometry from encoder readings (docs/calibration.md).

* :class:`Measurements`, :func:`read_measurements`, :func:`measurements_csv`: a campaign's
  encoder lengths (P, n) per pose and, optionally, external pose measurements;
* :func:`simulate_measurements`: a campaign on a plant robot whose geometry is known;
* :func:`calibrate` -> :class:`CalibrationResult`: nonlinear least squares with analytic
  Jacobians over anchors, attachments, pulley radii and axes and encoder offsets, the poses
  unknown without an external measurement (self-calibration); the combinations the readings
  cannot determine are reported in words and fixed by a gauge, never returned as numbers;
* :func:`suggest_poses`: poses in the wrench-feasible workspace that maximise the
  observability index O1 (Borm and Menq).
"""

from ._model import PARAMETER_GROUPS
from .measurements import Measurements, measurements_csv, read_measurements, simulate_measurements
from .poses import candidate_poses, observability, suggest_poses
from .solve import CalibrationResult, calibrate

__all__ = ["PARAMETER_GROUPS", "Measurements", "measurements_csv", "read_measurements", "simulate_measurements",
           "CalibrationResult", "calibrate", "suggest_poses", "observability", "candidate_poses"]
