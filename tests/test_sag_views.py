"""Sagging cables in the viewer and the animations: each drawn as its elastic catenary.

Checked against definitions, not the drawing's own route: the polyline's ends are the
attachment point and the anchor; its points are Irvine's closed-form catenary evaluated here
(asinh form) at the same unstrained coordinate, with end forces that close the span to the
anchor; a level inextensible span's mid-span sag against ``(H/w)(cosh(w lh / 2H) - 1)`` with
H found here by bisection on ``L0 = (2H/w) sinh(w lh / 2H)``; the lengths drawn for a run's
tensions are the plant's (round trip through ``cdpr.statics``); a massless robot is drawn by
its chords exactly as before; the browser is sent the polylines, and headless Chromium draws
cable pixels below the chords.
"""

from __future__ import annotations

import dataclasses
import io
import time

import numpy as np
import pytest
from PIL import Image
from scipy.optimize import brentq

import cdpr
from cdpr import catenary, statics
from cdpr.robot_file import load_robot
from cdpr.viewer import scene as sc
from cdpr.viewer.browser import HeadlessBrowser, find_chromium
from cdpr.viewer.sources import resolve_view_source

STEEL = cdpr.models.load("cogiro_steel")


def irvine_point(s, H, V, w, EA):
    """The point at unstrained coordinate s from B: (horizontal toward A, up), Irvine's closed form."""
    x = H * s / EA + (H / w) * (np.arcsinh((V + w * s) / H) - np.arcsinh(V / H))
    z = (V * s + 0.5 * w * s * s) / EA + (np.hypot(H, V + w * s) - np.hypot(H, V)) / w
    return x, z


def hanging_robot_file(tmp_path, mass_per_length=0.5, name="hanging"):
    """A planar point (2T) on two heavy cables from two anchors 2 m apart (gravity -y)."""
    cable = (f"mass_per_length: {mass_per_length}, EA: 50000.0" if mass_per_length > 0
             else "stiffness: 44700.0")
    text = f"""name: {name}
motion: 2T
gravity: [0.0, -9.81]
platform:
  mass: 0.2
tension_limits: [0.1, 200.0]
cables:
  - {{anchor: [0.0, 1.0], {cable}}}
  - {{anchor: [2.0, 1.0], {cable}}}
home_pose: [1.0, 0.5]
"""
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    return path


# --- the catenary as drawn ---------------------------------------------------------------------
@pytest.mark.parametrize("seed", range(6))
def test_polyline_ends_on_the_cable_and_points_on_the_catenary(seed):
    rng = np.random.default_rng(seed)
    for _ in range(8):
        B = rng.uniform(-3, 3, 3)
        A = B + rng.uniform(-6, 6, 3)
        up = np.array([0.0, 0.0, 1.0])
        chord = float(np.linalg.norm(A - B))
        L0 = chord * rng.choice([0.995, 1.0, 1.02, 1.3, 2.5])  # from stretched taut to deeply sagging
        w, EA = rng.uniform(0.05, 5.0), 10.0 ** rng.uniform(4, 7)
        line = sc.catenary_polyline(A, B, up, L0, w, EA)
        assert line.shape == (sc.SAG_POINTS, 3)
        assert np.array_equal(line[0], B) and np.array_equal(line[-1], A)
        # the same cable, evaluated here: end forces from the solve, checked to close the span
        d = A - B
        h = float(d @ up)
        e = d - h * up
        lh = float(np.linalg.norm(e))
        e /= lh
        sol = catenary.solve(lh, h, L0, w, EA)
        assert sol.success
        x_end, z_end = irvine_point(L0, sol.H, sol.V, w, EA)
        np.testing.assert_allclose([x_end, z_end], [lh, h], atol=1e-8 * (lh + abs(h) + L0))
        s = np.linspace(0.0, L0, sc.SAG_POINTS)
        x, z = irvine_point(s, sol.H, sol.V, w, EA)
        want = B + x[:, None] * e + z[:, None] * up
        np.testing.assert_allclose(line[1:-1], want[1:-1], rtol=0, atol=1e-8 * (chord + L0))
        # in the vertical plane through A and B
        normal = np.cross(e, up)
        np.testing.assert_allclose((line - B) @ normal, 0.0, atol=1e-9 * chord)


