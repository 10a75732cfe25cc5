"""Animations of runs: the file, its frame count and size, frames that change; the command."""

from __future__ import annotations

import math

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from cdpr.animation import animate_result, frame_times
from cdpr.cases import load_case, run_case
from cdpr.cli import main


@pytest.fixture(scope="module")
def planar_run():
    return run_case(load_case("disturbance_lbsc"), duration=0.4)


@pytest.fixture(scope="module")
def spatial_run():
    return run_case(load_case("spatial_lbsc"), duration=0.2)


def _mp4_frames(path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    return [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in gen], (w, h)


def _gif_frames(path):
    frames = []
    with Image.open(path) as im:
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB")))
        return frames, im.size


def _expected_frames(res, fps, speed):
    return math.floor((res.time[-1] - res.time[0]) * fps / speed + 1e-9) + 1


def _differs(a, b):
    return np.mean(np.any(np.abs(a.astype(int) - b.astype(int)) > 40, axis=-1))


def test_planar_mp4(planar_run, tmp_path):
    out = tmp_path / "run.mp4"
    info = animate_result(planar_run, out, fps=20, width=640, height=480)
    frames, size = _mp4_frames(out)
    assert out.is_file() and info.frames == _expected_frames(planar_run, 20, 1.0) == len(frames) == 8
    assert size == (640, 480) and frames[0].shape == (480, 640, 3)
    assert _differs(frames[-1], frames[0]) > 0.001  # the platform moved and the text changed
    assert frames[0].std() > 10  # not blank


def test_planar_gif_slow_motion_and_method(planar_run, tmp_path):
    out = tmp_path / "run.gif"
    info = planar_run.animate(out, fps=10, speed=0.5, width=320, height=240, tensions="commanded")
    frames, size = _gif_frames(out)
    assert info.frames == _expected_frames(planar_run, 10, 0.5) == len(frames) == 8
    assert size == (320, 240)
    assert _differs(frames[-1], frames[0]) > 0.001


def test_spatial_mp4(spatial_run, tmp_path):
    out = tmp_path / "spatial.mp4"
    info = animate_result(spatial_run, out, fps=25, width=480, height=360)
    frames, size = _mp4_frames(out)
    assert len(frames) == info.frames == _expected_frames(spatial_run, 25, 1.0) and size == (480, 360)
    assert _differs(frames[-1], frames[0]) > 0.0005


def test_frame_times_pick_the_nearest_step(planar_run):
    times, idx = frame_times(planar_run, 10, 1.0)
    np.testing.assert_allclose(times, np.arange(len(times)) * 0.1)
    assert np.all(np.abs(planar_run.time[idx] - times) < 1e-9)


def test_bad_arguments_write_nothing(planar_run, tmp_path):
    for kwargs, match in [({"fps": 0}, "fps"), ({"fps": 2.5}, "fps"), ({"speed": -1.0}, "speed"),
                          ({"tensions": "both"}, "tensions"), ({"width": 641}, "even")]:
        with pytest.raises(ValueError, match=match):
            animate_result(planar_run, tmp_path / "x.mp4", **kwargs)
    with pytest.raises(ValueError, match=".mp4 or .gif"):
        animate_result(planar_run, tmp_path / "x.avi")
    assert list(tmp_path.iterdir()) == []


def _cli(*args):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_cli_animate(planar_run, tmp_path):
    planar_run.save(tmp_path, "run")
    out = tmp_path / "anim" / "run.gif"
    r = _cli("animate", str(tmp_path), "--out", str(out), "--fps", "5", "--size", "320x240")
    assert r.exit_code == 0, r.output
    assert "2 frames, 320x240" in r.output and out.is_file()
    for args, match in [([str(tmp_path / "anim"), "--out", str(tmp_path / "a.gif")], "no simulation result"),
                        ([str(tmp_path), "--out", str(tmp_path / "a.avi")], ".mp4 or .gif"),
                        ([str(tmp_path), "--out", str(tmp_path / "a.gif"), "--robot", "spatial_point"],
                         "does not fit")]:
        r = _cli("animate", *args)
        assert r.exit_code == 2
        err = r.stderr.strip()
        assert err.count("\n") == 0 and err.startswith("cdpr: error:") and match in err, err


# --- issue 18, item 11: every label inside the frame ------------------------------------------
@pytest.mark.parametrize("size", [(640, 480), (800, 600), (480, 360)])
@pytest.mark.parametrize("which", ["planar", "spatial"])
def test_item11_labels_are_inside_the_frame(planar_run, spatial_run, tmp_path, monkeypatch, size, which):
    """fig9.gif (640x480) cut its x label: every text of the figure lies inside the picture."""
    import matplotlib.pyplot as plt

    from cdpr import animation

    kept = []
    monkeypatch.setattr(animation.plt, "close", lambda fig: kept.append(fig))
    run = planar_run if which == "planar" else spatial_run
    animate_result(run, tmp_path / "a.gif", fps=10, speed=0.5, width=size[0], height=size[1])
    (fig,) = kept
    renderer = fig.canvas.get_renderer()
    texts = [fig._suptitle, *fig.legends[0].get_texts()]
    for ax in fig.axes:
        texts += [ax.title, ax._left_title, ax._right_title]
        for axis in (ax.xaxis, ax.yaxis, getattr(ax, "zaxis", None)):
            if axis is None or not axis.get_visible():
                continue
            lo, hi = sorted(axis.get_view_interval())
            texts.append(axis.label)
            texts += [t.label1 for t in axis.get_major_ticks() if lo - 1e-9 <= t.get_loc() <= hi + 1e-9]
    texts = [t for t in texts if t is not None and t.get_text().strip() and t.get_visible()]
    labels = {t.get_text() for t in texts}
    assert {"x [m]", "y [m]", "reference", "actual", "actual cable tension [N]"} <= labels
    for t in texts:
        box = t.get_window_extent(renderer)
        assert box.x0 >= -1 and box.y0 >= -1 and box.x1 <= size[0] + 1 and box.y1 <= size[1] + 1, (t.get_text(), box)
    plt.close(fig)


def test_item7_a_time_that_is_not_finite_is_refused(planar_run, tmp_path):
    import dataclasses

    bad = dataclasses.replace(planar_run, time=np.concatenate([planar_run.time[:-1], [np.inf]]))
    with pytest.raises(ValueError, match="finite and increasing"):
        animate_result(bad, tmp_path / "a.gif")
