"""Beyond the paper: sagging cables (issue 23; docs/sag.md, "Reproduction: what sag costs").

Two robots with CoGiRo's geometry (15 x 11 x 6 m): ``cogiro_sag`` (its 4 mm fibre rope,
0.011 kg/m) and ``cogiro_steel`` (an 8 mm steel wire rope, 0.26 kg/m), each beside its
straight-cable twin (``*_straight``: the same geometry, limits and EA, massless cables):

- (a) the straight-cable controller on the sagging plant against the sag-aware one, the
  case files ``sag_<robot>_straight`` (``plant: {robot: ...}``) and ``sag_<robot>_aware``:
  tracking error, and the plant's attachment tensions against the commanded ones
  (:func:`sag_case_metrics`);
- (b) the stiffness LBSC believes against the stiffness the sagging robot has
  (:func:`stiffness_study`): along a line of poses, the straight model's LBSC tensions, the
  rest lengths the straight controller commands for them (``l - t/k``) and, at those
  lengths, ``lambda_min(sym K)`` of the straight model, of the same cables weightless (EA, no
  sag: ``k = EA / L0``) and of the sagging robot (:func:`cdpr.statics.stiffness`); and the
  sag-aware LBSC's answer at the same poses;
- (c) the stiffness-feasible workspace with and without sag on a coarse grid
  (:func:`workspace_study`, :func:`cdpr.workspace.evaluate` on each robot).

:func:`sag_studies` computes (b) and (c); :func:`plot_sag` draws ``sag.png``;
:func:`sag_section` states the numbers in the report.
"""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any, Callable, Mapping

import numpy as np

from .._cable_statics import stiffness as cable_stiffness_matrix
from .._cable_statics import wrench as cable_wrench
from ..cases import Case
from ..dynamics import gravity_term
from ..models import load as load_model
from ..robot import CableRobot
from ..sim import SimulationResult
from ..tensions import Status, distribute_tensions

__all__ = ["SAG_ROBOTS", "SAG_CASES", "SAG_PAIRS", "sag_case_metrics", "stiffness_study", "workspace_study",
           "sag_studies", "plot_sag", "sag_section", "line_poses", "grid_poses"]

#: robot -> (its straight twin, what its cable is, LBSC bound of (b) N/m, bound of (c) N/m)
SAG_ROBOTS: dict[str, tuple[str, str, float, float]] = {
    "cogiro_sag": ("cogiro_sag_straight", "4 mm fibre rope, 0.011 kg/m", 31500.0, 30000.0),
    "cogiro_steel": ("cogiro_steel_straight", "8 mm steel wire rope, 0.26 kg/m", 180000.0, 60000.0),
}
#: (a): robot -> (the straight controller's case, the sag-aware controller's case)
SAG_PAIRS: dict[str, tuple[str, str]] = {"cogiro_sag": ("sag_fibre_straight", "sag_fibre_aware"),
                                         "cogiro_steel": ("sag_steel_straight", "sag_steel_aware")}
#: every case of (a), in order
SAG_CASES = [c for pair in SAG_PAIRS.values() for c in pair]


def line_poses(count: int = 5) -> np.ndarray:
    """(count, 6) poses of (b): a diagonal across the frame at z = 2 m, x from -4 to 4 m,
    y = 0.3 x, orientation level."""
    x = np.linspace(-4.0, 4.0, count)
    return np.column_stack([x, 0.3 * x, np.full(count, 2.0), np.zeros((count, 3))])


def grid_poses(nx: int = 5, ny: int = 3) -> np.ndarray:
    """(nx ny, 6) poses of (c): a grid over the frame's middle at z = 2 m, x in [-6, 6] m,
    y in [-4, 4] m, orientation level."""
    xs, ys = np.meshgrid(np.linspace(-6.0, 6.0, nx), np.linspace(-4.0, 4.0, ny), indexing="ij")
    n = xs.size
    return np.column_stack([xs.ravel(), ys.ravel(), np.full(n, 2.0), np.zeros((n, 3))])


def _lam_min(K: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(0.5 * (K + K.T))[0])


def _num(v: float | None, spec: str = ".5g", unit: str = "") -> str:
    """A number of the report, '-' for None (a method that gave no answer)."""
    return "-" if v is None else f"{v:{spec}}{unit}"


