"""Animations of simulation runs (matplotlib's Agg canvas; Pillow and ffmpeg write the frames).

:func:`animate_result` draws the robot of a :class:`~cdpr.sim.result.SimulationResult`
step by step: in its plane (``2T``, ``1R2T``) or in 3-D (``3T``, ``3R3T``); the frame and
anchors, the platform, the cables coloured by tension between the limits (slack cables
grey and dashed), the reference path and the path travelled so far, with the time and
the position error written in a corner.  A cable over a swivelling pulley (docs/pulleys.md)
is drawn from its anchor along the wheel to the exit point and on to the platform, the
wheel (a thin dark circle, swivelled to the pose) and its swivel axis (behind the anchor)
with it.  A sagging cable (docs/sag.md) is drawn as the elastic catenary that pulls on the
platform with the tension shown at the pose shown (:func:`cdpr.viewer.scene.sag_lengths`;
the run's plant robot's cables where it is the sagging twin of the robot drawn), a massless
one as the chord.  ``.mp4`` is encoded by the ffmpeg binary that
the ``imageio-ffmpeg`` package ships (``pip install -e '.[viewer]'``); ``.gif`` by Pillow.
The figure is drawn once and each frame draws only what moves over a copy of it.

One frame per ``1 / fps`` s of the run times ``speed`` (the run's step nearest each
frame's time): ``frames = floor(duration * fps / speed) + 1``.  With the plant's (actual)
tensions the first frame shows the run's second step: the plant's tensions logged at the
first are those before any command (every cable slack), as the viewer also starts there.

A run is read through :class:`cdpr._run_log.RunLog` and drawn with the robot given or the
one it carries (:func:`cdpr._run_log.robot_of`): this module imports nothing of ``sim`` (nor
of ``cases``), so that ``SimulationResult.animate`` calls it with no import circle.
"""

from __future__ import annotations

import math
import textwrap
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

if TYPE_CHECKING:
    from ._run_log import RunLog
    from .robot import CableRobot

__all__ = ["AnimationInfo", "MAX_FRAMES", "animate_result", "frame_times"]

#: the most frames one animation may have (a guard against a long run at a high rate)
MAX_FRAMES = 5000
_SLACK = (0.59, 0.59, 0.59)


@dataclass(frozen=True)
class AnimationInfo:
    """What was written: ``path``, ``frames``, ``width`` x ``height`` pixels, ``fps``."""

    path: Path
    frames: int
    width: int
    height: int
    fps: int


def frame_times(result: "RunLog", fps: int, speed: float) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Times (s of the run) of the frames and the result's step shown in each."""
    t = np.asarray(result.time, dtype=float)
    if len(t) == 0:
        raise ValueError("the result has no steps to animate")
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
        raise ValueError("the result's time must be finite and increasing to be animated")
    duration = float(t[-1] - t[0])
    count = int(math.floor(duration * fps / speed + 1e-9)) + 1
    if count > MAX_FRAMES:
        raise ValueError(f"{count} frames at {fps:g} frames/s and speed {speed:g}: at most {MAX_FRAMES}; "
                         "lower fps or raise speed")
    times = t[0] + np.arange(count) * speed / fps
    idx = np.clip(np.searchsorted(t, times - 1e-9), 0, len(t) - 1)
    return times, idx


class _GifFrames:
    """Frames kept in memory and written by Pillow at the end (one palette per frame)."""

    def __init__(self, fps: int) -> None:
        self.fps = fps

    def open(self, target: Path, width: int, height: int) -> None:
        self._target, self._size = target, (width, height)
        self._frames: list[Any] = []

    def add(self, rgba: memoryview) -> None:
        from PIL import Image

        self._frames.append(Image.frombuffer("RGBA", self._size, bytes(rgba), "raw", "RGBA", 0, 1))

    def abort(self) -> None:
        self._frames = []

    def close(self) -> None:
        first, *rest = self._frames
        first.save(self._target, format="GIF", save_all=True, append_images=rest, duration=int(1000 / self.fps),
                   loop=0)


class _Mp4Frames:
    """Frames piped to the ffmpeg binary of ``imageio-ffmpeg`` (H.264, yuv420p)."""

    def __init__(self, fps: int) -> None:
        try:
            import imageio_ffmpeg
        except ImportError:
            raise ValueError("writing .mp4 needs imageio-ffmpeg (pip install -e '.[viewer]'); .gif needs nothing")\
                from None
        self.fps = fps
        self._ffmpeg = imageio_ffmpeg

    def open(self, target: Path, width: int, height: int) -> None:
        self._gen = self._ffmpeg.write_frames(str(target), (width, height), pix_fmt_in="rgba", fps=self.fps,
                                              codec="libx264", macro_block_size=1)
        self._gen.send(None)

    def add(self, rgba: memoryview) -> None:
        self._gen.send(bytes(rgba))

    def close(self) -> None:
        self._gen.close()

    abort = close  # what was written goes with the temporary file


