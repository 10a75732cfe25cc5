"""The viewer's server: a viser scene and its controls in the browser.

:class:`Viewer` draws a :class:`~cdpr.viewer.sources.ViewSource`: the frame, anchors,
platform, cables coloured by tension (slack ones grey and dashed), the pulleys' wheels
swivelled to the pose with the cable wrapped on them (docs/pulleys.md), a sagging cable as
its catenary (docs/sag.md, docs/viewer.md: sent as the polyline's segments), the stiffness
ellipsoid of ``sym(K)`` with its smallest axis and the LBSC bound (a sphere drawn as
three great circles), and beside the scene a colour bar and a table of the tensions.

Two modes:

* a robot, model or case: pose sliders, the tension method and the LBSC bound; every
  change solves the tensions again (:func:`cdpr.distribute_tensions` for the static
  wrench, :func:`~cdpr.viewer.scene.static_wrench`) and redraws; the time of each update
  is shown and kept in ``update_times``;
* a simulation result: a time slider, play/pause and speed, the reference and the actual
  path; cables coloured by the plant's (actual) or the commanded tensions.

The geometry comes from :mod:`cdpr.viewer.scene`; this module only sends it.  The server
binds to ``127.0.0.1`` unless told otherwise and refuses a port in use (``ValueError``).
"""

from __future__ import annotations

import contextlib
import html
import io
import socket
import sys
import threading
import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..robot import CableRobot
from ..tensions import METHODS, distribute_tensions
from . import scene as sc
from .sources import ViewSource

__all__ = ["METHOD_CHOICES", "Viewer", "bound_slider_max", "check_port_free", "slider_box"]

#: the tension methods the viewer offers (those that need no option beyond the LBSC bound)
METHOD_CHOICES = tuple(m for m in ("lp", "lbsc", "qp", "closed-form", "improved-closed-form", "pinv") if m in METHODS)

_FRAME_COLOR = (90, 90, 90)
_PLATFORM_COLOR = (120, 140, 170)
_ANCHOR_COLOR = (40, 40, 40)
_REFERENCE_COLOR = (230, 60, 200)
_ACTUAL_COLOR = (20, 20, 20)
_MET_COLOR = (0, 170, 60)
_UNMET_COLOR = (220, 30, 30)
_NO_BOUND_COLOR = (230, 140, 0)
_ELLIPSOID_COLOR = (110, 190, 120)
_WHEEL_COLOR = (60, 60, 60)


def check_port_free(host: str, port: int) -> None:
    """``ValueError`` when ``port`` on ``host`` cannot be bound (in use, or not an address here)."""
    if not 0 <= port <= 65535:
        raise ValueError(f"port {port}: expected a port number from 0 to 65535")
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server's own socket does
        try:
            s.bind((host, port))
        except OSError as exc:
            if exc.errno in (98, 48, 10048):  # EADDRINUSE on Linux, macOS, Windows
                raise ValueError(f"port {port} on {host} is in use; choose another port") from None
            raise ValueError(f"cannot listen on {host}:{port} ({exc.strerror or exc})") from None


#: a side of the anchors' box thinner than this fraction of the frame's size is flat (:func:`slider_box`)
FLAT_FRACTION = 0.01


