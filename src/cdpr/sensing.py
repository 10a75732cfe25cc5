"""What the controller knows: the sensing of a run (a case file's ``sensing:``, docs/sensing.md).

Two kinds, below both :mod:`cdpr.control` (the estimator) and :mod:`cdpr.sim` (the sensor):

* ``pose`` (the default, :data:`POSE_SENSING` is None): the controller is handed the plant's
  true pose and twist every control period (what ``cdpr`` did before sensing existed).
* ``encoders`` (:class:`EncoderSensing`): the controller receives the quantised encoder count
  of every winch, relative to a home calibration, and optionally a pose measurement at a lower
  rate with noise and latency; it computes its pose by forward kinematics on its own robot
  model and its twist by a filter (:class:`~cdpr.control.estimation.EncoderEstimator`).

Every value of the file is checked here (:func:`sensing_from_dict`); a bad one is a
:class:`~cdpr._files.FieldError` naming ``sensing.<field>`` (the case loader adds the file).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._files import FieldError, number_field

__all__ = ["SENSING_TYPES", "VELOCITY_FILTERS", "VelocityFilter", "PoseMeasurement", "EncoderSensing",
           "sensing_from_dict", "length_resolution_from_winch", "DEFAULT_CUTOFF", "DEFAULT_MAX_RESIDUAL",
           "DEFAULT_MAX_ITERATIONS", "DEFAULT_FUSION_GAIN"]

#: the kinds of sensing a case may give
SENSING_TYPES = ("pose", "encoders")
#: the velocity filters of :class:`VelocityFilter`
VELOCITY_FILTERS = ("lowpass",)
#: Hz, the velocity filter's default cut-off frequency
DEFAULT_CUTOFF = 50.0
#: m, the default largest length residual a forward-kinematics estimate may leave
DEFAULT_MAX_RESIDUAL = 1e-3
#: the default most Levenberg-Marquardt iterations per control period
DEFAULT_MAX_ITERATIONS = 50
#: the default share of a pose measurement's innovation that corrects the estimate
DEFAULT_FUSION_GAIN = 0.2

_KEYS = {"type", "length_resolution", "length_noise", "velocity_filter", "pose_measurement", "calibration_pose",
         "max_residual", "max_iterations", "seed"}
_FILTER_KEYS = {"type", "cutoff"}
_MEASUREMENT_KEYS = {"rate", "noise", "latency", "gain"}


def length_resolution_from_winch(drum_radius: float, gear_ratio: float, encoder_counts: float) -> float:
    """The cable length per encoder count (m) of a winch: one drum turn pays out ``2 pi
    drum_radius`` m of cable and takes ``gear_ratio`` motor turns of ``encoder_counts`` counts
    each, so ``2 pi r / (gear_ratio * counts)``.  ``drum_radius`` m, ``gear_ratio`` motor turns
    per drum turn, ``encoder_counts`` counts per motor revolution (all positive; ``ValueError``
    otherwise).  This is the one value :class:`EncoderSensing` takes (``length_resolution``),
    so a robot file's winch (drum, gear, encoder) gives it."""
    for name, v in (("drum_radius", drum_radius), ("gear_ratio", gear_ratio), ("encoder_counts", encoder_counts)):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                or not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive number; got {v!r}")
    return 2.0 * math.pi * float(drum_radius) / (float(gear_ratio) * float(encoder_counts))


@dataclass(frozen=True)
class VelocityFilter:
    """The estimator's twist: the finite difference of consecutive pose estimates (rotations:
    the rotation vector between them, base frame) through a first-order low-pass of cut-off
    ``cutoff`` Hz, discretised exactly for the control period T: ``v <- v + a (dX/T - v)``,
    ``a = 1 - exp(-2 pi cutoff T)`` (:meth:`coefficient`).  It lags a ramp by about
    ``1 / (2 pi cutoff)`` s and divides the quantisation's velocity noise ``resolution / T`` by
    about ``sqrt(2 / a)``."""

    cutoff: float = DEFAULT_CUTOFF
    type: str = "lowpass"

    def coefficient(self, period: float) -> float:
        """The low-pass's weight ``a`` in (0, 1] of a new difference at control period ``period`` s."""
        return 1.0 - math.exp(-2.0 * math.pi * self.cutoff * period)

    def as_dict(self) -> dict[str, Any]:
        return {"type": self.type, "cutoff": self.cutoff}


