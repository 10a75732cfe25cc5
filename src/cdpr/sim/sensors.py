"""The plant's side of encoder sensing (docs/sensing.md): what the drives and a pose sensor report.

:class:`EncoderSensor` reads the plant's true cable lengths (its own robot: pulleys where it
has them) as encoder counts relative to the home calibration — for ``torque`` winches the
cable the drums paid out (the rest lengths the motor angles give: a drum's encoder counts
its rotation, not the elastic cable's stretch) — with seeded Gaussian length noise where
configured, and takes the optional pose measurements (true pose plus seeded
noise, delivered after a latency).  The noise of step k is a function of (seed, k) alone
(:class:`NoiseStream`), so the compiled loop and the step-by-step loop, and a run split
between them at a cable event, read the same numbers.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._model import kernel_array, robot_model
from ..control._estimation_kernels import move_pose
from ..control.estimation import calibration_lengths, calibration_rest_lengths
from ..robot import CableRobot
from ..sensing import EncoderSensing
from ._sensor_kernels import encoder_counts_at, quantised_counts

__all__ = ["EncoderSensor", "NoiseStream", "NOISE_BLOCK_STEPS"]

#: control steps of one block of noise drawn at once
NOISE_BLOCK_STEPS = 4096
#: the streams of noise a run draws (one generator each, per block)
_LENGTH_STREAM, _POSE_STREAM = 1, 2


class NoiseStream:
    """Standard normal samples, ``width`` per control step, that depend only on ``(seed,
    stream, step)``: block ``b`` (steps ``b B .. (b + 1) B - 1``, ``B`` =
    :data:`NOISE_BLOCK_STEPS`) is drawn from ``numpy.random.default_rng((seed, stream, b))``."""

    def __init__(self, seed: int, stream: int, width: int) -> None:
        self.seed, self.stream, self.width = int(seed), int(stream), int(width)
        self._block: tuple[int, NDArray[np.float64]] | None = None

    def _get(self, b: int) -> NDArray[np.float64]:
        if self._block is None or self._block[0] != b:
            rng = np.random.default_rng((self.seed, self.stream, b))
            self._block = (b, rng.standard_normal((NOISE_BLOCK_STEPS, self.width)))
        return self._block[1]

    def rows(self, k0: int, k1: int) -> NDArray[np.float64]:
        """The samples of steps k0 .. k1-1: (k1 - k0, width)."""
        out = np.empty((max(0, k1 - k0), self.width))
        k = k0
        while k < k1:
            b = k // NOISE_BLOCK_STEPS
            end = min(k1, (b + 1) * NOISE_BLOCK_STEPS)
            out[k - k0: end - k0] = self._get(b)[k - b * NOISE_BLOCK_STEPS: end - b * NOISE_BLOCK_STEPS]
            k = end
        return out


class EncoderSensor:
    """The encoders (and the pose sensor) of the plant's ``robot`` under ``sensing``, at
    control period ``control_period`` s, seeded ``seed`` (see the module docstring).

    ``winch_mode`` the plant's: in ``torque`` mode the encoders are the drums' (:meth:`counts`
    takes the plant's rest lengths), zeroed where each cable is at its minimum tension at the
    calibration pose (:func:`~cdpr.control.estimation.calibration_rest_lengths`), and the
    resolution must be the drums' (``2 pi r / (G encoder_counts)`` of every winch of ``robot``,
    :func:`cdpr.winches.length_per_count`, to 1e-9 relative: ``ValueError`` otherwise)."""

    def __init__(self, robot: CableRobot, sensing: EncoderSensing, control_period: float, seed: int = 0,
                 winch_mode: str = "force") -> None:
        self.robot, self.sensing = robot, sensing
        self.model = robot_model(robot)
        self.resolution = float(sensing.length_resolution)
        self.drums = winch_mode == "torque"
        if self.drums:
            from ..winches import length_per_count

            per_count = length_per_count(robot.winches)
            if not np.all(np.abs(per_count - self.resolution) <= 1e-9 * self.resolution):
                i = int(np.argmax(~(np.abs(per_count - self.resolution) <= 1e-9 * self.resolution)))
                raise ValueError(f"sensing.length_resolution {self.resolution:.6g} m: the torque winches' drum "
                                 f"encoders count {per_count[i]:.6g} m of cable (cable {i} of the plant's robot "
                                 f"{robot.name!r}: 2 pi drum_radius / (gear_ratio encoder_counts)); leave "
                                 "length_resolution out to take the drums'")
            self.home_lengths = kernel_array(calibration_rest_lengths(robot, sensing, "plant's robot"))
        else:
            self.home_lengths = kernel_array(calibration_lengths(robot, sensing, "plant's robot"))
        meas = sensing.pose_measurement
        self.measurement_every, self.latency_steps = meas.steps(control_period) if meas is not None else (0, 0)
        self._pose_std = kernel_array(meas.noise) if meas is not None else np.zeros(robot.dof)
        self._length_noise = NoiseStream(seed, _LENGTH_STREAM, robot.n_cables)
        self._pose_noise = NoiseStream(seed, _POSE_STREAM, robot.dof)
        self._truth: deque[tuple[int, NDArray[np.float64]]] = deque(maxlen=self.latency_steps + 1)

    def length_noise(self, k0: int, k1: int) -> NDArray[np.float64]:
        """The length errors (k1 - k0, n) m of steps k0 .. k1-1."""
        if self.sensing.length_noise == 0:
            return np.zeros((max(0, k1 - k0), self.robot.n_cables))
        return np.ascontiguousarray(self._length_noise.rows(k0, k1) * self.sensing.length_noise)

    def pose_noise(self, k0: int, k1: int) -> NDArray[np.float64]:
        """The errors (k1 - k0, m) of the pose measurements taken at steps k0 .. k1-1 (m, rad)."""
        return np.ascontiguousarray(self._pose_noise.rows(k0, k1) * self._pose_std)

    def counts(self, pose: NDArray[np.float64], k: int,
               rest_lengths: NDArray[np.float64] | None = None) -> NDArray[np.int64]:
        """The encoder counts (n,) at control step ``k`` with the plant at the array-form ``pose``;
        torque winches (:attr:`drums`): of the plant's ``rest_lengths`` (n,) m (required), the
        cable the drums paid out."""
        noise = kernel_array(self.length_noise(k, k + 1)[0])
        if self.drums:
            if rest_lengths is None:
                raise ValueError("torque winches' encoders count the drums: the plant's rest lengths are needed")
            return quantised_counts(kernel_array(rest_lengths), self.home_lengths, self.resolution, noise)
        return encoder_counts_at(self.model, kernel_array(pose), self.home_lengths, self.resolution, noise)

    def read(self, plant: Any, pose: NDArray[np.float64], k: int) -> NDArray[np.int64]:
        """:meth:`counts` of ``plant`` at step ``k``, its platform at ``pose``: torque winches'
        encoders count its drums (``plant.rest_lengths()``), the others the geometry of ``pose``."""
        return self.counts(pose, k, plant.rest_lengths() if self.drums else None)

    def taken(self, k: int) -> bool:
        """Whether a pose measurement is taken at step ``k``."""
        return self.measurement_every > 0 and k >= 0 and k % self.measurement_every == 0

    def record(self, k: int, pose: NDArray[np.float64]) -> None:
        """The true pose at step ``k`` (kept for the measurements taken then: ``latency + 1`` steps)."""
        self._truth.append((int(k), np.array(pose, dtype=float)))

    def arriving(self, k: int) -> NDArray[np.float64] | None:
        """The pose measurement that arrives at step ``k`` (taken ``latency`` steps before, of the
        pose :meth:`record` was given then), or None."""
        j = k - self.latency_steps
        if not self.taken(j):
            return None
        for step, pose in self._truth:
            if step == j:
                return move_pose(self.model.motion, kernel_array(pose), kernel_array(self.pose_noise(j, j + 1)[0]))
        raise RuntimeError(f"the true pose of step {j} was not recorded")
