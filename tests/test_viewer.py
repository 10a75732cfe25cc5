"""The viewer: scene geometry (pure), input resolution, the server, and a real headless browser.

The browser test starts the viewer on a free loopback port, loads it in headless Chromium
(software WebGL), waits for the scene, and checks the pictures and the page's text.  It is
skipped only where no Chromium is installed.
"""

from __future__ import annotations

import io
import socket
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

import cdpr
from cdpr import distribute_tensions, stiffness
from cdpr.cases import load_case, run_case
from cdpr.cli import main
from cdpr.kinematics import cable_vectors
from cdpr.viewer import scene as sc
from cdpr.viewer.browser import HeadlessBrowser, find_chromium
from cdpr.viewer.sources import load_result_path, resolve_view_source

PAPER = cdpr.models.load("paper_planar")


def lbsc_tensions(robot, x, sigma):
    return distribute_tensions(robot, x, sc.static_wrench(robot, x), method="lbsc", sigma_min=sigma).tensions


# --- pure scene functions ---------------------------------------------------------------
@pytest.mark.parametrize("model", ["paper_planar", "planar_point", "spatial_point", "cogiro"])
def test_cable_segments_run_from_attachment_to_anchor(model):
    r = cdpr.models.load(model)
    x = r.home()
    if r.motion.rot_dof:
        x = x.copy()
        x[r.motion.dim:] += 0.1  # a rotated pose
    seg = sc.cable_segments(r, x)
    assert seg.shape == (r.n_cables, 2, 3)
    np.testing.assert_allclose(seg[:, 1, : r.motion.dim], r.anchors)
    np.testing.assert_allclose((seg[:, 1] - seg[:, 0])[:, : r.motion.dim], cable_vectors(r, x), atol=1e-12)
    if r.motion.dim == 2:
        assert np.all(seg[..., 2] == 0)  # planar robots are drawn in their plane


def test_tension_colours_between_the_limits_and_slack_grey():
    from matplotlib import colormaps

    r = PAPER
    lo, hi = r.tension_min[0], r.tension_max[0]
    t = np.array([lo, hi, 0.5 * (lo + hi), 0.0])
    c = sc.tension_colors(r, t)
    cm = colormaps[sc.COLORMAP]
    np.testing.assert_allclose(c[0], np.round(np.array(cm(0.0)[:3]) * 255), atol=1)
    np.testing.assert_allclose(c[1], np.round(np.array(cm(1.0)[:3]) * 255), atol=1)
    np.testing.assert_allclose(c[2], np.round(np.array(cm(0.5)[:3]) * 255), atol=1)
    assert tuple(c[3]) == sc.SLACK_COLOR  # zero tension: slack
    forced = sc.tension_colors(r, np.full(4, 50.0), slack=[False, True, False, False])
    assert tuple(forced[1]) == sc.SLACK_COLOR and tuple(forced[0]) != sc.SLACK_COLOR
    assert np.all(sc.tension_colors(r, None) == sc.SLACK_COLOR)


def test_slack_cables_are_dashed_along_the_cable():
    seg = np.array([[[0.0, 0, 0], [1.0, 0, 0]], [[0.0, 1, 0], [0.0, 2, 0]]])
    col = np.array([[10, 20, 30], [40, 50, 60]], dtype=np.uint8)
    out, oc = sc.dash_segments(seg, col, [False, True], dash=0.05)
    assert out.shape[0] == 1 + 10 and oc.shape == (11, 2, 3)
    np.testing.assert_allclose(out[0], seg[0])
    dashes = out[1:]
    assert np.allclose(dashes[..., 0], 0.0) and dashes[..., 1].min() >= 1.0 and dashes[..., 1].max() <= 2.0 + 1e-12
    lengths = np.linalg.norm(dashes[:, 1] - dashes[:, 0], axis=1)
    assert 0.4 < lengths.sum() < 0.6  # dashes and gaps of equal length
    assert np.all(oc[1:] == col[1])


