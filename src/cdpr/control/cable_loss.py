"""What a controller knows of failed cables (see :mod:`cdpr.sim.events`), and the robot it still commands.

A broken cable carries no tension and adds no stiffness.  A locked winch keeps its last
command: in ``force`` mode its cable keeps that tension; in ``length`` mode it keeps that
rest length, so its tension follows the pose, ``k (l(X) - l0)`` when taut.  The controller
subtracts the locked cables' wrench from the one it needs and distributes the rest over
the cables it still commands (:attr:`CableLoss.commanded_robot`); when fewer cables remain
than the platform has degrees of freedom, no distribution exists and every step says so.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from ..kinematics import cable_lengths, structure_matrix
from ..robot import CableRobot


def sub_robot(robot: CableRobot, keep: NDArray[np.intp], what: str) -> CableRobot:
    """``robot`` with only the cables ``keep`` (indices), named after ``what`` became of the others."""
    names = list(robot.cable_names) if robot.cable_names else [f"cable {i}" for i in range(robot.n_cables)]
    return dataclasses.replace(
        robot, name=f"{robot.name} ({what})", anchors=robot.anchors[keep], attachments=robot.attachments[keep],
        cable_stiffness=robot.cable_stiffness[keep], tension_min=robot.tension_min[keep],
        tension_max=robot.tension_max[keep], cable_names=[names[i] for i in keep],
        pulley_radii=robot.pulley_radii[keep], pulley_axes=robot.pulley_axes[keep],
        length_offsets=robot.length_offsets[keep],
        cable_mass_per_length=robot.cable_mass_per_length[keep], cable_ea=robot.cable_ea[keep],
        # the drives' limits are in tension_max already; the tension methods need no more
        winches=None,  # type: ignore[arg-type]
        home_pose=None)  # the cables left may not reach the full robot's home: the controller needs none


class CableLoss:
    """The failed cables of ``robot`` (index -> (kind, held command)) under ``winch_mode``."""

    def __init__(self, robot: CableRobot, winch_mode: str) -> None:
        self.robot = robot
        self.winch_mode = winch_mode
        self.failed: dict[int, tuple[str, float]] = {}
        self._update()

    def add(self, cable: int, kind: str, held: float) -> None:
        """Cable ``cable`` broke (``cable_break``) or its winch holds ``held`` (``winch_lock``)."""
        if not 0 <= cable < self.robot.n_cables:
            raise ValueError(f"cable {cable}: the robot has cables 0 to {self.robot.n_cables - 1}")
        self.failed[int(cable)] = (kind, float(held))
        self._update()

    def _update(self) -> None:
        n, m = self.robot.n_cables, self.robot.dof
        self.commanded = np.array([i for i in range(n) if i not in self.failed], dtype=np.intp)
        self.locked = np.array([i for i, (k, _) in self.failed.items() if k == "winch_lock"], dtype=np.intp)
        self.broken = np.array([i for i, (k, _) in self.failed.items() if k == "cable_break"], dtype=np.intp)
        broken = set(self.broken.tolist())
        self.attached = np.array([i for i in range(n) if i not in broken], dtype=np.intp)
        self.commanded_robot = (sub_robot(self.robot, self.commanded, "cables still commanded")
                                if len(self.commanded) >= m else None)
        self.attached_robot = (sub_robot(self.robot, self.attached, "cables still attached")
                               if len(self.attached) >= m else None)

    def failed_tensions(self, pose: NDArray[np.float64]) -> NDArray[np.float64]:
        """Tensions (n,) N of the failed cables at ``pose`` (zero elsewhere): broken 0, locked
        at their held tension (force), their spring tension at the held rest length (length)
        or the tension their held motor torque holds (torque)."""
        t = np.zeros(self.robot.n_cables)
        if len(self.locked):
            held = np.array([self.failed[i][1] for i in self.locked])
            if self.winch_mode == "force":
                t[self.locked] = held
            elif self.winch_mode == "torque":  # the held motor torque, statically: T = tau G / r
                w = self.robot.winches[self.locked]
                t[self.locked] = np.maximum(held * w[:, 1] / w[:, 0], 0.0)
            else:
                L = cable_lengths(self.robot, pose)[self.locked]
                t[self.locked] = np.maximum(self.robot.cable_stiffness[self.locked] * (L - held), 0.0)
        return t

    def remaining_wrench(self, pose: NDArray[np.float64], wrench: NDArray[np.float64],
                         failed_tensions: NDArray[np.float64]) -> NDArray[np.float64]:
        """The wrench (m,) the commanded cables must produce: ``wrench`` less the locked cables'."""
        if not len(self.locked):
            return wrench
        AT = structure_matrix(self.robot, pose)
        return wrench - AT[:, self.locked] @ failed_tensions[self.locked]

    def options(self, options: Mapping[str, Any]) -> dict[str, Any]:
        """Tension options for the commanded cables (per-cable ``cost`` and limits sliced)."""
        out = dict(options)
        n = self.robot.n_cables
        for key in ("cost", "tension_min", "tension_max", "reference"):
            if key in out and np.shape(out[key]) == (n,):
                out[key] = np.asarray(out[key], dtype=float)[self.commanded]
        return out

    def describe(self) -> str:
        names = self.robot.cable_names
        return ", ".join(f"{names[i] if i < len(names) else f'cable index {i}'} "
                         f"{'broken' if k == 'cable_break' else 'locked'}" for i, (k, _) in sorted(self.failed.items()))