def _arr(values: list) -> np.ndarray:
    """A list of the studies' numbers (None for none) as floats (NaN for none)."""
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def weightless(robot: CableRobot) -> CableRobot:
    """``robot`` with its cables' mass scaled by 1e-9: its catenaries are then, to that order,
    straight elastic cables of rigidity EA (``k = EA / L0``, the weightless limit of
    docs/sag.md), the sag-free reference of the same cables."""
    return dataclasses.replace(robot, cable_mass_per_length=robot.cable_mass_per_length * 1e-9)


def stiffness_study(robot: CableRobot, straight: CableRobot, sigma: float, poses: np.ndarray) -> dict[str, Any]:
    """(b) at each pose (rows of ``poses``), the gravity load as the wrench: the straight model's
    LBSC (``straight``, bound ``sigma`` N/m) tensions t and the rest lengths ``L0 = l - t/k``
    the straight controller commands; at L0 ``lambda_min(sym K)`` of the straight model
    (``believed``), of the same cables weightless (``weightless``: the fixed-k convention's
    share of the difference) and of the sagging ``robot`` (``actual``), and the wrench the
    sagging cables make there against the load (``wrench_error_n``, the largest component; of the
    weightless cables ``wrench_error_weightless_n``);
    then the sag-aware LBSC on ``robot`` at the same bound: its status, ``lambda_min`` of
    :func:`cdpr.statics.stiffness` at its unstrained lengths, its tension sum against the
    straight one.  Lists, one entry per pose (None where a method gave no answer)."""
    free = weightless(robot)
    out: dict[str, Any] = {k: [] for k in ("believed", "weightless", "actual", "wrench_error_n",
                                           "wrench_error_weightless_n", "straight_status",
                                           "straight_tension_sum_n", "aware_status", "aware_lam_min",
                                           "aware_tension_sum_n")}
    out["sigma_min"] = float(sigma)
    out["poses"] = np.asarray(poses, dtype=float).tolist()
    for x in np.asarray(poses, dtype=float):
        w = gravity_term(robot, x)
        res = distribute_tensions(straight, x, w, method="lbsc", sigma_min=sigma)
        out["straight_status"].append(Status(res.status).name.lower())
        if res.tensions is None:
            for k in ("believed", "weightless", "actual", "wrench_error_n", "wrench_error_weightless_n",
                      "straight_tension_sum_n"):
                out[k].append(None)
        else:
            L0 = straight.cable_lengths(x) - res.tensions / straight.cable_stiffness
            out["believed"].append(_lam_min(cable_stiffness_matrix(straight, x, L0)))
            out["weightless"].append(_lam_min(cable_stiffness_matrix(free, x, L0)))
            out["actual"].append(_lam_min(cable_stiffness_matrix(robot, x, L0)))
            out["wrench_error_n"].append(float(np.abs(cable_wrench(robot, x, L0) - w).max()))
            out["wrench_error_weightless_n"].append(float(np.abs(cable_wrench(free, x, L0) - w).max()))
            out["straight_tension_sum_n"].append(float(res.tensions.sum()))
        aware = distribute_tensions(robot, x, w, method="lbsc", sigma_min=sigma)
        out["aware_status"].append(Status(aware.status).name.lower())
        ok = aware.success and aware.unstrained_lengths is not None and aware.tensions is not None
        out["aware_lam_min"].append(_lam_min(cable_stiffness_matrix(robot, x, aware.unstrained_lengths))
                                    if ok else None)
        out["aware_tension_sum_n"].append(float(aware.tensions.sum()) if ok else None)
    return out


def workspace_study(robot: CableRobot, straight: CableRobot, sigma: float, poses: np.ndarray) -> dict[str, Any]:
    """(c) ``stiffness-feasible:sigma`` (the gravity load, :func:`cdpr.workspace.evaluate`) at
    ``poses`` on the straight twin, on the sagging robot and on its cables without weight
    (:func:`weightless`: EA / L0 springs, the sag-free reference of the fixed-k convention): the
    masks (lists of bools), their counts, and the warnings the sag-aware evaluations gave
    (poses where they did not settle)."""
    from ..workspace import evaluate

    cond = f"stiffness-feasible:{sigma:g}"
    X = np.ascontiguousarray(poses, dtype=float)
    straight_mask = evaluate(straight, X, [cond]).masks["stiffness-feasible"]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sag_mask = evaluate(robot, X, [cond]).masks["stiffness-feasible"]
        free_mask = evaluate(weightless(robot), X, [cond]).masks["stiffness-feasible"]
    return {"sigma_min": float(sigma), "poses": X.tolist(), "straight": [bool(v) for v in straight_mask],
            "sag": [bool(v) for v in sag_mask], "weightless": [bool(v) for v in free_mask],
            "straight_count": int(np.sum(straight_mask)), "sag_count": int(np.sum(sag_mask)),
            "weightless_count": int(np.sum(free_mask)), "total": int(len(X)),
            "warnings": [str(c.message) for c in caught]}


