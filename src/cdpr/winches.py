"""Winch drivetrains: motor, gearbox and drum of a cable (docs/winches.md).

A cable may have a winch (a robot file's ``winch: {...}``, :attr:`cdpr.CableRobot.winches`):
a motor of rotor inertia ``inertia`` (kg m^2, motor side, gearbox and drum reflected to
it), a gearbox of ratio ``gear_ratio`` (motor turns per drum turn) and a drum of radius
``drum_radius`` (m), with viscous friction ``viscous`` (N m s/rad) and Coulomb friction
``coulomb`` (N m) on the motor side, a torque limit ``torque_max`` (N m), a speed limit
``speed_max`` (rad/s, motor side) and an incremental encoder of ``encoder_counts`` counts
per motor revolution.

Sign convention: the motor angle ``theta`` (rad) and speed ``omega`` (rad/s) are positive
when the drum reels cable in; the cable reeled in is ``(r / G) theta`` (m), so the cable's
rest length is ``l0 = l0(theta = 0) - (r / G) theta``.  A positive motor torque pulls on
the cable; the cable's tension ``T`` loads the motor with ``-(r / G) T``.  The motor's
equation (``torque`` winch mode, :mod:`cdpr.sim.plant`)::

    J omega' = tau_m(tau_cmd, omega) - (r / G) T - b omega - tau_c tanh(omega / omega_s)

with ``tau_m`` the command saturated at ``torque_max`` and derated by the drive's speed
limiter (:func:`motor_torque`) and ``omega_s = COULOMB_SPEED_FRACTION * speed_max`` the
velocity scale of the smooth Coulomb friction (:func:`friction_torque`).

Everything here is a pure function on arrays; the compiled plant repeats the same
formulas (``cdpr.sim._plant_kernels``) and the tests bind them.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["WINCH_FIELDS", "WINCH_UNITS", "Winch", "COULOMB_SPEED_FRACTION", "SPEED_BAND_FRACTION",
           "winch_of", "length_per_count", "drive_tension_max", "friction_torque", "motor_torque",
           "reflected_mass", "coulomb_speed", "speed_band"]

#: the fields of a winch, in the column order of :attr:`cdpr.CableRobot.winches`
WINCH_FIELDS = ("drum_radius", "gear_ratio", "inertia", "viscous", "coulomb", "torque_max", "speed_max",
                "encoder_counts")
#: the unit of each field
WINCH_UNITS = {"drum_radius": "m", "gear_ratio": "motor turns per drum turn", "inertia": "kg m^2, motor side",
               "viscous": "N m s/rad, motor side", "coulomb": "N m, motor side", "torque_max": "N m, motor",
               "speed_max": "rad/s, motor", "encoder_counts": "counts per motor revolution"}

#: the smooth Coulomb friction's velocity scale as a share of the speed limit:
#: ``tau_c tanh(omega / omega_s)`` with ``omega_s = COULOMB_SPEED_FRACTION * speed_max``
COULOMB_SPEED_FRACTION = 1e-3
#: the drive's speed limiter derates the torque linearly over this share of the speed limit
SPEED_BAND_FRACTION = 0.05


class Winch(NamedTuple):
    """One cable's winch (units: :data:`WINCH_UNITS`)."""

    drum_radius: float
    gear_ratio: float
    inertia: float
    viscous: float
    coulomb: float
    torque_max: float
    speed_max: float
    encoder_counts: float

    def as_dict(self) -> dict[str, Any]:
        """The robot file's ``winch`` mapping (``encoder_counts`` an integer)."""
        out: dict[str, Any] = {f: float(getattr(self, f)) for f in WINCH_FIELDS}
        out["encoder_counts"] = int(round(self.encoder_counts))
        return out


def winch_of(winches: NDArray[np.float64], i: int) -> Winch | None:
    """Cable i's :class:`Winch` from a robot's ``winches`` (n, 8) array; None without one."""
    row = winches[i]
    if not row[0] > 0.0:
        return None
    return Winch(*(float(v) for v in row))


def _columns(winches: ArrayLike) -> NDArray[np.float64]:
    w = np.asarray(winches, dtype=float)
    if w.ndim != 2 or w.shape[1] != len(WINCH_FIELDS):
        raise ValueError(f"winches must be an (n, {len(WINCH_FIELDS)}) array (columns {', '.join(WINCH_FIELDS)}); "
                         f"got shape {w.shape}")
    return w


