"""The robot's batched pulley path (``cdpr.pulleys.cable_paths``, ``path_lengths``) works on
slices of a batch (``CHUNK_ENTRIES``); each pose is computed alone, so the numbers equal the
whole-batch definition (``geometry_of``) bit for bit, whatever the slicing, singular and
invalid poses included, and a robot's lengths and Jacobian on a large batch equal its
one-pose values."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr import pulleys
from cdpr._model import PULLEY_INSIDE, PULLEY_OK, PULLEY_ON_AXIS
from cdpr.pulleys import cable_paths, geometry_of, path_lengths, robot_pulleys
from conftest import random_pose, random_robot, with_pulleys


def batch_points(rng: np.random.Generator, robot, count: int) -> np.ndarray:
    """Attachment points (count, n, d) of random poses, with some cables put inside their
    wheel or on their swivel axis (in front of and behind the anchor)."""
    from cdpr.robot import pose_arrays

    X = np.array([random_pose(rng, robot) for _ in range(count)])
    p, R, _ = pose_arrays(robot, X)
    B = p[:, None, :] + np.einsum("kij,nj->kni", R, robot.attachments)
    A, a, r = np.asarray(robot.anchors), robot.pulley_axes, robot.pulley_radii
    cables = np.flatnonzero(r > 0)
    for q in rng.choice(count, count // 20, replace=False):
        i = int(rng.choice(cables))
        B[q, i] = rng.choice([A[i] + a[i] * rng.uniform(-0.5, 0.5), A[i] + 0.3 * r[i] * np.roll(a[i], 1)])
    return B


@pytest.mark.parametrize("motion", ["1R2T", "3R3T"])
def test_sliced_batches_equal_the_whole_batch_definition(monkeypatch, motion):
    rng = np.random.default_rng(11)
    robot = with_pulleys(rng, random_robot(rng, motion, 8))
    P = robot_pulleys(robot)
    A = np.asarray(robot.anchors, dtype=float)
    count = 3 * pulleys.CHUNK_ENTRIES // robot.n_cables + 7  # several slices and a short one
    B = batch_points(rng, robot, count)
    g = geometry_of(A, P, B)
    assert {PULLEY_OK, PULLEY_INSIDE, PULLEY_ON_AXIS} <= set(np.unique(g.status).tolist())
    for entries in (pulleys.CHUNK_ENTRIES, 5, 1 << 30):  # slices of 2048 poses, of one pose, one slice
        monkeypatch.setattr(pulleys, "CHUNK_ENTRIES", entries)
        lengths, units, free, status = cable_paths(A, P, B)
        np.testing.assert_array_equal(lengths, g.lengths)
        np.testing.assert_array_equal(units, g.units)
        np.testing.assert_array_equal(free, g.free_lengths)
        np.testing.assert_array_equal(status, g.status)
        only, st = path_lengths(A, P, B)
        np.testing.assert_array_equal(only, g.lengths)
        np.testing.assert_array_equal(st, g.status)
    empty = cable_paths(A, P, B[:0])
    assert [v.shape for v in empty] == [(0, 8), (0, 8, robot.motion.dim), (0, 8), (0, 8)]


def test_robot_batches_equal_single_poses():
    rng = np.random.default_rng(12)
    robot = with_pulleys(rng, random_robot(rng, "3R3T", 7))
    X = np.array([random_pose(rng, robot) for _ in range(pulleys.CHUNK_ENTRIES // 7 + 3)])
    L, J = robot.cable_lengths(X), robot.jacobian(X)
    for k in rng.choice(len(X), 12, replace=False):
        np.testing.assert_array_equal(L[k], robot.cable_lengths(X[k]))
        np.testing.assert_array_equal(J[k], robot.jacobian(X[k]))


def test_a_zoo_robot_takes_pulleys_and_read_only_poses():
    """IPAnema 2 (3R3T, a read-only home pose) with pulleys built from the zoo's model, as
    benchmarks/pulleys.py builds it: the home-pose check and read-only pose arrays work."""
    import dataclasses

    import cdpr

    robot = cdpr.models.load("ipanema2")
    home = robot.home_pose
    assert not home.flags.writeable
    axes = np.zeros((8, 3))
    axes[:, 2] = -np.sign(np.asarray(robot.anchors)[:, 2] - home[2])
    pr = dataclasses.replace(robot, pulley_radii=np.full(8, 0.05), pulley_axes=axes)
    np.testing.assert_array_equal(robot.cable_lengths(home), robot.cable_lengths(home.copy()))
    assert np.all(pr.cable_lengths(home) > robot.cable_lengths(home))