def test_stiffness_ellipsoid_of_the_paper_robot_against_the_lbsc_bound():
    r, x = PAPER, PAPER.home()
    scale = sc.ellipsoid_scale(r, 50.0)
    t = lbsc_tensions(r, x, 50.0)
    ell = sc.stiffness_ellipsoid(r, x, t, scale, sigma_min=50.0)
    lam = stiffness(r, x, t).eigenvalues
    np.testing.assert_allclose(ell.eigenvalues, lam, rtol=1e-9)  # 1R2T: the whole sym(K) in (x, y, phi)
    np.testing.assert_allclose(ell.radii, scale / np.sqrt(lam), rtol=1e-9)
    assert ell.lam_min == pytest.approx(50.0, rel=1e-6) and ell.meets_bound
    assert ell.bound_radius == pytest.approx(scale / np.sqrt(50.0))
    assert abs(ell.min_axis[2]) > 0.99  # the least stiff direction is the rotation
    # the least-cost tensions (lp) leave the rotation softer than the bound
    t_lp = distribute_tensions(r, x, sc.static_wrench(r, x), method="lp").tensions
    soft = sc.stiffness_ellipsoid(r, x, t_lp, scale, sigma_min=50.0)
    assert soft.lam_min < 50.0 and soft.meets_bound is False and soft.radii[0] > soft.bound_radius
    v, f = sc.ellipsoid_mesh(ell, 16)
    q = (v - ell.center) @ ell.axes / ell.radii  # every vertex on the surface
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-9)
    assert f.max() < len(v)


def test_stiffness_ellipsoid_spatial_block_and_slack_cables():
    r = cdpr.models.load("ipanema2")
    x = r.home()
    t = distribute_tensions(r, x, sc.static_wrench(r, x), method="lp").tensions
    slack = sc.is_slack(r, t)
    assert slack.any() and not slack.all()  # lp leaves the lower cables at zero tension
    ell = sc.stiffness_ellipsoid(r, x, t, 1.0, slack=slack)
    k = np.where(slack, 0.0, r.cable_stiffness)
    S = stiffness(r, x, np.where(slack, 0.0, t), cable_stiffness=k).symmetric
    np.testing.assert_allclose(ell.eigenvalues, np.linalg.eigvalsh(S[:3, :3]), rtol=1e-9)
    assert ell.lam_min == pytest.approx(np.linalg.eigvalsh(S)[0], rel=1e-9, abs=1e-9)
    scene = sc.robot_scene(r, x, t, scale=1.0)
    assert np.all(scene.colors[slack] == sc.SLACK_COLOR)


def test_displayed_colours_follow_the_browser_pipeline():
    # measured in headless Chromium with viser: vertex colours 90-grey and (67, 247, 135) sent
    # as they are, and the same colours sent linearised (what the viewer does)
    raw = np.array([[90, 90, 90], [67, 247, 135]], dtype=np.uint8)
    np.testing.assert_allclose(sc.displayed_colors(raw), [[176, 176, 176], [185, 226, 203]], atol=1)
    np.testing.assert_allclose(sc.displayed_colors(sc.vertex_colors(raw)), [[88, 88, 88], [152, 225, 167]], atol=1)


def _closure_grid():
    """Positions of a coarse grid over the paper robot's frame and where wrench closure holds."""
    from cdpr.kinematics import wrench_closure

    xs = np.linspace(0.1, 0.9, 5)
    poses = np.array([[x, y, 0.0] for x in xs for y in xs])
    closure = np.array([wrench_closure(PAPER, p).closure for p in poses])
    lam = np.array([stiffness(PAPER, p, lbsc_tensions(PAPER, p, 0.0)).min_eigenvalue if c else np.nan
                    for p, c in zip(poses, closure)])
    return poses, closure, lam