def _writer(path: Path, fps: int) -> Any:
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return _GifFrames(fps)
    if suffix == ".mp4":
        return _Mp4Frames(fps)
    raise ValueError(f"{path}: expected a .mp4 or .gif file name")


def animate_result(result: "RunLog", path: str | Path, robot: "CableRobot | None" = None, *,
                   fps: int = 25, speed: float = 1.0, width: int = 800, height: int = 600,
                   tensions: str = "actual", title: str | None = None) -> AnimationInfo:
    """Write an animation of ``result`` to ``path`` (``.mp4`` or ``.gif``).

    ``robot``: the robot it ran on (default: the one the result carries; for an older result
    saved without one, :func:`cdpr.viewer.sources.robot_for_result` finds it from its shipped
    case or its folder's ``robot.yaml``; :class:`~cdpr._run_log.NoRobotError` when there is
    none).  ``tensions``: ``"actual"`` (the plant's, slack flags from the run) or
    ``"commanded"``.  ``width`` and ``height`` in
    pixels (even numbers for ``.mp4``).  ``ValueError`` for a bad argument, before
    anything is written; the file is written whole or not at all.
    """
    from matplotlib import colormaps
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    from ._files import atomic_path
    from ._run_log import robot_of
    from .viewer import scene
    from .viewer.scene import COLORMAP, cable_polylines, frame_edges, platform_box, pose_transform, pulley_drawing

    path = Path(path)
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or not 1 <= fps <= 120:
        raise ValueError(f"fps {fps!r}: expected a whole number of frames per second from 1 to 120")
    fps = int(fps)
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed {speed:g}: expected a positive factor (1 = real time)")
    if tensions not in ("actual", "commanded"):
        raise ValueError(f"tensions {tensions!r}: expected 'actual' or 'commanded'")
    if not (16 <= width <= 4096 and 16 <= height <= 4096):
        raise ValueError(f"size {width}x{height}: expected 16 to 4096 pixels each way")
    if path.suffix.lower() == ".mp4" and (width % 2 or height % 2):
        raise ValueError(f"size {width}x{height}: an .mp4 needs even numbers of pixels")
    writer = _writer(path, fps)
    robot = robot_of(result, robot)
    # whose cables hang (mass, EA): the run's plant robot where it is the sagging twin of the one drawn
    hung = scene.hanging_robot(robot, getattr(result, "plant_robot", None))
    times, idx = frame_times(result, fps, speed)
    if tensions == "actual" and len(result.time) > 1:
        # the plant's tensions of the first step are those before any command (zero): show the second
        idx = np.maximum(idx, 1)

    planar = robot.motion.dim == 2
    dpi = 100
    # constrained layout, run once when the background is drawn: the labels, the colour bar,
    # the title and the text of the frame (sized by its longest form) all inside the picture
    fig = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi, layout="constrained")
    ax: Any = fig.add_subplot(projection=None if planar else "3d")
    tmin, tmax = float(robot.tension_min.min()), float(robot.tension_max.max())
    norm = Normalize(vmin=tmin, vmax=tmax if tmax > tmin else tmin + 1.0)
    cmap = colormaps[COLORMAP]
    fig.colorbar(matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, shrink=0.8,
                 label=f"{tensions} cable tension [N]")
    T = np.asarray(result.actual if tensions == "actual" else result.commanded, dtype=float)
    slack_all = (np.asarray(result.slack, dtype=bool) if tensions == "actual"
                 else T <= 1e-9 * robot.tension_max)
    edges = frame_edges(robot)
    anchors = robot.anchors
    ref = np.asarray(result.reference, dtype=float)[:, : robot.motion.dim]
    act = np.asarray(result.pose, dtype=float)[:, : robot.motion.dim]
    box = platform_box(robot)
    d = robot.motion.dim
    if box is not None:
        bv, bf = box
        # the box's edges (pairs of corners differing in one coordinate), in the platform frame
        pairs = [(i, j) for i in range(8) for j in range(i + 1, 8) if np.sum(np.abs(bv[i] - bv[j]) > 1e-12) == 1]
    reach = 2.0 * robot.pulley_radii[:, None]  # a wheel and its drawn axis lie within 2 r of the anchor
    lo = np.minimum((anchors - reach).min(axis=0), act.min(axis=0))
    hi = np.maximum((anchors + reach).max(axis=0), act.max(axis=0))
    pad = 0.06 * float(np.max(hi - lo) or 1.0)

    pulleys = robot.pulley_radii > 0.0
    home = pulley_drawing(robot, robot.home())
    if planar:
        for e in edges:
            ax.plot(e[:, 0], e[:, 1], color="0.35", lw=1.2)
        ax.plot(anchors[~pulleys, 0], anchors[~pulleys, 1], "s", color="0.15", ms=6)
        ax.plot(anchors[pulleys, 0], anchors[pulleys, 1], "o", color="0.15", ms=2.5)
        if home is not None:
            for k, a in enumerate(home.axes):
                ax.plot(a[:, 0], a[:, 1], color="0.35", lw=1.0, gid=f"axis {home.cables[k]}")
        (ref_line,) = ax.plot(ref[:, 0], ref[:, 1], "--", color="m", lw=1.2, label="reference")
        (trail,) = ax.plot([], [], "-", color="k", lw=1.0, label="actual")
        cables = LineCollection([], lw=2.5, gid="cables")
        ax.add_collection(cables)
        wheels = LineCollection([], lw=1.0, colors="0.2", gid="wheels")
        ax.add_collection(wheels)
        (plat,) = ax.plot([], [], "-", color="#4a6a9a", lw=2.0)
        (dot,) = ax.plot([], [], "o", color="#4a6a9a", ms=5)
        (ref_dot,) = ax.plot([], [], "o", color="m", ms=4)
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    else:
        for e in edges:
            ax.plot(e[:, 0], e[:, 1], e[:, 2], color="0.35", lw=1.0)
        ax.plot(anchors[~pulleys, 0], anchors[~pulleys, 1], anchors[~pulleys, 2], "s", color="0.15", ms=5)
        ax.plot(anchors[pulleys, 0], anchors[pulleys, 1], anchors[pulleys, 2], "o", color="0.15", ms=2)
        if home is not None:
            for k, a in enumerate(home.axes):
                ax.plot(a[:, 0], a[:, 1], a[:, 2], color="0.35", lw=1.0, gid=f"axis {home.cables[k]}")
        (ref_line,) = ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], "--", color="m", lw=1.2, label="reference")
        (trail,) = ax.plot([], [], [], "-", color="k", lw=1.0, label="actual")
        cable_lines = [ax.plot([], [], [], lw=2.5, gid=f"cable {i}")[0] for i in range(robot.n_cables)]
        wheel_lines = [ax.plot([], [], [], lw=1.0, color="0.2", gid=f"wheel {i}")[0]
                       for i in (home.cables if home is not None else [])]
        plat_lines = [ax.plot([], [], [], color="#4a6a9a", lw=1.5)[0] for _ in (pairs if box is not None else [])]
        (dot,) = ax.plot([], [], [], "o", color="#4a6a9a", ms=5)
        (ref_dot,) = ax.plot([], [], [], "o", color="m", ms=4)
        for k, setter in enumerate((ax.set_xlim, ax.set_ylim, ax.set_zlim)):
            setter(lo[k] - pad, hi[k] + pad)
        ax.set_box_aspect(tuple(np.maximum(hi - lo + 2 * pad, 1e-3)), zoom=0.85)  # room for the z label
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
    # below the plot, not over it
    fig.legend(handles=[ref_line, trail], loc="outside lower center", ncols=2, fontsize=8, frameon=False)
    err = np.asarray(result.position_error, dtype=float)

    # on one line where the plot is wide enough for it (9 pt monospace at 100 dpi: 7.5 px a character)
    one_line = 7.5 * len(f"t = {result.time[-1]:6.3f} s   error 0000.00 mm   {robot.n_cables} cable(s) slack") \
        <= 0.7 * width
    sep = "   " if one_line else "\n"

    broken_all = np.asarray(result.broken, dtype=bool)  # a broken cable is said broken, not slack

    def status(k: int, slack: int) -> str:
        gone = int(broken_all[k].sum())
        return (f"t = {result.time[k]:6.3f} s{sep}error {1e3 * err[k]:7.2f} mm"
                + (f"{sep}{slack - gone} cable(s) slack" if slack > gone else "")
                + (f"{sep}{gone} broken" if gone else ""))

    # the layout makes room for the longest form
    text = ax.set_title(status(len(err) - 1, robot.n_cables), fontsize=9, family="monospace")
    heading = title if title is not None else str((result.metadata or {}).get("title", ""))
    # wrapped to the picture's width (10 pt at 100 dpi: about 8 px a character)
    fig.suptitle(textwrap.fill(heading, max(16, int(width / 8))), fontsize=10)

    def draw(frame: int) -> None:
        k = int(idx[frame])
        x = np.asarray(result.pose[k], dtype=float)
        drawn = pulley_drawing(robot, x)
        t = T[k]
        sl = slack_all[k]
        if hung.has_sag:  # each sagging cable as the catenary that pulls with the tension shown
            lines = [c[:, :d] for c in cable_polylines(hung, x, drawn, scene.sag_lengths(hung, x, t, sl))]
        else:
            lines = [c[:, :d] for c in cable_polylines(robot, x, drawn)]
        colors = [(_SLACK if sl[i] else cmap(norm(t[i]))[:3]) for i in range(robot.n_cables)]
        styles: list[Any] = [(0, (3, 3)) if sl[i] else "solid" for i in range(robot.n_cables)]
        if box is not None:
            pos, wxyz = pose_transform(robot, x)
            from scipy.spatial.transform import Rotation

            R = Rotation.from_quat([wxyz[1], wxyz[2], wxyz[3], wxyz[0]]).as_matrix()
            world = pos + bv @ R.T
        if planar:
            cables.set_segments(lines)
            cables.set_colors(colors)
            cables.set_linestyle(styles)
            if drawn is not None:
                wheels.set_segments([w[:, :2] for w in drawn.wheels])
            if box is not None:
                ring = world[[0, 2, 6, 4, 0], :2]  # the box's bottom face, in the plane
                plat.set_data(ring[:, 0], ring[:, 1])
            dot.set_data([x[0]], [x[1]])
            ref_dot.set_data([ref[k, 0]], [ref[k, 1]])
            trail.set_data(act[: k + 1, 0], act[: k + 1, 1])
        else:
            for i, line in enumerate(cable_lines):
                line.set_data_3d(lines[i][:, 0], lines[i][:, 1], lines[i][:, 2])
                line.set_color(colors[i])
                line.set_linestyle(styles[i])
            if box is not None:
                for (a, b), line in zip(pairs, plat_lines):
                    line.set_data_3d(world[[a, b], 0], world[[a, b], 1], world[[a, b], 2])
            if drawn is not None:
                for w, line in zip(drawn.wheels, wheel_lines):
                    line.set_data_3d(w[:, 0], w[:, 1], w[:, 2])
            dot.set_data_3d([x[0]], [x[1]], [x[2]])
            ref_dot.set_data_3d([ref[k, 0]], [ref[k, 1]], [ref[k, 2]])
            trail.set_data_3d(act[: k + 1, 0], act[: k + 1, 1], act[: k + 1, 2])
        text.set_text(status(k, int((sl | broken_all[k]).sum())))

    # the moving artists are drawn over a copy of the rest, drawn once (blitting)
    moving: list[Any] = [trail, dot, ref_dot, text]
    moving += [cables, wheels, plat] if planar else [*cable_lines, *wheel_lines, *plat_lines]
    for artist in moving:
        artist.set_animated(True)
    canvas: Any = fig.canvas  # Agg's (matplotlib.use above): it can copy and restore regions
    path.parent.mkdir(parents=True, exist_ok=True)
    target = path
    try:
        with atomic_path(path) as tmp:
            # the writer picks its format from the suffix: keep it on the temporary name
            target = tmp.with_name(tmp.name + path.suffix) if tmp.suffix.lower() != path.suffix.lower() else tmp
            with warnings.catch_warnings():  # a picture too small for its labels: drawn as it comes
                warnings.filterwarnings("ignore", message="constrained_layout not applied")
                canvas.draw()
            background = canvas.copy_from_bbox(fig.bbox)
            writer.open(target, *canvas.get_width_height())
            try:
                for frame in range(len(idx)):
                    draw(frame)
                    canvas.restore_region(background)
                    for artist in moving:
                        (artist.axes or fig).draw_artist(artist)
                    writer.add(canvas.buffer_rgba())
            except BaseException:
                writer.abort()
                raise
            writer.close()
            if target != tmp:
                target.replace(tmp)
    finally:
        plt.close(fig)
        if target != tmp and target.exists():
            target.unlink()
    return AnimationInfo(path, len(idx), width, height, fps)