def sag_studies(line: np.ndarray | None = None, grid: np.ndarray | None = None,
                robots: Mapping[str, tuple[str, str, float, float]] | None = None) -> dict[str, Any]:
    """(b) and (c) for every robot of :data:`SAG_ROBOTS` (or ``robots``), on ``line`` and ``grid``
    (default :func:`line_poses`, :func:`grid_poses`): robot name -> ``{"cable", "stiffness",
    "workspace"}``."""
    line = line_poses() if line is None else line
    grid = grid_poses() if grid is None else grid
    out: dict[str, Any] = {}
    for name, (twin, cable, sigma_b, sigma_c) in (SAG_ROBOTS if robots is None else robots).items():
        robot, straight = load_model(name), load_model(twin)
        out[name] = {"cable": cable, "straight_model": twin,
                     "stiffness": stiffness_study(robot, straight, sigma_b, line),
                     "workspace": workspace_study(robot, straight, sigma_c, grid)}
    return out


def sag_case_metrics(res: SimulationResult, case: Case) -> dict[str, Any]:
    """(a) of one run: ``max_error_m`` (the peak position error over the run), ``max_rotation_error_rad``,
    ``final_error_m`` (at the run's end, the pose held), ``held_error_m`` (the largest over the
    case's window, the held part), ``max_tension_error_n`` (the plant's attachment tensions
    against the commanded, largest over the steps under a command) and ``held_tension_error_n``
    (the same over the window), ``completed`` and the controller's and the plant's robots."""
    e = np.linalg.norm(res.error[:, :3], axis=1)
    rot = np.linalg.norm(res.error[:, 3:], axis=1) if res.error.shape[1] > 3 else np.zeros_like(e)
    te = np.abs(res.actual - res.commanded).max(axis=1)
    te[0] = 0.0  # the first step logs the plant before any command
    t0, t1 = case.metrics_window
    win = (res.time >= t0) & (res.time <= t1)
    if not np.any(win):
        win = np.zeros_like(e, dtype=bool)
        win[-1] = True
    return {"title": case.title, "completed": bool(res.completed), "controller_robot": case.robot.name,
            "plant_robot": case.real_robot.name, "max_error_m": float(e.max()),
            "max_rotation_error_rad": float(rot.max()), "final_error_m": float(e[-1]),
            "held_error_m": float(e[win].max()), "max_tension_error_n": float(te.max()),
            "held_tension_error_n": float(te[win].max()), "window_s": [float(t0), float(t1)],
            "duration_s": float(res.time[-1]) if len(res.time) else 0.0}