def test_workspace_points():
    poses, mask, metric = _closure_grid()
    assert mask.any() and not mask.all()
    pts, cols, rng = sc.workspace_points(PAPER, poses[:, :2], mask)
    assert pts.shape == (len(poses), 3) and rng is None and np.all(pts[:, 2] == 0)
    assert np.all(cols[mask] == sc.HOLDS_COLOR) and np.all(cols[~mask] == sc.FAILS_COLOR)
    only, _, _ = sc.workspace_points(PAPER, poses[:, :2], mask, only_holding=True)
    assert len(only) == mask.sum()
    pts, cols, rng = sc.workspace_points(PAPER, poses[:, :2], metric, only_holding=True)
    fin = np.isfinite(metric)
    assert len(pts) == fin.sum() and rng == (metric[fin].min(), metric[fin].max())
    assert tuple(cols[np.argmin(metric[fin])]) != tuple(cols[np.argmax(metric[fin])])
    thin, _, _ = sc.workspace_points(PAPER, poses[:, :2], mask, max_points=5)
    assert len(thin) <= 5


def test_viewer_shows_a_workspace_result(tmp_path):
    pytest.importorskip("viser")
    ws = pytest.importorskip("cdpr.workspace")
    from cdpr.viewer.server import Viewer
    from cdpr.viewer.sources import ViewSource

    poses, mask, metric = _closure_grid()
    res = ws.WorkspaceResult(PAPER, None, poses, {"wrench-closure": mask}, {"min-eigenvalue": metric})
    ws.WorkspaceResult(PAPER, None, poses, {"wrench-closure": mask}, {}).save(tmp_path / "ws.npz")
    src = resolve_view_source(str(tmp_path / "ws.npz"))  # as `cdpr view ws.npz` reads it
    assert src.workspace is not None and src.robot.n_cables == 4 and len(src.workspace.poses) == len(poses)
    v = Viewer(ViewSource(PAPER, PAPER.home(), "lp", 0.0, workspace=res), port=0)
    try:
        assert len(v._cloud.points) == len(poses)
        v.workspace_only.value = True
        assert len(v._cloud.points) == mask.sum()
        v.workspace_name.value = "min-eigenvalue"
        assert len(v._cloud.points) == np.isfinite(metric).sum()
    finally:
        v.close()


# --- what the command is pointed at -------------------------------------------------------
def test_sources_model_case_and_result(tmp_path):
    s = resolve_view_source("paper_planar")
    assert s.robot.name == "paper-planar" and s.result is None and np.allclose(s.pose, PAPER.home())
    c = resolve_view_source("disturbance_lbsc")
    assert c.method == "lbsc" and c.sigma_min == 50.0 and c.reference is not None and len(c.reference) > 10
    case = load_case("disturbance_lbsc")
    res = run_case(case, duration=0.05)
    res.save(tmp_path, "run")
    r = resolve_view_source(str(tmp_path))
    assert r.result is not None and r.robot.n_cables == 4 and r.sigma_min == 50.0
    assert load_result_path(tmp_path / "run.json")[0].time.shape == res.time.shape
    with pytest.raises(ValueError, match="no such robot file, model, case"):
        resolve_view_source("no_such_model")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="no simulation result"):
        resolve_view_source(str(empty))


# --- the command line: bad input ------------------------------------------------------------
def _cli(*args):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def _one_line_error(r, match):
    assert r.exit_code == 2, r.output
    err = r.stderr.strip()
    assert err.count("\n") == 0 and err.startswith("cdpr: error:") and match in err, err


def test_cli_bad_input(tmp_path):
    _one_line_error(_cli("view", "no_such_model"), "no such robot file, model, case or result directory")
    _one_line_error(_cli("view", str(tmp_path)), "no simulation result in this directory")
    _one_line_error(_cli("view", "paper_planar", "--method", "simplex"), "--method")
    _one_line_error(_cli("view", "paper_planar", "--size", "big"), "--size")
    with socket.socket() as s:  # a port in use on the loopback address
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        _one_line_error(_cli("view", "paper_planar", "--port", str(port)), f"port {port} on 127.0.0.1 is in use")