def test_mid_span_sag_of_a_level_inextensible_span_is_the_closed_form():
    lh, w, EA = 10.0, 2.5, 1e13  # EA so large that the stretch is below 1e-9 of the sag
    A, B, up = np.array([lh, 0.0, 4.0]), np.array([0.0, 0.0, 4.0]), np.array([0.0, 0.0, 1.0])
    for L0 in (10.02, 10.5, 13.0):
        H = brentq(lambda H: 2.0 * H / w * np.sinh(w * lh / (2.0 * H)) - L0, 0.05, 1e6, xtol=1e-14, rtol=1e-15)
        sag = H / w * (np.cosh(w * lh / (2.0 * H)) - 1.0)
        line = sc.catenary_polyline(A, B, up, L0, w, EA)
        mid = line[(sc.SAG_POINTS - 1) // 2]  # s = L0 / 2: the lowest point of a level span
        np.testing.assert_allclose(mid, [0.5 * lh, 0.0, 4.0 - sag], rtol=0, atol=1e-7 * sag)
        assert np.all(line[1:-1, 2] < 4.0)  # below the chord everywhere inside


def test_a_cable_that_hangs_is_drawn_hanging_below_both_ends():
    A, B, up = np.array([2.0, 0.0, 1.0]), np.array([0.0, 0.0, 0.5]), np.array([0.0, 0.0, 1.0])
    line = sc.catenary_polyline(A, B, up, 4.0, 1.0, 1e6)  # twice the chord: a deep loop
    assert line[:, 2].min() < 0.5 - 0.8  # well below the lower end
    assert np.all(np.diff(line[:, 0]) > 0)  # a catenary: the horizontal coordinate grows along it
    with pytest.raises(ValueError, match="at least 2"):
        sc.catenary_polyline(A, B, up, 4.0, 1.0, 1e6, points=1)


# --- on a robot ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def steel_home():
    x = STEEL.home()
    res = cdpr.distribute_tensions(STEEL, x, sc.static_wrench(STEEL, x), method="pinv")
    assert res.success and res.unstrained_lengths is not None
    return x, res


def test_the_lengths_drawn_for_tensions_are_the_statics_ones_and_round_trip(steel_home):
    x, res = steel_home
    L0 = sc.sag_lengths(STEEL, x, res.tensions)
    np.testing.assert_allclose(L0, res.unstrained_lengths, rtol=1e-12)
    np.testing.assert_allclose(L0, statics.unstrained_lengths(STEEL, x, res.tensions), rtol=1e-12)
    # a plant's cable at other lengths: its tensions give its lengths back (what a run's log allows)
    other = res.unstrained_lengths * np.linspace(0.999, 1.0015, STEEL.n_cables)
    t = statics.cable_statics(STEEL, x, other).tensions
    np.testing.assert_allclose(sc.sag_lengths(STEEL, x, t), other, rtol=1e-10)
    # slack, NaN, or no tensions: no length (the chord); a straight robot: none at all
    sl = np.zeros(STEEL.n_cables, dtype=bool)
    sl[2] = True
    t2 = t.copy()
    t2[5] = np.nan
    got = sc.sag_lengths(STEEL, x, t2, sl)
    assert np.isnan(got[[2, 5]]).all() and np.isfinite(np.delete(got, [2, 5])).all()
    assert np.isnan(sc.sag_lengths(STEEL, x, None)).all()
    paper = cdpr.models.load("paper_planar")
    assert np.isnan(sc.sag_lengths(paper, paper.home(), np.full(4, 10.0))).all()


def test_below_the_least_tension_the_cable_is_drawn_at_its_least(steel_home):
    x, res = steel_home
    t = res.tensions.copy()
    t[0] = 1.0  # far below what 0.26 kg/m over 10 m allows
    L0 = sc.sag_lengths(STEEL, x, t)
    back = statics.unstrained_lengths(STEEL, x, t, at_least=True)
    np.testing.assert_allclose(L0[0], back[0], rtol=1e-9)


def test_robot_scene_of_a_sagging_robot_draws_catenaries(steel_home):
    x, res = steel_home
    state = sc.robot_scene(STEEL, x, res.tensions, scale=1.0, unstrained_lengths=res.unstrained_lengths)
    assert state.shapes is not None and len(state.shapes) == STEEL.n_cables
    np.testing.assert_array_equal(state.unstrained_lengths, res.unstrained_lengths)
    cs = statics.cable_statics(STEEL, x, res.unstrained_lengths)
    up = np.array([0.0, 0.0, 1.0])
    for i, line in enumerate(state.shapes):
        assert line.shape == (sc.SAG_POINTS, 3)
        np.testing.assert_array_equal(line[0], state.cables[i, 0])  # B
        np.testing.assert_array_equal(line[-1], state.cables[i, 1])  # A
        B, A = line[0], line[-1]
        # every inner point below the chord at the same horizontal position
        e = (A - B) - ((A - B) @ up) * up
        lh = np.linalg.norm(e)
        f = ((line - B) @ e) / lh**2
        chord_z = B[2] + f * (A[2] - B[2])
        below = chord_z[1:-1] - line[1:-1, 2]
        assert np.all(below > 0)
        # the sag against the inclined parabola (weight w c / lh per horizontal metre, c the chord):
        # w c lh / (8 H) at mid-span, H the statics' own end force
        H = cs.end_forces[i, 0]
        c = np.linalg.norm(A - B)
        k = int(np.argmin(np.abs(f - 0.5)))
        parabola = STEEL.cable_weights[i] * c * lh / (8.0 * H) * 4 * f[k] * (1 - f[k])
        assert below[k - 1] == pytest.approx(parabola, rel=0.02)
        # the cable leaves the platform along the force it exerts there (to the first step's angle)
        F = cs.forces[i]
        first = line[1] - line[0]
        angle = np.arccos(F @ first / np.linalg.norm(F) / np.linalg.norm(first))
        assert angle < 0.02
    # without given lengths the scene finds the same ones from the tensions
    again = sc.robot_scene(STEEL, x, res.tensions, scale=1.0)
    np.testing.assert_allclose(again.unstrained_lengths, res.unstrained_lengths, rtol=1e-12)
    # no tensions: chords, grey
    none = sc.robot_scene(STEEL, x, None, scale=1.0)
    assert all(len(line) == 2 for line in none.shapes) and none.slack.all()


@pytest.mark.parametrize("model", ["paper_planar", "cogiro", "ipanema2_pulleys"])
def test_a_massless_robot_is_drawn_as_before(model):
    r = cdpr.models.load(model)
    x = r.home()
    t = np.linspace(1.0, 2.0, r.n_cables) * r.tension_min.max() + 1.0
    state = sc.robot_scene(r, x, t, scale=1.0)
    assert state.shapes is None and state.unstrained_lengths is None
    before = sc.cable_polylines(r, x)
    after = sc.cable_polylines(r, x, unstrained_lengths=np.full(r.n_cables, 1.0))
    assert len(before) == len(after) and all(np.array_equal(a, b) for a, b in zip(before, after))
    assert sc.sag_lengths(r, x, t).shape == (r.n_cables,)


def test_dashes_along_a_polyline():
    seg = np.array([[[0.0, 0, 0], [1.0, 0, 0]], [[0.0, 1, 0], [0.0, 2, 0]]])
    col = np.array([[10, 20, 30], [40, 50, 60]], dtype=np.uint8)
    want, want_c = sc.dash_segments(seg, col, [False, True], dash=0.05)
    got, got_c = sc.dash_polylines(list(seg), col, [False, True], dash=0.05)
    np.testing.assert_allclose(got, want, atol=1e-15)  # a chord: as dash_segments dashes it
    assert np.array_equal(got_c, want_c)
    # a sagging cable: dashes cover half its length, every dash point on the catenary's polyline
    line = sc.catenary_polyline([2.0, 0, 0], [0.0, 0, 0], [0, 0, 1.0], 2.6, 1.0, 1e6)
    total = float(np.sum(np.linalg.norm(np.diff(line, axis=0), axis=1)))
    solid, _ = sc.dash_polylines([line], col[:1], [False], dash=0.05)
    assert np.array_equal(solid[:, 0], line[:-1]) and np.array_equal(solid[:, 1], line[1:])
    dashed, dc = sc.dash_polylines([line], col[:1], [True], dash=0.05)
    k = max(1, int(total / 0.1))
    drawn = float(np.sum(np.linalg.norm(dashed[:, 1] - dashed[:, 0], axis=1)))
    assert drawn == pytest.approx(total * k / (2 * k - 1), rel=1e-9)
    for p in dashed.reshape(-1, 3):  # on one of the polyline's segments
        a, b = line[:-1], line[1:]
        tt = np.clip(np.einsum("ij,ij->i", p - a, b - a) / np.einsum("ij,ij->i", b - a, b - a), 0, 1)
        assert np.min(np.linalg.norm(a + tt[:, None] * (b - a) - p, axis=1)) < 1e-12
    assert np.all(dc == col[0])


# --- the browser viewer -----------------------------------------------------------------------------
def test_the_viewer_sends_the_catenaries():
    pytest.importorskip("viser")
    from cdpr.viewer.server import Viewer

    src = resolve_view_source("cogiro_steel")
    src.method = "pinv"
    v = Viewer(src, port=0)
    try:
        state = v.scene_state
        assert state is not None and state.shapes is not None
        np.testing.assert_array_equal(state.unstrained_lengths, v.solution.unstrained_lengths)
        want, cols = sc.dash_polylines(state.shapes, state.colors, state.slack, v._cable_dash)
        sent = np.asarray(v._cables.points)
        assert sent.shape == (STEEL.n_cables * (sc.SAG_POINTS - 1), 2, 3)
        np.testing.assert_array_equal(sent, want.astype(np.float32))
        np.testing.assert_array_equal(np.asarray(v._cables.colors), sc.vertex_colors(cols))
        # points below the chords are among those sent
        chord_mid = 0.5 * (state.cables[:, 0] + state.cables[:, 1])
        mids = np.array([line[(sc.SAG_POINTS - 1) // 2] for line in state.shapes])
        assert np.all(chord_mid[:, 2] - mids[:, 2] > 0.02)
        v.pose_sliders[0].value = 1.0  # moved: the catenaries follow
        x = v.pose()
        lengths = v.solution.unstrained_lengths
        np.testing.assert_allclose(v.scene_state.unstrained_lengths, lengths)
        for i, line in enumerate(v.scene_state.shapes):
            np.testing.assert_array_equal(line, sc.cable_shapes(STEEL, x, lengths)[i])
    finally:
        v.close()


def test_a_massless_robot_sends_its_chords_as_before():
    pytest.importorskip("viser")
    from cdpr.viewer.server import Viewer

    v = Viewer(resolve_view_source("cogiro"), port=0)
    try:
        state = v.scene_state
        assert state.shapes is None
        segs, cols = sc.dash_segments(state.cables, state.colors, state.slack, v._cable_dash)
        np.testing.assert_array_equal(np.asarray(v._cables.points), segs.astype(np.float32))
        np.testing.assert_array_equal(np.asarray(v._cables.colors), sc.vertex_colors(cols))
    finally:
        v.close()


def _image(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def _cable_pixels(viewer, browser) -> np.ndarray:
    """The pixels the cables cover: the picture with them against the picture without."""
    with_cables = _image(browser.stable_screenshot())
    viewer._cables.visible = False
    deadline = time.monotonic() + 30
    without = _image(browser.stable_screenshot())
    while np.array_equal(without, with_cables) and time.monotonic() < deadline:
        without = _image(browser.stable_screenshot())
    viewer._cables.visible = True
    return np.any(np.abs(with_cables - without) > 40, axis=-1)


@pytest.mark.skipif(find_chromium() is None, reason="no Chromium installed (Debian's 'chromium' package)")
def test_chromium_draws_the_sag_below_the_chord(tmp_path):
    """The same planar robot with heavy cables and with massless ones, the same camera: the
    heavy cables' pixels reach lower on the screen than the chords' in the middle of the span."""
    pytest.importorskip("viser")
    from cdpr.viewer.server import Viewer

    masks = {}
    for mass in (0.5, 0.0):
        robot = load_robot(hanging_robot_file(tmp_path, mass, f"hanging{int(mass * 10)}"))
        src = resolve_view_source(str(tmp_path / f"hanging{int(mass * 10)}.yaml"))
        src.method = "pinv"
        v = Viewer(src, port=0)
        try:
            assert (v.scene_state.shapes is not None) == (mass > 0)
            if mass > 0:
                mids = np.array([line[(sc.SAG_POINTS - 1) // 2] for line in v.scene_state.shapes])
                chord = 0.5 * (v.scene_state.cables[:, 0] + v.scene_state.cables[:, 1])
                assert np.all(chord[:, 1] - mids[:, 1] > 0.05)  # sagging well below the chord (m)
            with HeadlessBrowser(800, 600, timeout=60) as b:
                b.open(v.url)
                assert v.wait_for_client(60), "the page did not connect"
                b.hide_notices()
                masks[mass] = _cable_pixels(v, b)[:, :480]  # left of the control panel
        finally:
            v.close()
        assert robot.has_sag == (mass > 0)
    heavy, chords = masks[0.5], masks[0.0]
    assert heavy.sum() > 200 and chords.sum() > 200, (heavy.sum(), chords.sum())
    cols = np.flatnonzero(heavy.any(axis=0) & chords.any(axis=0))
    assert len(cols) > 50
    # the lowest cable pixel of each column (image rows grow downward; gravity -y is down on screen)
    low_heavy = np.array([np.flatnonzero(heavy[:, c]).max() for c in cols])
    low_chord = np.array([np.flatnonzero(chords[:, c]).max() for c in cols])
    inner = slice(len(cols) // 6, len(cols) - len(cols) // 6)  # away from the anchors
    lower = low_heavy[inner] - low_chord[inner]
    assert np.median(lower) > 5, f"the heavy cables are not drawn below the chords: {np.median(lower)} px"
    assert np.mean(lower >= 0) > 0.9


# --- results and animations -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def steel_run():
    from cdpr.cases import load_case, run_case

    return run_case(load_case("sag_steel_straight"), duration=0.03)


def test_a_run_hangs_the_plant_robots_cables(steel_run, tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from cdpr import animation

    run = steel_run
    assert not run.robot.has_sag and run.plant_robot is not None and run.plant_robot.has_sag
    hung = sc.hanging_robot(run.robot, run.plant_robot)
    assert hung is run.plant_robot
    assert sc.hanging_robot(run.robot, None) is run.robot
    moved = dataclasses.replace(run.plant_robot, anchors=run.plant_robot.anchors + 0.01)
    assert sc.hanging_robot(run.robot, moved) is run.robot  # another geometry: not drawn as this one
    kept = []
    monkeypatch.setattr(animation.plt, "close", lambda fig: kept.append(fig))
    animation.animate_result(run, tmp_path / "a.gif", fps=100, width=480, height=360)
    _, idx = animation.frame_times(run, 100, 1.0)
    k = max(int(idx[-1]), 1)
    x = run.pose[k]
    by_gid = {line.get_gid(): line for line in kept[0].axes[0].lines}
    L0 = sc.sag_lengths(hung, x, run.actual[k], run.slack[k])
    assert np.isfinite(L0).all()
    want = sc.cable_polylines(hung, x, None, L0)
    for i in range(run.robot.n_cables):
        got = np.column_stack(by_gid[f"cable {i}"].get_data_3d())
        assert got.shape == (sc.SAG_POINTS, 3)
        np.testing.assert_allclose(got, want[i], atol=1e-12)
    plt.close(kept[0])


def test_the_viewer_plays_a_sagging_run(steel_run, tmp_path):
    pytest.importorskip("viser")
    from cdpr.viewer.server import Viewer

    steel_run.save(tmp_path, "run")
    v = Viewer(resolve_view_source(str(tmp_path)), port=0)
    try:
        v.time_slider.value = float(steel_run.time[-1])
        k = v.frame_index()
        state = v.scene_state
        assert state.shapes is not None
        hung = sc.hanging_robot(v.robot, steel_run.plant_robot)
        np.testing.assert_allclose(state.unstrained_lengths,
                                   sc.sag_lengths(hung, steel_run.pose[k], steel_run.actual[k], steel_run.slack[k]),
                                   rtol=1e-12)
        assert all(len(line) == sc.SAG_POINTS for line in state.shapes)
    finally:
        v.close()


def test_the_sliders_reach_cogiros_home_below_its_nearly_level_anchors():
    """CoGiRo's anchors differ in height by 3 cm over a 19 m frame: that side is flat, opened
    downward, so the home pose (z = 2 m) is within the sliders and the viewer starts there."""
    from cdpr.viewer.server import slider_box

    for name in ("cogiro", "cogiro_steel"):
        r = cdpr.models.load(name)
        lo, hi = slider_box(r)
        assert lo[2] < r.home()[2] < hi[2] == r.anchors[:, 2].max()
        np.testing.assert_allclose(lo[2], r.anchors[:, 2].min() - 0.5 * sc.frame_size(r))
        np.testing.assert_allclose(lo[:2], r.anchors[:, :2].min(axis=0))
