"""Pulleys in the pictures (issue 20): the viewer's scene, the animations and ``cdpr info``.

The drawing is checked against the model (:func:`cdpr.pulleys.pulley_geometry`, the robot's
lengths) and against geometry that owes nothing to the code that drew it: every drawn wheel
point lies at the radius from the centre, in one plane that holds the swivel axis and the
attachment point (the swivel), the free segment leaves the wheel tangentially at the exit
point, and free segment + drawn arc + offset add up to the robot's cable length.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

import cdpr
from cdpr.cli import main
from cdpr.pulleys import PULLEY_INSIDE, PULLEY_OK, pulley_geometry
from cdpr.robot import pose_arrays
from cdpr.robot_file import dump_robot, load_robot
from cdpr.viewer import scene as sc
from conftest import robot_cases

#: the paper's robot with pulleys on three cables (the first keeps its point anchor): the lower
#: right one fed horizontally from the right, the upper ones from below along the frame's posts
PAPER_AXES = {1: [-1.0, 0.0], 2: [0.0, 1.0], 3: [0.0, 1.0]}


def paper_with_pulleys(tmp_path, radius: float = 0.03, offset: float = 0.2):
    """A robot file: ``paper_planar`` dumped, with ``pulley: {radius, axis}`` on three cables
    and a ``length_offset`` on the last; returns its path and the loaded robot."""
    d = yaml.safe_load(dump_robot(cdpr.models.load("paper_planar")))
    for i, axis in PAPER_AXES.items():
        d["cables"][i]["pulley"] = {"radius": radius, "axis": axis}
    d["cables"][3]["length_offset"] = offset
    d["name"] = "paper-planar-pulleys"
    path = tmp_path / "paper_pulleys.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    return path, load_robot(path)


def ipanema_with_pulleys(radius: float = 0.08):
    """IPAnema 2 (3R3T, with its home_pose) with a pulley on every cable, each fed horizontally
    from outside the frame toward its vertical centre line."""
    r = cdpr.models.load("ipanema2")
    axes = r.anchors.mean(axis=0) - r.anchors
    axes[:, 2] = 0.0
    return dataclasses.replace(r, name="ipanema2-pulleys", pulley_radii=np.full(r.n_cables, radius),
                               pulley_axes=axes)


def attachment_points(robot, x):
    p, R, _ = pose_arrays(robot, x)
    return p[0] + robot.attachments @ R[0].T


def lift(v):
    v = np.asarray(v, dtype=float)
    return v if v.shape[-1] == 3 else np.concatenate([v, np.zeros(v.shape[:-1] + (1,))], axis=-1)


def check_drawing_against_geometry(robot, x, drawn):
    """The drawing of ``robot`` at ``x`` against the model and against plain geometry."""
    B = attachment_points(robot, x)
    g = pulley_geometry(robot.anchors, np.where(robot.pulley_radii[:, None] > 0, robot.pulley_axes, 1.0),
                        robot.pulley_radii, B, robot.length_offsets)
    idx = np.flatnonzero(robot.pulley_radii > 0)
    np.testing.assert_array_equal(drawn.cables, idx)
    np.testing.assert_allclose(drawn.centers, lift(g.centers[0, idx]), rtol=0, atol=1e-13)
    np.testing.assert_allclose(drawn.exit_points, lift(g.exit_points[0, idx]), rtol=0, atol=1e-13)
    np.testing.assert_allclose(drawn.wrap_angles, g.wrap_angles[0, idx], rtol=0, atol=1e-13)
    np.testing.assert_allclose(drawn.swivel_angles, g.swivel_angles[0, idx], rtol=0, atol=1e-13)
    lengths = robot.cable_lengths(x)
    for k, i in enumerate(idx):
        r, A, Bi = robot.pulley_radii[i], lift(robot.anchors[i]), lift(B[i])
        M, C = drawn.centers[k], drawn.exit_points[k]
        a = lift(robot.pulley_axes[i])
        wheel, arc = drawn.wheels[k], drawn.arcs[k]
        tol = 1e-12 * max(1.0, float(np.abs(A).max()))
        # the wheel: a closed circle of radius r about M through A, in the plane of the axis and B
        np.testing.assert_allclose(np.linalg.norm(wheel - M, axis=1), r, rtol=0, atol=tol)
        np.testing.assert_allclose(wheel[0], A, rtol=0, atol=tol)
        np.testing.assert_array_equal(wheel[-1], wheel[0])
        normal = np.linalg.svd(wheel - wheel.mean(axis=0))[2][-1]  # the plane the drawn points span
        assert abs(normal @ a) < 1e-9 and abs(normal @ (Bi - A)) < 1e-9 * np.linalg.norm(Bi - A)
        assert (M - A) @ (Bi - A) > 0  # the wheel on B's side of the axis
        assert abs((M - A) @ a) < tol  # touching the axis at A
        # the wrapped cable: on the wheel from A to C, leaving it tangentially toward B
        np.testing.assert_array_equal(arc[0], A)
        np.testing.assert_array_equal(arc[-1], C)
        np.testing.assert_allclose(np.linalg.norm(arc - M, axis=1), r, rtol=0, atol=tol)
        assert abs((C - M) @ (Bi - C)) < 1e-9 * r * np.linalg.norm(Bi - C)
        assert (arc[1] - arc[0]) @ a >= 0  # it leaves A the way the cable arrives
        chords = float(np.linalg.norm(np.diff(arc, axis=0), axis=1).sum())
        beta = drawn.wrap_angles[k]
        assert r * beta * (1 - 1e-3) <= chords <= r * beta + 1e-12  # the polyline follows the arc
        # free segment + the wrap + the offset: the robot's cable length
        free = np.linalg.norm(Bi - C)
        assert abs(free + r * beta + robot.length_offsets[i] - lengths[i]) < 1e-12 * max(1.0, lengths[i])
        np.testing.assert_allclose(drawn.axes[k], [A - sc.AXIS_RADII * r * a, A], rtol=0, atol=tol)


# --- the scene's pure functions --------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1])
def test_scene_pulleys_are_the_models_on_random_robots_of_every_pattern(seed):
    for robot, x in robot_cases(200 + seed, 8, pulleys=True):
        drawn = sc.pulley_drawing(robot, x)
        assert drawn is not None and np.all(drawn.status == PULLEY_OK)
        check_drawing_against_geometry(robot, x, drawn)
        if robot.motion.dim == 2:
            assert np.all(drawn.wheels[..., 2] == 0) and all(np.all(a[:, 2] == 0) for a in drawn.arcs)
        B = lift(attachment_points(robot, x))
        seg = sc.cable_segments(robot, x)
        np.testing.assert_allclose(seg[:, 0], B, rtol=0, atol=1e-13)
        point = robot.pulley_radii == 0
        np.testing.assert_array_equal(seg[point, 1], lift(robot.anchors[point]))  # point anchors unchanged
        np.testing.assert_array_equal(seg[drawn.cables, 1], drawn.exit_points)  # the free segments end at C
        lines = sc.cable_polylines(robot, x, drawn)
        for k, i in enumerate(drawn.cables):
            np.testing.assert_array_equal(lines[i][1:], drawn.arcs[k][::-1])
            np.testing.assert_allclose(lines[i][0], B[i], rtol=0, atol=1e-13)
        for i in np.flatnonzero(point):
            np.testing.assert_array_equal(lines[i], seg[i])


def test_scene_pulleys_of_the_paper_robot_file(tmp_path):
    _, robot = paper_with_pulleys(tmp_path)
    for x in (robot.home(), np.array([0.3, 0.7, 0.2]), np.array([0.8, 0.2, -0.3])):
        check_drawing_against_geometry(robot, x, sc.pulley_drawing(robot, x))
    # a planar pulley swivels by flipping to B's side: the upper left wheel left of its post, then right
    left = sc.pulley_drawing(robot, np.array([0.5, 0.5, 0.0]))
    assert left.centers[2, 0] > 0.0 and left.swivel_angles[2] == pytest.approx(np.pi)
    assert sc.pulley_drawing(cdpr.models.load("paper_planar"), robot.home()) is None


def test_robot_scene_colours_the_wrapped_cable_as_its_free_segment(tmp_path):
    _, robot = paper_with_pulleys(tmp_path)
    x = robot.home()
    t = cdpr.distribute_tensions(robot, x, sc.static_wrench(robot, x), method="lbsc", sigma_min=20.0).tensions
    t[3] = 0.0  # slack: grey on the wheel too
    state = sc.robot_scene(robot, x, t, scale=1.0)
    np.testing.assert_array_equal(state.cables, sc.cable_segments(robot, x))
    segs, cols = sc.wrap_segments(state.pulleys, state.colors)
    start = 0
    for k, i in enumerate(state.pulleys.cables):
        arc = state.pulleys.arcs[k]
        part = slice(start, start + len(arc) - 1)
        np.testing.assert_array_equal(segs[part, 0], arc[:-1])
        np.testing.assert_array_equal(segs[part, 1], arc[1:])
        assert np.all(cols[part] == state.colors[i])
        start += len(arc) - 1
    assert start == len(segs) and np.all(cols[-1] == sc.SLACK_COLOR)
    wheels = sc.wheel_segments(state.pulleys)
    assert wheels.shape == (3 * (sc.WHEEL_POINTS - 1), 2, 3)
    np.testing.assert_array_equal(wheels[: sc.WHEEL_POINTS - 1, 0], state.pulleys.wheels[0, :-1])
    assert sc.wrap_segments(None)[0].shape == (0, 2, 3) and sc.wheel_segments(None).shape == (0, 2, 3)


def test_a_pose_inside_a_wheel_is_drawn_finite_and_flagged(tmp_path):
    _, robot = paper_with_pulleys(tmp_path, radius=0.2)
    # the lower right corner's attachment (0.15, -0.075) put on its wheel's centre (1, 0.2)
    x = np.array([0.85, 0.275, 0.0])
    drawn = sc.pulley_drawing(robot, x)
    assert drawn.status[0] == PULLEY_INSIDE
    assert np.all(np.isfinite(drawn.wheels)) and all(np.all(np.isfinite(a)) for a in drawn.arcs)
    with pytest.raises(ValueError, match="inside"):
        sc.cable_segments(robot, x)  # no free segment to draw: the viewer says why


def test_spatial_pulley_robot_with_a_home_pose():
    """A 3R3T robot with a home_pose and pulleys builds (its read-only home pose is rotated by
    scipy, which refuses a read-only view) and is drawn at home and at a rotated pose."""
    robot = ipanema_with_pulleys()
    np.testing.assert_allclose(robot.cable_lengths(robot.home_pose), robot.cable_lengths(robot.home()))
    for x in (robot.home(), np.array([0.5, -0.3, 2.5, 0.1, -0.05, 0.2])):
        check_drawing_against_geometry(robot, x, sc.pulley_drawing(robot, x))


# --- the viewer ------------------------------------------------------------------------------
def test_viewer_sends_the_wheels_and_the_wrapped_cables(tmp_path):
    pytest.importorskip("viser")
    from cdpr.viewer.server import Viewer, bound_slider_max
    from cdpr.viewer.sources import resolve_view_source

    path, robot = paper_with_pulleys(tmp_path)
    v = Viewer(resolve_view_source(str(path)), port=0)
    try:
        for x in (None, [0.3, 0.7, 0.2]):
            if x is not None:
                for h, value in zip(v.pose_sliders, x):
                    h.value = value
            state = v.scene_state
            assert state is not None and state.pulleys is not None
            check_drawing_against_geometry(robot, v.pose(), state.pulleys)
            np.testing.assert_allclose(v._wheels.points, sc.wheel_segments(state.pulleys), atol=1e-6)
            arcs, cols = sc.wrap_segments(state.pulleys, state.colors)
            np.testing.assert_allclose(v._wrapped.points, arcs, atol=1e-6)
            np.testing.assert_array_equal(v._wrapped.colors, sc.vertex_colors(cols))
        assert v.bound.max == bound_slider_max(robot, robot.home(), 0.0)
    finally:
        v.close()


def test_the_bound_slider_follows_the_robot_and_the_case():
    pytest.importorskip("viser")
    from cdpr.viewer.server import FALLBACK_BOUND_MAX, bound_slider_max

    for name, top in (("paper_planar", 200.0), ("ipanema2", 1e4), ("planar_point", 5e3)):
        r = cdpr.models.load(name)
        x = r.home()
        w = sc.static_wrench(r, x)
        best = cdpr.distribute_tensions(r, x, w, method="lbsc", sigma_min=1e15).min_eigenvalue
        got = bound_slider_max(r, x)
        assert got == top and 2 * best <= got < 5 * best  # twice the best, rounded up to 1, 2 or 5 x 10^k
        # the slider's lower part is met, its upper part missed
        assert cdpr.distribute_tensions(r, x, w, method="lbsc", sigma_min=0.99 * best).success
        assert not cdpr.distribute_tensions(r, x, w, method="lbsc", sigma_min=min(1.01 * best, got)).success
    paper = cdpr.models.load("paper_planar")
    assert bound_slider_max(paper, paper.home(), 50.0) == 200.0  # the case's bound is within reach
    assert bound_slider_max(paper, paper.home(), 700.0) == 2000.0  # beyond: twice the case's
    unlimited = dataclasses.replace(paper, tension_max=np.full(4, np.inf))
    assert bound_slider_max(unlimited, paper.home(), 0.0) == FALLBACK_BOUND_MAX
    assert bound_slider_max(unlimited, paper.home(), 100.0) == 400.0


# --- the animations --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def planar_pulley_run(tmp_path_factory):
    from cdpr.cases import load_case, run_case

    _, robot = paper_with_pulleys(tmp_path_factory.mktemp("robot"), radius=0.05)
    return run_case(dataclasses.replace(load_case("disturbance_lbsc"), robot=robot), duration=0.05)


@pytest.fixture(scope="module")
def spatial_pulley_run():
    from cdpr.cases import load_case, run_case

    return run_case(dataclasses.replace(load_case("spatial_lbsc"), robot=ipanema_with_pulleys()), duration=0.02)


def _last_figure(monkeypatch, run, tmp_path, **kw):
    """Animate ``run`` and keep its figure (the last frame's artists) and the step it shows."""
    from cdpr import animation

    kept = []
    monkeypatch.setattr(animation.plt, "close", lambda fig: kept.append(fig))
    fps, speed = kw.pop("fps", 10), kw.pop("speed", 1.0)
    info = animation.animate_result(run, tmp_path / "a.gif", fps=fps, speed=speed, width=480, height=360, **kw)
    _, idx = animation.frame_times(run, fps, speed)
    k = int(idx[-1])
    return kept[0], info, max(k, 1) if kw.get("tensions", "actual") == "actual" else k


def test_planar_animation_draws_the_wheels_and_the_wrapped_cables(planar_pulley_run, tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    run = planar_pulley_run
    robot = run.robot
    assert robot is not None and robot.has_pulleys
    fig, info, k = _last_figure(monkeypatch, run, tmp_path, fps=100)
    assert info.frames == 1 + int(np.floor(run.time[-1] * 100 + 1e-9)) > 1 and k > 1
    ax = fig.axes[0]
    x = run.pose[k]
    drawn = sc.pulley_drawing(robot, x)
    check_drawing_against_geometry(robot, x, drawn)
    (cables,) = [c for c in ax.collections if c.get_gid() == "cables"]
    (wheels,) = [c for c in ax.collections if c.get_gid() == "wheels"]
    lines = cables.get_segments()
    assert len(lines) == robot.n_cables
    for i, want in enumerate(sc.cable_polylines(robot, x, drawn)):
        np.testing.assert_allclose(lines[i], want[:, :2], rtol=0, atol=1e-12)
    for kk, i in enumerate(drawn.cables):
        path = lines[i]  # B, C, along the wheel, A
        np.testing.assert_allclose(path[1], drawn.exit_points[kk, :2], atol=1e-12)
        np.testing.assert_allclose(path[-1], robot.anchors[i], atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(path[1:] - drawn.centers[kk, :2], axis=1), robot.pulley_radii[i],
                                   atol=1e-12)
        assert len(path) > 3  # an arc, not a chord
    np.testing.assert_array_equal(lines[0], [attachment_points(robot, x)[0], robot.anchors[0]])  # a point anchor
    got = wheels.get_segments()
    assert len(got) == 3
    for w, want in zip(got, drawn.wheels):
        np.testing.assert_allclose(w, want[:, :2], atol=1e-12)
    axes = {a.get_gid(): a for a in ax.lines if str(a.get_gid()).startswith("axis")}
    assert set(axes) == {"axis 1", "axis 2", "axis 3"}
    np.testing.assert_allclose(np.column_stack(axes["axis 2"].get_data()), drawn.axes[1, :, :2], atol=1e-12)
    plt.close(fig)


def test_spatial_animation_draws_the_wheels_and_the_wrapped_cables(spatial_pulley_run, tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    run = spatial_pulley_run
    robot = run.robot
    fig, _, k = _last_figure(monkeypatch, run, tmp_path, fps=25)
    x = run.pose[k]
    drawn = sc.pulley_drawing(robot, x)
    ax = fig.axes[0]
    by_gid = {line.get_gid(): line for line in ax.lines}
    for i, want in enumerate(sc.cable_polylines(robot, x, drawn)):
        np.testing.assert_allclose(np.column_stack(by_gid[f"cable {i}"].get_data_3d()), want, atol=1e-12)
        assert len(want) > 3
    for kk, i in enumerate(drawn.cables):
        np.testing.assert_allclose(np.column_stack(by_gid[f"wheel {i}"].get_data_3d()), drawn.wheels[kk], atol=1e-12)
    plt.close(fig)


@pytest.mark.parametrize("tensions", ["actual", "commanded"])
def test_the_first_frame_shows_the_cables_under_a_command(planar_pulley_run, tmp_path, monkeypatch, tensions):
    """The plant's tensions logged at step 0 are those before any command (all slack): an
    animation of the actual tensions starts at the second step, as the viewer does."""
    run = planar_pulley_run
    assert run.slack[0].all() and not run.slack[1].all() and not np.any(run.commanded[0] <= 0)
    fig, info, _ = _last_figure(monkeypatch, run, tmp_path, fps=10, speed=10.0, tensions=tensions)
    assert info.frames == 1
    ax = fig.axes[0]
    (cables,) = [c for c in ax.collections if c.get_gid() == "cables"]
    grey = np.all(np.isclose(cables.get_colors()[:, :3], 0.59, atol=0.01), axis=1)
    k = 1 if tensions == "actual" else 0  # the step shown
    shown = run.slack[1] if tensions == "actual" else np.zeros(run.robot.n_cables, dtype=bool)
    assert len(grey) == run.robot.n_cables and np.array_equal(grey, shown) and not grey.all()
    assert ax.title.get_text().startswith(f"t = {run.time[k]:6.3f} s")


# --- cdpr info -----------------------------------------------------------------------------------
def _numbers(text):
    return [float(v) for v in re.findall(r"-?\d+(?:\.\d*)?(?:e[-+]?\d+)?", text)]


@pytest.mark.parametrize("pose", [None, "0.3,0.7,0.2"])
def test_info_prints_the_pulleys_at_the_pose(tmp_path, pose):
    path, robot = paper_with_pulleys(tmp_path)
    args = ["info", str(path)] + ([] if pose is None else ["--pose", pose])
    r = CliRunner().invoke(main, args, catch_exceptions=False)
    lines = r.output.splitlines()
    x = robot.home() if pose is None else np.array([float(v) for v in pose.split(",")])
    g = pulley_geometry(robot.anchors, np.where(robot.pulley_radii[:, None] > 0, robot.pulley_axes, 1.0),
                        robot.pulley_radii, attachment_points(robot, x), robot.length_offsets)
    head = [i for i, line in enumerate(lines) if line.startswith("pulleys:")]
    assert len(head) == 1 and lines[head[0]].startswith("pulleys:      3 of 4 cables")
    assert lines[head[0] - 1].startswith("lengths:") and lines[head[0] + 4].startswith("closure:")
    for j, i in enumerate(PAPER_AXES):
        line = lines[head[0] + 1 + j]
        assert line.startswith(f"  {robot.cable_names[i]}: radius 0.03 m, axis ")
        assert ("length offset 0.2 m" in line) == (i == 3)
        m = re.search(r"axis \[(.*)\].*; swivel (\S+) deg, wrap (\S+) deg, exit point \[(.*)\] m$", line)
        assert m, line
        np.testing.assert_allclose(_numbers(m.group(1)), PAPER_AXES[i])
        assert float(m.group(2)) == pytest.approx(np.degrees(g.swivel_angles[0, i]), abs=0.006)
        assert float(m.group(3)) == pytest.approx(np.degrees(g.wrap_angles[0, i]), abs=0.006)
        np.testing.assert_allclose(_numbers(m.group(4)), g.exit_points[0, i], atol=6e-5)
    assert "cable 1 (lower left):" not in r.output  # the point anchor is not listed
    plain = CliRunner().invoke(main, ["info", "paper_planar"], catch_exceptions=False)
    assert "pulleys:" not in plain.output


def test_info_pose_inside_a_wheel_is_one_line(tmp_path):
    path, _ = paper_with_pulleys(tmp_path, radius=0.2)
    r = CliRunner().invoke(main, ["info", str(path), "--pose", "0.85,0.275,0"])
    assert r.exit_code == 2 and r.output.count("\n") == 1
    assert "--pose" in r.output and "inside" in r.output