def slider_box(robot: CableRobot) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The range (lower, upper corner, m) of the position sliders: the robot's
    ``workspace_box``, else the anchors' bounding box; a side of the anchors' box that is
    flat (all anchors at one height, to 1 % of the frame's size: CoGiRo's differ by 3 cm over
    a 19 m frame) is opened by half the frame's size, along gravity only when gravity acts
    along it (a suspended robot hangs below its anchors).  Along gravity, the range never
    goes above the highest anchor."""
    a = robot.anchors
    size = sc.frame_size(robot)
    g = np.zeros(robot.motion.dim) if robot.gravity is None else np.asarray(robot.gravity, dtype=float)
    if robot.workspace_box is not None:
        lo, hi = (np.array(v, dtype=float) for v in robot.workspace_box)
    else:
        lo, hi = a.min(axis=0).astype(float), a.max(axis=0).astype(float)
        for i in np.flatnonzero(hi - lo < FLAT_FRACTION * size):
            lo[i] -= 0.5 * size if g[i] <= 0 else 0.0
            hi[i] += 0.5 * size if g[i] >= 0 else 0.0
    down, up = g < 0, g > 0  # gravity along -axis: the anchors are the top; along +axis: the bottom
    hi[down] = np.minimum(hi[down], a.max(axis=0)[down])
    lo[up] = np.maximum(lo[up], a.min(axis=0)[up])
    flat = hi - lo < 1e-9
    lo[flat] -= 0.5 * size * ~up[flat]
    hi[flat] += 0.5 * size * ~down[flat]
    return lo, hi


def _nice_ceiling(x: float) -> float:
    """The smallest of 1, 2, 5 times a power of ten that is >= ``x`` (> 0)."""
    k = np.floor(np.log10(x))
    for f in (1.0, 2.0, 5.0, 10.0):
        if f * 10.0 ** k >= x * (1 - 1e-12):
            return float(f * 10.0 ** k)
    return float(10.0 ** (k + 1))  # pragma: no cover (10 * 10^k >= x always)


#: the LBSC slider's range where no reachable bound is known (the static wrench out of reach,
#: or a cable without an upper tension limit): N/m, or 4 sigma_min if more
FALLBACK_BOUND_MAX = 200.0


def bound_slider_max(robot: CableRobot, pose: ArrayLike, sigma_min: float = 0.0) -> float:
    """The top of the LBSC bound slider (N/m): twice the largest bound LBSC can meet at
    ``pose`` (the largest ``lambda_min(sym K)`` over the tensions within the limits that hold
    the static wrench, :func:`cdpr.lbsc`'s answer to a bound out of reach), and at least twice
    ``sigma_min`` (the case's bound), rounded up to 1, 2 or 5 times a power of ten: the lower
    part of the slider is met, the upper part shows the bound missed.  Where no finite
    positive maximum exists (the static wrench out of reach at ``pose``) or a cable has no
    upper tension limit, ``max(FALLBACK_BOUND_MAX, 4 sigma_min)``."""
    sigma = max(float(sigma_min), 0.0)
    x = np.asarray(pose, dtype=float)
    if not np.all(np.isfinite(robot.tension_max)):  # no upper limit: no largest bound to scale by
        return max(FALLBACK_BOUND_MAX, 4.0 * sigma)
    try:
        res = distribute_tensions(robot, x, sc.static_wrench(robot, x), method="lbsc", sigma_min=1e15)
        lam = res.min_eigenvalue
    except ValueError:
        lam = None
    if lam is None or not np.isfinite(lam) or lam <= 0:
        return max(FALLBACK_BOUND_MAX, 4.0 * sigma)
    return _nice_ceiling(2.0 * max(float(lam), sigma))


def _rotation_wxyz(axes: NDArray[np.float64]) -> NDArray[np.float64]:
    """Quaternion (w, x, y, z) of an orthonormal matrix, its last column flipped if a reflection."""
    from scipy.spatial.transform import Rotation

    R = np.array(axes, dtype=float)
    if np.linalg.det(R) < 0:
        R[:, 2] = -R[:, 2]
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


def _circles(center: ArrayLike, radius: float, planar: bool, n: int = 72) -> NDArray[np.float64]:
    """Segments (k, 2, 3) of great circles of a sphere (only the one in the plane for planar)."""
    c = np.asarray(center, dtype=float)
    a = np.linspace(0.0, 2 * np.pi, n + 1)
    ca, sa = np.cos(a), np.sin(a)
    rings = [np.stack([ca, sa, 0 * a], -1)]
    if not planar:
        rings += [np.stack([ca, 0 * a, sa], -1), np.stack([0 * a, ca, sa], -1)]
    segs = [np.stack([c + radius * r[:-1], c + radius * r[1:]], axis=1) for r in rings]
    return np.concatenate(segs)


class Viewer:
    """The viewer of one :class:`ViewSource`, served on ``host:port`` until :meth:`close`.

    ``pose_sliders`` (one per coordinate), ``method``, ``bound`` (pose mode) and
    ``time_slider``, ``play``, ``speed``, ``tension_source`` (result mode) are viser GUI
    handles: assigning ``handle.value`` from Python moves them in every browser and
    redraws, as a click would.  ``tensions`` (n,) or None and ``solution`` (the last
    :class:`~cdpr.TensionResult`, pose mode) describe what is shown; ``update_times``
    the seconds each redraw took (solve, scene and sending).
    """

    def __init__(self, source: ViewSource, *, host: str = "127.0.0.1", port: int = 8080,
                 verbose: bool = False) -> None:
        import viser

        check_port_free(host, port)
        self.source = source
        self.robot: CableRobot = source.robot
        self.update_times: list[float] = []
        self.tensions: NDArray[np.float64] | None = None
        self.solution: Any = None
        self.scene_state: sc.RobotScene | None = None
        #: which tensions the cables, the ellipsoid and its eigenvalue shown are of, in words
        self.tension_label = ""
        self._lock = threading.RLock()
        self._closed = threading.Event()
        self._size = sc.frame_size(self.robot)
        #: whose cables hang in the drawing: a run's plant robot with sagging cables (its real robot)
        self._hung = sc.hanging_robot(self.robot, getattr(source.result, "plant_robot", None))
        with contextlib.redirect_stdout(sys.stdout if verbose else io.StringIO()):  # viser's banner
            self.server = viser.ViserServer(host=host, port=port, verbose=verbose, label="cdpr viewer")
        if port and self.server.get_port() != port:  # viser moves on to the next port when one is taken
            self.server.stop()
            raise ValueError(f"port {port} on {host} is in use; choose another port")
        self.host, self.port = host, self.server.get_port()
        try:
            self._build()
        except BaseException:
            self.server.stop()
            raise

    # --- set-up ----------------------------------------------------------------
    def _redraw(self, _event: Any = None) -> None:
        """A control's callback: redraw."""
        self.update()

    @property
    def url(self) -> str:
        """The viewer's address."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    @property
    def result_mode(self) -> bool:
        """True when a simulation result is played back."""
        return self.source.result is not None

    def _build(self) -> None:
        r, s = self.robot, self.server
        D = self._size
        s.gui.configure_theme(control_width="medium", show_logo=False, show_share_button=False)
        s.scene.set_up_direction("+z")
        centre = sc.frame_edges(r).reshape(-1, 3).mean(axis=0) if r.n_cables else np.zeros(3)
        centre = centre + np.array([0.12 * D, 0.0, 0.0])  # the robot left of the control panel
        planar = r.motion.dim == 2
        s.initial_camera.look_at = tuple(centre)
        offset = np.array([0.0, -0.45 * D, 0.7 * D]) if planar else np.array([0.85 * D, -0.7 * D, 0.45 * D])
        s.initial_camera.position = tuple(centre + offset)
        s.initial_camera.up = (0.0, 0.0, 1.0)
        s.scene.add_line_segments("/frame", sc.frame_edges(r), _FRAME_COLOR, thickness=0.004 * D)
        for i, a in enumerate(sc.lift_vectors(r.anchors)):
            # a pulley's anchor (where the cable meets its wheel) as a small ball that hides no wheel
            size = 0.012 * D if r.pulley_radii[i] == 0 else min(0.012 * D, 0.3 * float(r.pulley_radii[i]))
            s.scene.add_icosphere(f"/anchors/{i}", radius=size, color=_ANCHOR_COLOR, position=tuple(a),
                                  subdivisions=2)
        self._wheels: Any = None
        self._wrapped: Any = None
        if r.has_pulleys:
            drawn = sc.pulley_drawing(r, r.home())
            assert drawn is not None
            s.scene.add_line_segments("/pulleys/axes", drawn.axes, _FRAME_COLOR, thickness=0.003 * D)
            self._wheels = s.scene.add_line_segments("/pulleys/wheels", sc.wheel_segments(drawn), _WHEEL_COLOR,
                                                     thickness=0.004 * D)
            self._wrapped = s.scene.add_line_segments("/cables/wrapped", np.zeros((1, 2, 3)), sc.SLACK_COLOR,
                                                      thickness=0.012 * D)
        box = sc.platform_box(r)
        self._platform: Any
        if box is None:
            self._platform = s.scene.add_icosphere("/platform", radius=0.025 * D, color=_PLATFORM_COLOR)
        else:
            self._platform = s.scene.add_mesh_simple("/platform", box[0], box[1], color=_PLATFORM_COLOR,
                                                     flat_shading=True)
        unit_v, unit_f = sc.ellipsoid_mesh(sc.Ellipsoid(np.zeros(3), np.eye(3), np.ones(3), np.ones(3),
                                                         np.array([1.0, 0, 0]), 1.0, None, None, ""), 32)
        self._ellipsoid = s.scene.add_mesh_simple("/stiffness/ellipsoid", unit_v, unit_f, color=_ELLIPSOID_COLOR,
                                                  opacity=0.35, side="double", cast_shadow=False,
                                                  receive_shadow=False)
        self._min_axis = s.scene.add_line_segments("/stiffness/smallest_axis", np.zeros((1, 2, 3)), _MET_COLOR,
                                                   thickness=0.006 * D)
        self._bound = s.scene.add_line_segments("/stiffness/bound", np.zeros((1, 2, 3)), _MET_COLOR,
                                                thickness=0.002 * D)
        self._cables = s.scene.add_line_segments("/cables", np.zeros((1, 2, 3)), sc.SLACK_COLOR, thickness=0.012 * D)
        # planar paths just above the plate (whose half thickness is 1% of the frame), so it does not hide them
        lift = (0.0, 0.0, 0.012 * D if planar else 0.0)
        if self.source.reference is not None and len(self.source.reference) > 1:
            ref = sc.path_segments(sc.path_points(r, self.source.reference))
            s.scene.add_line_segments("/paths/reference", ref, _REFERENCE_COLOR, thickness=0.004 * D, position=lift)
        res = self.source.result
        if res is not None:
            act = sc.path_segments(sc.path_points(r, res.pose))
            s.scene.add_line_segments("/paths/actual", act, _ACTUAL_COLOR, thickness=0.003 * D, position=lift)
            self._ref_marker = s.scene.add_icosphere("/paths/reference_now", radius=0.01 * D,
                                                     color=_REFERENCE_COLOR)
        self._cable_dash = 0.02 * D
        self._lift = np.array(lift)

        title = self.source.title or r.name
        s.gui.add_markdown(f"**{html.escape(title)}**  \n{r.motion.name}, {r.n_cables} cables")
        if res is None:
            self._build_pose_controls()
        else:
            self._build_playback_controls()
        if self.source.workspace is not None:
            self._build_workspace_controls()
        self._stiffness_md = s.gui.add_markdown("")
        self._table = s.gui.add_html("")
        self._colorbar = s.gui.add_html(self._colorbar_html())
        self._status_md = s.gui.add_markdown("")
        self.update()

    def _build_pose_controls(self) -> None:
        r, g = self.robot, self.server.gui
        lo, hi = slider_box(r)
        names = {"2T": ["x", "y"], "1R2T": ["x", "y", "phi"], "3T": ["x", "y", "z"],
                 "3R3T": ["x", "y", "z", "rx", "ry", "rz"]}[r.motion.name]
        x0 = np.asarray(self.source.pose, dtype=float)
        self.pose_sliders = []
        with g.add_folder("Pose"):
            for i, name in enumerate(names):
                if i < r.motion.dim:
                    a, b, unit = float(lo[i]), float(hi[i]), "m"
                    step = (b - a) / 1000.0
                else:
                    a, b, unit, step = -0.6, 0.6, "rad", 0.001
                v = float(np.clip(x0[i], a, b))
                h = g.add_slider(f"{name} [{unit}]", min=a, max=b, step=step, initial_value=v)
                h.on_update(self._redraw)
                self.pose_sliders.append(h)
        with g.add_folder("Tensions"):
            method = self.source.method if self.source.method in METHOD_CHOICES else "lp"
            self.method = g.add_dropdown("method", METHOD_CHOICES, initial_value=method)
            self.method.on_update(self._redraw)
            top = bound_slider_max(r, x0, float(self.source.sigma_min))
            self.bound = g.add_slider("LBSC bound sigma_min", min=0.0, max=top, step=top / 400.0,
                                      initial_value=float(np.clip(self.source.sigma_min, 0.0, top)))
            self.bound.on_update(self._redraw)
        ref_t = self._solve(x0)
        ref = float(self.source.sigma_min)
        if ref <= 0 and ref_t is not None:
            ref = sc.stiffness_ellipsoid(r, x0, ref_t, 1.0).lam_min
        self._scale = sc.ellipsoid_scale(r, ref)

    def _build_workspace_controls(self) -> None:
        ws, g = self.source.workspace, self.server.gui
        names = list(ws.masks) + list(ws.metrics)
        if not names:
            return
        with g.add_folder("Workspace"):
            self.workspace_name = g.add_dropdown("show", tuple(names), initial_value=names[-1 if not ws.masks else 0])
            self.workspace_only = g.add_checkbox("only where it holds", initial_value=False)
            self._workspace_legend = g.add_html("")
        self._cloud = self.server.scene.add_point_cloud("/workspace", np.zeros((1, 3)), sc.HOLDS_COLOR,
                                                        point_size=0.012 * self._size, point_shape="circle",
                                                        point_shading="flat")
        self.workspace_name.on_update(self._redraw_workspace)
        self.workspace_only.on_update(self._redraw_workspace)
        self._redraw_workspace()

    def _redraw_workspace(self, _event: Any = None) -> None:
        """Colour the workspace's points by the chosen mask or metric."""
        ws = self.source.workspace
        name = str(self.workspace_name.value)
        values = np.asarray(ws.masks[name] if name in ws.masks else ws.metrics[name])
        pts, cols, rng = sc.workspace_points(self.robot, ws.positions, values,
                                             only_holding=bool(self.workspace_only.value))
        self._cloud.points = pts.astype(np.float32)
        self._cloud.colors = cols  # viser's point shader shows its colours as they are (no tone mapping)
        if name in ws.masks:
            text = (f"<span style='color:rgb{sc.HOLDS_COLOR}'>&#9679;</span> holds "
                    f"({int(values.sum())} of {len(values)}) &nbsp; "
                    f"<span style='color:rgb{sc.FAILS_COLOR}'>&#9679;</span> fails")
        else:
            text = (f"{html.escape(name)}: {rng[0]:.4g} (dark blue) to {rng[1]:.4g} (dark red); grey: none"
                    if rng else f"{html.escape(name)}: no finite value")
        shown = "" if len(pts) == len(values) else f" ({len(pts)} of {len(values)} points shown)"
        self._workspace_legend.content = f"<div style='font-size:0.85em'>{text}{shown}</div>"

    def _build_playback_controls(self) -> None:
        res, g = self.source.result, self.server.gui
        assert res is not None
        t = np.asarray(res.time)
        dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
        with g.add_folder("Playback"):
            # the plant's tensions of the first step are those before any command (zero): start at the second
            self.time_slider = g.add_slider("time [s]", min=float(t[0]), max=float(t[-1]), step=dt,
                                            initial_value=float(t[1] if len(t) > 1 else t[0]))
            self.time_slider.on_update(self._redraw)
            self.play = g.add_button("Play / pause")
            self.play.on_click(lambda _e: self.toggle_play())
            self.speed = g.add_dropdown("speed", ("0.1x", "0.25x", "0.5x", "1x"), initial_value="0.25x")
            self.tension_source = g.add_dropdown("tensions", ("actual (plant)", "commanded"),
                                                 initial_value="actual (plant)")
            self.tension_source.on_update(self._redraw)
        self._broken = res.broken  # (k, n): cables broken at each step (cable events of the run)
        sigma = float(self.source.sigma_min)
        ref = sigma if sigma > 0 else float(np.nanmedian(res.lam_min)) if len(res.lam_min) else 1.0
        self._scale = sc.ellipsoid_scale(self.robot, ref)
        self.playing = False
        self._player = threading.Thread(target=self._play_loop, name="cdpr-viewer-playback", daemon=True)
        self._player.start()

    def _colorbar_html(self) -> str:
        r = self.robot
        stops = ", ".join(f"rgb{c} {100 * f:.0f}%" for f, c in sc.colorbar_stops(displayed=True))
        lo, hi = float(r.tension_min.min()), float(r.tension_max.max())
        grey = "rgb({},{},{})".format(*(int(v) for v in sc.displayed_colors(sc.vertex_colors(sc.SLACK_COLOR))))
        return (f'<div style="font-size:0.8em">cable tension [N]'
                f'<div style="height:12px;border-radius:3px;background:linear-gradient(to right, {stops})"></div>'
                f'<div style="display:flex;justify-content:space-between"><span>{lo:g}</span>'
                f'<span>{0.5 * (lo + hi):g}</span><span>{hi:g}</span></div>'
                f'<div><span style="color:{grey}">- - -</span> slack (grey, dashed)</div></div>')

    # --- state ---------------------------------------------------------------------
    def pose(self) -> NDArray[np.float64]:
        """The pose shown (array form)."""
        res = self.source.result
        if res is not None:
            return np.array(res.pose[self.frame_index()], dtype=np.float64)
        return np.array([float(h.value) for h in self.pose_sliders])

    def frame_index(self) -> int:
        """The result's step shown (result mode)."""
        res = self.source.result
        assert res is not None
        k = int(np.searchsorted(res.time, float(self.time_slider.value) - 1e-12))
        return min(max(k, 0), len(res.time) - 1)

    def sigma_min(self) -> float:
        """The LBSC bound in force (0: none)."""
        if self.result_mode:
            return float(self.source.sigma_min)
        return float(self.bound.value)

    def _solve(self, x: NDArray[np.float64]) -> NDArray[np.float64] | None:
        method = str(self.method.value)
        opts: dict[str, Any] = {"sigma_min": float(self.bound.value)} if method == "lbsc" else {}
        try:
            res = distribute_tensions(self.robot, x, sc.static_wrench(self.robot, x), method=method, **opts)
        except ValueError as exc:
            self.solution = None
            self._message = str(exc).splitlines()[0]
            return None
        self.solution = res
        self._message = ("" if res.success else f"not solved: {res.message}")
        t = res.tensions
        if t is None or not np.all(np.isfinite(t)):
            return None
        return np.asarray(t, dtype=float)

    # --- drawing -------------------------------------------------------------------
    def update(self) -> float:
        """Solve (pose mode) or look up (result mode) the tensions and redraw; returns seconds taken."""
        with self._lock:
            t0 = time.perf_counter()
            x = self.pose()
            slack = None
            lengths = None
            extra = ""
            if self.result_mode:
                res = self.source.result
                assert res is not None
                k = self.frame_index()
                actual = str(self.tension_source.value).startswith("actual")
                t: NDArray[np.float64] | None = np.asarray(res.actual[k] if actual else res.commanded[k], dtype=float)
                slack = np.asarray(res.slack[k], dtype=bool) if actual else None
                self._ref_marker.position = tuple(sc.path_points(self.robot, res.reference[k])[0] + self._lift)
                err = float(res.position_error[k])
                extra = f"t = {res.time[k]:.3f} s, position error {1e3 * err:.2f} mm"
                self._message = ""
                self.tension_label = ("the actual (plant) tensions, slack cables left out" if actual
                                      else "the commanded tensions")
            else:
                t = self._solve(x)
                self.tension_label = f"the tensions of {self.method.value} for the static wrench"
                if t is not None and self.solution is not None:
                    lengths = self.solution.unstrained_lengths  # a sagging robot's: the method's own
            try:
                state = sc.robot_scene(self.robot, x, t, scale=self._scale, slack=slack,
                                       sigma_min=self.sigma_min() or None, unstrained_lengths=lengths,
                                       cable_robot=self._hung)
            except ValueError as exc:
                self._message = str(exc).splitlines()[0]
                self._status_md.content = f"**{html.escape(self._message)}**"
                return time.perf_counter() - t0
            self.tensions, self.scene_state = t, state
            self._draw(state)
            self._show_text(state, extra)
            dt = time.perf_counter() - t0
            self.update_times.append(dt)
            msg = f"<span style='color:#c00'>{html.escape(self._message)}</span>  \n" if self._message else ""
            self._status_md.content = f"{msg}update {1e3 * dt:.1f} ms"
            return dt

    def _draw(self, state: sc.RobotScene) -> None:
        if state.shapes is None:  # straight cables: their chords
            segs, cols = sc.dash_segments(state.cables, state.colors, state.slack, self._cable_dash)
        else:  # a robot with sagging cables: each cable's polyline (a catenary's, or a chord's 2 points)
            segs, cols = sc.dash_polylines(state.shapes, state.colors, state.slack, self._cable_dash)
        self._cables.points = segs.astype(np.float32)
        self._cables.colors = sc.vertex_colors(cols)
        if state.pulleys is not None and self._wheels is not None:
            self._wheels.points = sc.wheel_segments(state.pulleys).astype(np.float32)
            arcs, arc_cols = sc.wrap_segments(state.pulleys, state.colors)
            self._wrapped.points = arcs.astype(np.float32)
            self._wrapped.colors = sc.vertex_colors(arc_cols)
        self._platform.position = tuple(state.position)
        self._platform.wxyz = tuple(state.wxyz)
        ell = state.ellipsoid
        if ell is None:
            for h in (self._ellipsoid, self._min_axis, self._bound):
                h.visible = False
            return
        self._ellipsoid.position = tuple(ell.center)
        self._ellipsoid.wxyz = tuple(_rotation_wxyz(ell.axes))
        r0, r1, r2 = (float(v) for v in np.maximum(ell.radii, 1e-6))
        self._ellipsoid.scale = (r0, r1, r2)
        color = _NO_BOUND_COLOR if ell.meets_bound is None else _MET_COLOR if ell.meets_bound else _UNMET_COLOR
        a = ell.min_axis * ell.radii[0]
        self._min_axis.points = np.array([[ell.center - a, ell.center + a]], dtype=np.float32)
        self._min_axis.colors = np.array(color, dtype=np.uint8)
        self._ellipsoid.visible = ell.definite
        self._min_axis.visible = True
        if ell.bound_radius is not None:
            ring = _circles(ell.center, ell.bound_radius, self.robot.motion.name == "2T")
            self._bound.points = ring.astype(np.float32)
            self._bound.colors = np.array(color, dtype=np.uint8)
            self._bound.visible = True
        else:
            self._bound.visible = False

    def _show_text(self, state: sc.RobotScene, extra: str) -> None:
        r = self.robot
        rows = []
        t = self.tensions
        broken = self._broken[self.frame_index()] if self.result_mode else None
        for i in range(r.n_cables):
            shown = sc.displayed_colors(sc.vertex_colors(state.colors[i]))
            rgb = "rgb({},{},{})".format(*(int(v) for v in shown))
            name = r.cable_names[i] if i < len(r.cable_names) and r.cable_names[i] else f"cable {i + 1}"
            value = "&ndash;" if t is None else f"{t[i]:.3f} N"
            mark = " slack" if state.slack[i] and t is not None else ""
            if broken is not None and broken[i]:
                mark = " broken"
            rows.append(f'<tr><td><span style="display:inline-block;width:1.6em;height:0.7em;background:{rgb}">'
                        f'</span></td><td>{html.escape(name)}</td>'
                        f'<td style="text-align:right;font-variant-numeric:tabular-nums">{value}{mark}</td></tr>')
        head = f"<div style='font-size:0.85em'>{html.escape(extra)}</div>" if extra else ""
        self._table.content = f'{head}<table style="font-size:0.85em;width:100%">{"".join(rows)}</table>'
        ell = state.ellipsoid
        unit = "N/m" if r.motion.is_point else "N/m, N m/rad"
        if ell is None:
            self._stiffness_md.content = "stiffness: no tensions"
            return
        sigma = self.sigma_min()
        bound = "" if not sigma else (f" vs LBSC bound {sigma:g}: **{'met' if ell.meets_bound else 'NOT met'}**")
        shape = (f"ellipsoid: {ell.drawn}; longest axis = least stiff" if ell.definite
                 else "not positive definite: no ellipsoid (the least stiff axis is drawn capped)")
        logged = ""
        res = self.source.result
        if res is not None and str(self.tension_source.value).startswith("actual"):
            # what the controller logged (and what ``cdpr simulate`` reports): at its commanded tensions
            lam = float(res.lam_min[self.frame_index()])
            met = "" if not sigma else f": {'met' if lam >= sigma - 1e-6 * max(1.0, abs(sigma)) else 'NOT met'}"
            logged = f"  \nat the commanded tensions (the controller's, as logged): {lam:.4g} {unit}{met}"
        self._stiffness_md.content = (f"smallest eigenvalue of sym(K) at {html.escape(self.tension_label)}: "
                                      f"{ell.lam_min:.4g} {unit}{bound}{logged}  \n{shape}")

    # --- playback ------------------------------------------------------------------
    def toggle_play(self) -> None:
        """Start or pause the playback (result mode)."""
        self.playing = not self.playing

    def _play_loop(self) -> None:
        res = self.source.result
        assert res is not None
        period = 1.0 / 20.0
        while not self._closed.wait(period):
            if not self.playing:
                continue
            speed = float(str(self.speed.value).rstrip("x"))
            t = float(self.time_slider.value) + speed * period
            if t > float(res.time[-1]):
                t = float(res.time[0])
            self.time_slider.value = float(np.round(t / self.time_slider.step) * self.time_slider.step)  # type: ignore[misc]

    # --- end -------------------------------------------------------------------------
    def wait_for_client(self, timeout: float = 60.0) -> bool:
        """Wait (at most ``timeout`` s) until a browser has connected; True if one did."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.server.get_clients():
                return True
            time.sleep(0.05)
        return False

    def close(self) -> None:
        """Stop the playback and the server."""
        self._closed.set()
        self.server.stop()

    def __enter__(self) -> "Viewer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def screenshot(viewer: Viewer, path: str, width: int = 1280, height: int = 800, timeout: float = 90.0) -> bytes:
    """Open ``viewer`` in headless Chromium, wait until its scene is drawn, save a PNG to ``path``.

    Waits for the browser to connect to the server, then until two pictures in a row
    are the same; returns the PNG bytes.  ``BrowserError`` when Chromium fails.
    """
    from .._files import atomic_write_bytes
    from .browser import BrowserError, HeadlessBrowser

    with HeadlessBrowser(width, height, timeout=timeout) as b:
        b.open(viewer.url)
        if not viewer.wait_for_client(timeout):
            raise BrowserError(f"the page at {viewer.url} did not connect to the viewer within {timeout:g} s")
        b.hide_notices()
        png = b.stable_screenshot()
    atomic_write_bytes(path, png)
    return png