def test_cli_binds_to_loopback_by_default():
    opts = {p.name: p for p in main.commands["view"].params}
    assert opts["bind"].default == "127.0.0.1"


# --- the server, without a browser ---------------------------------------------------------
def _listening_addresses(port):
    """Local addresses (hex, as in /proc/net/tcp) of sockets listening on ``port``."""
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            addr, p = f[1].split(":")
            if int(p, 16) == port and f[3] == "0A":
                out.append(addr)
    return out


@pytest.fixture
def viewer():
    pytest.importorskip("viser")
    from cdpr.viewer.server import Viewer

    src = resolve_view_source("paper_planar")
    src.method, src.sigma_min = "lbsc", 50.0
    v = Viewer(src, port=0)
    yield v
    v.close()


def test_viewer_binds_to_loopback_and_refuses_a_taken_port(viewer):
    from cdpr.viewer.server import Viewer

    assert viewer.host == "127.0.0.1" and viewer.url.startswith("http://127.0.0.1:")
    if Path("/proc/net/tcp").exists():
        assert _listening_addresses(viewer.port) == ["0100007F"]  # 127.0.0.1 only
    with pytest.raises(ValueError, match="is in use"):
        Viewer(resolve_view_source("paper_planar"), port=viewer.port)


def test_pose_sliders_resolve_the_tensions(viewer):
    r = PAPER
    x0 = viewer.pose()
    np.testing.assert_allclose(viewer.tensions, lbsc_tensions(r, x0, 50.0), rtol=1e-9)
    viewer.pose_sliders[0].value = 0.4
    viewer.pose_sliders[2].value = 0.15
    x1 = viewer.pose()
    assert np.allclose(x1, [0.4, 0.5, 0.15])
    np.testing.assert_allclose(viewer.tensions, lbsc_tensions(r, x1, 50.0), rtol=1e-9)
    np.testing.assert_allclose(viewer.scene_state.cables, sc.cable_segments(r, x1))
    assert viewer.scene_state.ellipsoid.meets_bound
    viewer.method.value = "lp"  # the method and the bound are controls too
    lp = distribute_tensions(r, x1, sc.static_wrench(r, x1), method="lp").tensions
    np.testing.assert_allclose(viewer.tensions, lp, rtol=1e-9)
    assert viewer.scene_state.ellipsoid.meets_bound is False
    viewer.method.value = "lbsc"
    viewer.bound.value = 30.0
    np.testing.assert_allclose(viewer.tensions, lbsc_tensions(r, x1, 30.0), rtol=1e-9)


def test_update_time(viewer):
    viewer.update_times.clear()
    for k in range(30):
        viewer.pose_sliders[0].value = 0.4 + 0.004 * k
    times = np.array(viewer.update_times)
    assert len(times) == 30
    assert np.median(times) < 0.05, f"median update {1e3 * np.median(times):.1f} ms"  # live: well under 50 ms


def test_result_playback(tmp_path):
    pytest.importorskip("viser")
    from cdpr.viewer.server import Viewer

    res = run_case(load_case("disturbance_lbsc"), duration=0.3)
    res.save(tmp_path, "run")
    v = Viewer(resolve_view_source(str(tmp_path)), port=0)
    try:
        v.time_slider.value = 0.2
        k = v.frame_index()
        assert abs(res.time[k] - 0.2) < 1e-9
        np.testing.assert_allclose(v.tensions, res.actual[k])
        np.testing.assert_allclose(v.pose(), res.pose[k])
        v.tension_source.value = "commanded"
        np.testing.assert_allclose(v.tensions, res.commanded[k])
        v.speed.value = "1x"
        v.toggle_play()
        deadline = time.monotonic() + 5.0
        while float(v.time_slider.value) <= 0.2 and time.monotonic() < deadline:
            time.sleep(0.05)
        v.toggle_play()
        assert abs(float(v.time_slider.value) - 0.2) > 1e-9  # it played on (or wrapped round to the start)
    finally:
        v.close()