def plot_sag(runs: Mapping[str, SimulationResult], studies: Mapping[str, Any], title: str = "") -> Any:
    """``sag.png``: top row, per robot of ``studies``, (b) lambda_min along the line (the straight
    model's belief, the weightless cables, the sagging robot at the straight controller's
    lengths, the sag-aware LBSC), and (a) the position error and the tension error of the runs
    (``runs``: case name -> result) against time; bottom row, per robot, (c) the grid's poses
    stiffness-feasible with and without sag."""
    from ..plotting import plt  # pyplot, with the Agg backend cdpr.plotting sets

    names = list(studies)
    fig, axes = plt.subplots(2, max(2, len(names)) + 1, figsize=(5.0 * (len(names) + 1), 8.0), squeeze=False,
                             constrained_layout=True)
    for j, name in enumerate(names):
        st = studies[name]["stiffness"]
        ax = axes[0, j]
        xs = np.array(st["poses"])[:, 0]
        ax.plot(xs, _arr(st["believed"]) / 1e3, "o-", label="straight model (what LBSC believes)")
        ax.plot(xs, _arr(st["weightless"]) / 1e3, "s--", label="weightless cables, EA / L0")
        ax.plot(xs, _arr(st["actual"]) / 1e3, "v-", label="sagging robot, same lengths")
        ax.plot(xs, _arr(st["aware_lam_min"]) / 1e3, "^:", label="sag-aware LBSC")
        ax.axhline(st["sigma_min"] / 1e3, color="k", lw=0.8, ls="--", label="bound")
        ax.set_title(f"(b) {name} ({studies[name]['cable']})\nlambda_min(sym K) along the line", fontsize=9)
        ax.set_xlabel("x (m), y = 0.3 x, z = 2 m")
        ax.set_ylabel("kN/m")
        ax.legend(fontsize=7)
        ws = studies[name]["workspace"]
        ax = axes[1, j]
        P = np.array(ws["poses"])
        s_in, g_in = np.array(ws["straight"]), np.array(ws["sag"])
        ax.scatter(P[:, 0], P[:, 1], s=160, facecolors=np.where(s_in, "C0", "none"), edgecolors="C0",
                   label=f"straight model: {ws['straight_count']} of {ws['total']}")
        ax.scatter(P[:, 0], P[:, 1], s=50, c=np.where(g_in, "C3", "white"), edgecolors="C3", marker="s",
                   label=f"with sag: {ws['sag_count']} of {ws['total']}")
        f_in = np.array(ws["weightless"])
        ax.scatter(P[:, 0] + 0.45, P[:, 1], s=30, c=np.where(f_in, "C2", "white"), edgecolors="C2", marker="D",
                   label=f"weightless EA/L0: {ws['weightless_count']} of {ws['total']}")
        ax.set_title(f"(c) {name}: stiffness-feasible at {ws['sigma_min'] / 1e3:g} kN/m, z = 2 m\n"
                     "(filled: feasible)", fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal")
        ax.set_ylim(-5.5, 7.5)
        ax.legend(fontsize=7, loc="upper center", ncol=2)
    ax_e, ax_t = axes[0, -1], axes[1, -1]
    for k, (case, res) in enumerate(runs.items()):
        style = dict(color=f"C{k // 2}", ls="-" if case.endswith("aware") else "--", lw=1.2)
        e = np.linalg.norm(res.error[:, :3], axis=1)
        te = np.abs(res.actual - res.commanded).max(axis=1)
        ax_e.semilogy(res.time[1:], np.maximum(e[1:] * 1e3, 1e-9), label=case, **style)
        ax_t.semilogy(res.time[1:], np.maximum(te[1:], 1e-6), label=case, **style)
    ax_e.set_title("(a) position error, same sagging plant\n(dashed: straight controller)", fontsize=9)
    ax_e.set_xlabel("time (s)")
    ax_e.set_ylabel("|e| (mm)")
    ax_e.legend(fontsize=7)
    ax_t.set_title("(a) plant's attachment tensions against the commanded\n(largest over the cables)", fontsize=9)
    ax_t.set_xlabel("time (s)")
    ax_t.set_ylabel("N")
    ax_t.legend(fontsize=7)
    for ax in axes[:, len(names):-1].ravel():
        ax.set_visible(False)
    if title:
        fig.suptitle(title, fontsize=11)
    return fig


def _ratio_range(a: list, b: list) -> tuple[float, float]:
    r = _arr(a) / _arr(b)
    r = r[np.isfinite(r)]
    return (float(r.min()), float(r.max())) if len(r) else (float("nan"), float("nan"))


def sag_section(a: Callable[[str], None], metrics: Mapping[str, Any]) -> None:
    """The report's section on sagging cables, every number from ``metrics`` (``metrics["sag"]``:
    ``cases`` (case name -> :func:`sag_case_metrics`) and ``studies`` (:func:`sag_studies`))."""
    cases, studies = metrics.get("cases") or {}, metrics.get("studies") or {}
    a("## Beyond the paper: sagging cables\n")
    a("Two robots with CoGiRo's geometry, each cable a quasi-static elastic catenary: `cogiro_sag` (its 4 mm fibre "
      "rope, 0.011 kg/m) and `cogiro_steel` (an 8 mm steel wire rope, 0.26 kg/m, chosen to show what a heavy cable "
      "does), each beside its straight twin (`*_straight`: the same geometry, limits and EA, massless cables). "
      "Figure: `sag.png`; data: `sag_*.csv`, `metrics.json` (`sag`); docs/sag.md.\n")
    if cases:
        a("**(a) The straight-cable controller on the sagging plant against the sag-aware one** (a 2 m line at z = 2 m "
          "in 2 s, then held; qp, length winches, the own plant with catenary cables):\n")
        a("| case | controller's model | plant | peak error (motion) | error held (window) | final error "
          "| tension error, peak | tension error held |")
        a("|---|---|---|---|---|---|---|---|")
        for n, m in cases.items():
            a(f"| `{n}` | `{m['controller_robot']}` | `{m['plant_robot']}` | {m['max_error_m'] * 1e3:.3g} mm | "
              f"{m['held_error_m'] * 1e3:.3g} mm | {m['final_error_m'] * 1e3:.3g} mm | "
              f"{m['max_tension_error_n']:.4g} N | {m['held_tension_error_n']:.3g} N |")
        a("")
        for robot, (s_case, a_case) in SAG_PAIRS.items():
            if s_case in cases and a_case in cases:
                s, w = cases[s_case], cases[a_case]
                a(f"- **{robot}**: held, the straight controller misses the pose by {s['held_error_m'] * 1e3:.3g} mm "
                  f"and its tensions by {s['held_tension_error_n']:.3g} N (its rest lengths `l - t/k` ignore the sag "
                  f"and the cables' reach); the sag-aware one by {w['held_error_m'] * 1e3:.2g} mm and "
                  f"{w['held_tension_error_n']:.2g} N. During the motion both errors are dominated by the dynamics "
                  f"(peak {s['max_error_m'] * 1e3:.3g} against {w['max_error_m'] * 1e3:.3g} mm; the tension error "
                  f"peaks, {s['max_tension_error_n']:.4g} and {w['max_tension_error_n']:.4g} N, are the held rest "
                  "lengths' ripple over a 10 ms control period on stiff cables).")
        a("")
    for name, st in studies.items():
        b, c = st["stiffness"], st["workspace"]
        lo, hi = _ratio_range(b["actual"], b["believed"])
        wlo, whi = _ratio_range(b["weightless"], b["believed"])
        a(f"**(b) {name} ({st['cable']}): the stiffness LBSC believes against the stiffness the sagging robot has** "
          f"(straight-model LBSC at {b['sigma_min']:g} N/m along the line x = -4..4 m, y = 0.3 x, z = 2 m; "
          "lambda_min(sym K) in N/m at the rest lengths the straight controller commands):\n")
        a("| x (m) | straight LBSC | believed (straight) | weightless cables (EA/L0) | sagging robot "
          "| wrench error there, weightless / sagging | sag-aware LBSC | its lambda_min "
          "| tension sum straight / sag-aware |")
        a("|---|---|---|---|---|---|---|---|---|")
        for k, x in enumerate(b["poses"]):
            a(f"| {x[0]:g} | {b['straight_status'][k]} | {_num(b['believed'][k])} | {_num(b['weightless'][k])} | "
              f"{_num(b['actual'][k])} | {_num(b['wrench_error_weightless_n'][k], '.3g')} / "
              f"{_num(b['wrench_error_n'][k], '.3g', ' N')} | {b['aware_status'][k]} | {_num(b['aware_lam_min'][k])} "
              f"| {_num(b['straight_tension_sum_n'][k], '.4g')} / {_num(b['aware_tension_sum_n'][k], '.4g')} N |")
        a("")
        met = sum(1 for v in b["aware_lam_min"] if v is not None and v >= b["sigma_min"] * (1 - 1e-6))
        a(f"- At the straight controller's lengths the sagging robot has {lo:.3g}-{hi:.3g} times the stiffness "
          f"LBSC believes; the same cables without weight {wlo:.3g}-{whi:.3g} times (the straight model's fixed "
          "k = EA / l_home against EA / L0 at the pose): the difference between the two is the sag. Of the "
          "wrench error the weightless column is that fixed k's share, the rest the sag's. The sag-aware LBSC "
          f"meets the bound at {met} of {len(b['poses'])} poses (the others: their status).")
        a(f"- **(c)** stiffness-feasible at {c['sigma_min']:g} N/m on a {c['total']}-pose grid at z = 2 m: "
          f"{c['straight_count']} poses for the straight model, {c['sag_count']} with sag, "
          f"{c['weightless_count']} for the same cables without weight (EA / L0)"
          + (f" ({len(c['warnings'])} warnings: {'; '.join(c['warnings'])})" if c["warnings"] else "") + ".\n")
