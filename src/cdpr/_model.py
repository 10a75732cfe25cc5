"""The compiled robot model and the integer codes every kernel shares.

This module sits at the bottom of the package: it imports nothing of ``cdpr`` (the robot
arrives duck-typed), so every kernel module can import it.

* Integer codes, defined once: the motion patterns (``MOTION_*``, mirrored by
  ``MotionPattern.code``), the outcome of a kernel (``OPTIMAL`` ... ``SOLVER_ERROR``
  mirrored by :class:`cdpr.tensions.Status`, plus two kernel-only outcomes) and the winch
  modes (``WINCH_*``, mirrored by :data:`cdpr.messages.WINCH_MODES`).
* :class:`RobotModel`: a robot's data as the kernels take it, in 3-D form (planar and
  point-mass robots embedded with z = 0; the robot's coordinates picked out of a spatial
  ``(f, m)`` 6-vector by ``idx``).  Built once per robot and revision by
  :func:`robot_model`, so a robot changed after a controller or plant was built is seen
  whole by every kernel, never half.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

__all__ = [
    "MOTION_2T", "MOTION_1R2T", "MOTION_3T", "MOTION_3R3T", "MOTION_CODES",
    "OPTIMAL", "INFEASIBLE", "SINGULAR", "UNBOUNDED", "SOLVER_ERROR", "BOUND_UNREACHABLE", "HAND_OVER",
    "WINCH_FORCE", "WINCH_LENGTH", "WINCH_TORQUE", "WINCH_CODES", "TENSION_STEP_LP", "TENSION_STEP_LBSC",
    "PLANT_OK", "PLANT_NAN", "PLANT_ESCAPED", "RANK_TOL",
    "PULLEY_OK", "PULLEY_ON_AXIS", "PULLEY_INSIDE", "PULLEY_TOL",
    "RobotModel", "robot_model", "kernel_array",
]

# --- motion patterns (``MotionPattern.code``) ------------------------------------------
MOTION_2T = 0
MOTION_1R2T = 1
MOTION_3T = 2
MOTION_3R3T = 3
MOTION_CODES = {"2T": MOTION_2T, "1R2T": MOTION_1R2T, "3T": MOTION_3T, "3R3T": MOTION_3R3T}

# --- outcomes (``cdpr.tensions.Status`` mirrors 0-4) --------------------------------------
OPTIMAL = 0            #: the request is met
INFEASIBLE = 1         #: the wrench (or the desired stiffness) is out of reach within the limits
SINGULAR = 2           #: rank-deficient structure matrix, or a cable of zero length
UNBOUNDED = 3          #: the cost decreases without limit
SOLVER_ERROR = 4       #: the numerical method stopped without an answer
BOUND_UNREACHABLE = 5  #: kernel only: wrench feasible, stiffness bound not (Status.INFEASIBLE)
HAND_OVER = 6          #: kernel only: the compiled route cannot finish; the general path takes over

# --- winch modes (``cdpr.messages.WINCH_MODES``) ------------------------------------------
WINCH_FORCE = 0   #: ideal tension source
WINCH_LENGTH = 1  #: the winch holds a rest length; the cable is a pull-only spring
WINCH_TORQUE = 2  #: the command is the motor torque; the winch's drum pays the cable (a pull-only spring) out or in
WINCH_CODES = {"force": WINCH_FORCE, "length": WINCH_LENGTH, "torque": WINCH_TORQUE}

# --- compiled tension steps of the controller (``Method.compiled_step``) -------------------
TENSION_STEP_LP = 0    #: least-cost tensions, degree of redundancy 1
TENSION_STEP_LBSC = 1  #: LBSC, degree of redundancy 1

# --- certification of an answer (``tensions._problem_kernels.certify``) -----------------
CERT_OK = 0          #: finite, within the limits, the wrench met
CERT_NOT_FINITE = 1  #: a tension is NaN or infinite
CERT_LIMITS = 2      #: a tension is outside its limits
CERT_RESIDUAL = 3    #: the wrench residual is above its tolerance
#: how far below the LBSC bound a certified smallest eigenvalue may be, relative to max(1, |bound|)
BOUND_TOL = 1e-6

# --- outcome of the plant's integration -------------------------------------------------
PLANT_OK = 0       #: integrated
PLANT_NAN = 1      #: the state became NaN or infinite
PLANT_ESCAPED = 2  #: a cable is longer than physically possible (the platform has escaped)

# --- pulley geometry (``cdpr.pulleys``, docs/pulleys.md) ---------------------------------
PULLEY_OK = 0       #: B outside the wheel's circle and off the swivel axis
PULLEY_ON_AXIS = 1  #: singular: B on the swivel axis (the swivel angle is undefined)
PULLEY_INSIDE = 2   #: invalid: B inside or on the wheel's circle (no free segment); r = 0: B on A
#: m: B within this distance of the swivel axis is on it; a free segment this short is none
PULLEY_TOL = 1e-12

#: relative singular-value threshold below which the structure matrix counts as rank-deficient
RANK_TOL = 1e-9

_INDEX3D = {MOTION_2T: (0, 1), MOTION_1R2T: (0, 1, 5), MOTION_3T: (0, 1, 2), MOTION_3R3T: (0, 1, 2, 3, 4, 5)}


class RobotModel(NamedTuple):
    """A robot in the form every kernel takes (one dtype and layout per field).

    ``motion`` a ``MOTION_*`` code; ``idx`` (m,) int64, the robot's coordinates within a
    spatial ``(f, m)`` 6-vector; ``anchors`` (n, 3) m base frame; ``attachments`` (n, 3) m
    platform frame; ``stiffness`` (n,) N/m; ``mass`` kg; ``com`` (3,) m platform frame;
    ``inertia`` (3, 3) kg m^2 about the COM (planar: ``diag(1, 1, Izz)``, point: zeros);
    ``gravity`` (3,) m/s^2; ``tension_min``, ``tension_max`` (n,) N; the pulleys
    (docs/pulleys.md): ``pulley_radii`` (n,) m (0: a point anchor), ``pulley_axes`` and
    ``pulley_references`` (n, 3) unit vectors (zero rows for point anchors),
    ``length_offsets`` (n,) m (winch to anchor, added to every length); ``has_pulleys``
    whether any radius is positive; ``winches`` (n, 8) the winch drivetrains, columns
    ``drum_radius, gear_ratio, inertia, viscous, coulomb, torque_max, speed_max,
    encoder_counts`` (``cdpr.winches.WINCH_FIELDS``; zero rows: no winch), ``has_winches``
    whether every cable has one; ``cable_weights`` (n,) N/m the weight per unstrained metre
    ``mass_per_length |gravity|`` and ``cable_ea`` (n,) N the axial rigidity EA
    (``CableRobot.axial_rigidity``; on a robot without sagging cables, where no kernel reads
    it, the given ``cable_ea``, 0 where none), ``sag`` (n,) bool whether cable i is a
    catenary (mass > 0; docs/sag.md), ``has_sag`` whether any is; ``sag_state`` (n, 3) the
    last end forces ``H, V`` (N) and anchor tension (N) the plant's kernels solved for each
    sagging cable: a warm start only (it changes where the Newton solve starts, not its
    answer beyond the solve's tolerance), written by the kernels.  All float arrays are C-contiguous, float64 and
    writeable (one compiled specialisation).
    """

    motion: int
    idx: np.ndarray
    anchors: np.ndarray
    attachments: np.ndarray
    stiffness: np.ndarray
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray
    tension_min: np.ndarray
    tension_max: np.ndarray
    pulley_radii: np.ndarray
    pulley_axes: np.ndarray
    pulley_references: np.ndarray
    length_offsets: np.ndarray
    has_pulleys: bool
    winches: np.ndarray
    has_winches: bool
    cable_weights: np.ndarray
    cable_ea: np.ndarray
    sag: np.ndarray
    has_sag: bool
    sag_state: np.ndarray


def kernel_array(x: Any, ndim: int | None = None) -> np.ndarray:
    """``x`` as a C-contiguous, writeable float64 array (the one layout kernels are compiled for)."""
    a = np.asarray(x, dtype=np.float64)
    if not (a.flags.c_contiguous and a.flags.writeable):
        a = np.array(a, dtype=np.float64, order="C")
    if ndim is not None and a.ndim != ndim:
        raise ValueError(f"expected a {ndim}-D array; got shape {a.shape}")
    return a


def _lift(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    if v.shape[-1] == 3:
        return kernel_array(v)
    return kernel_array(np.concatenate([v, np.zeros(v.shape[:-1] + (1,))], axis=-1))


def _build(robot: Any) -> RobotModel:
    code = MOTION_CODES[str(robot.motion)]
    if code == MOTION_3R3T:
        inertia = np.asarray(robot.inertia, dtype=np.float64)
    elif code == MOTION_1R2T:
        inertia = np.diag([1.0, 1.0, float(np.asarray(robot.inertia).reshape(-1)[0])])
    else:
        inertia = np.zeros((3, 3))
    return RobotModel(
        motion=code,
        idx=np.array(_INDEX3D[code], dtype=np.int64),
        anchors=_lift(robot.anchors),
        attachments=_lift(robot.attachments),
        stiffness=kernel_array(robot.cable_stiffness),
        mass=float(robot.mass),
        com=_lift(robot.center_of_mass),
        inertia=kernel_array(inertia),
        gravity=_lift(robot.gravity),
        tension_min=kernel_array(robot.tension_min),
        tension_max=kernel_array(robot.tension_max),
        pulley_radii=kernel_array(robot.pulley_radii),
        pulley_axes=_lift(robot.pulley_axes),
        pulley_references=_lift(robot.pulley_references),
        length_offsets=kernel_array(robot.length_offsets),
        has_pulleys=bool(np.any(robot.pulley_radii > 0.0)),
        winches=kernel_array(robot.winches),
        has_winches=bool(np.all(robot.winches[:, 0] > 0.0)),
        cable_weights=kernel_array(robot.cable_weights),
        cable_ea=kernel_array(robot.axial_rigidity if robot.has_sag else robot.cable_ea),
        sag=np.ascontiguousarray(robot.cable_mass_per_length > 0.0),
        has_sag=bool(np.any(robot.cable_mass_per_length > 0.0)),
        sag_state=np.concatenate([np.full((robot.n_cables, 1), -1.0), np.zeros((robot.n_cables, 2))], axis=1),
    )


def _content_key(robot: Any) -> tuple:
    return (str(robot.motion), robot.anchors.tobytes(), robot.attachments.tobytes(),
            robot.cable_stiffness.tobytes(), float(robot.mass), robot.center_of_mass.tobytes(),
            np.asarray(robot.inertia).tobytes(), robot.gravity.tobytes(), robot.tension_min.tobytes(),
            robot.tension_max.tobytes(), robot.pulley_radii.tobytes(), robot.pulley_axes.tobytes(),
            robot.length_offsets.tobytes(), robot.winches.tobytes(),
            np.asarray(getattr(robot, "cable_mass_per_length", np.zeros(0))).tobytes(),
            np.asarray(getattr(robot, "cable_ea", np.zeros(0))).tobytes())


def robot_model(robot: Any) -> RobotModel:
    """The :class:`RobotModel` of a :class:`~cdpr.CableRobot`, cached on the robot.

    The cache is keyed on the robot's ``revision`` (bumped by every change of the robot)
    where it has one, else on the content of its arrays; a changed robot gets a new model.
    """
    revision = getattr(robot, "revision", None)
    key: Any = ("revision", revision) if revision is not None else _content_key(robot)
    cached = robot.__dict__.get("_robot_model_cache")
    if cached is not None and cached[0] == key:
        return cached[1]
    model = _build(robot)
    object.__setattr__(robot, "_robot_model_cache", (key, model))
    return model


def finite_tension_max(robot: Any) -> bool:
    """Whether every maximum tension of ``robot`` is finite (cached with its model)."""
    model = robot_model(robot)
    cached = robot.__dict__.get("_finite_max_cache")
    if cached is not None and cached[0] is model:
        return cached[1]
    finite = bool(np.all(np.isfinite(model.tension_max)))
    object.__setattr__(robot, "_finite_max_cache", (model, finite))
    return finite