# --- in a real browser -----------------------------------------------------------------------
def _image(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def _colour_pixels(img: np.ndarray, rgb, tol: int = 10) -> int:
    return int(np.sum(np.all(np.abs(img - np.asarray(rgb, dtype=int)) <= tol, axis=-1)))


def _wait_for_text(browser, needles, timeout=30.0) -> str:
    deadline = time.monotonic() + timeout
    text = browser.text()
    while not all(n in text for n in needles) and time.monotonic() < deadline:
        time.sleep(0.2)
        text = browser.text()
    return text


@pytest.mark.skipif(find_chromium() is None, reason="no Chromium installed (Debian's 'chromium' package)")
def test_in_headless_chromium(viewer):
    r = PAPER
    W, H = 1000, 700
    scene_part = slice(0, int(0.6 * W))  # left of the control panel
    with HeadlessBrowser(W, H, timeout=60) as b:
        b.open(viewer.url)
        assert viewer.wait_for_client(60), "the page did not connect"
        b.hide_notices()
        first = _image(b.stable_screenshot())
        assert first.shape == (H, W, 3)
        view = first[:, scene_part]
        assert view.std() > 10 and np.mean(np.any(np.abs(view - 255) > 30, axis=-1)) > 0.01  # not blank
        # the cables' colours (as the browser shows them) appear in the scene
        shown = sc.displayed_colors(sc.vertex_colors(viewer.scene_state.colors))
        for rgb in {tuple(c) for c in shown}:
            assert _colour_pixels(view, rgb) > 200, f"cable colour {rgb} not in the picture"
        t0 = viewer.tensions.copy()
        text = _wait_for_text(b, [f"{t:.3f} N" for t in t0])
        assert all(f"{t:.3f} N" in text for t in t0), text

        viewer.pose_sliders[0].value = 0.35  # move the platform through the viewer's API
        viewer.pose_sliders[2].value = 0.2
        x1 = np.array([0.35, 0.5, 0.2])
        expected = lbsc_tensions(r, x1, 50.0)
        np.testing.assert_allclose(viewer.tensions, expected, rtol=1e-9)
        assert np.ptp(expected) > 1.0 and not np.allclose(expected, t0)
        text = _wait_for_text(b, [f"{t:.3f} N" for t in expected])
        assert all(f"{t:.3f} N" in text for t in expected), text  # the tensions shown
        assert not any(f"{t:.3f} N" in text for t in t0)
        deadline = time.monotonic() + 30
        second = _image(b.stable_screenshot())
        while np.array_equal(second, first) and time.monotonic() < deadline:
            second = _image(b.stable_screenshot())
        changed = np.any(second[:, scene_part] != first[:, scene_part], axis=-1)
        assert changed.mean() > 0.005, "the scene did not change"
        shown = sc.displayed_colors(sc.vertex_colors(viewer.scene_state.colors))
        for rgb in {tuple(c) for c in shown}:
            assert _colour_pixels(second[:, scene_part], rgb) > 100, f"cable colour {rgb} not in the picture"


@pytest.mark.skipif(find_chromium() is None, reason="no Chromium installed (Debian's 'chromium' package)")
def test_cli_screenshot(tmp_path):
    pytest.importorskip("viser")
    out = tmp_path / "shot.png"
    r = _cli("view", "spatial_point", "--port", "0", "--screenshot", str(out), "--size", "640x480")
    assert r.exit_code == 0, r.output
    img = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert img.shape == (480, 640, 3) and img.std() > 10


@pytest.mark.parametrize("cmd", ["view", "animate"])
def test_help(cmd):
    r = _cli(cmd, "--help")
    assert r.exit_code == 0 and "Usage" in r.output and ("--bind" in r.output or cmd == "animate")


# --- issue 18, items 8 and 11: sliders within the workspace box; which tensions an eigenvalue is of ---
def _hanging(box=None):
    anchors = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]])
    return cdpr.CableRobot(name="hanging", motion=cdpr.robot.MOTION_PATTERNS["3T"], anchors=anchors,
                           attachments=np.zeros((4, 3)), cable_stiffness=np.full(4, 2000.0),
                           tension_min=np.full(4, 0.5), tension_max=np.full(4, 100.0), mass=0.5,
                           inertia=np.zeros((0, 0)), center_of_mass=np.zeros(3), gravity=np.array([0, 0, -9.81]),
                           home_pose=np.array([0.5, 0.5, 0.5]), workspace_box=box)