def length_per_count(winches: ArrayLike) -> NDArray[np.float64]:
    """The cable length one encoder count stands for, (n,) m: the drum's circumference over
    the gear ratio and the counts per motor revolution, ``2 pi r / (G counts)``; NaN for a
    cable without a winch.  ``winches`` a robot's (n, 8) array (or the robot itself)."""
    w = _columns(getattr(winches, "winches", winches))
    has = w[:, 0] > 0.0
    out = np.full(w.shape[0], np.nan)
    out[has] = 2.0 * np.pi * w[has, 0] / (w[has, 1] * w[has, 7])
    return out


def drive_tension_max(winches: ArrayLike) -> NDArray[np.float64]:
    """The largest tension each drive can hold, (n,) N: ``T_max = torque_max G / r``
    (``+inf`` for a cable without a winch)."""
    w = _columns(getattr(winches, "winches", winches))
    has = w[:, 0] > 0.0
    out = np.full(w.shape[0], np.inf)
    out[has] = w[has, 5] * w[has, 1] / w[has, 0]
    return out


def reflected_mass(winches: ArrayLike) -> NDArray[np.float64]:
    """The winch's inertia seen along the cable, ``J (G / r)^2`` (n,) kg (0 without a winch)."""
    w = _columns(getattr(winches, "winches", winches))
    has = w[:, 0] > 0.0
    out = np.zeros(w.shape[0])
    out[has] = w[has, 2] * (w[has, 1] / w[has, 0]) ** 2
    return out


def coulomb_speed(speed_max: ArrayLike) -> NDArray[np.float64]:
    """The smooth Coulomb friction's velocity scale ``omega_s`` rad/s."""
    return COULOMB_SPEED_FRACTION * np.asarray(speed_max, dtype=float)


def speed_band(speed_max: ArrayLike) -> NDArray[np.float64]:
    """The width of the speed limiter's band ``omega_b`` rad/s (:func:`motor_torque`)."""
    return SPEED_BAND_FRACTION * np.asarray(speed_max, dtype=float)


def friction_torque(speed: ArrayLike, viscous: ArrayLike, coulomb: ArrayLike,
                    speed_max: ArrayLike) -> NDArray[np.float64]:
    """The friction torque N m opposing a motor speed ``omega`` rad/s:
    ``b omega + tau_c tanh(omega / omega_s)``, ``omega_s`` = :func:`coulomb_speed`.

    The tanh is Coulomb friction made smooth: it reaches 76 % of ``tau_c`` at ``omega_s``
    and 99.9 % at ``4 omega_s``, and is continuous through zero speed, so an integrator
    never sees its sign flip from step to step (no chattering); the price is that a load
    below ``tau_c`` makes the winch creep at ``omega_s atanh(tau / tau_c)`` instead of
    sticking (docs/winches.md)."""
    w = np.asarray(speed, dtype=float)
    return np.asarray(viscous) * w + np.asarray(coulomb) * np.tanh(w / coulomb_speed(speed_max))


def motor_torque(command: ArrayLike, speed: ArrayLike, torque_max: ArrayLike,
                 speed_max: ArrayLike) -> NDArray[np.float64]:
    """The torque the motor gives, N m: the command clipped to ``[lo(omega), hi(omega)]``
    with ``hi = torque_max clip((speed_max - omega) / omega_b, -1, 1)`` and
    ``lo = -torque_max clip((speed_max + omega) / omega_b, -1, 1)``, ``omega_b`` =
    :func:`speed_band`: up to ``speed_max - omega_b`` the command saturated at
    ``+-torque_max``; toward the speed limit the drive's speed limiter derates the torque
    that would speed the motor up linearly to 0 at ``speed_max``, and beyond it brakes (up
    to ``torque_max``), so the speed stays at the limit unless a load stronger than the
    motor drives it past."""
    w = np.asarray(speed, dtype=float)
    tm, wm = np.asarray(torque_max, dtype=float), np.asarray(speed_max, dtype=float)
    band = speed_band(wm)
    hi = tm * np.clip((wm - w) / band, -1.0, 1.0)
    lo = -tm * np.clip((wm + w) / band, -1.0, 1.0)
    return np.minimum(np.maximum(np.asarray(command, dtype=float), lo), hi)