@dataclass(frozen=True)
class PoseMeasurement:
    """An absolute pose measurement (a camera, a laser tracker) at ``rate`` Hz, each a sample of
    the true pose with Gaussian noise of standard deviations ``noise`` (m,) (m for position
    coordinates, rad for rotation ones; 3R3T: a rotation vector composed onto the true rotation),
    delivered ``latency`` s after it was taken.  Taken every ``round(1 / (rate T))`` control
    periods from step 0 and delivered ``round(latency / T)`` periods later (:meth:`steps`).
    The estimator fuses it by a complementary filter of ``gain`` in (0, 1]: docs/sensing.md."""

    rate: float
    noise: NDArray[np.float64]
    latency: float = 0.0
    gain: float = DEFAULT_FUSION_GAIN

    def steps(self, period: float) -> tuple[int, int]:
        """(control periods between measurements, control periods of latency) at ``period`` s."""
        return max(1, int(round(1.0 / (self.rate * period)))), int(round(self.latency / period))

    def as_dict(self) -> dict[str, Any]:
        return {"rate": self.rate, "noise": [float(v) for v in self.noise], "latency": self.latency,
                "gain": self.gain}


@dataclass(frozen=True)
class EncoderSensing:
    """Encoder sensing (docs/sensing.md).

    ``length_resolution`` m of cable per encoder count (:func:`length_resolution_from_winch`
    from a winch's drum, gear and encoder); ``length_noise`` m, the standard deviation of a
    Gaussian error of each true length before it is quantised (default 0); the count is
    ``round((l - l_home) / length_resolution)``, ``l_home`` the cable's length at
    ``calibration_pose`` (array form; None: the robot's home pose), where the encoders were
    zeroed.  ``velocity_filter``; ``pose_measurement`` (optional); ``max_residual`` m: the
    largest length residual the forward kinematics may leave for its pose to be taken
    (otherwise the step counts as a failure of the estimator); ``max_iterations`` the most
    Levenberg-Marquardt iterations per period; ``seed`` of the noise."""

    length_resolution: float
    velocity_filter: VelocityFilter = field(default_factory=VelocityFilter)
    pose_measurement: PoseMeasurement | None = None
    length_noise: float = 0.0
    calibration_pose: NDArray[np.float64] | None = None
    max_residual: float = DEFAULT_MAX_RESIDUAL
    max_iterations: int = DEFAULT_MAX_ITERATIONS
    seed: int = 0
    type: str = "encoders"

    def __post_init__(self) -> None:
        if not (isinstance(self.length_resolution, (int, float)) and math.isfinite(self.length_resolution)
                and self.length_resolution > 0):
            raise ValueError(f"length_resolution must be a positive number of m per count; got "
                             f"{self.length_resolution!r}")
        if not (math.isfinite(self.length_noise) and self.length_noise >= 0):
            raise ValueError(f"length_noise must be a number >= 0 (m); got {self.length_noise!r}")
        if not (math.isfinite(self.max_residual) and self.max_residual > 0):
            raise ValueError(f"max_residual must be a positive number (m); got {self.max_residual!r}")
        if int(self.max_iterations) < 1:
            raise ValueError(f"max_iterations must be a positive integer; got {self.max_iterations!r}")

    def as_dict(self) -> dict[str, Any]:
        """The spec as a case file (and a result's metadata) writes it."""
        out: dict[str, Any] = {"type": "encoders", "length_resolution": self.length_resolution,
                               "length_noise": self.length_noise, "velocity_filter": self.velocity_filter.as_dict(),
                               "max_residual": self.max_residual, "max_iterations": int(self.max_iterations),
                               "seed": int(self.seed)}
        if self.calibration_pose is not None:
            out["calibration_pose"] = [float(v) for v in self.calibration_pose]
        if self.pose_measurement is not None:
            out["pose_measurement"] = self.pose_measurement.as_dict()
        return out


def _mapping(where: str, value: Any, keys: set[str]) -> Mapping:
    if not isinstance(value, Mapping):
        raise FieldError(where, f"a mapping with keys among {', '.join(sorted(keys))}", value)
    bad = sorted(str(k) for k in set(value) - keys)
    if bad:
        raise FieldError(f"{where}.{bad[0]}", f"no such key (allowed: {', '.join(sorted(keys))})")
    return value


