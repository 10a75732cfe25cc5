"""Compiled encoder readings of the plant (docs/sensing.md): the definition is the plant's
true cable lengths (:func:`cdpr.kinematics.cable_lengths` of the plant's robot) quantised to
counts, or for torque winches the cable their drums paid out (the rest lengths the motor
angles give); ``tests/test_sensing.py`` binds the kernels to it."""

from __future__ import annotations

import numpy as np
from numba import njit

from .._kinematics_kernels import cable_lengths_at


@njit(cache=True)
def encoder_counts_at(model, x, home_lengths, resolution, length_noise):
    """The encoder counts (n,) int64 at the array-form pose x (m,): the nearest count to
    ``(l_i(x) + length_noise_i - home_lengths_i) / resolution`` (halves up, ``floor(q + 1/2)``),
    ``l(x)`` the cable lengths of ``model`` (pulleys and length offsets included), m."""
    return quantised_counts(cable_lengths_at(model, x), home_lengths, resolution, length_noise)


@njit(cache=True)
def quantised_counts(lengths, home_lengths, resolution, length_noise):
    """The nearest counts (n,) int64 to ``(lengths_i + length_noise_i - home_lengths_i) /
    resolution`` (halves up, ``floor(q + 1/2)``): an incremental encoder zeroed at
    ``home_lengths`` (m).  Torque winches' drums: ``lengths`` the rest lengths (the cable paid
    out, :func:`cdpr.sim._plant_kernels.winch_rest_lengths_into`), ``home_lengths`` those at the
    calibration."""
    n = lengths.shape[0]
    out = np.empty(n, dtype=np.int64)
    for i in range(n):
        out[i] = np.int64(np.floor((lengths[i] + length_noise[i] - home_lengths[i]) / resolution + 0.5))
    return out