def test_item8_sliders_follow_the_workspace_box_and_stay_below_the_anchors():
    from cdpr.viewer.server import slider_box

    # no box: the anchors' flat top opened downwards (along gravity) only
    lo, hi = slider_box(_hanging())
    size = sc.frame_size(_hanging())
    np.testing.assert_allclose(lo, [0.0, 0.0, 1.0 - 0.5 * size])
    np.testing.assert_allclose(hi, [1.0, 1.0, 1.0])
    lo, hi = slider_box(_hanging(np.array([[0.2, 0.3, 0.1], [0.8, 0.7, 0.9]])))
    np.testing.assert_allclose(lo, [0.2, 0.3, 0.1]) and np.testing.assert_allclose(hi, [0.8, 0.7, 0.9])
    lo, hi = slider_box(_hanging(np.array([[0.2, 0.3, 0.1], [0.8, 0.7, 1.5]])))
    assert hi[2] == 1.0  # never above the highest anchor
    lo, hi = slider_box(PAPER)  # a robot without gravity or box: the anchors' box
    np.testing.assert_allclose(lo, PAPER.anchors.min(axis=0)) and np.testing.assert_allclose(hi,
                                                                                             PAPER.anchors.max(axis=0))


def test_item8_the_viewer_uses_the_box():
    pytest.importorskip("viser")
    from cdpr.viewer.server import Viewer
    from cdpr.viewer.sources import ViewSource

    r = _hanging(np.array([[0.2, 0.3, 0.1], [0.8, 0.7, 0.9]]))
    v = Viewer(ViewSource(r, r.home()), port=0)
    try:
        ranges = [(h.min, h.max) for h in v.pose_sliders]
        np.testing.assert_allclose(ranges, [(0.2, 0.8), (0.3, 0.7), (0.1, 0.9)])
    finally:
        v.close()


def test_item11_viewer_says_which_tensions_its_eigenvalue_is_of(tmp_path):
    pytest.importorskip("viser")
    from cdpr.viewer.server import Viewer

    res = run_case(load_case("disturbance_lbsc"), duration=0.05)
    res.save(tmp_path, "run")
    v = Viewer(resolve_view_source(str(tmp_path)), port=0)
    try:
        k = v.frame_index()
        text = v._stiffness_md.content
        assert f"at the actual (plant) tensions, slack cables left out: {v.scene_state.ellipsoid.lam_min:.4g}" in text
        # what the controller logged, the number ``cdpr simulate`` judged the bound by
        assert f"at the commanded tensions (the controller's, as logged): {res.lam_min[k]:.4g}" in text
        assert res.lam_min[k] >= 50.0 - 1e-6 and f"{res.lam_min[k]:.4g} N/m, N m/rad: met" in text
        v.tension_source.value = "commanded"
        text = v._stiffness_md.content
        assert "smallest eigenvalue of sym(K) at the commanded tensions:" in text and "as logged" not in text
        np.testing.assert_allclose(v.scene_state.ellipsoid.lam_min, res.lam_min[k], rtol=1e-6)
    finally:
        v.close()
    p = Viewer(resolve_view_source("paper_planar"), port=0)
    try:
        assert "at the tensions of lp for the static wrench" in p._stiffness_md.content
    finally:
        p.close()
