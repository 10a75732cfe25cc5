"""Figures mark what the report compares, with units, readable scales and distinguishable lines (issue 9, item 21)."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest
import yaml

from cdpr.cases import case_path, list_cases, load_case, run_case
from cdpr.plotting import plot_result, plot_sweep

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def disturbance_lbsc():
    c = load_case("disturbance_lbsc")
    return c, run_case(c, duration=0.7)


def axis_by_title(fig, word):
    hits = [ax for ax in fig.axes if word in ax.get_title()]
    assert hits, [ax.get_title() for ax in fig.axes]
    return hits[0]


def test_metres_and_radians_on_separate_axes(disturbance_lbsc):
    c, res = disturbance_lbsc
    fig = plot_result(res, title=c.title, paper_max_error_m=c.paper["max_error_m"])
    labels = [ax.get_ylabel() for ax in fig.axes]
    for lab in labels:
        assert not ("m]" in lab and "rad]" in lab and "N" not in lab), lab
    pos = axis_by_title(fig, "position error")
    rot = axis_by_title(fig, "orientation error")
    assert "[mm]" in pos.get_ylabel() and "[rad]" in rot.get_ylabel()


def test_the_compared_peak_error_and_the_papers_are_plotted(disturbance_lbsc):
    c, res = disturbance_lbsc
    # the 0.7 s run covers a window of 0.5-0.699 s completely; the case's 0.5-1.7 s it does not
    fig = plot_result(res, title=c.title, paper_max_error_m=c.paper["max_error_m"], window=(0.5, 0.699))
    pos = axis_by_title(fig, "position error")
    lines = {ln.get_label(): ln for ln in pos.get_lines()}
    norm = [ln for lab, ln in lines.items() if lab.startswith("|e_p|")]
    assert norm and np.allclose(norm[0].get_ydata(), res.position_error * 1e3)
    paper = [ln for lab, ln in lines.items() if "paper" in lab]
    assert paper and np.allclose(paper[0].get_ydata(), c.paper["max_error_m"] * 1e3)
    assert any("peak" in lab and "ours" in lab for lab in lines)


def test_disturbance_window_is_marked(disturbance_lbsc):
    c, res = disturbance_lbsc
    fig = plot_result(res, title=c.title)
    pos = axis_by_title(fig, "position error")
    spans = [p for p in pos.patches if "disturbance" in str(p.get_label())]
    assert spans
    x = spans[0].get_x()
    assert x == pytest.approx(0.5) and spans[0].get_width() == pytest.approx(res.time[-1] - 0.5, abs=1e-9)


def test_actual_tensions_beside_commanded(disturbance_lbsc):
    c, res = disturbance_lbsc
    fig = plot_result(res, title=c.title)
    cmd = axis_by_title(fig, "tensions, commanded")
    act = axis_by_title(fig, "tensions, actual")
    assert np.allclose(act.get_lines()[0].get_ydata(), res.actual[:, 0])
    assert np.allclose(cmd.get_lines()[0].get_ydata(), res.commanded[:, 0])
    assert cmd.get_ylim() == act.get_ylim()


def test_eigenvalue_axis_units_and_bound_distinguishable(disturbance_lbsc):
    c, res = disturbance_lbsc
    fig = plot_result(res, title=c.title)
    ax = axis_by_title(fig, "eigenvalues")
    assert "N/m" in ax.get_ylabel() and "N m/rad" in ax.get_ylabel()
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    lo = next(ln for lab, ln in lines.items() if lab.startswith("smallest"))
    bound = next(ln for lab, ln in lines.items() if lab.startswith("bound"))
    assert (lo.get_color(), lo.get_linestyle()) != (bound.get_color(), bound.get_linestyle())
    assert lo.get_linestyle() != bound.get_linestyle()
    assert bound.get_zorder() > lo.get_zorder()  # drawn over the curve that sits on it


def test_point_mass_eigenvalue_axis_is_readable():
    # the eigenvalues span about 1% (1100 N/m): a log axis labels every tick "1.1e3"
    c = load_case("point_mass_lbsc")
    res = run_case(c, duration=0.2)
    fig = plot_result(res, title=c.title)
    ax = axis_by_title(fig, "eigenvalues")
    assert ax.get_yscale() == "linear"
    fig.canvas.draw()
    ticks = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
    assert len(set(ticks)) == len(ticks) >= 3, ticks
    assert "[N/m]" in ax.get_ylabel() and "rad" not in ax.get_ylabel()
    assert not [a for a in fig.axes if "orientation" in a.get_title()]


def test_sweep_marks_the_papers_values():
    bounds = [0.0, 50.0]
    series = {"length winches": {"max_error_m": [4e-3, 2.4e-3], "mean_tension_n": [2.0, 41.0]},
              "force winches": {"max_error_m": [25e-3, 25e-3], "mean_tension_n": [2.0, 41.0]}}
    fig = plot_sweep(bounds, series, paper={0.0: 6e-3, 50.0: 2.3e-3})
    ax = fig.axes[0]
    paper = [ln for ln in ax.get_lines() if "paper" in ln.get_label()]
    assert paper and np.allclose(paper[0].get_xdata(), [0.0, 50.0]) and np.allclose(paper[0].get_ydata(), [6, 2.3])
    styles = [(ln.get_linestyle(), ln.get_marker()) for ln in fig.axes[1].get_lines()]
    assert len(set(styles)) == len(styles)  # the two tension curves coincide: different styles keep both visible


def test_length_mode_case_notes_say_the_transient_overshoots():
    for name in list_cases():
        data = yaml.safe_load(case_path(name).read_text())
        if data["plant"].get("winch_mode") == "length" and "gains" in (data.get("notes") or {}):
            assert "overshoot" in data["notes"]["gains"], name
            assert "critically damped" not in data["notes"]["gains"] or "force" in data["notes"]["gains"], name


def test_papers_peak_is_not_drawn_over_a_window_the_run_did_not_cover(disturbance_lbsc):
    c, res = disturbance_lbsc
    fig = plot_result(res, title=c.title, paper_max_error_m=c.paper["max_error_m"])  # case window 0.5-1.7 s
    pos = axis_by_title(fig, "position error")
    assert not [ln for ln in pos.get_lines() if "paper" in ln.get_label()]