def sensing_from_dict(spec: Any, dof: int, control_period: float, where: str = "sensing",
                      winch_resolution: float | None = None) -> EncoderSensing | None:
    """The case file's ``sensing`` field checked: None or ``pose`` gives None (the true pose);
    ``{type: encoders, length_resolution: m, ...}`` an :class:`EncoderSensing`.  ``dof`` the
    robot's coordinates (m), ``control_period`` s (a pose measurement's rate may not exceed the
    control rate, nor its latency be negative).  ``winch_resolution`` (m per count): the
    robot's winches' (every cable's winch the same, :func:`cdpr.winches.length_per_count`),
    taken where ``length_resolution`` is not given.  A bad value is a
    :class:`~cdpr._files.FieldError` naming ``where.field``."""
    if spec is None or spec == "pose":
        return None
    if isinstance(spec, str):
        raise FieldError(where, f"one of {', '.join(SENSING_TYPES)} or a mapping {{type: encoders, ...}}", spec)
    spec = _mapping(where, spec, _KEYS)
    kind = spec.get("type", "encoders")
    if kind == "pose":
        extra = sorted(str(k) for k in spec if k != "type")
        if extra:
            raise FieldError(f"{where}.{extra[0]}", "nothing else with type pose (the true pose is handed over)")
        return None
    if kind not in SENSING_TYPES:
        raise FieldError(f"{where}.type", " or ".join(SENSING_TYPES), kind)
    if "length_resolution" not in spec:
        if winch_resolution is None:
            raise FieldError(f"{where}.length_resolution", "a value (required key is missing, as the robot's cables "
                             "have no winches with one encoder resolution): m of cable per count")
        res = float(winch_resolution)
    else:
        res = number_field(f"{where}.length_resolution", spec["length_resolution"], positive=True,
                           unit=" (m per count)")
    noise = number_field(f"{where}.length_noise", spec.get("length_noise", 0.0), minimum=0.0, unit=" (m)")
    vf = _mapping(f"{where}.velocity_filter", spec.get("velocity_filter", {}), _FILTER_KEYS)
    vtype = vf.get("type", "lowpass")
    if vtype not in VELOCITY_FILTERS:
        raise FieldError(f"{where}.velocity_filter.type", " or ".join(VELOCITY_FILTERS), vtype)
    cutoff = number_field(f"{where}.velocity_filter.cutoff", vf.get("cutoff", DEFAULT_CUTOFF), positive=True,
                          unit=" (Hz)")
    meas = None
    if spec.get("pose_measurement") is not None:
        pm = _mapping(f"{where}.pose_measurement", spec["pose_measurement"], _MEASUREMENT_KEYS)
        if "rate" not in pm:
            raise FieldError(f"{where}.pose_measurement.rate", "a value (required key is missing): Hz")
        rate = number_field(f"{where}.pose_measurement.rate", pm["rate"], positive=True, unit=" (Hz)")
        if rate > (1.0 + 1e-9) / control_period:
            raise FieldError(f"{where}.pose_measurement.rate", f"at most the control rate {1.0 / control_period:g} Hz",
                             pm["rate"])
        raw = pm.get("noise", 0.0)
        vals = raw if isinstance(raw, list) else [raw] * dof
        if len(vals) != dof:
            raise FieldError(f"{where}.pose_measurement.noise", f"a number or a list of {dof} (m, rad)", raw)
        std = np.array([number_field(f"{where}.pose_measurement.noise" + (f"[{i}]" if isinstance(raw, list) else ""),
                                     v, minimum=0.0, unit=" (m or rad)") for i, v in enumerate(vals)])
        latency = number_field(f"{where}.pose_measurement.latency", pm.get("latency", 0.0), minimum=0.0, unit=" (s)")
        if latency > 10.0:
            raise FieldError(f"{where}.pose_measurement.latency", "at most 10 s", pm["latency"])
        gain = number_field(f"{where}.pose_measurement.gain", pm.get("gain", DEFAULT_FUSION_GAIN), positive=True)
        if gain > 1.0:
            raise FieldError(f"{where}.pose_measurement.gain", "a number in (0, 1]", pm["gain"])
        meas = PoseMeasurement(rate, std, latency, gain)
    cal = spec.get("calibration_pose")
    if cal is not None:
        if not isinstance(cal, list) or len(cal) != dof:
            raise FieldError(f"{where}.calibration_pose", f"a list of {dof} numbers (an array-form pose)", cal)
        cal = np.array([number_field(f"{where}.calibration_pose[{i}]", v) for i, v in enumerate(cal)])
    max_res = number_field(f"{where}.max_residual", spec.get("max_residual", DEFAULT_MAX_RESIDUAL), positive=True,
                           unit=" (m)")
    its = spec.get("max_iterations", DEFAULT_MAX_ITERATIONS)
    if isinstance(its, bool) or not isinstance(its, int) or not 1 <= its <= 10_000:
        raise FieldError(f"{where}.max_iterations", "an integer from 1 to 10000", its)
    seed = spec.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise FieldError(f"{where}.seed", "an integer >= 0", seed)
    return EncoderSensing(res, VelocityFilter(cutoff, vtype), meas, noise, cal, max_res, its, seed)
